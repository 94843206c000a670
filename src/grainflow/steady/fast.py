r"""Fast default solver: compiled Prüfer-Newton shooting with the sixth-order Magnus integrator.

Same mathematics as :mod:`grainflow.steady.magnus` (centre-out shooting of
:math:`\phi'' = (\beta - \mu\xi^2)\phi` with sixth-order Magnus steps on a
phase-equidistributed mesh), made fast in three ways:

* **Newton on the Prüfer angle instead of Brent on a mismatch.** With
  :math:`\phi = \rho\sin\theta`, :math:`\phi' = \rho\cos\theta` tracked
  continuously from :math:`\theta(0) = \pi/2`, the end angle
  :math:`\theta(1/2;\mu)` is strictly increasing in μ, and the principal
  eigenvalue is the *only* root of
  :math:`F(\mu) = \theta(1/2;\mu) - \theta_T`, :math:`\theta_T = \pi/2 + \arctan\kappa_w`
  (higher modes sit at :math:`\theta_T + k\pi`). Its derivative is exact and
  costs nothing extra in the same sweep:

  .. math:: \frac{\partial\theta}{\partial\mu}(1/2) = \frac{\int_0^{1/2}\xi^2\phi^2\,d\xi}{\phi(1/2)^2 + \phi'(1/2)^2}.

  A safeguarded Newton iteration (bisection inside the bracket
  :math:`[4(\beta+\omega^2), \infty)` kept by the sign of F) converges in about
  five shots, to the principal mode by construction.
* **No mesh arrays while iterating**: steps are sized on the fly from the local
  WKB/Airy rate; the mesh is frozen (and the output nodes inserted) only for
  the last iterations, so the converged μ is the exact root of the discrete
  problem on the mesh the profiles use.
* **numba**: the 2x2 recurrence runs compiled (``cache=True``, so compilation
  happens once per machine).

Derived quantities (:func:`derived_scalars`) are integrals of the quintic
Hermite interpolant of φ built from φ, φ' and φ'' = (β − μξ²)φ at the nodes,
sixth-order accurate like the integrator. The same compiled routine serves
every method (see :func:`grainflow.solution.solve_steady`) and the batch
kernel :func:`solve_batch` behind ``grainflow sweep``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .mode import PrincipalMode

_S15 = math.sqrt(15.0)
_G1 = 0.5 - _S15 / 10.0
_G3 = 0.5 + _S15 / 10.0
_PI = math.pi
# Taylor coefficients 1/(2k)! and 1/(2k+1)!
_C1, _C2, _C3, _C4, _C5, _C6, _C7, _C8, _C9 = (1.0 / math.factorial(2 * k) for k in range(1, 10))
_S1, _S2, _S3, _S4, _S5, _S6, _S7, _S8, _S9 = (1.0 / math.factorial(2 * k + 1) for k in range(1, 10))
# reassociation and contraction only: no assumptions about NaN/inf, which the checks rely on
_FM = {"contract", "reassoc", "arcp", "nsz"}

#: default Magnus steps per unit of WKB phase; measured in docs/performance.md
STEPS_PER_PHASE = 8.0

# Status codes of the compiled solver (0 = success)
STATUS = {
    0: "ok",
    1: "could not bracket the principal eigenvalue",
    2: "Newton iteration did not converge",
    3: "eigenfunction has an interior zero (not the principal mode)",
    4: "non-finite result",
    5: "invalid parameters",
}

#: order of the values returned by :func:`derived_scalars` (matches grainflow.SCALARS)
SCALAR_ORDER = (
    "pressure", "eigenvalue", "wall_thermal_velocity", "center_thermal_velocity", "max_thermal_velocity",
    "max_thermal_velocity_position", "center_flow_velocity", "mean_flow_velocity", "wall_gap", "center_gap",
    "max_gap_over_diameter", "shear_band_thickness", "shear_band_thickness_grains", "plug_fraction",
    "damping_length", "wall_stress_ratio", "gradient_length_grains", "shear_heating", "collisional_dissipation",
    "wall_loss", "eigenvalue_error", "zero_stress_position", "wall_thermal_velocity_right", "wall_gap_right",
    "shear_band_thickness_right", "shear_band_thickness_grains_right", "wall_stress_ratio_right", "max_flow_velocity",
    "wall_slip_velocity", "wall_slip_velocity_right", "wall_slip_work",
)
_NS = len(SCALAR_ORDER)


# ---------------------------------------------------------------------------------------------
# one Magnus step and the local step size
@njit(cache=True, inline="always")
def _comm(p1, b1, c1, p2, b2, c2):
    """Commutator of traceless 2x2 matrices [[p, b], [c, -p]]."""
    return b1 * c2 - b2 * c1, 2.0 * (p1 * b2 - p2 * b1), 2.0 * (p2 * c1 - p1 * c2)


@njit(cache=True, fastmath=_FM)
def _magnus(x0, h, mu, beta):
    """Propagator exp(Omega) of one sixth-order Magnus step (Blanes, Casas & Oteo 2009, eq. 257)."""
    xa = x0 + _G1 * h
    xb = x0 + 0.5 * h
    xc = x0 + _G3 * h
    ca = beta - mu * xa * xa
    cb = beta - mu * xb * xb
    cc = beta - mu * xc * xc
    a2 = (_S15 / 3.0) * h * (cc - ca)
    a3 = (10.0 / 3.0) * h * (cc - 2.0 * cb + ca)
    hc = h * cb
    # a1 = (0, h, hc), a2 = (0, 0, a2), a3 = (0, 0, a3)
    c1p, c1b, c1c = _comm(0.0, h, hc, 0.0, 0.0, a2)
    q2p, q2b, q2c = _comm(0.0, h, hc, c1p, c1b, 2.0 * a3 + c1c)
    c2p, c2b, c2c = -q2p / 60.0, -q2b / 60.0, -q2c / 60.0
    zp, zb, zc = _comm(c1p, -20.0 * h + c1b, -20.0 * hc - a3 + c1c, c2p, c2b, a2 + c2c)
    p = zp / 240.0
    b = h + zb / 240.0
    c = hc + a3 / 12.0 + zc / 240.0
    z = p * p + b * c
    if abs(z) < 0.5:
        # Taylor series of cosh(sqrt z) and sinh(sqrt z)/sqrt z (Horner, to z^9: < 1e-21 for |z| < 1/2):
        # the fine steps (|z| ~ 1/64) need no transcendental function, and no 0/0 at z = 0
        ch = 1.0 + z * (_C1 + z * (_C2 + z * (_C3 + z * (_C4 + z * (_C5 + z * (_C6 + z * (_C7 + z * (_C8 + z * _C9))))))))
        sh = 1.0 + z * (_S1 + z * (_S2 + z * (_S3 + z * (_S4 + z * (_S5 + z * (_S6 + z * (_S7 + z * (_S8 + z * _S9))))))))
    elif z > 0.0:
        s = math.sqrt(z)
        em = math.expm1(s)  # one exponential for both, without cancellation
        ch = 1.0 + 0.5 * em * em / (1.0 + em)
        sh = 0.5 * (em + em / (1.0 + em)) / s
    else:
        s = math.sqrt(-z)
        ch = math.cos(s)
        sh = math.sin(s) / s
    return ch + sh * p, sh * b, sh * c, ch - sh * p


@njit(cache=True, inline="always")
def _density(x, mu, beta):
    """Local rate of change of the solution: WKB rate, Airy rate, floor.

    As in :func:`grainflow.steady.mode.phase_mesh`, but with a twentieth of the
    WKB rate in the plug (c > 0): there the wanted solution is the dominant,
    growing one, direction errors decay outwards, and Magnus steps are exact for
    constant c. Measured: the eigenvalue error changes by < 2e-12 while the
    thin-band case needs 18 % fewer nodes than with a tenth.
    """
    c = beta - mu * x * x
    f = 0.05 if c > 0.0 else 1.0
    return f * math.sqrt(abs(c)) + (2.0 * mu * x) ** (1.0 / 3.0) + 16.0


@njit(cache=True, inline="always")
def _density_near(x, mu, beta, x_full):
    """:func:`_density` with the full WKB rate also in the plug beyond ``x_full`` (> 1/2: nowhere).

    With slip heating the wall can be a heat source, and the mode then lives in a layer
    next to the wall where c = beta - mu xi^2 > 0 (no turning point before the wall): there
    it needs the resolution of a band, not the twentieth of the plug.
    """
    c = beta - mu * x * x
    f = 0.05 if (c > 0.0 and x < x_full) else 1.0
    return f * math.sqrt(abs(c)) + (2.0 * mu * abs(x)) ** (1.0 / 3.0) + 16.0  # x < 0: past the zero-stress point


@njit(cache=True, inline="always")
def _xi2phi2(x, v, w):
    """f = xi^2 phi^2 and f' at a node."""
    return x * x * v * v, 2.0 * x * v * (v + x * w)


