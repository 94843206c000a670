r"""Exact solutions to any number of digits (mpmath): the test oracle.

With :math:`x = (4\mu)^{1/4}\xi`, :math:`-\phi'' + \beta\phi = \mu\xi^2\phi` is Weber's
equation :math:`w'' + (x^2/4 - A)w = 0`, :math:`A = \beta/(2\sqrt\mu)`, whose even
solution is :math:`W(A, x) + W(A, -x)` (DLMF §12.14); for γ = 0 it is
:math:`\sqrt\xi\,J_{-1/4}(\sqrt\mu\,\xi^2/2)`.

``mpmath.pcfw`` evaluates W but takes seconds per value at the A of thin shear
bands (A ≈ 250 needs ~700 digits). The same even solution is the entire power
series :math:`\phi = \sum_k a_k\xi^{2k}`, :math:`a_0 = 1`,

.. math:: (2k+2)(2k+1)\,a_{k+1} = \beta a_k - \mu a_{k-1},

summed here at adaptive precision (the precision is raised until the
cancellation between terms, measured, leaves the wanted digits). Its
derivatives in μ and β follow from the differentiated recurrence, which gives

* Newton's method for the eigenvalue condition :math:`\phi'(1/2) + (\kappa_w - \lambda\mu)\phi(1/2) = 0`
  (λ = c/4 the slip heating, 0 without slip);
* the normalisation integral exactly, from the identity
  :math:`\phi^2 = (\phi\,\partial_\beta\phi' - \partial_\beta\phi\,\phi')'`
  (differentiate the ODE in β), so
  :math:`\int_0^{1/2}\phi^2 = [\phi\,\partial_\beta\phi' - \partial_\beta\phi\,\phi']_{1/2}`;
* the flow velocity from the termwise integral :math:`\int_0^\xi s\phi\,ds = \sum a_k\xi^{2k+2}/(2k+2)`.

Tests check this series against ``mpmath.pcfw`` and against the Bessel form.
"""

from __future__ import annotations

from dataclasses import dataclass

import mpmath as mp
import numpy as np

from ..problem import ChannelProblem


def _series(beta, mu, xs):
    """Sum the series and its β, μ derivatives at the points xs (at the current precision).

    Returns a dict of lists of mpf, and the decimal digits lost to cancellation
    (largest term over the sum at the largest x).
    """
    beta, mu = mp.mpf(beta), mp.mpf(mu)
    xs = [mp.mpf(x) for x in xs]
    xmax = max(xs)
    x2 = [x * x for x in xs]
    n = len(xs)
    out = {key: [mp.mpf(0)] * n for key in ("v", "dv", "f", "vb", "dvb", "vm", "dvm")}
    a_prev, a = mp.mpf(0), mp.mpf(1)
    b_prev, b = mp.mpf(0), mp.mpf(0)
    c_prev, c = mp.mpf(0), mp.mpf(0)
    pw = [mp.mpf(1)] * n  # x^(2k)
    eps = mp.mpf(10) ** (-mp.mp.dps - 5)
    biggest = mp.mpf(0)
    growth_end = int(mp.sqrt(beta + mu) * xmax) + 5  # terms grow until (2k)^2 ~ (beta + mu) x^2
    k, small = 0, 0
    while True:
        for i in range(n):
            p = pw[i]
            out["v"][i] += a * p
            out["vb"][i] += b * p
            out["vm"][i] += c * p
            out["f"][i] += a * p * x2[i] / (2 * k + 2)
            if k and xs[i] != 0:
                q = 2 * k * p / xs[i]
                out["dv"][i] += a * q
                out["dvb"][i] += b * q
                out["dvm"][i] += c * q
        term = max(abs(a), abs(b), abs(c)) * xmax ** (2 * k)
        biggest = max(biggest, term)
        if k > growth_end and term < eps * biggest:
            small += 1
            if small >= 3:
                break
        else:
            small = 0
        den = (2 * k + 2) * (2 * k + 1)
        a_new = (beta * a - mu * a_prev) / den
        b_new = (a + beta * b - mu * b_prev) / den
        c_new = (beta * c - mu * c_prev - a_prev) / den
        a_prev, a, b_prev, b, c_prev, c = a, a_new, b, b_new, c, c_new
        pw = [p * x2[i] for i, p in enumerate(pw)]
        k += 1
    i_max = xs.index(xmax)
    scale = abs(out["dv"][i_max]) + abs(out["v"][i_max])
    lost = float(mp.log10(biggest / scale)) if scale > 0 else float(mp.mp.dps)
    return out, max(lost, 0.0)


