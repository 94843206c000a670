r"""Haff's own procedure: shoot from the wall, adjust P0 until dV/dY = 0 at the midline.

The paper (after [14]) integrates [11] from the wall with an arbitrary
:math:`V_0` and the slope from [14], and changes :math:`P_0` until the midline
condition holds. Here the integration is scipy's DOP853 at ``rtol = 1e-13``,
the adjustment is Brent's method inside a Sturm bracket (so the principal mode
is still guaranteed), and the normalisation [16] is applied afterwards. No
error estimate is given (``eigenvalue_error`` is nan).

Where it cannot work: integrating from the wall into a plug, the wanted
solution decays like :math:`e^{-\int\sqrt{c}}` (c = β − μξ² > 0 in the plug)
while the integration error grows like :math:`e^{+\int\sqrt{c}}`, so the
midline condition is contaminated by a factor :math:`e^{2\int\sqrt c}`. The
eigenvalue itself stays accurate for a while (measured: 1e-14 at an
amplification of 1e8), but past ~1e12 the mismatch is noise and no Sturm
bracket is found. The method then reports failure (``success = False``) with
the amplification — in wide plugs, not at random.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from ..errors import SolverError
from .mode import PrincipalMode, bracket_principal, count_sign_changes, eigenvalue_lower_bound, phase_mesh

_RTOL = 1e-13


def plug_amplification(mu, beta, n=4001):
    r"""Growth of integration error from wall to centre, :math:`\exp(2\int_0^{1/2}\sqrt{\max(c,0)}\,d\xi)`,
    as a base-10 exponent."""
    s = np.linspace(0.0, 0.5, n)
    root = np.sqrt(np.maximum(beta - mu * s * s, 0.0))
    return 2.0 * float(np.sum(0.5 * (root[1:] + root[:-1]) * np.diff(s))) / math.log(10.0)


def _shoot(mu, beta, kappa_w, xi_desc, lam=0.0):
    def rhs(x, y):
        return (y[1], (beta - mu * x * x) * y[0])

    # the wall condition [14] with slip heating: phi' = -(kappa_w - lam mu) phi at the wall
    sol = solve_ivp(
        rhs, (0.5, 0.0), (1.0, -(kappa_w - lam * mu)), method="DOP853", t_eval=xi_desc, rtol=_RTOL, atol=1e-20
    )
    if sol.status != 0 or not np.all(np.isfinite(sol.y)):
        raise SolverError(f"integration from the wall failed: {sol.message}")
    return sol.y


def solve(beta, kappa_w, *, slip_heating=0.0, extra_xi=None, steps_per_phase=8.0, max_amplification=12.0):
    r"""Principal mode by Haff's wall-to-centre shooting.

    Parameters
    ----------
    beta, kappa_w, slip_heating : float
        As in :func:`grainflow.steady.magnus.solve` (with slip heating the wall slope of each
        shot is -(κ_w − λμ) φ, and the centre slope still changes sign only at the eigenvalues).
    extra_xi : array_like, optional
        Output nodes (in ξ).
    steps_per_phase : float
        Density of the output/quadrature nodes (the integrator's own steps are adaptive).
    max_amplification : float
        Largest base-10 exponent of the plug amplification (see
        :func:`plug_amplification`) for which a result is vouched for.

    Returns
    -------
    PrincipalMode
    """
    shots = 0

    def g(mu):
        nonlocal shots
        shots += 1
        xi = phase_mesh(mu, beta, 2.0, plug_density=dens)[::-1]
        y = _shoot(mu, beta, kappa_w, xi, lam)
        v0, w0 = y[0, -1], y[1, -1]
        # below mu_1 the centre slope dphi/dxi is negative (phi rises from the wall inwards)
        return -w0 / math.hypot(v0, w0), count_sign_changes(y[0])

    def failed(message):
        empty = np.array([])
        return PrincipalMode(eigenvalue=float("nan"), xi=empty, phi=empty, dphi=empty, method="shooting",
                             success=False, message=message, n_shots=shots)

    lam = float(slip_heating)
    dens = 1.0 if lam > 0 else 0.1  # plug density of the mesh (a wall-heated layer is resolved like a band)
    mu_lo = eigenvalue_lower_bound(beta, kappa_w, lam)
    amp = plug_amplification(mu_lo, beta)
    if amp > 300:  # the wanted solution underflows against the growing one: do not try
        return failed(
            f"plug too wide for shooting from the wall: integration error grows by ~1e{amp:.0f} "
            "towards the centre (growing exponential); use the default method"
        )
    try:
        lo, hi, _ = bracket_principal(g, mu_lo, max_iter=60)
        mu = brentq(lambda m: g(m)[0], lo, hi, xtol=1e-300, rtol=1e-15, maxiter=200)
    except SolverError as exc:
        return failed(f"{exc}: plug too wide for shooting from the wall (error amplification ~1e{amp:.0f})")
    amp = plug_amplification(mu, beta)
    xi = phase_mesh(mu, beta, steps_per_phase, extra=extra_xi, plug_density=dens)
    y = _shoot(mu, beta, kappa_w, xi[::-1], lam)
    phi, dphi = y[0][::-1], y[1][::-1]
    s = np.max(np.abs(phi))
    phi, dphi = phi / s, dphi / s
    zeros = count_sign_changes(phi)
    ok = zeros == 0 and amp <= max_amplification
    msg = "principal mode (no interior zero)" if ok else (
        f"eigenfunction has {zeros} zeros" if zeros
        else f"plug too wide for shooting from the wall (error amplification ~1e{amp:.0f})"
    )
    return PrincipalMode(
        eigenvalue=mu, xi=xi, phi=phi, dphi=dphi, method="shooting", success=bool(ok), message=msg,
        n_shots=shots, info={"nodes": int(xi.size), "amplification_log10": amp},
    )