@njit(cache=True, inline="always")
def _end_angle(v, w, zeros, k):
    """Continuous scaled Prüfer angle theta = atan2(k phi, phi') from the node zero count.

    theta only crosses multiples of pi upwards (at zeros of phi), so after m
    zeros it lies in (m pi, (m+1) pi) and phi has the sign (-1)^m. The constant
    scale k > 0 changes neither property (see :func:`prufer_scale`).
    """
    sg = 1.0 if zeros % 2 == 0 else -1.0
    return zeros * _PI + math.atan2(sg * k * v, sg * w)


@njit(cache=True, inline="always")
def prufer_scale(beta, kappa):
    r"""Scale k of the Prüfer angle :math:`\theta = \arctan(k\phi/\phi')`.

    k should be of the size of |φ'/φ| at the wall, where the angle is read. In a thin
    band (4β ≥ 1) that is the Airy wavenumber (4β)^{1/3}: with k = 1 the angle sat within
    1e-5 of 0 or π for almost every μ and crossed its target in a sliver of width
    ~1e-5 (4β)^{2/3}, too narrow for Newton. When β and κ are both small, φ is nearly
    constant and φ'/φ is of order max(β, κ): k = min(1, max(β, κ)) keeps the angle's
    offset from π/2 above round-off. Any constant k > 0 keeps θ increasing in μ and
    its zero count, so the Sturm bracket holds unchanged.
    """
    if 4.0 * beta >= 1.0:
        return (4.0 * beta) ** (1.0 / 3.0)
    return min(1.0, max(beta, kappa))


_BIG = 1e120


#: Deep plugs: the mesh starts where the plug phase left to the turning point is PLUG_KEEP
#: (only when the whole plug holds more than PLUG_KEEP + PLUG_MARGIN of it; see _plug_start)
PLUG_KEEP = 750.0
PLUG_MARGIN = 50.0


@njit(cache=True)
def _phase_to(x, x_end, mu, beta):
    r"""WKB phase :math:`\int_x^{\min(\xi_t, x_e)}\sqrt{\beta - \mu s^2}\,ds` from x to the turning
    point, or to the wall :math:`x_e` if that comes first (0 past it).

    With :math:`u = x/\xi_t`, :math:`\xi_t = \sqrt{\beta/\mu}` the phase to the turning point is
    :math:`\tfrac12\sqrt\mu\,\xi_t^2\,(\arccos u - u\sqrt{1 - u^2})`. A turning point beyond the wall
    (μ < β/x_e², possible only with slip heating) leaves the plug reaching the wall.
    """
    if beta <= 0.0 or mu <= 0.0:
        return 0.0
    xt2 = beta / mu
    xt = math.sqrt(xt2)
    if x >= min(xt, x_end):
        return 0.0
    u = x / xt
    left = 0.5 * math.sqrt(mu) * xt2 * (math.acos(u) - u * math.sqrt(max(1.0 - u * u, 0.0)))
    if xt > x_end:
        u = x_end / xt
        left -= 0.5 * math.sqrt(mu) * xt2 * (math.acos(u) - u * math.sqrt(max(1.0 - u * u, 0.0)))
    return left


@njit(cache=True)
def _plug_phase_left(x, mu, beta):
    """WKB phase from x to the turning point, or to the wall at 1/2 if that comes first (:func:`_phase_to`)."""
    return _phase_to(x, 0.5, mu, beta)


@njit(cache=True)
def _plug_start(mu, beta):
    """Where the shooting starts: 0, or inside a deep plug the point with PLUG_KEEP of phase left.

    In a plug (c = beta - mu xi^2 > 0) the even solution grows like exp of the WKB phase
    from the centre. Where the whole plug holds more than PLUG_KEEP + PLUG_MARGIN of it,
    the solution at the point with PLUG_KEEP left is the growing one to exp(-2 PLUG_MARGIN)
    (the decaying part has died out), and everything nearer the centre is below
    exp(-PLUG_KEEP) = 1e-326 of the wall values: zero in double precision. So the
    integration starts there, on the growing WKB solution, and the nodes between are not
    needed: the mesh costs the same however deep the plug (the phase, and the node
    count of a mesh from the centre, grow as sqrt(beta)).
    """
    total = _plug_phase_left(0.0, mu, beta)
    if total <= PLUG_KEEP + PLUG_MARGIN:
        return 0.0
    return _plug_keep_point(mu, beta)


@njit(cache=True)
def _plug_keep_point(mu, beta):
    """The point of a plug with PLUG_KEEP of WKB phase left to the turning point (by bisection:
    the phase left falls from its centre value at 0 to 0 at the turning point sqrt(beta/mu))."""
    lo, hi = 0.0, math.sqrt(beta / mu)
    if hi > 0.5:  # the plug reaches the wall (slip heating)
        hi = 0.5
    for _ in range(80):
        m = 0.5 * (lo + hi)
        if _plug_phase_left(m, mu, beta) > PLUG_KEEP:
            lo = m
        else:
            hi = m
    return lo


#: Slip heating: the mesh has the full density within this much WKB phase of the end of the plug
#: (the turning point, or the wall), where a mode heated by the wall lives (e^-120 of it beyond)
FULL_PHASE = 60.0


@njit(cache=True)
def _full_point(mu, beta, x_end):
    """Where the mesh of :func:`_density_near` starts its full density: FULL_PHASE of phase before the
    end of the plug (0 if the whole plug holds less)."""
    if _phase_to(0.0, x_end, mu, beta) <= FULL_PHASE:
        return 0.0
    lo, hi = 0.0, min(math.sqrt(beta / mu), x_end)
    for _ in range(80):
        m = 0.5 * (lo + hi)
        if _phase_to(m, x_end, mu, beta) > FULL_PHASE:
            lo = m
        else:
            hi = m
    return lo


@njit(cache=True)
def _start_valid(x0, mu, beta):
    """Whether a mesh starting at x0 (built for another mu) still suits mu."""
    if x0 == 0.0:
        return True
    left = _plug_phase_left(x0, mu, beta)
    return PLUG_KEEP - 200.0 <= left <= PLUG_KEEP + 200.0 and _plug_phase_left(0.0, mu, beta) - left >= 20.0


@njit(cache=True, inline="always")
def _start_slope(x0, mu, beta):
    """phi'/phi at the first node: 0 at the centre (even mode), else the growing WKB solution.

    phi ~ c^(-1/4) exp(int sqrt c), so phi'/phi = sqrt(c) - c'/(4c) with c' = -2 mu x.
    """
    if x0 == 0.0:
        return 0.0
    c = beta - mu * x0 * x0
    return math.sqrt(c) + 0.5 * mu * x0 / c


@njit(cache=True)
def _build_mesh(mu, beta, spp):
    """Nodes from the start (0, or :func:`_plug_start` in a deep plug) to 1/2, one step per 1/spp of local phase.

    The step is 1/(spp * density) with the density taken half a previous step ahead
    (a midpoint rule for the phase). Returns (nodes, ok); the node array grows as needed.
    """
    x0 = _plug_start(mu, beta)
    cap = 64 + int(spp * (4.0 * PLUG_KEEP * 0.05 + (0.5 - x0) * (math.sqrt(max(0.25 * mu - beta, 0.0))
                                                                  + (mu + 1.0) ** (1.0 / 3.0) + 16.0)))
    xs = np.empty(cap)
    xs[0] = x0
    n = 1
    x = x0
    h = 1.0 / (spp * _density(x0, mu, beta))
    while x < 0.5:
        h = 1.0 / (spp * _density(min(x + 0.5 * h, 0.5), mu, beta))
        if x + h > 0.5 - 1e-3 * h:
            h = 0.5 - x
        if n >= xs.size:
            grown = np.empty(2 * xs.size)
            grown[:n] = xs[:n]
            xs = grown
        x = x + h
        xs[n] = x
        n += 1
    xs[n - 1] = 0.5
    return xs[:n], True


