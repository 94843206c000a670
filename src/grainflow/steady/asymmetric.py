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
from .fast import (PLUG_KEEP, PLUG_MARGIN, _density, _magnus, _plug_keep_point, _plug_phase_left, _plug_start,
                   _start_slope, prufer_scale)

_BIG = 1e120


@njit(cache=True)
def _mesh_to(mesh_mu, beta, spp, x_end, x_start):
    """Nodes from x_start (0, or a point in a deep plug) to x_end, one step per 1/spp of local phase at ``mesh_mu``."""
    cap = 64 + int(spp * (4.0 * PLUG_KEEP * 0.05 + (x_end - x_start) * (
        math.sqrt(max(mesh_mu * x_end * x_end - beta, 0.0)) + (mesh_mu + 1.0) ** (1.0 / 3.0) + 16.0)))
    xs = np.empty(cap)
    xs[0] = x_start
    n = 1
    x = x_start
    h = 1.0 / (spp * _density(x_start, mesh_mu, beta))
    while x < x_end:
        h = 1.0 / (spp * _density(min(x + 0.5 * h, x_end), mesh_mu, beta))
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


@njit(cache=True)
def _half(xs, mu, beta, s, k, store, phi, dphi, logs):
    """Shoot (phi, phi') = (1, s) and psi = d phi/d s, (0, 1), from x = xs[0] = 0 over the nodes ``xs``.

    From xs[0] > 0 (a deep plug) the start is the growing WKB solution instead and s is unused.
    Returns (theta, zeros, log_scale, v, w, dth_dmu_hat, moment_hat, dmoment_ds_hat, psi_end), where
    v, w are phi, phi' at the end, theta the Prüfer angle of scale k, and *_hat quantities are in
    the scale exp(log_scale) (dth_dmu is returned already divided by k^2 phi^2 + phi'^2).
    """
    v, w, p, q = 1.0, s if xs[0] == 0.0 else _start_slope(xs[0], mu, beta), 0.0, 1.0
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


@njit(cache=True)
def _trunc_start(mu, beta):
    """Start of both halves in a deep plug: the point with PLUG_KEEP of WKB phase left to the turning
    point (see :func:`grainflow.steady.fast._plug_start`); -1 if the plug is not deep at this mu."""
    if _plug_phase_left(0.0, mu, beta) < PLUG_KEEP + 20.0:
        return -1.0
    return _plug_keep_point(mu, beta)


