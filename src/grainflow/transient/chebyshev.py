"""Chebyshev–Gauss–Lobatto collocation on [0, 1]: points, differentiation matrices, Clenshaw–Curtis weights."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
import scipy.interpolate


@dataclass(frozen=True)
class ChebyshevGrid:
    """Chebyshev–Gauss–Lobatto points of [0, 1] with differentiation and quadrature.

    Attributes
    ----------
    y : ndarray, shape (n + 1,)
        Points Y_k = (1 − cos(πk/n))/2, ascending from the wall Y = 0 to the wall Y = 1.
    d1, d2 : ndarray, shape (n + 1, n + 1)
        First and second derivative matrices (exact for polynomials of degree ≤ n).
    weights : ndarray, shape (n + 1,)
        Clenshaw–Curtis weights: Σ w_k f(Y_k) = ∫₀¹ f dY for polynomials of degree ≤ n.
    """

    n: int
    y: np.ndarray = field(repr=False)
    d1: np.ndarray = field(repr=False)
    d2: np.ndarray = field(repr=False)
    weights: np.ndarray = field(repr=False)

    def interpolate(self, values, y):
        """Barycentric interpolation of nodal ``values`` (last axis) to points ``y``."""
        return scipy.interpolate.barycentric_interpolate(self.y, np.asarray(values).T, np.asarray(y)).T


@lru_cache(maxsize=16)
def chebyshev_grid(n: int) -> ChebyshevGrid:
    """Chebyshev–Gauss–Lobatto grid of n intervals on [0, 1] (Trefethen, *Spectral Methods in MATLAB*, 2000)."""
    k = np.arange(n + 1)
    x = np.cos(np.pi * k / n)  # 1 ... -1
    c = np.where((k == 0) | (k == n), 2.0, 1.0) * (-1.0) ** k
    dx = x[:, None] - x[None, :]
    d = np.outer(c, 1.0 / c) / (dx + np.eye(n + 1))
    d -= np.diag(d.sum(axis=1))  # negative-sum trick: exact derivative of constants
    # Clenshaw–Curtis weights on [-1, 1]
    theta = np.pi * k / n
    w = np.zeros(n + 1)
    inner = np.arange(1, n)
    v = np.ones(n - 1)
    if n % 2 == 0:
        w[0] = w[n] = 1.0 / (n * n - 1)
        for j in range(1, n // 2):
            v -= 2.0 * np.cos(2 * j * theta[inner]) / (4 * j * j - 1)
        v -= np.cos(n * theta[inner]) / (n * n - 1)
    else:
        w[0] = w[n] = 1.0 / (n * n)
        for j in range(1, (n - 1) // 2 + 1):
            v -= 2.0 * np.cos(2 * j * theta[inner]) / (4 * j * j - 1)
    w[inner] = 2.0 * v / n
    # map x in [-1, 1] to Y = (1 - x)/2 in [0, 1]: d/dY = -2 d/dx, dY = dx/2
    y = (1.0 - x) / 2.0
    d1 = -2.0 * d
    for arr in (y, d1, w):
        arr.setflags(write=False)
    d2 = d1 @ d1
    d2.setflags(write=False)
    return ChebyshevGrid(n=n, y=y, d1=d1, d2=d2, weights=w / 2.0)
