"""The discrete steady state (Newton on the collocated equations) and the spectrum of the linearised operator."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from ..errors import SolverError
from ..problem import ChannelProblem
from .discretisation import Discretisation, default_points


def discrete_steady_state(problem: ChannelProblem, points: int | None = None, *, guess=None, source=None,
                          tol: float = 1e-13, max_iter: int = 60):
    """The steady state of the collocated equations, by Newton's method.

    ``guess`` is a nodal (U, V) pair (default: the steady solver's state);
    ``source`` a pair (S_U, S_z) of time-independent forcings. Returns the state
    vector ``[U, ln V]`` on :func:`chebyshev_grid` ``(points)``.
    """
    if points is None:
        points = default_points(problem)
    disc = Discretisation(problem, points)
    m = disc.m
    if guess is None:
        from ..solution import solve_steady

        ev = solve_steady(problem).evaluate(disc.grid.y)
        guess = (ev["flow_velocity"], ev["thermal_velocity"])
    y = np.r_[np.asarray(guess[0], float), np.log(np.asarray(guess[1], float))]
    prev = math.inf
    for _ in range(max_iter):
        (fu, gz, _), (fu_u, fu_w, gz_u, gz_w), _ = disc.jacobians(y)
        if source is not None:
            fu, gz = fu + source[0], gz + source[1]
        res = np.r_[fu, gz]
        jac = np.block([[fu_u, fu_w], [gz_u, gz_w]])
        bidx, brows = disc.boundary_jacobian(y)
        jac[bidx] = brows
        res[bidx] = disc.boundary_residual(y)
        dy = np.linalg.solve(jac, -res)
        big = np.max(np.abs(dy[m:]))
        if big > 2.0:
            dy *= 2.0 / big
        y = y + dy
        size = max(np.max(np.abs(dy[:m])) / (1.0 + np.max(np.abs(y[:m]))), np.max(np.abs(dy[m:])))
        # converged, or at the round-off floor (the updates stopped shrinking below 1e-9)
        if size < tol or (size < 1e-9 and size > 0.5 * prev):
            return y
        prev = size
    raise SolverError(f"Newton on the discrete steady state did not converge in {max_iter} iterations")


@dataclass(frozen=True)
class StabilityResult:
    """Spectrum of the transient equations linearised about the steady state.

    Perturbations evolve as e^{λτ} (τ in units √(h/g)).

    Attributes
    ----------
    eigenvalues : ndarray (complex)
        Finite eigenvalues, the least stable first.
    slowest_decay_rate : float
        −Re λ₁ (> 0 when the steady state is linearly stable; units √(g/h)).
    growth_rate : float
        max(0, Re λ₁).
    stable : bool
        Re λ₁ < 0.
    y : ndarray
        Chebyshev points.
    mode_flow_velocity, mode_thermal_velocity : ndarray (complex)
        The least stable mode: δU and δV = V·δ(ln V), scaled to max |δU| + max |δV| = 1.
    parity : ndarray of int
        Per eigenvalue: +1 for a mode symmetric about Y = 1/2, −1 antisymmetric (with
        equal walls every mode is one or the other: each gets the parity of its larger
        part), 0 for every mode with unequal walls. A symmetric start (such as rest)
        excites only +1 modes.
    points : int
    """

    eigenvalues: np.ndarray = field(repr=False)
    slowest_decay_rate: float
    growth_rate: float
    stable: bool
    y: np.ndarray = field(repr=False)
    mode_flow_velocity: np.ndarray = field(repr=False)
    mode_thermal_velocity: np.ndarray = field(repr=False)
    parity: np.ndarray = field(repr=False)
    points: int

    @property
    def slowest_symmetric_decay_rate(self) -> float:
        """−Re λ of the least stable mode symmetric about Y = 1/2 (what a symmetric start shows)."""
        sym = self.eigenvalues[self.parity == 1]
        return float(-sym[0].real) if len(sym) else math.nan


def linear_stability(problem: ChannelProblem, points: int | None = None) -> StabilityResult:
    r"""Eigenvalues of M δẏ = J δy about the discrete steady state.

    J is the Jacobian of the collocated right-hand sides (∂τU, ∂τz) with respect to
    (U, ln V), with the wall conditions (linearised, with slip heating) as its boundary rows; M is the
    Jacobian of (U, z) with respect to (U, ln V) (identity for U, the rank-one
    corrected (1+6t)I − 3t·1·(2wV²/Q)ᵀ for z) with zero boundary rows, so the
    wall rows give infinite eigenvalues, which are dropped. The generalised problem
    is solved by QZ (:func:`scipy.linalg.eig`).
    """
    if points is None:
        points = default_points(problem)
    disc = Discretisation(problem, points)
    m = disc.m
    y = discrete_steady_state(problem, points)
    (_, _, _), (fu_u, fu_w, gz_u, gz_w), z_w = disc.jacobians(y)
    bidx, brows = disc.boundary_jacobian(y)
    jac = np.block([[fu_u, fu_w], [gz_u, gz_w]])
    mass = np.block([[np.eye(m), np.zeros((m, m))], [np.zeros((m, m)), z_w]])
    jac[bidx] = brows
    mass[bidx] = 0.0
    lam, vec = scipy.linalg.eig(jac, mass)
    finite = np.isfinite(lam) & (np.abs(lam) < 1e14)
    lam, vec = lam[finite], vec[:, finite]
    # slowest decay first; the two members of a complex pair share their real part (to round-off:
    # compared at 10 significant digits), so ties are broken by the imaginary part, +Im first: the
    # order (and the mode reported as the slowest) must not depend on which member LAPACK returns first
    key = np.array([float(f"{v:.10g}") for v in -lam.real])
    order = np.lexsort((-lam.imag, key))
    lam, vec = lam[order], vec[:, order]
    if problem.symmetric:
        # equal walls: the operator commutes with the reflection Y -> 1 - Y, so every mode is symmetric
        # or antisymmetric, and each is labelled by whichever part of it is larger. A threshold on the
        # other part would mislabel modes whose round-off (in a cold plug, 1e-6 of the mode) depends on
        # the BLAS's summation order.
        flip = np.r_[np.arange(m)[::-1], m + np.arange(m)[::-1]]
        odd = np.linalg.norm(vec - vec[flip], axis=0)
        even = np.linalg.norm(vec + vec[flip], axis=0)
        parity = np.where(odd <= even, 1, -1)
    else:
        parity = np.zeros(len(lam), dtype=int)  # unequal walls: no reflection symmetry
    v0 = np.exp(y[m:])
    du, dv = vec[:m, 0], v0 * vec[m:, 0]
    scale = np.max(np.abs(du)) + np.max(np.abs(dv))
    k = np.argmax(np.abs(du) + np.abs(dv))
    phase = (du + dv)[k] / abs((du + dv)[k]) if abs((du + dv)[k]) > 0 else 1.0
    lead = float(lam[0].real)
    return StabilityResult(eigenvalues=lam, slowest_decay_rate=-lead, growth_rate=max(0.0, lead), stable=lead < 0,
                           y=disc.grid.y.copy(), mode_flow_velocity=du / scale / phase,
                           mode_thermal_velocity=dv / scale / phase, parity=parity, points=points)