def _adaptive(beta, mu, xs, digits):
    """:func:`_series` at a precision that leaves ``digits`` correct digits."""
    dps = digits + 30
    while True:
        with mp.workdps(dps):
            out, lost = _series(beta, mu, xs)
        if dps >= lost + digits + 15:
            return out, dps
        dps = int(lost + digits + 30)


@dataclass(frozen=True)
class ExactSolution:
    """Exact principal solution; numbers are mpmath mpf at ``precision`` digits."""

    problem: ChannelProblem
    eigenvalue: object
    pressure: object
    y: np.ndarray
    thermal_velocity: list
    flow_velocity: list
    precision: int

    def as_float(self):
        """(P0, V, U) as floats and float arrays."""
        return (
            float(self.pressure),
            np.array([float(v) for v in self.thermal_velocity]),
            np.array([float(u) for u in self.flow_velocity]),
        )


def principal_eigenvalue(problem: ChannelProblem, mu_guess: float, digits: int = 20):
    """Principal μ1 by Newton's method on the exact eigenvalue condition.

    ``mu_guess`` must lie in the basin of μ1 (any double-precision solver's
    answer does); the result is certified principal by checking that the exact
    eigenfunction has no zero on a fine sampling.

    Returns
    -------
    (mu, dps) : (mpf, int)
    """
    beta, kw, lam = problem.beta, problem.wall_robin, problem.slip_heating
    mu = mp.mpf(mu_guess)
    for _ in range(50):
        out, dps = _adaptive(beta, mu, [0.5], digits + 10)
        with mp.workdps(dps):
            # the wall condition with slip heating: phi' + (kappa_w - lam mu) phi = 0
            k_eff = kw - mp.mpf(lam) * mu
            g = out["dv"][0] + k_eff * out["v"][0]
            dg = out["dvm"][0] + k_eff * out["vm"][0] - mp.mpf(lam) * out["v"][0]
            step = g / dg
            mu = mu - step
            if abs(step) < abs(mu) * mp.mpf(10) ** (-digits - 3):
                break
    else:  # pragma: no cover - Newton from a good guess converges in a few steps
        raise RuntimeError("Newton iteration on the exact eigenvalue condition did not converge")
    xs = [mp.mpf(i) / 800 for i in range(1, 401)]
    out, _ = _adaptive(beta, mu, xs, 10)
    if any(v <= 0 for v in out["v"]):
        raise RuntimeError("exact eigenfunction has a zero: the guess was not in the principal basin")
    return mu, dps


def exact_solution(problem: ChannelProblem, y, mu_guess: float, digits: int = 20) -> ExactSolution:
    r"""Exact P0, V(Y) and U(Y) at the points ``y`` of [0, 1].

    V is normalised by [16] and U follows [17] (see the module docstring).
    """
    mu, _ = principal_eigenvalue(problem, mu_guess, digits)
    y = np.asarray(y, dtype=float)
    keys = sorted({abs(0.5 - float(v)) for v in y} | {0.5})  # xi in double, as the solvers use
    xs = [mp.mpf(k) for k in keys]
    out, dps = _adaptive(problem.beta, mu, xs, digits)
    with mp.workdps(dps):
        t, q, dlt = mp.mpf(problem.t), mp.mpf(problem.q), mp.mpf(problem.delta)
        pressure = t / (dlt * mp.sqrt(q * mp.mpf(problem.r) * mu))
        iw = keys.index(0.5)
        norm = out["v"][iw] * out["dvb"][iw] - out["vb"][iw] * out["dv"][iw]  # = int_0^1/2 phi^2
        amp = mp.sqrt(pressure * mp.mpf(problem.free_space) / (6 * t * norm))
        f_wall = out["f"][iw]
        c_u = t / (q * dlt * pressure)
        u_slip = mp.mpf(problem.slip_coefficient) * c_u * amp * out["v"][iw] / 2  # U(0) = c U'(0), Sigma0 = 1/2
        by_xi = {x: (amp * out["v"][i], u_slip + c_u * amp * (f_wall - out["f"][i])) for i, x in enumerate(keys)}
        vals = [by_xi[abs(0.5 - float(v))] for v in y]
    return ExactSolution(
        problem=problem,
        eigenvalue=mu,
        pressure=pressure,
        y=y,
        thermal_velocity=[v for v, _ in vals],
        flow_velocity=[u for _, u in vals],
        precision=dps,
    )