@njit(cache=True)
def _build_mesh_near(mu, beta, spp, x_full):
    """:func:`_build_mesh` with the density of :func:`_density_near` (slip heating: the full density beyond
    ``x_full``, where a wall-heated mode may live)."""
    x0 = _plug_start(mu, beta)
    cap = 64 + int(spp * (4.0 * PLUG_KEEP * 0.05 + (0.5 - x0) * (math.sqrt(max(0.25 * mu - beta, 0.0))
                                                                  + (mu + 1.0) ** (1.0 / 3.0) + 16.0)))
    xs = np.empty(cap)
    xs[0] = x0
    n = 1
    x = x0
    h = 1.0 / (spp * _density_near(x0, mu, beta, x_full))
    while x < 0.5:
        h = 1.0 / (spp * _density_near(min(x + 0.5 * h, 0.5), mu, beta, x_full))
        if x + h > 0.5 - 1e-3 * h:
            h = 0.5 - x
        if n >= xs.size:
            grown = np.empty(2 * xs.size)
            grown[:n] = xs[:n]
            xs = grown
        x = x + h
        xs[n] = x
        n += 1
    xs[n - 1] = 0.5
    return xs[:n], True


@njit(cache=True)
def _refine_mesh(coarse, m):
    """Each step of ``coarse`` split into ``m`` equal steps."""
    nc = coarse.size
    xs = np.empty((nc - 1) * m + 1)
    xs[0] = coarse[0]
    n = 1
    for i in range(nc - 1):
        a = coarse[i]
        h = (coarse[i + 1] - a) / m
        for j in range(1, m + 1):
            xs[n] = a + j * h if j < m else coarse[i + 1]
            n += 1
    return xs


@njit(cache=True, fastmath=_FM)
def _shot_mesh(xs, mu, beta, k, store, phi, dphi, logs):
    """theta(1/2) (scale k), d theta/d mu and the zero count of phi on a given mesh; optionally store the solution.

    Stored values are phi, phi' in a running scale, with log of the scale dropped so far.
    The shot starts at xs[0]: the centre (phi' = 0) or a point in a deep plug (:func:`_start_slope`).
    """
    v, w, integ = 1.0, _start_slope(xs[0], mu, beta), 0.0
    zeros = 0
    lg = 0.0
    fa, da = _xi2phi2(xs[0], v, w)
    if store:
        phi[0], dphi[0], logs[0] = v, w, 0.0
    for i in range(xs.size - 1):
        x = xs[i]
        x1 = xs[i + 1]
        h = x1 - x
        e00, e01, e10, e11 = _magnus(x, h, mu, beta)
        v1 = e00 * v + e01 * w
        w1 = e10 * v + e11 * w
        fb, db = _xi2phi2(x1, v1, w1)
        # cubic Hermite (fourth order): d theta/d mu only steers Newton, 1e-6 is plenty
        integ += h * (0.5 * (fa + fb) + h * (da - db) / 12.0)
        if v1 * v < 0.0:
            zeros += 1
        v, w = v1, w1
        fa, da = fb, db
        s = abs(v) + abs(w)
        if s > _BIG:
            v /= s
            w /= s
            integ /= s * s
            fa /= s * s
            da /= s * s
            lg += math.log(s)
        if store:
            phi[i + 1], dphi[i + 1], logs[i + 1] = v, w, lg
    # d theta/d mu = k int xi^2 phi^2 / (k^2 phi^2 + phi'^2) at the end (the Wronskian identity),
    # written with phi'/k so that neither k^2 phi^2 nor phi'^2 underflows when k is tiny
    wk = w / k
    return _end_angle(v, w, zeros, k), integ / (k * (v * v + wk * wk)), zeros


@njit(cache=True, fastmath=_FM)
def _shot_angle(xs, mu, beta, k, store, phi, dphi, logs):
    """theta(1/2) and the zero count only: the confirming fine shots, whose Newton steps reuse
    the derivative of the first fine shot (the steps are ~1e-12, so its error does not matter)."""
    v, w = 1.0, _start_slope(xs[0], mu, beta)
    zeros = 0
    lg = 0.0
    if store:
        phi[0], dphi[0], logs[0] = v, w, 0.0
    for i in range(xs.size - 1):
        x = xs[i]
        e00, e01, e10, e11 = _magnus(x, xs[i + 1] - x, mu, beta)
        v1 = e00 * v + e01 * w
        w1 = e10 * v + e11 * w
        if v1 * v < 0.0:
            zeros += 1
        v, w = v1, w1
        s = abs(v) + abs(w)
        if s > _BIG:
            v /= s
            w /= s
            lg += math.log(s)
        if store:
            phi[i + 1], dphi[i + 1], logs[i + 1] = v, w, lg
    return _end_angle(v, w, zeros, k), zeros


@njit(cache=True)
def _robin_frequency(kappa):
    """Root omega in [0, pi) of omega tan(omega/2) = kappa (bisection-safeguarded Newton)."""
    if kappa <= 0.0:
        return 0.0
    lo, hi = 0.0, _PI
    x = min(math.sqrt(2.0 * kappa), 0.5 * (lo + hi))  # small-kappa asymptote
    for _ in range(200):
        f = x * math.sin(0.5 * x) - kappa * math.cos(0.5 * x)
        if f > 0.0:
            hi = x
        else:
            lo = x
        df = math.sin(0.5 * x) + 0.5 * x * math.cos(0.5 * x) + 0.5 * kappa * math.sin(0.5 * x)
        xn = x - f / df
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= 1e-13 * xn or hi - lo <= 1e-13 * hi:  # a bound only (checked by a shot)
            return xn
        x = xn
    return x


@njit(cache=True)
def _wkb_phase(mu, beta):
    """WKB phase int sqrt(mu xi^2 - beta) over the oscillatory part of [0, 1/2], and its mu-derivative."""
    a2 = beta / mu
    if a2 >= 0.25:
        return 0.0, 0.0
    s = math.sqrt(0.25 - a2)
    lg = math.log((0.5 + s) / math.sqrt(a2)) if a2 > 0.0 else 0.0
    rm = math.sqrt(mu)
    return rm * (0.25 * s - 0.5 * a2 * lg), (0.25 * s + 0.5 * a2 * lg) / (2.0 * rm)


@njit(cache=True)
def _rayleigh_cos(beta, kappa, omega):
    r"""Rayleigh quotient of the trial :math:`\cos\omega\xi` (an upper bound of mu1).

    :math:`R = (\int\phi'^2 + \beta\int\phi^2 + \kappa_w\phi(1/2)^2)/\int\xi^2\phi^2` on [0, 1/2];
    the trial is the Robin eigenfunction of :math:`-\phi''`, good when the mode is not confined to a band.
    """
    if omega < 1e-3:  # cos ~ 1: the series avoids cancellation
        return (kappa + 0.5 * beta) * 24.0
    a = 2.0 * omega
    c2 = 0.25 + math.sin(omega) / (4.0 * omega)  # int cos^2
    s2 = 0.25 - math.sin(omega) / (4.0 * omega)  # int sin^2
    x = 0.5
    x2cos = (x * x / a) * math.sin(a * x) + (2.0 * x / (a * a)) * math.cos(a * x) - (2.0 / a**3) * math.sin(a * x)
    w2 = 1.0 / 48.0 + 0.5 * x2cos  # int xi^2 cos^2
    return (omega * omega * s2 + beta * c2 + kappa * math.cos(0.5 * omega) ** 2) / w2


@njit(cache=True)
def _airy_guess(beta, kappa):
    r"""Thin-band estimate :math:`\mu \approx 4\beta + 4s^2|z_0|`, :math:`s = (4\beta)^{1/3}`.

    Near the wall (distance η) the equation is Airy's, :math:`\phi'' \approx (4\beta\eta - E/4)\phi`
    with :math:`E = \mu - 4\beta`, so :math:`\phi = \mathrm{Ai}(s\eta + z_0)` with
    :math:`s\,\mathrm{Ai}'(z_0) = \kappa\,\mathrm{Ai}(z_0)`: z0 runs from −1.0188 (adiabatic wall,
    Ai' = 0) to −2.3381 (κ → ∞, Ai = 0); a rational interpolation in κ/s is close enough
    for a start (a few per cent in E).
    """
    s = (4.0 * beta) ** (1.0 / 3.0)
    rho = kappa / s
    z0 = 1.0188 + 1.3193 * rho / (rho + 1.0)
    return 4.0 * beta + 4.0 * s * s * z0


