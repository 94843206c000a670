"""The thin-band (Airy) law of docs/model.md ("The thin-band limit") and docs/validation.md ("Shear-band thickness").

For β = γ/(rδ²) ≫ 1 the shear band is an Airy layer of width ℓ_A = (rδ²/(4γ))^(1/3) h. In the Airy
variable Z = y/ℓ_A, V ≈ Ai(Z − Ê) near the wall, with the wall condition V' = V/α of [14], i.e.
Ai'(−Ê) = k Ai(−Ê), k = ℓ_A/(αh). The band thickness (U − U(0) at 99 % of its rise) is then C(k) ℓ_A,
with C from the Airy function alone (computed here with scipy, independently of grainflow):

* C(∞) = 4.6235: a dissipative wall (e_w < 1; k ∝ δ^(−1/3) → ∞ as δ → 0, a zero-V wall in the limit);
* C(0) = 3.5585: an adiabatic wall (e_w = 1, k = 0: V' = 0).

The solver's thickness/ℓ_A approaches these limits with two corrections: C(∞) − C(k) ≈ 1/k = αh/ℓ_A
(the wall's extrapolation length; ∝ δ^(1/3), absent for e_w = 1) and a term ∝ ℓ_A/h (∝ δ^(2/3)) from the
quadratic part of the heating profile. The largest gap grows like ΔH h/ℓ_A: max s/d → c ΔH h/ℓ_A with
c = Ai(a₁')²/(6 Ai'(a₁)²) = 0.0973 (dissipative wall) and 1/(6|a₁'|) = 0.1636 (adiabatic), a₁, a₁' the
first zeros of Ai and Ai'. So s/d < 0.1 needs ΔH below about ℓ_A/h (0.6 ℓ_A/h at an adiabatic wall).

Run as a script (``python tests/test_airy_law.py``) to print the table quoted in docs/validation.md.
"""

from __future__ import annotations

import math

import pytest
from scipy.integrate import quad
from scipy.optimize import brentq
from scipy.special import ai_zeros, airy

import grainflow

A1, A1P = -ai_zeros(1)[0][0], -ai_zeros(1)[1][0]  # 2.3381 (Ai), 1.0188 (Ai'): zeros at -A1, -A1P


def airy_band(k: float) -> float:
    """Band thickness in ℓ_A of the pure Airy layer Ai(Z − Ê) with Ai'(−Ê) = k Ai(−Ê) (k = inf: Ai(−Ê) = 0)."""
    if math.isinf(k):
        e = A1
    elif k == 0:
        e = A1P
    else:
        e = brentq(lambda e: airy(-e)[1] - k * airy(-e)[0], A1P, A1)

    def phi(z):
        return airy(z - e)[0]

    total = quad(phi, 0, 40, limit=200)[0]
    return brentq(lambda w: quad(phi, 0, w, limit=200)[0] - 0.99 * total, 0.1, 20)


def airy_length(gamma, delta, r=1.0):
    return (r * delta**2 / (4 * gamma)) ** (1 / 3)


def wall_k(gamma, delta, ew, r=1.0, a=1.0):
    """k = ℓ_A/(αh), α = 2rδ/(a(1 − e_w²)) the wall's extrapolation length in units of h."""
    return (a * (1 - ew**2) / (2 * r * delta)) * airy_length(gamma, delta, r)


def band(gamma, delta, ew, free_space=0.1):
    s = grainflow.solve(gamma=gamma, delta=delta, free_space=free_space, wall_restitution=ew, n_points=3)
    return s.scalars["shear_band_thickness"] / airy_length(gamma, delta), s.scalars["max_gap_over_diameter"]


C_D, C_N = airy_band(math.inf), airy_band(0.0)


def test_airy_limits():
    assert C_D == pytest.approx(4.6235, abs=1e-4)
    assert C_N == pytest.approx(3.5585, abs=1e-4)
    # a strong Robin wall is a Dirichlet wall moved out by the extrapolation length: C(k) ≈ C(∞) − 1/k
    for k in (20.0, 80.0):
        assert (C_D - airy_band(k)) * k == pytest.approx(1.0, rel=0.05)


@pytest.mark.parametrize("gamma", [0.01, 0.1, 1.0])
def test_adiabatic_band_tends_to_3p56_with_a_correction_of_order_delta_two_thirds(gamma):
    m = {d: band(gamma, d, 1.0)[0] for d in (1e-5, 1e-6)}
    assert m[1e-6] == pytest.approx(C_N, rel=0.01)
    # the deficit C_N − m is ∝ ℓ_A/h ∝ δ^(2/3): a factor 10^(2/3) per decade of δ
    assert (C_N - m[1e-5]) / (C_N - m[1e-6]) == pytest.approx(10 ** (2 / 3), rel=0.01)


def test_dissipative_band_tends_to_4p62_with_the_wall_and_the_curvature_corrections():
    gamma, ew = 0.01, 0.66
    m = {d: band(gamma, d, ew)[0] for d in (1e-5, 1e-6)}
    assert m[1e-6] == pytest.approx(C_D, rel=0.01)
    ck = {d: airy_band(wall_k(gamma, d, ew)) for d in m}
    # the wall term C(∞) − C(k) ≈ αh/ℓ_A falls like δ^(1/3); what is left, C(k) − m, like δ^(2/3)
    wall = {d: C_D - ck[d] for d in m}
    assert wall[1e-5] / wall[1e-6] == pytest.approx(10 ** (1 / 3), rel=0.02)
    assert (ck[1e-5] - m[1e-5]) / (ck[1e-6] - m[1e-6]) == pytest.approx(10 ** (2 / 3), rel=0.01)


def test_gap_grows_like_free_space_over_airy_length():
    c_d = airy(-A1P)[0] ** 2 / (6 * airy(-A1)[1] ** 2)
    c_n = 1 / (6 * A1P)
    assert (c_d, c_n) == pytest.approx((0.0973, 0.1636), abs=1e-4)
    for ew, c in ((0.66, c_d), (1.0, c_n)):
        sd = band(0.01, 1e-6, ew, free_space=0.1)[1]
        assert sd * airy_length(0.01, 1e-6) / 0.1 == pytest.approx(c, rel=0.02)
    # at ΔH = 0.1 the collapsed bands (δ ≤ 1e-4, γ = 0.01) are far outside s << d
    assert band(0.01, 1e-4, 0.66)[1] > 1.5


if __name__ == "__main__":
    print(f"Airy limits: C(inf) = {C_D:.4f} (dissipative wall), C(0) = {C_N:.4f} (adiabatic wall)")
    print("| e_w | γ | δ | ℓ_A/h | thickness/ℓ_A | Airy C(k) | max s/d at ΔH = 0.1 |")
    print("|---|---|---|---|---|---|---|")
    for ew in (0.66, 1.0):
        for gamma in (0.01, 0.1, 1.0):
            for delta in (1e-3, 1e-4, 1e-5, 1e-6):
                m, sd = band(gamma, delta, ew)
                ck = airy_band(wall_k(gamma, delta, ew)) if ew < 1 else C_N
                la = airy_length(gamma, delta)
                print(f"| {ew} | {gamma} | {delta:.0e} | {la:.3g} | {m:.3f} | {ck:.3f} | {sd:.3g} |")
