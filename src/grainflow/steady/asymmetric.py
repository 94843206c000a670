r"""Unequal walls: the principal mode when the two walls differ, and the stress offset Σ0.

With different wall coefficients :math:`\kappa_0` (wall at Y = 0) and
:math:`\kappa_1` (Y = 1) the stress :math:`\Sigma = \Sigma_0 - Y` vanishes at the
unknown :math:`Y = \Sigma_0`, the velocity maximum. In the stress coordinate
:math:`\xi = \Sigma_0 - Y \in [\Sigma_0 - 1, \Sigma_0]`

.. math::

    -\phi'' + \beta\phi = \mu\xi^2\phi,\qquad
    \phi' + \kappa_0\phi = 0\ \text{at}\ \xi = \Sigma_0,\qquad
    \phi' - \kappa_1\phi = 0\ \text{at}\ \xi = \Sigma_0 - 1,

and no slip at both walls fixes Σ0 (docs/model.md, Unequal walls): :math:`U(1) \propto \int_0^1(\Sigma_0 - Y)V\,dY = \int\xi\phi\,d\xi = 0`.

Method. Shoot from the zero-stress point ξ = 0 outwards to both walls, where the
wanted solution is the growing one on each side (stable however wide the plug):
:math:`(\phi, \phi') = (1, s)` towards wall 0 and, mirrored, :math:`(1, -s)` towards
wall 1 (x = −ξ). Three unknowns :math:`(\mu, \Sigma_0, s)` meet three conditions — the
Prüfer angle at each wall equals its target :math:`\pi/2 + \arctan\kappa_i`, and
:math:`M_0 = M_1` for the moments :math:`M_i = \int x\phi\,dx` of the two halves — by
Newton's method with an analytic Jacobian: :math:`\partial\theta/\partial\mu = \int x^2\phi^2/\rho^2`,
:math:`\partial\theta/\partial X = (\phi'^2 - c\phi^2)/\rho^2`, :math:`\partial\theta/\partial s = \mp W/\rho^2`
(W = 1 the Wronskian with :math:`\psi = \partial\phi/\partial s`, carried along), and
:math:`\partial M/\partial s = \pm\int x\psi`; only :math:`\partial M/\partial\mu` is a finite difference on a
frozen mesh. The iteration starts from the symmetric solution and, when the walls
differ much, walks there by continuation in the wall coefficients. A mode with no
zero on either side is the principal one (Sturm).

In a wide plug the two shear bands barely couple: the angle conditions then fix μ
and Σ0 (both bands must have the same local eigenvalue) and the no-slip condition
fixes s, the ratio of the bands' amplitudes — the system stays well conditioned.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..errors import SolverError
from . import fast
from .fast import (PLUG_KEEP, PLUG_MARGIN, _density_near, _full_point, _magnus, _phase_to, _plug_phase_left,
                   prufer_scale)

_BIG = 1e120
#: most continuation steps with slip heating (without slip: 60); the walls' slips can differ by ten decades
SLIP_STEPS = 200
#: a deep plug with slip heating: the shortest plug (WKB phase) a half may start at the zero-stress point on
SHORT_PLUG = 40.0


@njit(cache=True)
def _mesh_to(mesh_mu, beta, spp, x_end, x_start, x_full):
    """Nodes from x_start (0, or a point in a deep plug) to x_end, one step per 1/spp of local phase at ``mesh_mu``
    (the density of :func:`grainflow.steady.fast._density_near`; ``x_full`` > x_end: the plain one)."""
    cap = 64 + int(spp * (4.0 * PLUG_KEEP * 0.05 + (x_end - x_start) * (
        math.sqrt(max(mesh_mu * x_end * x_end - beta, 0.0)) + (mesh_mu + 1.0) ** (1.0 / 3.0) + 16.0)))
    xs = np.empty(cap)
    xs[0] = x_start
    n = 1
    x = x_start
    h = 1.0 / (spp * _density_near(x_start, mesh_mu, beta, x_full))
    while x < x_end:
        h = 1.0 / (spp * _density_near(min(x + 0.5 * h, x_end), mesh_mu, beta, x_full))
        if x + h > x_end - 1e-3 * h:
            h = x_end - x
        if n >= xs.size:
            grown = np.empty(2 * xs.size)
            grown[:n] = xs[:n]
            xs = grown
        x = x + h
        xs[n] = x
        n += 1
    xs[n - 1] = x_end
    return xs[:n]


@njit(cache=True, inline="always")
def _growing_slope(x0, mu, beta):
    """phi'/phi of the growing WKB solution at x0 in a plug, sqrt(c) - c'/(4c) (also at x0 = 0, unlike
    :func:`grainflow.steady.fast._start_slope`, whose centre start is the even mode)."""
    c = beta - mu * x0 * x0
    return math.sqrt(c) + 0.5 * mu * x0 / c


@njit(cache=True)
def _half(xs, mu, beta, s, k, store, phi, dphi, logs, wkb):
    """Shoot (phi, phi') = (1, s) and psi = d phi/d s, (0, 1), from x = xs[0] over the nodes ``xs``.

    xs[0] is the matching point: the zero-stress point 0, or (with slip heating) a point on
    either side of it. ``wkb`` (a deep plug, xs[0] > 0): the start is the growing WKB solution
    instead and s is unused.
    Returns (theta, zeros, log_scale, v, w, dth_dmu_hat, moment_hat, dmoment_ds_hat, psi_end), where
    v, w are phi, phi' at the end, theta the Prüfer angle of scale k, and *_hat quantities are in
    the scale exp(log_scale) (dth_dmu is returned already divided by k^2 phi^2 + phi'^2).
    """
    v, w, p, q = 1.0, _growing_slope(xs[0], mu, beta) if wkb else s, 0.0, 1.0
    lg = 0.0
    zeros = 0
    integ = 0.0  # int x^2 phi^2
    mom = 0.0  # int x phi
    momp = 0.0  # int x psi
    if store:
        phi[0], dphi[0], logs[0] = 1.0, s, 0.0
    for i in range(xs.size - 1):
        x0 = xs[i]
        x1 = xs[i + 1]
        h = x1 - x0
        e00, e01, e10, e11 = _magnus(x0, h, mu, beta)
        v1 = e00 * v + e01 * w
        w1 = e10 * v + e11 * w
        p1 = e00 * p + e01 * q
        q1 = e10 * p + e11 * q
        # cubic-Hermite quadratures (fourth order: they only steer Newton) of x^2 phi^2 and x psi
        fa, fb = x0 * x0 * v * v, x1 * x1 * v1 * v1
        da, db = 2.0 * x0 * v * (v + x0 * w), 2.0 * x1 * v1 * (v1 + x1 * w1)
        integ += h * (0.5 * (fa + fb) + h * (da - db) / 12.0)
        # the moment fixes Sigma0 and s through no slip: quintic Hermite (sixth order, like the steps)
        c0 = beta - mu * x0 * x0
        c1 = beta - mu * x1 * x1
        mom += h * (0.5 * (x0 * v + x1 * v1) + h * (((v + x0 * w) - (v1 + x1 * w1)) / 10.0
                                                   + h * ((2.0 * w + x0 * c0 * v) + (2.0 * w1 + x1 * c1 * v1)) / 120.0))
        momp += h * (0.5 * (x0 * p + x1 * p1) + h * ((p + x0 * q) - (p1 + x1 * q1)) / 12.0)
        if v1 * v < 0.0:
            zeros += 1
        v, w, p, q = v1, w1, p1, q1
        sc = abs(v) + abs(w) + abs(p) + abs(q)
        if sc > _BIG:
            v /= sc
            w /= sc
            p /= sc
            q /= sc
            integ /= sc * sc
            mom /= sc
            momp /= sc
            lg += math.log(sc)
        if store:
            phi[i + 1], dphi[i + 1], logs[i + 1] = v, w, lg
    sg = 1.0 if zeros % 2 == 0 else -1.0
    theta = zeros * math.pi + math.atan2(sg * k * v, sg * w)
    wk = w / k
    return theta, zeros, lg, v, w, integ / (k * (v * v + wk * wk)), mom, momp, p


#: with slip heating, an iterate whose band holds more WKB phase than this is refused (the principal
#: mode's holds about 2; such an iterate would build a mesh of millions of nodes for nothing)
MAX_BAND_PHASE = 30.0


@njit(cache=True)
def _band_phase(mu, beta, x_end):
    """WKB phase of the oscillatory part, the integral of sqrt(mu x^2 - beta) from the turning point to x_end."""
    if mu * x_end * x_end <= beta:
        return 0.0
    a = math.sqrt(mu)
    r = math.sqrt(mu * x_end * x_end - beta)
    if beta <= 0.0:
        return 0.5 * a * x_end * x_end
    return 0.5 * (x_end * r - (beta / a) * math.log((a * x_end + r) / math.sqrt(beta)))


@njit(cache=True)
def _trunc_start(mu, beta, x_end):
    """Start of both halves in a deep plug: the point with PLUG_KEEP of WKB phase left to the turning
    point (see :func:`grainflow.steady.fast._plug_start`), or to the nearer wall ``x_end`` if the plug
    reaches it (a wall-heated layer, with slip heating); -1 if the plug is not deep at this mu."""
    if _phase_to(0.0, x_end, mu, beta) < PLUG_KEEP + 20.0:
        return -1.0
    lo, hi = 0.0, min(math.sqrt(beta / mu), x_end)
    for _ in range(80):
        m = 0.5 * (lo + hi)
        if _phase_to(m, x_end, mu, beta) > PLUG_KEEP:
            lo = m
        else:
            hi = m
    return lo


def _residual(mu, sigma0, s, beta, k0, k1, spp, mesh_mu, jac=True, c0=0.0, c1=0.0, kp=1.0, trunc=False, match=0.0):
    """Residuals (angle at wall 0, angle at wall 1, velocity condition) and their Jacobian in (mu, sigma0, s).

    The velocity condition is U(1) = -c1 U'(1) given U(0) = c0 U'(0) (no slip when c = 0):
    M0 - M1 + c0 X0 phi0(X0) - c1 X1 phi1(X1) = 0 with X0 = sigma0, X1 = 1 - sigma0.
    The wall condition of each half, with slip heating, is phi' + (kappa_i - c_i X_i^2 mu) phi = 0
    (the slip heating c_i X_i^2 mu V grows with the wall stress X_i): its target angle depends on mu
    and sigma0 too, and the Jacobian has those derivatives.

    ``trunc``: a deep plug. Both halves then start inside it, at the same point (with slip, each
    PLUG_KEEP before its own end), on the growing WKB solution (the two bands are coupled only
    through their amplitudes), and the third
    unknown s is the log of the amplitude of the half towards Y = 1 relative to the other; the
    velocity condition fixes it in closed form, so its residual is s minus that value.
    Angles are scaled Prüfer angles of scale ``kp``.

    ``match``: the matching point ξ_m of the two halves (0: the zero-stress point), where
    (φ, dφ/dξ) = (1, s). With slip heating one band can be a hot wall layer and the other a
    cold band: at the zero-stress point the mode is then the tail of the hot one, the other
    band's part lies below round-off there, and s no longer resolves it. Matching where φ is
    smallest keeps both in view; the half that contains the zero-stress point then runs
    through it (x < 0 on its first nodes, with a node at x = 0).
    """
    none = np.empty(0)
    out = []
    x0 = 0.0
    slip = c0 > 0 or c1 > 0
    if trunc and not slip:
        x0 = _trunc_start(mesh_mu, beta, math.inf)
        if not 0.0 < x0 < min(sigma0, 1.0 - sigma0):
            f = np.full(3, np.nan)
            return (f, None) if not jac else (f, None, np.full((3, 3), np.nan))
    for x_end, sign, kappa, c in ((sigma0, 1.0, k0, c0), (1.0 - sigma0, -1.0, k1, c1)):
        if slip and _band_phase(mesh_mu, beta, x_end) > MAX_BAND_PHASE:  # far from the principal mode
            f = np.full(3, np.nan)
            return (f, None) if not jac else (f, None, np.full((3, 3), np.nan))
        if trunc and slip:
            # with slip heating a band may be a wall-heated layer with no turning point before its wall, and
            # the two halves' plugs end at different points: each half starts PLUG_KEEP of phase before its
            # own end (what lies nearer the zero-stress point is below 1e-326 of that half's band)
            x0 = _trunc_start(mesh_mu, beta, x_end)
            if x0 < 0.0 and _phase_to(0.0, x_end, mesh_mu, beta) >= SHORT_PLUG:
                # this half's plug is shorter than PLUG_KEEP (the other's is deep: at the zero-stress point
                # the mode is this half's tail alone): start at the zero-stress point on the growing
                # solution, whose direction error decays by exp(-2 SHORT_PLUG) before the band
                x0 = 0.0
            if not 0.0 <= x0 < x_end:
                f = np.full(3, np.nan)
                return (f, None) if not jac else (f, None, np.full((3, 3), np.nan))
        # with slip heating the mode may sit in a wall-heated plug: full mesh density there
        x_full = _full_point(mesh_mu, beta, x_end) if c > 0 else 1.0
        if not trunc and match != 0.0:
            x0 = sign * match  # side 0: x = xi; side 1: x = -xi
            if not x0 < x_end:
                f = np.full(3, np.nan)
                return (f, None) if not jac else (f, None, np.full((3, 3), np.nan))
        if x0 < 0.0:  # through the zero-stress point, with a node there
            xs = np.concatenate((_mesh_to(mesh_mu, beta, spp, 0.0, x0, x_full),
                                 _mesh_to(mesh_mu, beta, spp, x_end, 0.0, x_full)[1:]))
        else:
            xs = _mesh_to(mesh_mu, beta, spp, x_end, x0, x_full)
        th, z, lg, v, w, dth_dmu, mom, momp, pe = _half(xs, mu, beta, sign * s, kp, False, none, none, none, trunc)
        if trunc and sign < 0:
            lg += s  # the amplitude ratio
        c_end = beta - mu * x_end * x_end
        wk = w / kp
        rho2 = kp * (v * v + wk * wk)  # (k^2 phi^2 + phi'^2)/k
        target, dtg_dmu, dtg_dx = 0.5 * math.pi + math.atan(kappa / kp), 0.0, 0.0
        if c > 0:  # slip heating: kappa_eff = kappa - c X^2 mu, target pi/2 + atan(kappa_eff/kp)
            xe = (kappa - c * x_end * x_end * mu) / kp
            target = 0.5 * math.pi + math.atan(xe)
            dtg_dmu = -(c * x_end * x_end / kp) / (1.0 + xe * xe)
            dtg_dx = -(2.0 * c * x_end * mu / kp) / (1.0 + xe * xe)
        out.append(dict(xs=xs, th=th - target, zeros=z, lg=lg, v=v, w=w,
                        dth_dmu=dth_dmu - dtg_dmu, dth_dx=(w * w - c_end * v * v) / rho2 - dtg_dx,
                        # d theta/d s = -sign k W / (k^2 phi^2 + phi'^2), W = 1 (initial data (1, sign s), psi (0, sign))
                        dth_ds=0.0 if trunc else (-sign * math.exp(-2.0 * lg) / rho2 if lg < 300 else 0.0),
                        mom=mom, momp=sign * momp, psi=sign * pe, x_end=x_end, sign=sign))
    a, b = out
    if trunc:
        # the angles do not depend on the amplitude ratio, and the velocity condition is linear in exp(s):
        # (M0 + W0) = exp(s) (M1 + W1) with the half towards Y = 1 at unit amplitude, solved exactly
        raw_b = b["lg"] - s
        wa, wb = a["mom"] + c0 * a["x_end"] * a["v"], b["mom"] + c1 * b["x_end"] * b["v"]
        if not (wa > 0 and wb > 0):  # a half with a zero (an iterate far from the principal mode): no ratio
            f = np.full(3, np.nan)
            return (f, None) if not jac else (f, None, np.full((3, 3), np.nan))
        s_opt = math.log(wa) + a["lg"] - math.log(wb) - raw_b
        f = np.array([a["th"], b["th"], s - s_opt])
        if not jac:
            return f, out
        j = np.array([[a["dth_dmu"], a["dth_dx"], 0.0], [b["dth_dmu"], -b["dth_dx"], 0.0], [0.0, 0.0, 1.0]])
        return f, out, j
    # moments and slip terms in a common scale: M_i = mom_i exp(lg_i); W_i = c_i X_i phi_i(X_i)
    ea, eb = math.exp(a["lg"] - max(a["lg"], b["lg"])), math.exp(b["lg"] - max(a["lg"], b["lg"]))
    ma, mb = a["mom"] * ea, b["mom"] * eb
    wa, wb = c0 * a["x_end"] * a["v"] * ea, c1 * b["x_end"] * b["v"] * eb
    den = abs(ma) + abs(mb) + abs(wa) + abs(wb)  # (a moment from a matching point past the zero-stress point may be < 0)
    f = np.array([a["th"], b["th"], (ma - mb + wa - wb) / den])
    if not jac:
        return f, out
    # derivatives of N = ma - mb + wa - wb; d/d sigma0: x_end phi at each end (X1 = 1 - sigma0), slip terms
    dn_dx = (a["x_end"] * a["v"] + c0 * (a["v"] + a["x_end"] * a["w"])) * ea \
        + (b["x_end"] * b["v"] + c1 * (b["v"] + b["x_end"] * b["w"])) * eb
    dn_ds = (a["momp"] + c0 * a["x_end"] * a["psi"]) * ea - (b["momp"] + c1 * b["x_end"] * b["psi"]) * eb
    # d/d mu by a forward difference on the same (frozen) meshes
    eps = 1e-7 * mu
    nm = []
    for d, e, c in ((a, ea, c0), (b, eb, c1)):
        th, z, lg, v, w, _, mom, _, _ = _half(d["xs"], mu + eps, beta, d["sign"] * s, kp, False, none, none, none,
                                              False)
        sc = math.exp(lg - d["lg"]) * e
        nm.append((mom + c * d["x_end"] * v) * sc)
    dn_dmu = ((nm[0] - nm[1]) - (ma - mb + wa - wb)) / eps
    j = np.array([
        [a["dth_dmu"], a["dth_dx"], a["dth_ds"]],
        [b["dth_dmu"], -b["dth_dx"], b["dth_ds"]],
        [dn_dmu / den, dn_dx / den, dn_ds / den],  # the denominator's own variation only rescales near the root
    ])
    return f, out, j


def _newton(beta, k0, k1, spp, start, max_iter=60, c0=0.0, c1=0.0, kp=1.0, trunc=False, match=0.0):
    mu, sigma0, s = start
    opts = dict(c0=c0, c1=c1, kp=kp, trunc=trunc)
    if match != 0.0:
        opts["match"] = match

    def resid(mu_, sig_, s_, jac):
        r = _residual(mu_, sig_, s_, beta, k0, k1, spp, mu_, jac=jac, **opts)
        if trunc and np.isfinite(r[0][2]):  # eliminate the amplitude ratio: a Newton iteration in (mu, Sigma0)
            s_ = s_ - r[0][2]
            r[0][2] = 0.0
        return (s_, *r)

    s, f, out, j = resid(mu, sigma0, s, True)
    creep = 0  # consecutive damped steps (slip heating only: a start outside the basin, better left to continuation)
    for _ in range(max_iter):
        if not np.all(np.isfinite(j)) or not np.all(np.isfinite(f)):
            return None
        try:
            step = np.linalg.solve(j, -f)
        except np.linalg.LinAlgError:
            return None
        lam = 1.0
        norm0 = np.max(np.abs(f))
        while lam > 1e-4:
            mu_n, sig_n, s_n = mu + lam * step[0], sigma0 + lam * step[1], s + lam * step[2]
            if mu_n > 0 and 0.0 < sig_n < 1.0:
                s_n, f_n, out_n = resid(mu_n, sig_n, s_n, False)
                if np.max(np.abs(f_n)) < (1 - 0.1 * lam) * norm0 + 1e-15:  # False for NaN
                    break
            lam *= 0.5
        else:
            return None
        if c0 > 0 or c1 > 0:
            creep = creep + 1 if lam < 0.1 else 0
            if creep >= 4:
                return None
        # mu relative to its distance from the Rayleigh bound beta / max(xi^2): in a thin band mu sits
        # within (4 beta)^(-1/3) of it, relatively, and the mode changes on that scale
        scale = mu - beta / max(sigma0, 1.0 - sigma0) ** 2
        if c0 > 0 or c1 > 0:  # slip heating: mu may fall below that bound (a wall-heated layer), as in fast
            b_ = beta / max(sigma0, 1.0 - sigma0) ** 2
            scale = min(mu, max(abs(scale), b_ ** (2.0 / 3.0)))
        # (or within a few units in the last place of mu: in a thin band the angles reach round-off first)
        tol_mu = max(1e-13 * max(scale, 1e-300), 4.0 * np.spacing(mu))
        small = np.all(np.abs(lam * step) <= np.array([tol_mu, 1e-13, 1e-13 * (1 + abs(s))]))
        mu, sigma0, s = mu_n, sig_n, s_n
        s, f, out, j = resid(mu, sigma0, s, True)
        if out is None:
            return None
        if small or np.max(np.abs(f)) < 1e-14:
            if out[0]["zeros"] or out[1]["zeros"]:
                return None  # converged to a mode with a zero: not the principal one
            return mu, sigma0, s, f, out
    return None


def solve_two_walls(beta, kappa0, kappa1, *, slip0=0.0, slip1=0.0, steps_per_phase=fast.STEPS_PER_PHASE, start=None,
                    match=0.0):
    r"""Principal mode and Σ0 for walls with Robin coefficients κ0 (Y = 0) and κ1 (Y = 1).

    Returns
    -------
    dict
        ``eigenvalue`` μ1, ``sigma0`` Σ0, ``slope`` the third unknown (s = φ'/φ, d/dξ, at the
        matching point ``match``: the zero-stress point ξ = 0, or with slip heating the point
        where φ is smallest; in a deep plug, ``truncated``, the log amplitude ratio of the
        two bands), ``halves``: for each wall (0, 1) the nodes x (distance from the
        zero-stress point towards that wall), φ and dφ/dx on them, normalised to a common
        scale with max φ = 1; ``residual``, ``n_continuation``, ``truncated``, ``match``.

    Parameters
    ----------
    slip0, slip1 : float
        Slip coefficients (units of h) of the walls at Y = 0 and Y = 1 (0: no slip).
    start : (mu, sigma0, s), optional
        Start of Newton's method instead of the symmetric mode (no continuation), with s at
        the matching point ``match`` (ξ, default the zero-stress point).

    Raises
    ------
    SolverError
        If Newton's method fails even with continuation in the wall coefficients.
    """
    kp = prufer_scale(beta, max(kappa0, kappa1))
    # continuation in the target angles atan(kappa/k), not in kappa: walls that differ by orders of
    # magnitude (an adiabatic wall and a dead one) then move in even steps of what the mode sees
    ang0, ang1 = math.atan(kappa0 / kp), math.atan(kappa1 / kp)
    ang_m = 0.5 * (ang0 + ang1)
    km = kp * math.tan(ang_m)
    cm = 0.5 * (slip0 + slip1)
    if slip0 > 0 or slip1 > 0:
        # continuation in asinh(c sref), sref = mu/(4k) at the mean wall without slip: linear in the slip
        # heating c X^2 mu while it is below k (it moves the target angles), logarithmic above, where the
        # wall-heated layer's eigenvalue falls like 1/c; slips that differ by orders of magnitude then move
        # in even steps too
        sref = fast.principal_eigenvalue(beta, km) / (4.0 * kp)
        sa0, sa1 = math.asinh(slip0 * sref), math.asinh(slip1 * sref)
        sa_m = 0.5 * (sa0 + sa1)
        cm = math.sinh(sa_m) / sref
    # the start: equal walls with the mean angle and the mean slip (slip heating c Sigma0^2 = c/4)
    mu_sym = fast.principal_eigenvalue(beta, km, slip_heating=0.25 * cm)
    # a deep plug (the centre's mode below 1e-326 of the bands'): both halves start inside it
    trunc = bool(_plug_phase_left(0.0, mu_sym, beta) > PLUG_KEEP + PLUG_MARGIN)
    opts = dict(kp=kp, trunc=trunc)
    # continuation: from equal walls (exact start: the symmetric mode) to the wanted ones, in steps of the
    # homotopy parameter lam that halve where Newton fails and grow where it succeeds; each step starts
    # from the secant extrapolation of the last two solutions

    def walls(lam):
        if lam >= 1.0:
            return kappa0, kappa1, slip0, slip1
        if slip0 > 0 or slip1 > 0:
            return (kp * math.tan(ang_m + lam * (ang0 - ang_m)), kp * math.tan(ang_m + lam * (ang1 - ang_m)),
                    math.sinh(sa_m + lam * (sa0 - sa_m)) / sref, math.sinh(sa_m + lam * (sa1 - sa_m)) / sref)
        return (kp * math.tan(ang_m + lam * (ang0 - ang_m)), kp * math.tan(ang_m + lam * (ang1 - ang_m)),
                cm + lam * (slip0 - cm), cm + lam * (slip1 - cm))

    n_steps = 0
    slip = slip0 > 0 or slip1 > 0
    if start is not None:
        res = _newton(beta, kappa0, kappa1, steps_per_phase, start, c0=slip0, c1=slip1, match=match, **opts)
        if res is None:
            raise SolverError("unequal walls: Newton's method from the given start did not converge")
    else:
        lam, dlam = 0.0, 1.0
        states = [(0.0, np.array([mu_sym, 0.5, 0.0]))]
        res = None
        match = 0.0  # the matching point of the latest state (slip heating: where phi is smallest)
        xm = 0.0
        while lam < 1.0:
            target = min(1.0, lam + dlam)
            guess = states[-1][1]
            if len(states) > 1:  # secant predictor
                (l0, x0), (l1, x1) = states[-2], states[-1]
                guess = x1 + (x1 - x0) * (target - l1) / (l1 - l0)
                if not 0.0 < guess[1] < 1.0 or not guess[0] > 0.0:
                    guess = x1
            k0_, k1_, c0_, c1_ = walls(target)
            r = _newton(beta, k0_, k1_, steps_per_phase, tuple(guess), c0=c0_, c1=c1_, match=xm, **opts)
            if r is None and len(states) > 1:  # the plain last solution, before giving up on this step
                r = _newton(beta, k0_, k1_, steps_per_phase, tuple(states[-1][1]), c0=c0_, c1=c1_, match=xm,
                            **opts)
            n_steps += 1
            if r is None:
                dlam *= 0.5
                if dlam < 1.0 / 1024 or n_steps > (SLIP_STEPS if slip else 60):
                    why = ""
                    if slip:  # how strongly the slip heats each wall at the last state reached
                        mu_, sig_ = states[-1][1][:2]
                        k0_, k1_, c0_, c1_ = walls(lam)
                        h0, h1 = c0_ * sig_**2 * mu_, c1_ * (1.0 - sig_) ** 2 * mu_
                        why = ("; there the slip heating is " + ", ".join(
                            f"{h / k:.3g} times the collisional loss at Y = {w}" if k > 0 else f"a net source at Y = {w}"
                            for h, k, w in ((h0, k0_, 0), (h1, k1_, 1)) if h > 0))
                    raise SolverError("unequal walls: Newton's method for (P0, Sigma0) did not converge (continuation "
                                      f"from equal walls stalled at {lam:.3g} of the way{why})")
                continue
            lam = target
            states.append((lam, np.array(r[:3])))
            res, match = r, xm
            dlam = min(2.0 * dlam, 1.0)
            if slip and not trunc and lam < 1.0:
                # move the matching point to where phi is smallest (the predictor restarts there)
                xm_new, s_new = _rematch(r, beta, kp, xm)
                if xm_new != xm:
                    xm = xm_new
                    states = [(lam, np.array([r[0], r[1], s_new]))]
    mu, sigma0, s, f, out = res
    halves = []
    for d in out:
        n = d["xs"].size
        phi, dphi, logs = np.empty(n), np.empty(n), np.empty(n)
        _half(d["xs"], mu, beta, d["sign"] * s, opts["kp"], True, phi, dphi, logs, trunc)
        if trunc and d["sign"] < 0:
            logs += s  # the amplitude ratio of the two bands
        halves.append((d["xs"], phi, dphi, logs))
    lmax = max(h[3].max() for h in halves)
    out_h = []
    for xs, phi, dphi, logs in halves:
        sc = np.exp(logs - lmax)
        if trunc and xs[0] > 0.0:  # the deep plug between the zero-stress point and the start: zero in double precision
            xs, phi, dphi, sc = (np.concatenate(([0.0], a)) for a in (xs, phi, dphi, sc))
            phi[0] = dphi[0] = 0.0
        out_h.append([xs, phi * sc, dphi * sc])
    if match != 0.0 and not trunc:
        # the half that runs through the zero-stress point gives its part before it to the other half
        i = 0 if out_h[0][0][0] < 0.0 else 1
        xs, ph, dp = out_h[i]
        k = int(np.nonzero(xs == 0.0)[0][0])
        back = (-xs[k::-1], ph[k::-1], -dp[k::-1])  # x -> -x: from 0 to the other half's start
        out_h[1 - i] = [np.concatenate((b, o[1:])) for b, o in zip(back, out_h[1 - i])]
        out_h[i] = [xs[k:], ph[k:], dp[k:]]
    pmax = max(h[1].max() for h in out_h)
    for h in out_h:
        h[1] = h[1] / pmax
        h[2] = h[2] / pmax
    if any(np.any(h[1] < 0) for h in out_h):
        raise SolverError("unequal walls: the mode has a zero (not the principal one)")
    return {"eigenvalue": float(mu), "sigma0": float(sigma0), "slope": float(s), "halves": [tuple(h) for h in out_h],
            "residual": float(np.max(np.abs(f))), "n_continuation": n_steps, "truncated": trunc,
            "match": float(match)}


def _rematch(r, beta, kp, xm):
    """The matching point ξ where the converged mode ``r`` of :func:`_newton` (matched at ``xm``) is smallest,
    within 80 % of each half, and s = (dφ/dξ)/φ there; (xm, s) itself if that is not at least 5 % of the
    shorter half away."""
    mu, sigma0, s, _, out = r
    best = (math.inf, xm, s)
    for d in out:
        n = d["xs"].size
        phi, dphi, logs = np.empty(n), np.empty(n), np.empty(n)
        _half(d["xs"], mu, beta, d["sign"] * s, kp, True, phi, dphi, logs, False)
        xi = d["sign"] * d["xs"]
        lo, hi = -0.8 * (1.0 - sigma0), 0.8 * sigma0
        ok = (xi >= lo) & (xi <= hi) & (phi > 0)
        if not ok.any():
            continue
        lp = np.where(ok, np.log(np.where(ok, phi, 1.0)) + logs, np.inf)
        j = int(np.argmin(lp))
        if lp[j] < best[0]:
            best = (lp[j], float(xi[j]), float(d["sign"] * dphi[j] / phi[j]))
    _, xi_m, s_m = best
    if abs(xi_m - xm) < 0.05 * min(sigma0, 1.0 - sigma0):
        return xm, s
    return xi_m, s_m