@njit(cache=True)
def _initial_guess(beta, kappa, lo):
    """Smallest of the cosine Rayleigh bound, the mu where the WKB phase equals theta_T - pi/4 and,
    for thin bands (beta > 1e4), the Airy estimate; above the lower bound lo.

    The Rayleigh bound is good for modes spread over the channel, the WKB and Airy
    estimates for thin bands (many e-folds, turning point near the wall), where the root
    lies within (4 beta)^(-1/3) of 4 beta in relative terms: every tolerance here is
    relative to mu - 4 beta, not to mu.
    """
    target = max(0.25 * _PI + math.atan(kappa), 0.3)
    mu = max(lo + 0.05 * (lo - 4.0 * beta), 4.0 * beta + 1.0)
    for _ in range(60):  # Newton on an increasing function; a guess needs no precision
        ph, dph = _wkb_phase(mu, beta)
        if dph == 0.0:
            mu = 4.0 * beta + 2.0 * (mu - 4.0 * beta)
            continue
        step = (target - ph) / dph
        mu = max(mu + step, 0.5 * (mu + 4.0 * beta))
        if abs(step) < 1e-3 * (mu - 4.0 * beta):
            break
    ray = _rayleigh_cos(beta, kappa, _robin_frequency(kappa))
    guess = ray
    if lo < mu < guess:  # estimates below the strict lower bound are dropped
        guess = mu
    if beta > 1e4:
        airy = _airy_guess(beta, kappa)
        if lo < airy < guess:
            guess = airy
    if not guess > lo:
        guess = lo + 0.01 * (ray - lo)
    return guess


@njit(cache=True)
def _slip_bound(beta, kappa, lam):
    r"""ν with :math:`4\nu < \mu_1` when the wall condition is :math:`\phi' + (\kappa_w - \lambda\mu)\phi = 0` (slip heating).

    The slip heating puts the point mass λ at the wall into the weight of the Rayleigh
    quotient, :math:`\mu_1 = \min(\int\phi'^2 + \beta\int\phi^2 + \kappa_w\phi_w^2)/(\int\xi^2\phi^2 + \lambda\phi_w^2)`,
    and :math:`\xi^2 < 1/4` gives :math:`\mu_1 > 4\nu` with ν the principal eigenvalue of
    :math:`-\phi'' + \beta\phi = \nu\phi`, :math:`\phi'(1/2) + (\kappa_w - 4\lambda\nu)\phi(1/2) = 0`:
    φ = cos(ωξ), ν = β + ω², or φ = cosh(ϖξ), ν = β − ϖ², where
    :math:`s(\nu) = -\phi'/\phi\,(1/2)` (ω tan(ω/2), or −ϖ tanh(ϖ/2)) meets κ_w − 4λν.
    ``s(ν) + 4λν − κ_w`` increases from below 0 at ν = 0 to +∞ at β + π²: bisection, in ν below β (no
    cancellation in β − ϖ² for thin layers) and in ω above. For λ = 0 it is β + ω² of :func:`_robin_frequency`.
    """
    if 4.0 * lam * beta - kappa >= 0.0:  # s(beta) = 0: the root is at or below beta, phi = cosh
        lo, hi = 0.0, beta
        for _ in range(200):
            m = 0.5 * (lo + hi)
            om = math.sqrt(beta - m)
            if -om * math.tanh(0.5 * om) + 4.0 * lam * m - kappa > 0.0:
                hi = m
            else:
                lo = m
            if hi - lo <= 1e-14 * hi:
                break
        return lo  # a bound only (checked by a shot, as the Rayleigh bound of no slip)
    # phi = cos(omega xi), nu = beta + omega^2: omega sin(omega/2) - (kappa - 4 lam nu) cos(omega/2) has the
    # sign of s + 4 lam nu - kappa on [0, pi], without the pole of tan
    lo, hi = 0.0, _PI
    for _ in range(200):
        m = 0.5 * (lo + hi)
        if m * math.sin(0.5 * m) - (kappa - 4.0 * lam * (beta + m * m)) * math.cos(0.5 * m) > 0.0:
            hi = m
        else:
            lo = m
        if hi - lo <= 1e-14 * hi:
            break
    return beta + lo * lo


@njit(cache=True, inline="always")
def _wall_target(mu, kappa, lam, kp):
    """Target Prüfer angle pi/2 + atan(kappa_eff/kp) of the wall condition and its mu-derivative.

    With slip heating the wall coefficient is kappa_eff = kappa - lam mu (lam = c Sigma0^2, the slip
    length times the squared wall stress), so the target falls as mu rises: F = theta - target stays
    strictly increasing, with one root on the principal branch.
    """
    if lam == 0.0:
        return 0.5 * _PI + math.atan(kappa / kp), 0.0
    x = (kappa - lam * mu) / kp
    return 0.5 * _PI + math.atan(x), -(lam / kp) / (1.0 + x * x)


@njit(cache=True, inline="always")
def _mode_scale(mu, beta, lam):
    """The scale of mu on which the mode changes, for the relative tolerances: mu - 4 beta (no slip:
    mu > 4 beta, and in a thin band mu - 4 beta << mu). With slip heating mu may fall below 4 beta
    (a wall-heated layer): then the smaller of mu and |mu - 4 beta|, at least the Airy scale (4 beta)^(2/3)."""
    if lam == 0.0:
        return mu - 4.0 * beta
    return min(mu, max(abs(mu - 4.0 * beta), (4.0 * beta) ** (2.0 / 3.0)))


COARSE_STEPS_PER_PHASE = 1.0


