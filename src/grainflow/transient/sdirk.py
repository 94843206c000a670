"""One step of the two-stage SDIRK2 of Alexander (1977): the Newton stage solves and the error estimate.

Each stage is a Newton solve with the analytic Jacobian of :class:`~.discretisation.Discretisation`,
the wall conditions as its algebraic rows; the embedded first-order error estimate is filtered
through the stage matrix (Shampine's filter).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.linalg

from .discretisation import Discretisation

#: SDIRK2 coefficient (Alexander 1977): L-stable, stiffly accurate, order 2
SDIRK_GAMMA = 1.0 - 1.0 / math.sqrt(2.0)


class _NewtonFailure(Exception):
    pass


@dataclass
class _Stage:
    y: np.ndarray
    k_u: np.ndarray  # stage derivatives on the interior rows
    k_z: np.ndarray
    lu: tuple
    iterations: int


def _stage_residual(disc, y, base_u, base_z, h, source):
    fu, gz, _ = disc.rates(y)
    if source is not None:
        fu = fu + source[0]
        gz = gz + source[1]
    u, w = disc.split(y)
    res = np.r_[u - base_u - h * fu, disc.z_of(w) - base_z - h * gz]
    bidx, _ = disc.boundary_rows()
    res[bidx] = disc.boundary_residual(y)
    return res


def _stage_matrix(disc, y, h):
    """LU of ∂(stage residual)/∂(U, w) at y (wall rows included)."""
    m = disc.m
    (_, _, _), (fu_u, fu_w, gz_u, gz_w), z_w = disc.jacobians(y)
    jac = np.empty((2 * m, 2 * m))
    jac[:m, :m] = np.eye(m) - h * fu_u
    jac[:m, m:] = -h * fu_w
    jac[m:, :m] = -h * gz_u
    jac[m:, m:] = z_w - h * gz_w
    bidx, brows = disc.boundary_jacobian(y)
    jac[bidx] = brows
    return scipy.linalg.lu_factor(jac, check_finite=False)


def _solve_stage(disc: Discretisation, guess, base_u, base_z, h, source, newton_tol, max_iter, lu=None) -> _Stage:
    """Solve U − base_u − h ∂τU = 0, z − base_z − h ∂τz = 0 (interior) with the wall rows.

    Simplified Newton: the stage matrix ``lu`` (from the previous stage of the same
    step, whose h is the same) is reused while it contracts well, and rebuilt at the
    current iterate when it does not (then the iteration is full Newton).
    """
    m, inner = disc.m, disc.interior
    y = guess.copy()
    built_at = 0  # iteration at which lu was built (0: passed in)
    prev = math.inf
    with np.errstate(over="raise", invalid="raise", divide="raise"):
        for it in range(1, max_iter + 1):
            try:
                if lu is None:
                    lu, built_at = _stage_matrix(disc, y, h), it
                res = _stage_residual(disc, y, base_u, base_z, h, source)
            except FloatingPointError as exc:
                raise _NewtonFailure(str(exc)) from None
            dy = scipy.linalg.lu_solve(lu, -res, check_finite=False)
            if not np.all(np.isfinite(dy)):
                raise _NewtonFailure("non-finite Newton update")
            # Where V is within 1e-3 of its maximum, ln V may not jump by more than 2 in
            # one iteration (a factor e² in V); colder points by at most 20.
            v = np.exp(y[m:])
            warm = v >= 1e-3 * v.max()
            big = np.max(np.abs(dy[m:][warm]))
            if big > 2.0:
                dy *= 2.0 / big
            np.clip(dy[m:], -20.0, 20.0, out=dy[m:])
            y = y + dy
            # converged: the updates of U and of V = e^w, relative to their maxima, are below
            # newton_tol (in a cold plug ln V itself cannot settle to 1e-11: the terms ∝ 1/V
            # amplify round-off there, and nothing depends on it) ...
            size = max(np.max(np.abs(dy[:m])) / (1.0 + np.max(np.abs(y[:m]))),
                       np.max(v * np.abs(dy[m:])) / v.max())
            # ... or stagnating at the round-off floor under full Newton (measured ~1e-10 in
            # U for a plug with V/max V ~ 1e-8, where the viscosity ∝ 1/V is 1e8 times larger)
            floor = built_at == it and size < 1e3 * newton_tol and size > 0.5 * prev
            if (size < newton_tol or floor) and big <= 2.0:
                u, w = disc.split(y)
                k_u = (u - base_u)[inner] / h
                k_z = (disc.z_of(w) - base_z)[inner] / h
                return _Stage(y, k_u, k_z, lu, it)
            if size > 0.3 * prev and built_at != it:  # slow contraction: a fresh matrix next
                lu = None
            prev = size
    raise _NewtonFailure(f"Newton did not converge in {max_iter} iterations")


def _sdirk2_step(disc, y, tau, dt, source_fn, newton_tol, max_iter):
    """One SDIRK2 step: returns (y_new, stages, error estimate in (U, w) on all rows)."""
    g = SDIRK_GAMMA
    m, inner = disc.m, disc.interior
    u0, w0 = disc.split(y)
    z0 = disc.z_of(w0)
    h = g * dt
    src1 = None if source_fn is None else source_fn(tau + g * dt)
    s1 = _solve_stage(disc, y, u0, z0, h, src1, newton_tol, max_iter)
    bu, bz = u0.copy(), z0.copy()
    bu[inner] += dt * (1.0 - g) * s1.k_u
    bz[inner] += dt * (1.0 - g) * s1.k_z
    src2 = None if source_fn is None else source_fn(tau + dt)
    s2 = _solve_stage(disc, s1.y, bu, bz, h, src2, newton_tol, max_iter, lu=s1.lu)
    est = np.zeros(2 * m)
    est[inner] = dt * g * (s1.k_u - s2.k_u)
    est[m + inner] = dt * g * (s1.k_z - s2.k_z)
    # Shampine's filter: (stage matrix)^-1 · estimate, in the variables (U, w)
    err = scipy.linalg.lu_solve(s2.lu, est, check_finite=False)
    return s2.y, (s1, s2), err