def weber_even_solution(problem: ChannelProblem, mu, xi, dps=None):
    r"""The even solution :math:`W(A, x) + W(A, -x)` (``mpmath.pcfw``) at ξ, as a check.

    Precision ``dps`` defaults to 2.7·A + 20 digits (Weber's W loses about 2.7·A digits to cancellation; docs/model.md, Closed forms).
    """
    dps = dps or int(2.7 * problem.beta / (2 * float(mp.sqrt(mu)))) + 20
    with mp.workdps(dps):
        mu = mp.mpf(mu)
        a_param = mp.mpf(problem.beta) / (2 * mp.sqrt(mu))
        x = (4 * mu) ** mp.mpf(0.25) * mp.mpf(xi)
        return mp.pcfw(a_param, x) + mp.pcfw(a_param, -x)


def bessel_even_solution(mu, xi):
    r"""γ = 0 even solution :math:`\sqrt\xi\,J_{-1/4}(\sqrt\mu\,\xi^2/2)` (ξ > 0)."""
    xi = mp.mpf(xi)
    return mp.sqrt(xi) * mp.besselj(mp.mpf(-0.25), mp.sqrt(mp.mpf(mu)) * xi * xi / 2)


def bessel_principal_eigenvalue(problem: ChannelProblem, mu_guess: float, digits: int = 20):
    """γ = 0 principal eigenvalue from the Bessel form (an oracle independent of the series)."""
    if problem.gamma != 0:
        raise ValueError("the Bessel form holds for gamma = 0 only")
    kw = mp.mpf(problem.wall_robin)
    with mp.workdps(digits + 15):

        def g(mu):
            f = lambda x: bessel_even_solution(mu, x)  # noqa: E731
            return mp.diff(f, mp.mpf(0.5)) + kw * f(mp.mpf(0.5))

        return mp.findroot(g, mp.mpf(mu_guess))


# ---------------------------------------------------------------------------------------------
# unequal walls: the two-sided combination of the even and odd series
def _two_sided_coefficients(beta, mu, xmax, eps):
    """Coefficients a_k (even series, a_0 = 1) and b_k (odd series, b_0 = 1) until negligible on |x| <= xmax."""
    a = [mp.mpf(1), beta / 2]
    b = [mp.mpf(1), beta / 6]
    biggest = mp.mpf(1)
    k = 1
    growth_end = int(mp.sqrt(abs(beta) + mu) * xmax) + 5
    while True:
        # (2k+2)(2k+1) a_{k+1} = beta a_k - mu a_{k-1};  (2k+3)(2k+2) b_{k+1} = beta b_k - mu b_{k-1}
        a.append((beta * a[k] - mu * a[k - 1]) / ((2 * k + 2) * (2 * k + 1)))
        b.append((beta * b[k] - mu * b[k - 1]) / ((2 * k + 3) * (2 * k + 2)))
        k += 1
        ta = abs(a[k]) * xmax ** (2 * k)
        tb = abs(b[k]) * xmax ** (2 * k + 1)
        biggest = max(biggest, ta, tb)
        if k > growth_end and ta + tb < eps * biggest and abs(a[k - 1]) * xmax ** (2 * k - 2) < eps * biggest:
            return a, b, biggest


def _two_sided_values(a, b, s, x):
    """phi, phi', F = int_0^x xi phi, at x for phi = even + s odd."""
    x2 = x * x
    pe = dpe = fe = mp.mpf(0)
    po = dpo = fo = mp.mpf(0)
    pw = mp.mpf(1)  # x^(2k)
    for k in range(len(a)):
        pe += a[k] * pw
        fe += a[k] * pw * x2 / (2 * k + 2)
        if k:
            dpe += 2 * k * a[k] * pw / x
        po += b[k] * pw * x
        dpo += (2 * k + 1) * b[k] * pw
        fo += b[k] * pw * x2 * x / (2 * k + 3)
        pw *= x2
    return pe + s * po, dpe + s * dpo, fe + s * fo