def _residual(mu, sigma0, s, beta, k0, k1, spp, mesh_mu, jac=True, c0=0.0, c1=0.0, kp=1.0, trunc=False):
    """Residuals (angle at wall 0, angle at wall 1, velocity condition) and their Jacobian in (mu, sigma0, s).

    The velocity condition is U(1) = -c1 U'(1) given U(0) = c0 U'(0) (no slip when c = 0):
    M0 - M1 + c0 X0 phi0(X0) - c1 X1 phi1(X1) = 0 with X0 = sigma0, X1 = 1 - sigma0.

    ``trunc``: a deep plug. Both halves then start inside it, at the same point, on the growing
    WKB solution (the two bands are coupled only through their amplitudes), and the third
    unknown s is the log of the amplitude of the half towards Y = 1 relative to the other; the
    velocity condition fixes it in closed form, so its residual is s minus that value.
    Angles are scaled Prüfer angles of scale ``kp``.
    """
    none = np.empty(0)
    out = []
    x0 = 0.0
    if trunc:
        x0 = _trunc_start(mesh_mu, beta)
        if not 0.0 < x0 < min(sigma0, 1.0 - sigma0):
            f = np.full(3, np.nan)
            return (f, None) if not jac else (f, None, np.full((3, 3), np.nan))
    for x_end, sign, kappa in ((sigma0, 1.0, k0), (1.0 - sigma0, -1.0, k1)):
        xs = _mesh_to(mesh_mu, beta, spp, x_end, x0)
        th, z, lg, v, w, dth_dmu, mom, momp, pe = _half(xs, mu, beta, sign * s, kp, False, none, none, none)
        if trunc and sign < 0:
            lg += s  # the amplitude ratio
        c_end = beta - mu * x_end * x_end
        wk = w / kp
        rho2 = kp * (v * v + wk * wk)  # (k^2 phi^2 + phi'^2)/k
        out.append(dict(xs=xs, th=th - (0.5 * math.pi + math.atan(kappa / kp)), zeros=z, lg=lg, v=v, w=w,
                        dth_dmu=dth_dmu, dth_dx=(w * w - c_end * v * v) / rho2,
                        # d theta/d s = -sign k W / (k^2 phi^2 + phi'^2), W = 1 (initial data (1, sign s), psi (0, sign))
                        dth_ds=0.0 if trunc else (-sign * math.exp(-2.0 * lg) / rho2 if lg < 300 else 0.0),
                        mom=mom, momp=sign * momp, psi=sign * pe, x_end=x_end, sign=sign))
    a, b = out
    if trunc:
        # the angles do not depend on the amplitude ratio, and the velocity condition is linear in exp(s):
        # (M0 + W0) = exp(s) (M1 + W1) with the half towards Y = 1 at unit amplitude, solved exactly
        raw_b = b["lg"] - s
        s_opt = (math.log(a["mom"] + c0 * a["x_end"] * a["v"]) + a["lg"]
                 - math.log(b["mom"] + c1 * b["x_end"] * b["v"]) - raw_b)
        f = np.array([a["th"], b["th"], s - s_opt])
        if not jac:
            return f, out
        j = np.array([[a["dth_dmu"], a["dth_dx"], 0.0], [b["dth_dmu"], -b["dth_dx"], 0.0], [0.0, 0.0, 1.0]])
        return f, out, j
    # moments and slip terms in a common scale: M_i = mom_i exp(lg_i); W_i = c_i X_i phi_i(X_i)
    ea, eb = math.exp(a["lg"] - max(a["lg"], b["lg"])), math.exp(b["lg"] - max(a["lg"], b["lg"]))
    ma, mb = a["mom"] * ea, b["mom"] * eb
    wa, wb = c0 * a["x_end"] * a["v"] * ea, c1 * b["x_end"] * b["v"] * eb
    den = ma + mb + wa + wb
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
        th, z, lg, v, w, _, mom, _, _ = _half(d["xs"], mu + eps, beta, d["sign"] * s, kp, False, none, none, none)
        sc = math.exp(lg - d["lg"]) * e
        nm.append((mom + c * d["x_end"] * v) * sc)
    dn_dmu = ((nm[0] - nm[1]) - (ma - mb + wa - wb)) / eps
    j = np.array([
        [a["dth_dmu"], a["dth_dx"], a["dth_ds"]],
        [b["dth_dmu"], -b["dth_dx"], b["dth_ds"]],
        [dn_dmu / den, dn_dx / den, dn_ds / den],  # the denominator's own variation only rescales near the root
    ])
    return f, out, j


def _newton(beta, k0, k1, spp, start, max_iter=60, c0=0.0, c1=0.0, kp=1.0, trunc=False):
    mu, sigma0, s = start
    opts = dict(c0=c0, c1=c1, kp=kp, trunc=trunc)

    def resid(mu_, sig_, s_, jac):
        r = _residual(mu_, sig_, s_, beta, k0, k1, spp, mu_, jac=jac, **opts)
        if trunc and np.isfinite(r[0][2]):  # eliminate the amplitude ratio: a Newton iteration in (mu, Sigma0)
            s_ = s_ - r[0][2]
            r[0][2] = 0.0
        return (s_, *r)

    s, f, out, j = resid(mu, sigma0, s, True)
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
        # mu relative to its distance from the Rayleigh bound beta / max(xi^2): in a thin band mu sits
        # within (4 beta)^(-1/3) of it, relatively, and the mode changes on that scale
        scale = mu - beta / max(sigma0, 1.0 - sigma0) ** 2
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