@njit(cache=True)
def _eigen(beta, kappa, spp, rtol, want_mode):
    """Principal eigenvalue and stored mode; returns (mu, xs, phi, dphi, err, shots, status).

    Phase 1 finds the root on a coarse mesh (one step per unit phase: ~1e-7 from
    the fine root at a sixth of the cost per shot) by safeguarded Newton inside
    the Sturm bracket; phase 2 polishes on the fine mesh (two or three shots).
    """
    kp = prufer_scale(beta, kappa)
    target = 0.5 * _PI + math.atan(kappa / kp)  # phi' + kappa phi = 0 at the wall
    spc = COARSE_STEPS_PER_PHASE
    none = np.empty(0)
    lo = 4.0 * (beta + _robin_frequency(kappa) ** 2)
    hi = math.inf
    shots = 0
    mu = _initial_guess(beta, kappa, lo)
    mesh_mu = mu
    xs, ok = _build_mesh(mu, beta, spc)
    status = 2
    f_prev = math.inf
    r_prev = math.inf
    newton_prev = False
    for it in range(160):  # phase 1: safeguarded Newton on the coarse mesh
        if abs(mu - lo) <= 1e-7 * (mu - 4.0 * beta) and it > 0:
            # converging onto the Rayleigh bound: it is strict for the ODE, so confirm it for the
            # discrete problem and lower it if needed (never seen; kept for the guarantee)
            f, df, z = _shot_mesh(xs, lo, beta, kp, False, none, none, none)
            shots += 1
            if f - target >= 0.0:
                hi = lo
                lo *= 0.5
                mu = 0.5 * (lo + hi)
        # the mesh follows mu (and a start inside a deep plug must stay in the plug); the bracket may shift by ~1e-7
        if abs(mu - mesh_mu) > 0.25 * (mesh_mu - 4.0 * beta) or not _start_valid(xs[0], mu, beta):
            xs, ok = _build_mesh(mu, beta, spc)
            mesh_mu = mu
            lo *= 1.0 - 1e-6
            hi *= 1.0 + 1e-6
        f, df, z = _shot_mesh(xs, mu, beta, kp, False, none, none, none)
        shots += 1
        f -= target
        if f < 0.0:
            lo = mu
        else:
            hi = mu
        mn = mu - f / df
        newton = True
        slow = abs(f) > 0.9 * f_prev
        if not (lo < mn < hi) or not math.isfinite(mn) or (slow and math.isfinite(hi)):
            mn = 0.5 * (lo + hi) if math.isfinite(hi) else max(4.0 * beta + 2.0 * (mu - 4.0 * beta),
                                                               mn if math.isfinite(mn) else 0.0)
            newton = False
        f_prev = abs(f)
        # relative to mu - 4 beta (> 0: mu > 4(beta + omega^2)), the scale on which the mode changes:
        # in a thin band mu = 4 beta (1 + O(beta^(-1/3))), and 1e-7 of mu would be far from converged
        r = abs(mn - mu) / (mu - 4.0 * beta)
        # done if the step is tiny, or if two Newton steps in a row converge quadratically and
        # K = r_k / r_{k-1}^2 predicts an error below 1e-7 after this one: the fine mesh's own root
        # is ~1e-7 away anyway, and its Newton step leaves K (2e-7)^2 ~ 1e-12
        done = r <= 1e-7 or (newton and newton_prev and r < 0.1 * r_prev and (r / (r_prev * r_prev)) * r * r <= 1e-7)
        r_prev = r
        newton_prev = newton
        mu = mn
        if done:
            status = 0
            break
    if status != 0:
        return mu, none, none, none, math.nan, shots, status
    # the fine mesh: the coarse one (rebuilt if mu moved by more than 5 %), each step split in m
    m = max(1, int(round(spp / spc)))
    if abs(mu - mesh_mu) > 0.05 * (mesh_mu - 4.0 * beta) or not _start_valid(xs[0], mu, beta):
        xs, ok = _build_mesh(mu, beta, spc)
        if not ok:
            return mu, none, none, none, math.nan, shots, 4
    xs = _refine_mesh(xs, m)
    n = xs.size
    phi = np.empty(n if want_mode else 0)
    dphi = np.empty(n if want_mode else 0)
    logs = np.empty(n if want_mode else 0)
    status = 2
    prev = math.inf
    zeros = 0
    df = 1.0
    for it in range(8):  # phase 2: fine mesh, Newton to round-off; each shot stores its solution
        if it == 0:  # the derivative must come from the fine mesh (coarse quadrature is ~1e-3 off)
            f, df, zeros = _shot_mesh(xs, mu, beta, kp, want_mode, phi, dphi, logs)
        else:
            f, zeros = _shot_angle(xs, mu, beta, kp, want_mode, phi, dphi, logs)
        shots += 1
        step = -(f - target) / df
        if abs(step) <= rtol * (mu - 4.0 * beta) or (abs(step) > 0.5 * prev and abs(step) <= 1e-10 * mu):
            status = 0  # converged, or the step is round-off in theta: keep the stored solution at mu
            break
        mu += step
        prev = abs(step)
    if status == 0 and zeros != 0:
        status = 3  # phi vanishes somewhere: not the principal mode
    if not want_mode:  # P0 alone: the same root as the full solve, without the stored mode
        return mu, none, none, none, math.nan, shots, status
    lmax = logs.max()
    for i in range(n):
        sc = math.exp(logs[i] - lmax)
        phi[i] *= sc
        dphi[i] *= sc
    pmax = phi.max()
    phi /= pmax
    dphi /= pmax
    # error estimate: one Newton step on every other node (twice the step: sixth order makes it ~60x conservative)
    half = np.empty((n + 2) // 2)
    for i in range(half.size):
        half[i] = xs[min(2 * i, n - 1)]
    half[-1] = 0.5
    fc, z = _shot_angle(half, mu, beta, kp, False, none, none, none)
    shots += 1
    err = abs((fc - target) / df) / mu
    if not (math.isfinite(mu) and math.isfinite(err)):
        status = 4
    if xs[0] > 0.0:
        # a deep plug: the mode between the centre and the first node is below 1e-326 of its
        # maximum, zero in double precision; a node at the centre says so to every consumer
        xs = np.concatenate((np.zeros(1), xs))
        phi = np.concatenate((np.zeros(1), phi))
        dphi = np.concatenate((np.zeros(1), dphi))
    return mu, xs, phi, dphi, err, shots, status



@njit(cache=True)
def _eigen_slip(beta, kappa, spp, rtol, want_mode, lam):
    """:func:`_eigen` with slip heating ``lam`` > 0: the wall condition phi' + (kappa - lam mu) phi = 0 (see
    :func:`_wall_target`). The same iteration on F(mu) = theta(1/2; mu) - target(mu), with the lower bound of
    :func:`_slip_bound`, tolerances relative to :func:`_mode_scale`, a bisection in log mu while the bracket
    spans decades, and the mesh of :func:`_build_mesh_near`. (:func:`_eigen` is kept apart, operation for
    operation the solver without slip, so that no-slip walls pay nothing for it.)
    """
    slip = lam > 0.0
    # with slip heating the mode sees about kappa/(1 + 24 lam) at the wall while it is spread over
    # the channel (phi ~ 1); in a thin band the scale is the Airy one either way
    kp = prufer_scale(beta, kappa / (1.0 + 24.0 * lam) if slip else kappa)
    target, dtarget = _wall_target(0.0, kappa, 0.0, kp)  # phi' + kappa phi = 0 at the wall
    spc = COARSE_STEPS_PER_PHASE
    none = np.empty(0)
    lo = 4.0 * (beta + _robin_frequency(kappa) ** 2)
    mu = _initial_guess(beta, kappa, lo)  # with slip: the guess without it, above the root
    if slip:
        lo = 4.0 * _slip_bound(beta, kappa, lam)
    hi = math.inf
    shots = 0
    x_full = _full_point(mu, beta, 0.5) if slip else 1.0
    mesh_mu = mu
    xs, ok = _build_mesh_near(mu, beta, spc, x_full)
    status = 2
    f_prev = math.inf
    r_prev = math.inf
    newton_prev = False
    for it in range(160):  # phase 1: safeguarded Newton on the coarse mesh
        if abs(mu - lo) <= 1e-7 * _mode_scale(mu, beta, lam) and it > 0:
            # converging onto the Rayleigh bound: it is strict for the ODE, so confirm it for the
            # discrete problem and lower it if needed (never seen; kept for the guarantee)
            f, df, z = _shot_mesh(xs, lo, beta, kp, False, none, none, none)
            shots += 1
            if slip:
                target, dtarget = _wall_target(lo, kappa, lam, kp)
            if f - target >= 0.0:
                hi = lo
                lo *= 0.5
                mu = 0.5 * (lo + hi)
        # the mesh follows mu (and a start inside a deep plug must stay in the plug); the bracket may shift by ~1e-7
        if abs(mu - mesh_mu) > 0.25 * _mode_scale(mesh_mu, beta, lam) or not _start_valid(xs[0], mu, beta):
            if slip:
                x_full = _full_point(mu, beta, 0.5)
            xs, ok = _build_mesh_near(mu, beta, spc, x_full)
            mesh_mu = mu
            lo *= 1.0 - 1e-6
            hi *= 1.0 + 1e-6
        f, df, z = _shot_mesh(xs, mu, beta, kp, False, none, none, none)
        shots += 1
        if slip:
            target, dtarget = _wall_target(mu, kappa, lam, kp)
            df -= dtarget
        f -= target
        if f < 0.0:
            lo = mu
        else:
            hi = mu
        mn = mu - f / df
        newton = True
        slow = abs(f) > 0.9 * f_prev
        if not (lo < mn < hi) or not math.isfinite(mn) or (slow and math.isfinite(hi)):
            if not slip:
                mn = 0.5 * (lo + hi) if math.isfinite(hi) else max(4.0 * beta + 2.0 * (mu - 4.0 * beta),
                                                                   mn if math.isfinite(mn) else 0.0)
            elif math.isfinite(hi):  # a bracket that may span decades (a wall-heated layer): bisect in log mu
                mn = math.sqrt(lo * hi) if (lo > 0.0 and hi > 4.0 * lo) else 0.5 * (lo + hi)
            else:
                mn = max(mu + _mode_scale(mu, beta, lam), mn if math.isfinite(mn) else 0.0)
            newton = False
        f_prev = abs(f)
        # relative to mu - 4 beta (> 0: mu > 4(beta + omega^2)), the scale on which the mode changes:
        # in a thin band mu = 4 beta (1 + O(beta^(-1/3))), and 1e-7 of mu would be far from converged
        r = abs(mn - mu) / _mode_scale(mu, beta, lam)
        # done if the step is tiny, or if two Newton steps in a row converge quadratically and
        # K = r_k / r_{k-1}^2 predicts an error below 1e-7 after this one: the fine mesh's own root
        # is ~1e-7 away anyway, and its Newton step leaves K (2e-7)^2 ~ 1e-12
        done = r <= 1e-7 or (newton and newton_prev and r < 0.1 * r_prev and (r / (r_prev * r_prev)) * r * r <= 1e-7)
        r_prev = r
        newton_prev = newton
        mu = mn
        if done:
            status = 0
            break
    if status != 0:
        return mu, none, none, none, math.nan, shots, status
    # the fine mesh: the coarse one (rebuilt if mu moved by more than 5 %), each step split in m
    m = max(1, int(round(spp / spc)))
    if abs(mu - mesh_mu) > 0.05 * _mode_scale(mesh_mu, beta, lam) or not _start_valid(xs[0], mu, beta):
        if slip:
            x_full = _full_point(mu, beta, 0.5)
        xs, ok = _build_mesh_near(mu, beta, spc, x_full)
        if not ok:
            return mu, none, none, none, math.nan, shots, 4
    xs = _refine_mesh(xs, m)
    n = xs.size
    phi = np.empty(n if want_mode else 0)
    dphi = np.empty(n if want_mode else 0)
    logs = np.empty(n if want_mode else 0)
    status = 2
    prev = math.inf
    zeros = 0
    df = 1.0
    for it in range(8):  # phase 2: fine mesh, Newton to round-off; each shot stores its solution
        if it == 0:  # the derivative must come from the fine mesh (coarse quadrature is ~1e-3 off)
            f, df, zeros = _shot_mesh(xs, mu, beta, kp, want_mode, phi, dphi, logs)
            if slip:
                df -= _wall_target(mu, kappa, lam, kp)[1]
        else:
            f, zeros = _shot_angle(xs, mu, beta, kp, want_mode, phi, dphi, logs)
        shots += 1
        if slip:
            target = _wall_target(mu, kappa, lam, kp)[0]
        step = -(f - target) / df
        if abs(step) <= rtol * _mode_scale(mu, beta, lam) or (abs(step) > 0.5 * prev and abs(step) <= 1e-10 * mu):
            status = 0  # converged, or the step is round-off in theta: keep the stored solution at mu
            break
        mu += step
        prev = abs(step)
    if status == 0 and zeros != 0:
        status = 3  # phi vanishes somewhere: not the principal mode
    if not want_mode:  # P0 alone: the same root as the full solve, without the stored mode
        return mu, none, none, none, math.nan, shots, status
    lmax = logs.max()
    for i in range(n):
        sc = math.exp(logs[i] - lmax)
        phi[i] *= sc
        dphi[i] *= sc
    pmax = phi.max()
    phi /= pmax
    dphi /= pmax
    # error estimate: one Newton step on every other node (twice the step: sixth order makes it ~60x conservative)
    half = np.empty((n + 2) // 2)
    for i in range(half.size):
        half[i] = xs[min(2 * i, n - 1)]
    half[-1] = 0.5
    fc, z = _shot_angle(half, mu, beta, kp, False, none, none, none)
    shots += 1
    err = abs((fc - target) / df) / mu
    if not (math.isfinite(mu) and math.isfinite(err)):
        status = 4
    if xs[0] > 0.0:
        # a deep plug: the mode between the centre and the first node is below 1e-326 of its
        # maximum, zero in double precision; a node at the centre says so to every consumer
        xs = np.concatenate((np.zeros(1), xs))
        phi = np.concatenate((np.zeros(1), phi))
        dphi = np.concatenate((np.zeros(1), dphi))
    return mu, xs, phi, dphi, err, shots, status


# ---------------------------------------------------------------------------------------------
# derived quantities from (xi, phi, phi') on any mesh
@njit(cache=True, inline="always")
def _hermite(t, f0, d0, s0, f1, d1, s1):
    """Quintic Hermite on t in [0, 1]; d = h f', s = h^2 f''."""
    t2 = t * t
    t3 = t2 * t
    t4 = t3 * t
    t5 = t4 * t
    return (f0 * (1.0 - 10.0 * t3 + 15.0 * t4 - 6.0 * t5) + d0 * (t - 6.0 * t3 + 8.0 * t4 - 3.0 * t5)
            + s0 * 0.5 * (t2 - 3.0 * t3 + 3.0 * t4 - t5) + f1 * (10.0 * t3 - 15.0 * t4 + 6.0 * t5)
            + d1 * (-4.0 * t3 + 7.0 * t4 - 3.0 * t5) + s1 * 0.5 * (t3 - 2.0 * t4 + t5))


@njit(cache=True, inline="always")
def _hermite_integral(t, f0, d0, s0, f1, d1, s1):
    """Integral from 0 to t (in units of the step) of the quintic Hermite interpolant."""
    t2 = t * t
    t3 = t2 * t
    t4 = t3 * t
    t5 = t4 * t
    t6 = t5 * t
    return (f0 * (t - 2.5 * t4 + 3.0 * t5 - t6) + d0 * (0.5 * t2 - 1.5 * t4 + 1.6 * t5 - 0.5 * t6)
            + s0 * 0.5 * (t3 / 3.0 - 0.75 * t4 + 0.6 * t5 - t6 / 6.0) + f1 * (2.5 * t4 - 3.0 * t5 + t6)
            + d1 * (-t4 + 1.4 * t5 - 0.5 * t6) + s1 * 0.5 * (0.25 * t4 - 0.4 * t5 + t6 / 6.0))


@njit(cache=True, inline="always")
def _step_integral(h, f0, f0p, f0pp, f1, f1p, f1pp):
    return h * (0.5 * (f0 + f1) + h * (f0p - f1p) / 10.0 + h * h * (f0pp + f1pp) / 120.0)


@njit(cache=True)
def _root_in_step(kind, x0, h, p0, q0, r0, p1, q1, r1, level):
    """t in [0, 1] where a quintic Hermite quantity equals ``level`` (bisection, 60 halvings).

    kind 0: value interpolant, kind 1: running integral.
    """
    a, b = 0.0, 1.0
    fa = (_hermite(0.0, p0, q0, r0, p1, q1, r1) if kind == 0 else 0.0) - level
    for _ in range(60):
        m = 0.5 * (a + b)
        fm = (_hermite(m, p0, q0, r0, p1, q1, r1) if kind == 0 else h * _hermite_integral(m, p0, q0, r0, p1, q1, r1)) - level
        if (fm > 0.0) == (fa > 0.0):
            a, fa = m, fm
        else:
            b = m
    return 0.5 * (a + b)


@njit(cache=True, fastmath=_FM)
def half_integrals(xs, phi, dphi, mu, beta, g_out):
    r"""Integrals over one side of the zero-stress point: (∫φ², ∫φ, ∫x²φ, max|φ'|, max xφ).

    Fills ``g_out`` with the running :math:`G(x) = \int_0^x s\,\phi\,ds` at the nodes.
    Quintic Hermite quadrature from φ, φ' and φ'' = (β − μx²)φ: sixth order.
    """
    n = xs.size
    norm = 0.0
    m0 = 0.0
    m2 = 0.0
    g_out[0] = 0.0
    dmax = 0.0
    xphi_max = 0.0
    for i in range(n):
        dmax = max(dmax, abs(dphi[i]))
        xphi_max = max(xphi_max, xs[i] * phi[i])
    for i in range(n - 1):
        x0, x1 = xs[i], xs[i + 1]
        h = x1 - x0
        p0, p1 = phi[i], phi[i + 1]
        d0, d1 = dphi[i], dphi[i + 1]
        s0 = (beta - mu * x0 * x0) * p0
        s1 = (beta - mu * x1 * x1) * p1
        norm += _step_integral(h, p0 * p0, 2 * p0 * d0, 2 * d0 * d0 + 2 * p0 * s0,
                               p1 * p1, 2 * p1 * d1, 2 * d1 * d1 + 2 * p1 * s1)
        m0 += _step_integral(h, p0, d0, s0, p1, d1, s1)
        m2 += _step_integral(h, x0 * x0 * p0, 2 * x0 * p0 + x0 * x0 * d0, 2 * p0 + 4 * x0 * d0 + x0 * x0 * s0,
                             x1 * x1 * p1, 2 * x1 * p1 + x1 * x1 * d1, 2 * p1 + 4 * x1 * d1 + x1 * x1 * s1)
        g_out[i + 1] = g_out[i] + _step_integral(h, x0 * p0, p0 + x0 * d0, 2 * d0 + x0 * s0,
                                                 x1 * p1, p1 + x1 * d1, 2 * d1 + x1 * s1)
    return norm, m0, m2, dmax, xphi_max


@njit(cache=True, inline="always")
def _dphi_in_step(t, x0, h, mu, beta, p0, d0, p1, d1):
    """phi' at x0 + t h: the quintic Hermite of phi' from its first two derivatives at both ends.

    phi'' = c phi and its derivative -2 mu x phi + c phi', with c = beta - mu x^2.
    """
    x1 = x0 + h
    c0 = beta - mu * x0 * x0
    c1 = beta - mu * x1 * x1
    return _hermite(t, d0, h * c0 * p0, h * h * (-2.0 * mu * x0 * p0 + c0 * d0),
                    d1, h * c1 * p1, h * h * (-2.0 * mu * x1 * p1 + c1 * d1))


@njit(cache=True, fastmath=_FM)
def half_maximum(xs, phi, dphi, mu, beta):
    """(x, phi) of the maximum of phi on one side: the largest node, refined to the root of phi'.

    The root is looked for in the steps on either side of the largest node, where phi'
    goes from rising to falling. A node where phi' = 0 (the centre of a symmetric channel)
    counts as rising if phi'' = (beta - mu x^2) phi > 0 there: a shallow maximum just off
    the centreline (a dimple) can lie inside the first step, above both its nodes.
    """
    n = xs.size
    k_max = 0
    for i in range(n):
        if phi[i] > phi[k_max]:
            k_max = i
    xi_max = xs[k_max]
    phi_max = phi[k_max]
    for lo in (k_max - 1, k_max):
        hi = lo + 1
        if lo < 0 or hi >= n:
            continue
        x0, h = xs[lo], xs[hi] - xs[lo]
        rising = dphi[lo] > 0.0 or (dphi[lo] == 0.0 and (beta - mu * x0 * x0) * phi[lo] > 0.0)
        if rising and dphi[hi] < 0.0:
            a, b = 0.0, 1.0  # bisection on the sign of phi' (rising at a, falling at b)
            for _ in range(60):
                m = 0.5 * (a + b)
                if _dphi_in_step(m, x0, h, mu, beta, phi[lo], dphi[lo], phi[hi], dphi[hi]) > 0.0:
                    a = m
                else:
                    b = m
            tm = 0.5 * (a + b)
            c0 = beta - mu * x0 * x0
            c1 = beta - mu * xs[hi] ** 2
            value = _hermite(tm, phi[lo], h * dphi[lo], h * h * c0 * phi[lo],
                             phi[hi], h * dphi[hi], h * h * c1 * phi[hi])
            if value > phi_max:
                xi_max = x0 + tm * h
                phi_max = value
            break
    return xi_max, phi_max


@njit(cache=True, fastmath=_FM)
def half_band_edge(xs, phi, dphi, mu, beta, g, level_g):
    """x where the running integral G first reaches ``level_g`` (the shear-band edge)."""
    for i in range(xs.size - 1):
        if g[i + 1] >= level_g:
            x0, x1 = xs[i], xs[i + 1]
            h = x1 - x0
            p0, p1, d0, d1 = phi[i], phi[i + 1], dphi[i], dphi[i + 1]
            s0 = (beta - mu * x0 * x0) * p0
            s1 = (beta - mu * x1 * x1) * p1
            tb = _root_in_step(1, x0, h, x0 * p0, h * (p0 + x0 * d0), h * h * (2 * d0 + x0 * s0),
                               x1 * p1, h * (p1 + x1 * d1), h * h * (2 * d1 + x1 * s1), level_g - g[i])
            return x0 + tb * h
    return xs[xs.size - 1]


@njit(cache=True, fastmath=_FM)
def half_plug_edge(xs, phi, dphi, mu, beta, level_p):
    """x where phi first reaches ``level_p`` going out from the zero-stress point (0 if it starts above)."""
    if phi[0] >= level_p:
        return 0.0
    for i in range(xs.size - 1):
        if phi[i + 1] >= level_p:
            x0, x1 = xs[i], xs[i + 1]
            h = x1 - x0
            s0 = (beta - mu * x0 * x0) * phi[i]
            s1 = (beta - mu * x1 * x1) * phi[i + 1]
            tp = _root_in_step(0, x0, h, phi[i], h * dphi[i], h * h * s0, phi[i + 1], h * dphi[i + 1],
                               h * h * s1, level_p)
            return x0 + tp * h
    return xs[xs.size - 1]


@njit(cache=True, fastmath=_FM)
def derived_scalars(xs, phi, dphi, mu, gamma, delta, free_space, t, q, r, kappa, plug_threshold, err, g_out):
    r"""All scalar outputs (in :data:`SCALAR_ORDER`) from the principal mode on its nodes.

    Parameters
    ----------
    xs, phi, dphi : ndarray
        Nodes :math:`\xi\in[0,1/2]` (increasing), φ and φ' there.
    mu : float
        Principal eigenvalue.
    gamma, delta, free_space, t, q, r, kappa : float
        Problem parameters; ``kappa`` is the wall Robin coefficient.
    plug_threshold : float
        Plug where V < plug_threshold · max V.
    err : float
        Eigenvalue error estimate (copied to the output).
    g_out : ndarray, shape (n,)
        Filled with the running integral :math:`G(\xi) = \int_0^\xi s\,\phi\,ds` at the nodes.

    Returns
    -------
    ndarray, shape (21,)
        The scalars, then the profile amplitude A (V = Aφ) and cu (U = cu A (G(1/2) − G)).
    """
    beta = gamma / (r * delta * delta)
    n = xs.size
    norm, m0, m2, dmax, xphi_max = half_integrals(xs, phi, dphi, mu, beta, g_out)
    g_wall = g_out[n - 1]
    xi_max, phi_max = half_maximum(xs, phi, dphi, mu, beta)
    # shear band: G(xi_b) = 0.01 G(1/2); plug: phi(xi_p) = threshold * phi_max (phi rises from the centre)
    xi_band = half_band_edge(xs, phi, dphi, mu, beta, g_out, 0.01 * g_wall)
    xi_plug = half_plug_edge(xs, phi, dphi, mu, beta, plug_threshold * phi_max)

    p_wall = t / (delta * math.sqrt(q * r * mu))
    amp = math.sqrt(p_wall * free_space / (6.0 * t * norm))
    cu = t / (q * delta * p_wall)
    v0 = amp * phi[n - 1]
    vc = amp * phi[0]
    vmax = amp * phi_max
    uc = cu * amp * g_wall
    dv = amp * dmax
    du = cu * amp * xphi_max
    grad = min(vmax / dv if dv > 0.0 else math.inf, uc / du)
    shear = 2.0 * cu * amp * m2
    out = np.empty(_NS + 2)
    out[0] = p_wall
    out[1] = mu
    out[2] = v0
    out[3] = vc
    out[4] = vmax
    out[5] = 0.5 - xi_max
    out[6] = uc
    out[7] = shear
    out[8] = t * delta * v0 * v0 / p_wall
    out[9] = t * delta * vc * vc / p_wall
    out[10] = t * vmax * vmax / p_wall
    out[11] = 0.5 - xi_band
    out[12] = (0.5 - xi_band) / delta
    out[13] = 2.0 * xi_plug
    out[14] = delta * math.sqrt(r) / math.sqrt(gamma) if gamma > 0.0 else math.inf  # r/gamma overflows for subnormal gamma
    out[15] = 0.5 / p_wall
    out[16] = grad / delta
    out[17] = shear
    out[18] = 2.0 * gamma * p_wall / (t * delta) * amp * m0
    out[19] = 2.0 * (r * delta * p_wall / t) * kappa * v0
    out[20] = err
    out[21] = 0.5  # zero-stress position Sigma0 = velocity maximum
    out[22] = out[2]  # right wall = left wall
    out[23] = out[8]
    out[24] = out[11]
    out[25] = out[12]
    out[26] = out[15]
    out[27] = uc
    out[28] = 0.0  # no slip (slip is added by grainflow.solution)
    out[29] = 0.0
    out[30] = 0.0
    out[_NS] = amp
    out[_NS + 1] = cu
    return out


@njit(cache=True)
def interpolate_mode(xs, phi, dphi, g, mu, beta, xq):
    r"""φ and :math:`G(\xi) = \int_0^\xi s\,\phi\,ds` at arbitrary points ``xq`` in [0, xs[-1]].

    Off the nodes, φ is carried from the node on the left by one Magnus sub-step
    (as accurate as the solver's own steps, and keeping relative accuracy across
    the long steps of a plug), and G adds the quintic-Hermite integral over the
    sub-step. At nodes the stored values are returned exactly.
    """
    n = xs.size
    pq = np.empty(xq.size)
    gq = np.empty(xq.size)
    for j in range(xq.size):
        x = min(max(xq[j], 0.0), xs[n - 1])
        i = min(max(np.searchsorted(xs, x, "right") - 1, 0), n - 1)
        if xs[i] == x or i == n - 1:
            pq[j] = phi[i]
            gq[j] = g[i]
            continue
        x0 = xs[i]
        h = x - x0
        p0, d0 = phi[i], dphi[i]
        if p0 == 0.0 and d0 == 0.0:  # deep in a plug (below 1e-326 of the maximum): zero up to the next node
            pq[j] = 0.0
            gq[j] = g[i]
            continue
        e00, e01, e10, e11 = _magnus(x0, h, mu, beta)
        p1 = e00 * p0 + e01 * d0
        d1 = e10 * p0 + e11 * d0
        s0 = (beta - mu * x0 * x0) * p0
        s1 = (beta - mu * x * x) * p1
        pq[j] = p1
        gq[j] = g[i] + _step_integral(h, x0 * p0, p0 + x0 * d0, 2 * d0 + x0 * s0, x * p1, p1 + x * d1, 2 * d1 + x * s1)
    return pq, gq


@njit(cache=True)
def channel_profiles(xs, phi, dphi, g, mu, beta, y, amp, cu, t, delta, p_wall):
    """V, U, S and s/d on the output points ``y`` in [0, 1] (V = A phi, U = cu A (G(1/2) - G), S = t delta V^2/P0)."""
    xq = np.abs(0.5 - y)
    pq, gq = interpolate_mode(xs, phi, dphi, g, mu, beta, xq)
    n = y.size
    v = np.empty(n)
    u = np.empty(n)
    gap = np.empty(n)
    gap_d = np.empty(n)
    gw = g[g.size - 1]
    for j in range(n):
        v[j] = amp * pq[j]
        u[j] = 0.0 if xq[j] == 0.5 else cu * amp * (gw - gq[j])  # no slip holds exactly at the walls
        gap[j] = t * delta * v[j] * v[j] / p_wall
        gap_d[j] = gap[j] / delta
    return v, u, gap, gap_d


# ---------------------------------------------------------------------------------------------
# Python entry points
def solve(beta, kappa_w, *, slip_heating=0.0, steps_per_phase=STEPS_PER_PHASE, extra_xi=None, rtol=1e-12):
    r"""Principal mode of :math:`-\phi'' + \beta\phi = \mu\xi^2\phi` (compiled Prüfer-Newton shooting).

    Parameters
    ----------
    beta, kappa_w : float
        Dissipation coefficient and wall Robin coefficient.
    slip_heating : float
        λ ≥ 0 of the slip heating: the wall condition is :math:`\phi' + (\kappa_w - \lambda\mu)\phi = 0`
        (λ = c Σ0² = c/4, c the slip coefficient in units of h; docs/model.md, "Slip heating").
        0 is the wall without slip, computed as before.
    steps_per_phase : float
        Magnus steps per unit of WKB phase (the error estimate uses half).
    extra_xi : array_like, optional
        Accepted for the common method signature and not needed: output points
        are evaluated by exact sub-steps (:func:`interpolate_mode`), so the mesh,
        and every number, is the same as in the batch kernel.
    rtol : float
        Newton stops when the relative step is below this.

    Returns
    -------
    PrincipalMode
    """
    if slip_heating > 0:
        mu, xs, phi, dphi, err, shots, status = _eigen_slip(float(beta), float(kappa_w), float(steps_per_phase),
                                                            float(rtol), True, float(slip_heating))
    else:
        mu, xs, phi, dphi, err, shots, status = _eigen(float(beta), float(kappa_w), float(steps_per_phase),
                                                       float(rtol), True)
    return PrincipalMode(
        eigenvalue=float(mu), xi=xs, phi=phi, dphi=dphi, method="fast", success=status == 0,
        message="principal mode (Prüfer angle below pi)" if status == 0 else STATUS[status],
        eigenvalue_error=float(err), n_shots=int(shots),
        info={"nodes": int(xs.size), "steps_per_phase": float(steps_per_phase)},
    )


@njit(cache=True)
def _eigenvalue_only(beta, kappa, spp, rtol, lam):
    if lam > 0.0:
        mu, xs, phi, dphi, err, shots, status = _eigen_slip(beta, kappa, spp, rtol, False, lam)
    else:
        mu, xs, phi, dphi, err, shots, status = _eigen(beta, kappa, spp, rtol, False)
    return mu, status


def principal_eigenvalue(beta, kappa_w, *, slip_heating=0.0, steps_per_phase=STEPS_PER_PHASE, rtol=1e-12):
    """Just μ1, the fastest call (for P0 alone: no profile, no error estimate; ``slip_heating`` as in :func:`solve`).

    The same iteration as :func:`solve` with the same arguments, without storing the
    mode: the eigenvalue is the one the full solve returns, to the last bit.

    Raises
    ------
    SolverError
        If the compiled solver reports a failure.
    """
    mu, status = _eigenvalue_only(float(beta), float(kappa_w), float(steps_per_phase), float(rtol),
                                  float(slip_heating))
    if status:
        from ..errors import SolverError

        raise SolverError(f"method 'fast': {STATUS[status]}")
    return mu


@njit(cache=True)
def _solve_point(gamma, delta, free_space, ew, t, q, r, a, slip, spp, plug_threshold, rtol, out):
    beta = gamma / (r * delta * delta)
    kappa = a * (1.0 - ew * ew) / (2.0 * r * delta)
    if slip > 0.0:  # slip heating at both walls: lam = c Sigma0^2, c = slip delta (slip in grain diameters), Sigma0 = 1/2
        mu, xs, phi, dphi, err, shots, status = _eigen_slip(beta, kappa, spp, rtol, True, 0.25 * slip * delta)
    else:
        mu, xs, phi, dphi, err, shots, status = _eigen(beta, kappa, spp, rtol, True)
    if status != 0:
        out[:] = math.nan
        out[1] = mu
        return status
    g = np.empty(xs.size)
    vals = derived_scalars(xs, phi, dphi, mu, gamma, delta, free_space, t, q, r, kappa, plug_threshold, err, g)
    for j in range(_NS):
        out[j] = vals[j]
    for j in range(_NS):
        if math.isnan(out[j]):
            return 4
    return 0


@njit(cache=True, parallel=True, nogil=True)
def _batch_parallel(params, spp, plug_threshold, rtol, out, status):
    # cyclic distribution: neighbouring points (similar cost: a sweep's thin bands sit together)
    # go to different threads, so no thread is left with all the slow ones
    n = params.shape[0]
    nblk = 64
    for b in prange(nblk):
        for i in range(b, n, nblk):
            p = params[i]
            status[i] = _solve_point(p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], spp, plug_threshold,
                                     rtol, out[i])


@njit(cache=True, nogil=True)
def _batch_serial(params, spp, plug_threshold, rtol, out, status):
    for i in range(params.shape[0]):
        p = params[i]
        status[i] = _solve_point(p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8], spp, plug_threshold, rtol,
                                 out[i])


