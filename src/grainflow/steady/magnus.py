r"""Pure-numpy steady solver (`method="magnus"`): Sturm-bracketed shooting with a sixth-order Magnus integrator.

The half-channel problem :math:`\phi'' = (\beta - \mu\xi^2)\phi` (see
:mod:`grainflow.steady.mode`) is the linear system :math:`y' = A(\xi)y`,
:math:`y = (\phi, \phi')`, :math:`A = \begin{pmatrix}0&1\\ \beta-\mu\xi^2&0\end{pmatrix}`.
Each step applies :math:`\exp\Omega`, with Ω the sixth-order Magnus expansion
on three Gauss-Legendre points (Blanes, Casas & Oteo 2009, Phys. Rep. 470,
eqs. 251, 257). Why Magnus: it is exact for constant coefficients, so steps
may span many e-foldings of the growing exponential in the plug and many
radians of oscillation without loss of accuracy; only the variation of the
coefficient limits the step. The 2x2 exponential is closed-form
(:math:`\exp\Omega = \cosh s\,I + \sinh s/s\,\Omega`, :math:`s^2 = -\det\Omega`).

The solution is shot from the centre (:math:`\phi = 1, \phi' = 0`), where the
wanted solution is the growing one, so the integration is stable however wide
the plug; it is renormalised after every step. The eigenvalue is bracketed
by the Sturm criterion of :func:`grainflow.steady.mode.bracket_principal` and
polished by Brent's method; a second solve at half the step gives the error
estimate.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq

from ..errors import InputError
from .mode import (PrincipalMode, bracket_principal, count_sign_changes, eigenvalue_lower_bound, mesh_size,
                   phase_mesh)

#: largest mesh the numpy path takes (its step loop runs in Python: about 0.1 s per 10^4 nodes and shot, tens of shots)
MAX_NODES = 2.5e4

_S15 = math.sqrt(15.0)
_GAUSS3 = np.array([0.5 - _S15 / 10, 0.5, 0.5 + _S15 / 10])


def _comm(x, y):
    """Commutator of traceless 2x2 matrices stored as (p, b, c) for [[p, b], [c, -p]]."""
    p1, b1, c1 = x
    p2, b2, c2 = y
    return (b1 * c2 - b2 * c1, 2.0 * (p1 * b2 - p2 * b1), 2.0 * (p2 * c1 - p1 * c2))


def _lin(*terms):
    """Linear combination sum(w * X) of (p, b, c) triples given as (w, X) pairs."""
    return tuple(sum(w * x[i] for w, x in terms) for i in range(3))


def step_propagators(xi, mu, beta):
    r"""Sixth-order Magnus propagators of all steps of the mesh ``xi``.

    Returns
    -------
    ndarray, shape (n-1, 2, 2)
        :math:`\exp\Omega_n`, mapping :math:`(\phi, \phi')` at ``xi[n]`` to ``xi[n+1]``.
    """
    h = np.diff(xi)
    x = xi[:-1, None] + _GAUSS3[None, :] * h[:, None]
    c = beta - mu * x * x  # phi'' = c phi at the Gauss points
    zero = np.zeros_like(h)
    a1 = (zero, h, h * c[:, 1])
    a2 = (zero, zero, (_S15 / 3.0) * h * (c[:, 2] - c[:, 0]))
    a3 = (zero, zero, (10.0 / 3.0) * h * (c[:, 2] - 2.0 * c[:, 1] + c[:, 0]))
    c1 = _comm(a1, a2)
    c2 = _lin((-1.0 / 60.0, _comm(a1, _lin((2.0, a3), (1.0, c1)))),)
    om = _lin(
        (1.0, a1),
        (1.0 / 12.0, a3),
        (1.0 / 240.0, _comm(_lin((-20.0, a1), (-1.0, a3), (1.0, c1)), _lin((1.0, a2), (1.0, c2)))),
    )
    p, b, cc = om
    z = p * p + b * cc
    r = np.sqrt(np.abs(z))
    with np.errstate(over="ignore", invalid="ignore"):
        ch = np.where(z > 0, np.cosh(r), np.cos(r))
        sh = np.where(z > 0, np.sinh(r), np.sin(r)) / np.where(r > 0, r, 1.0)
    small = np.abs(z) < 1e-6  # series avoids 0/0 and cancellation
    ch = np.where(small, 1.0 + z / 2 + z * z / 24, ch)
    sh = np.where(small, 1.0 + z / 6 + z * z / 120, sh)
    out = np.empty((h.size, 2, 2))
    out[:, 0, 0] = ch + sh * p
    out[:, 0, 1] = sh * b
    out[:, 1, 0] = sh * cc
    out[:, 1, 1] = ch - sh * p
    return out


def propagate(prop):
    r"""Carry :math:`(\phi, \phi') = (1, 0)` from the centre through the steps.

    Returns unit direction vectors at every node and the log of the dropped
    scale factors, so that :math:`\phi_n = \hat\phi_n e^{L_n}` without overflow.
    """
    m = prop.reshape(-1, 4).tolist()
    n = len(m) + 1
    vs = [0.0] * n
    ws = [0.0] * n
    logs = [0.0] * n
    v, w, lg = 1.0, 0.0, 0.0
    vs[0] = 1.0
    log = math.log
    for i, (e00, e01, e10, e11) in enumerate(m, start=1):
        v, w = e00 * v + e01 * w, e10 * v + e11 * w
        s = abs(v) + abs(w)
        v /= s
        w /= s
        lg += log(s)
        vs[i], ws[i], logs[i] = v, w, lg
    return np.array(vs), np.array(ws), np.array(logs)


def _end_state(prop):
    """Direction at the wall only (no storage), for root finding."""
    v, w = 1.0, 0.0
    zeros = 0
    for e00, e01, e10, e11 in prop.reshape(-1, 4).tolist():
        v_new, w = e00 * v + e01 * w, e10 * v + e11 * w
        if v_new * v < 0:
            zeros += 1
        v = v_new
        s = abs(v) + abs(w)
        v /= s
        w /= s
    return v, w, zeros


def _mismatch(v, w, kappa_w):
    """G = cos(theta - arctan kappa_w) of the Prüfer angle at the wall (> 0 below mu_1)."""
    return (w + kappa_w * v) / (math.hypot(v, w) * math.hypot(1.0, kappa_w))


def solve(beta, kappa_w, *, slip_heating=0.0, steps_per_phase=4.0, extra_xi=None, xtol=1e-15, estimate_error=True):
    r"""Principal mode of :math:`-\phi'' + \beta\phi = \mu\xi^2\phi` with the channel's conditions.

    Parameters
    ----------
    beta, kappa_w : float
        Dissipation coefficient and wall Robin coefficient (see
        :class:`grainflow.problem.ChannelProblem`).
    slip_heating : float
        λ ≥ 0: the wall condition is :math:`\phi' + (\kappa_w - \lambda\mu)\phi = 0` (slip heating,
        docs/model.md). The mismatch G is then read against the μ-dependent coefficient; it
        is still positive below μ1 and the Sturm bracket holds (the target angle falls with μ).
        The mesh then resolves the plug like a band (the mode may sit in a wall-heated layer).
    steps_per_phase : float
        Magnus steps per unit of WKB phase (see :func:`~grainflow.steady.mode.phase_mesh`).
        The final solve uses twice this; the error estimate is the difference.
    extra_xi : array_like, optional
        Nodes (in ξ) where the eigenfunction is wanted exactly (output points).
    xtol : float
        Relative tolerance of the root finder on μ.
    estimate_error : bool
        Solve once more on the coarser mesh to estimate the discretisation error.

    Returns
    -------
    PrincipalMode
    """
    lam = float(slip_heating)
    dens = 1.0 if lam > 0 else 0.1  # plug density of the mesh
    mesh = lambda mu, spp, **kw: phase_mesh(mu, beta, spp, plug_density=dens, **kw)  # noqa: E731
    mu_bound = eigenvalue_lower_bound(beta, kappa_w, lam)
    n_nodes = mesh_size(mu_bound, beta, 2 * steps_per_phase, plug_density=dens)
    if n_nodes > MAX_NODES:
        raise InputError("method", "fast for this problem", "magnus",
                         f"method 'magnus' integrates the whole plug: about {n_nodes:.2g} nodes, beyond its limit "
                         f"of {MAX_NODES:g}; the fast method starts inside a deep plug")
    shots = 0

    def end(mu, xi):
        nonlocal shots
        shots += 1
        v, w, z = _end_state(step_propagators(xi, mu, beta))
        return _mismatch(v, w, kappa_w - lam * mu), z

    coarse = max(2.0, steps_per_phase / 2)
    mu_lo, mu_hi, _ = bracket_principal(lambda mu: end(mu, mesh(mu, coarse)), mu_bound)

    def root(xi, lo, hi):
        return brentq(lambda mu: end(mu, xi)[0], lo, hi, xtol=1e-300, rtol=max(xtol, 1e-15), maxiter=200)

    mu = root(mesh(mu_hi, coarse), mu_lo, mu_hi)

    def polish(xi, mu0):
        # The mesh now follows mu0; the root moves by the discretisation error only.
        w = 1e-8
        while True:
            lo, hi = mu0 * (1 - w), mu0 * (1 + w)
            lo, hi = max(lo, mu_lo), min(hi, mu_hi)
            g_lo, z_lo = end(lo, xi)
            g_hi, z_hi = end(hi, xi)
            if g_lo > 0 and g_hi <= 0 and z_lo == 0 and z_hi == 0:
                return root(xi, lo, hi)
            if lo == mu_lo and hi == mu_hi:
                return root(xi, mu_lo, mu_hi)
            w *= 100.0

    err = float("nan")
    if estimate_error:
        mu_c = polish(mesh(mu, steps_per_phase), mu)
    xi = mesh(mu, 2 * steps_per_phase, extra=extra_xi)
    mu_f = polish(xi, mu)
    if estimate_error:
        err = abs(mu_f - mu_c) / mu_f
    v, w, lg = propagate(step_propagators(xi, mu_f, beta))
    scale = np.exp(lg - lg.max())
    phi, dphi = v * scale, w * scale
    # zeros from the unit direction vectors: deep in a plug phi underflows to exact zeros, which are not sign changes
    zeros = count_sign_changes(v)
    ok = zeros == 0 and np.all(phi >= 0)
    return PrincipalMode(
        eigenvalue=mu_f,
        xi=xi,
        phi=phi,
        dphi=dphi,
        method="magnus",
        success=bool(ok),
        message="principal mode (no interior zero)" if ok else f"eigenfunction has {zeros} zeros",
        eigenvalue_error=err,
        n_shots=shots,
        info={"nodes": int(xi.size), "steps_per_phase": 2 * steps_per_phase},
    )