def _square_integral(a, b, s, x):
    """int_0^x (even + s odd)^2 by termwise integration of the Cauchy products."""
    n = len(a)
    total = mp.mpf(0)
    for m in range(2 * n - 1):
        lo, hi = max(0, m - n + 1), min(m, n - 1)
        cee = mp.fsum(a[i] * a[m - i] for i in range(lo, hi + 1))  # x^(2m)
        ceo = mp.fsum(a[i] * b[m - i] for i in range(lo, hi + 1))  # x^(2m+1)
        coo = mp.fsum(b[i] * b[m - i] for i in range(lo, hi + 1))  # x^(2m+2)
        total += cee * x ** (2 * m + 1) / (2 * m + 1) + 2 * s * ceo * x ** (2 * m + 2) / (2 * m + 2) \
            + s * s * coo * x ** (2 * m + 3) / (2 * m + 3)
    return total


def two_wall_solution(problem: ChannelProblem, y, start, dps=60):
    r"""Exact solution for unequal walls: :math:`\phi = \phi_e + s\,\phi_o` from the even and odd series.

    Solves the wall conditions at ξ = Σ0 and ξ = Σ0 − 1 (with slip heating, κ_i − c_i X_i² μ in
    place of κ_i, X0 = Σ0, X1 = 1 − Σ0) and the velocity condition
    (no slip: :math:`\int\xi\phi = 0`; with slip the walls' terms are added) for (μ, Σ0, s) with mpmath's multidimensional Newton
    method, from ``start`` = (μ, Σ0, s) of a double-precision solver, at ``dps``
    digits (the series loses about log10 of its largest term to cancellation; choose
    ``dps`` above that plus the digits wanted).

    Returns
    -------
    (P0, Sigma0, V, U) as floats / float arrays on ``y``.
    """
    k0, k1 = problem.wall_robin, problem.wall_robin_right
    c0, c1 = problem.slip_coefficient, problem.slip_coefficient_right
    with mp.workdps(dps):
        beta = mp.mpf(problem.beta)
        eps = mp.mpf(10) ** (-dps)

        def equations(mu, sig, s):
            a, b, _ = _two_sided_coefficients(beta, mu, max(abs(sig), abs(1 - sig)) + mp.mpf("0.01"), eps)
            p_r, d_r, f_r = _two_sided_values(a, b, s, sig)
            p_l, d_l, f_l = _two_sided_values(a, b, s, sig - 1)
            # velocity: U(0) = c0 U'(0), U(1) = -c1 U'(1) with U' = cu (Sigma0 - Y) V
            w_r, w_l = c0 * sig * p_r, c1 * (1 - sig) * p_l
            # the energy conditions with slip heating: kappa - c X^2 mu at each wall
            e0, e1 = k0 - c0 * sig**2 * mu, k1 - c1 * (1 - sig) ** 2 * mu
            return [(d_r + e0 * p_r) / mp.sqrt(p_r**2 + d_r**2), (d_l - e1 * p_l) / mp.sqrt(p_l**2 + d_l**2),
                    (f_r - f_l + w_r - w_l) / (abs(f_r) + abs(f_l) + abs(w_r) + abs(w_l))]

        mu, sig, s = mp.findroot(equations, [mp.mpf(v) for v in start], tol=mp.mpf(10) ** (-(dps - 10)))
        a, b, biggest = _two_sided_coefficients(beta, mu, max(abs(sig), abs(1 - sig)) + mp.mpf("0.01"), eps)
        if mp.log10(biggest) > dps - 25:
            raise RuntimeError(f"series cancellation ({int(mp.log10(biggest))} digits) too large for dps={dps}")
        norm = _square_integral(a, b, s, sig) - _square_integral(a, b, s, sig - 1)
        p0 = mp.mpf(problem.t) / (mp.mpf(problem.delta) * mp.sqrt(mp.mpf(problem.q) * problem.r * mu))
        amp = mp.sqrt(p0 * problem.free_space / (3 * problem.t * norm))
        cu = problem.t / (problem.q * problem.delta * p0)
        p_top, _, f_top = _two_sided_values(a, b, s, sig)
        u_wall = c0 * cu * sig * amp * p_top  # slip velocity at Y = 0
        v, u = [], []
        for yy in np.asarray(y, dtype=float):
            p, _, f = _two_sided_values(a, b, s, sig - mp.mpf(yy))
            v.append(float(amp * p))
            u.append(float(u_wall + cu * amp * (f_top - f)))
        return float(p0), float(sig), np.array(v), np.array(u)