#: column order of the ``params`` array of :func:`solve_batch`
PARAM_ORDER = ("gamma", "delta", "free_space", "wall_restitution", "t", "q", "r", "a")


def solve_batch(params, *, steps_per_phase=STEPS_PER_PHASE, plug_threshold=0.01, rtol=1e-12, parallel=True):
    """Scalar outputs of many validated parameter sets at once (compiled, optionally multithreaded).

    Parameters
    ----------
    params : ndarray, shape (n, 8) or (n, 9)
        Columns in :data:`PARAM_ORDER`, already validated (e.g. by ChannelProblem rules), and
        optionally a ninth, the slip length in grain diameters of both walls (finite; 0 if
        absent). Its slip heating changes the eigenvalue; the profiles and flow velocities
        are relative to the walls (the slip velocity is not added here).
    parallel : bool
        Use all numba threads (``numba.set_num_threads`` limits them).

    Returns
    -------
    values : ndarray, shape (n, len(SCALAR_ORDER))
        NaN rows where the solve failed.
    status : ndarray of int8, shape (n,)
        0 for success, else a key of :data:`STATUS`.
    """
    params = np.asarray(params, dtype=float)
    if params.ndim != 2 or params.shape[1] not in (8, 9):
        raise ValueError("params must have 8 columns (PARAM_ORDER) or 9 (and the slip length)")
    if params.shape[1] == 8:
        params = np.column_stack((params, np.zeros(params.shape[0])))
    params = np.ascontiguousarray(params)
    out = np.empty((params.shape[0], _NS))
    status = np.empty(params.shape[0], dtype=np.int8)
    kern = _batch_parallel if parallel else _batch_serial
    kern(params, float(steps_per_phase), float(plug_threshold), float(rtol), out, status)
    return out, status