def solve_two_walls(beta, kappa0, kappa1, *, slip0=0.0, slip1=0.0, steps_per_phase=fast.STEPS_PER_PHASE, start=None):
    r"""Principal mode and Σ0 for walls with Robin coefficients κ0 (Y = 0) and κ1 (Y = 1).

    Returns
    -------
    dict
        ``eigenvalue`` μ1, ``sigma0`` Σ0, ``slope`` the third unknown (s = φ'(0)/φ(0) at the
        zero-stress point; in a deep plug, ``truncated``, the log amplitude ratio of the
        two bands), ``halves``: for each wall (0, 1) the nodes x (distance from the
        zero-stress point towards that wall), φ and dφ/dx on them, normalised to a common
        scale with max φ = 1; ``residual``, ``n_continuation``, ``truncated``.

    Parameters
    ----------
    slip0, slip1 : float
        Slip coefficients (units of h) of the walls at Y = 0 and Y = 1 (0: no slip).
    start : (mu, sigma0, s), optional
        Start of Newton's method instead of the symmetric mode (no continuation).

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
    mu_sym = fast.principal_eigenvalue(beta, km)
    # a deep plug (the centre's mode below 1e-326 of the bands'): both halves start inside it
    trunc = bool(_plug_phase_left(0.0, mu_sym, beta) > PLUG_KEEP + PLUG_MARGIN)
    opts = dict(kp=kp, trunc=trunc)
    # continuation: from equal walls (exact start: the symmetric mode) to the wanted ones, in steps of the
    # homotopy parameter lam that halve where Newton fails and grow where it succeeds; each step starts
    # from the secant extrapolation of the last two solutions
    cm = 0.5 * (slip0 + slip1)

    def walls(lam):
        if lam >= 1.0:
            return kappa0, kappa1, slip0, slip1
        return (kp * math.tan(ang_m + lam * (ang0 - ang_m)), kp * math.tan(ang_m + lam * (ang1 - ang_m)),
                cm + lam * (slip0 - cm), cm + lam * (slip1 - cm))

    n_steps = 0
    if start is not None:
        res = _newton(beta, kappa0, kappa1, steps_per_phase, start, c0=slip0, c1=slip1, **opts)
        if res is None:
            raise SolverError("unequal walls: Newton's method from the given start did not converge")
    else:
        lam, dlam = 0.0, 1.0
        states = [(0.0, np.array([mu_sym, 0.5, 0.0]))]
        res = None
        while lam < 1.0:
            target = min(1.0, lam + dlam)
            guess = states[-1][1]
            if len(states) > 1:  # secant predictor
                (l0, x0), (l1, x1) = states[-2], states[-1]
                guess = x1 + (x1 - x0) * (target - l1) / (l1 - l0)
                if not 0.0 < guess[1] < 1.0 or not guess[0] > 0.0:
                    guess = x1
            k0_, k1_, c0_, c1_ = walls(target)
            r = _newton(beta, k0_, k1_, steps_per_phase, tuple(guess), c0=c0_, c1=c1_, **opts)
            if r is None and len(states) > 1:  # the plain last solution, before giving up on this step
                r = _newton(beta, k0_, k1_, steps_per_phase, tuple(states[-1][1]), c0=c0_, c1=c1_, **opts)
            n_steps += 1
            if r is None:
                dlam *= 0.5
                if dlam < 1.0 / 1024 or n_steps > 60:
                    raise SolverError("unequal walls: Newton's method for (P0, Sigma0) did not converge (continuation "
                                      f"from equal walls stalled at {lam:.3g} of the way)")
                continue
            lam = target
            states.append((lam, np.array(r[:3])))
            res = r
            dlam = min(2.0 * dlam, 1.0)
    mu, sigma0, s, f, out = res
    halves = []
    for d in out:
        n = d["xs"].size
        phi, dphi, logs = np.empty(n), np.empty(n), np.empty(n)
        _half(d["xs"], mu, beta, d["sign"] * s, opts["kp"], True, phi, dphi, logs)
        if trunc and d["sign"] < 0:
            logs += s  # the amplitude ratio of the two bands
        halves.append((d["xs"], phi, dphi, logs))
    lmax = max(h[3].max() for h in halves)
    out_h = []
    for xs, phi, dphi, logs in halves:
        sc = np.exp(logs - lmax)
        if trunc:  # the deep plug between the zero-stress point and the start: zero in double precision
            xs, phi, dphi, sc = (np.concatenate(([0.0], a)) for a in (xs, phi, dphi, sc))
            phi[0] = dphi[0] = 0.0
        out_h.append([xs, phi * sc, dphi * sc])
    pmax = max(h[1].max() for h in out_h)
    for h in out_h:
        h[1] = h[1] / pmax
        h[2] = h[2] / pmax
    if any(np.any(h[1] < 0) for h in out_h):
        raise SolverError("unequal walls: the mode has a zero (not the principal one)")
    return {"eigenvalue": float(mu), "sigma0": float(sigma0), "slope": float(s), "halves": [tuple(h) for h in out_h],
            "residual": float(np.max(np.abs(f))), "n_continuation": n_steps, "truncated": trunc}
