r"""Garzó & Dufty (1999), "Dense fluid transport for inelastic hard spheres", Phys. Rev. E 59, 5895.

The Enskog transport coefficients of a dense granular gas to first order in gradients,
with the first Sonine correction c* of the homogeneous cooling state, for grains in
d = 3 (spheres) and d = 2 (disks). χ is g0 of the radial model.

d = 3 is MFIX ``model/calc_mu_s.f`` ``GT_PDE_GD`` (pressure, η*, γ*, κ*, μ*) and
``model/kintheory_mod.f`` ``CALC_GD_99_ENERGY_DISSIPATION_SS`` (ζ0*) term by term. For d = 2
the d-dimensional forms of the paper are used:

* c* = 32(1 − e)(1 − 2e²)/(9 + 24d − e(41 − 8d) + 30e²(1 − e)),
* ζ0* = ((d + 2)/(4d)) χ (1 − e²)(1 + 3c*/32),
* p* = 1 + 2^(d−2) (1 + e) φ χ,
* ν_η* = (3/(4d)) χ (1 − e + 2d/3)(1 + e)(1 − c*/64),
* η_k* = [1 − (2^(d−2)/(d + 2))(1 + e)(1 − 3e) φ χ]/(ν_η* − ζ0*/2),
* γ* = (2^(2d+1)/(π(d + 2))) φ² χ (1 + e)(1 − c*/32),
* η* = η_k* [1 + (2^(d−1)/(d + 2)) φ χ (1 + e)] + (d/(d + 2)) γ*,
* ν_κ* = ((1 + e)/d) χ [(d − 1)/2 + (3/16)(d + 8)(1 − e) + (4 + 5d − 3(4 − d)e) c*/1024],
* κ_k* = ((d − 1)/d)[1 + ½(1 + p*)c* + (3·2^(d−3)/(d + 2)) φ χ (1 + e)²
  (2e − 1 + ((1 + e)/2 − (d + 2)/(d(1 + e))) c*)]/(ν_κ* − 2ζ0*),
* κ* = κ_k* [1 + (3·2^(d−2)/(d + 2)) φ χ (1 + e)] + (2^(2d+1)(d − 1)/((d + 2)² π)) φ² χ (1 + e)(1 + 7c*/32),

with η0 = ((d + 2)Γ(d/2)/(8π^((d−1)/2))) m√Θ/σ^(d−1) — (5/96)ρ_p d√(πΘ) for spheres,
(√π/8)ρ_p d√Θ for disks — and κ0 = (d(d + 2)/(2(d − 1))) η0 as the coefficient of ∇Θ.
These reduce to the MFIX expressions at d = 3 and, at e = 1, to Gass's (1971) Enskog
values for disks (checked by the tests). The d-dependence of the c*-terms of κ_k* (the
(d + 2)/(d(1 + e)) in particular) is reconstructed from the paper's d-dimensional
structure and has not been checked against a second source. The φ-gradient coefficient
μ is implemented for d = 3 only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..errors import InputError
from ..validate import choice
from ._common import PowerOfTheta, dimension as _dimension

SQRT_PI = math.sqrt(math.pi)


def c_star(restitution, dimension=3):
    r"""c* = 32(1 − e)(1 − 2e²)/(9 + 24d − e(41 − 8d) + 30e²(1 − e)) (= 2 a2 of van Noije & Ernst)."""
    e, d = restitution, dimension
    return 32.0 * (1.0 - e) * (1.0 - 2.0 * e * e) / (9.0 + 24.0 * d - e * (41.0 - 8.0 * d) + 30.0 * e * e * (1.0 - e))


def reduced(phi, chi, e, d):
    """The reduced coefficients as a dict (complex-safe in φ and χ)."""
    c = c_star(e, d)
    zeta0 = (d + 2.0) / (4.0 * d) * chi * (1.0 - e * e) * (1.0 + 3.0 * c / 32.0)
    p_star = 1.0 + 2.0 ** (d - 2) * (1.0 + e) * phi * chi
    nu_eta = 3.0 / (4.0 * d) * chi * (1.0 - e + 2.0 * d / 3.0) * (1.0 + e) * (1.0 - c / 64.0)
    eta_k = (1.0 - 2.0 ** (d - 2) / (d + 2.0) * (1.0 + e) * (1.0 - 3.0 * e) * phi * chi) / (nu_eta - 0.5 * zeta0)
    gamma = 2.0 ** (2 * d + 1) / (math.pi * (d + 2.0)) * phi**2 * chi * (1.0 + e) * (1.0 - c / 32.0)
    eta = eta_k * (1.0 + 2.0 ** (d - 1) / (d + 2.0) * phi * chi * (1.0 + e)) + d / (d + 2.0) * gamma
    nu_kappa = (1.0 + e) / d * chi * (
        (d - 1.0) / 2.0 + 3.0 / 16.0 * (d + 8.0) * (1.0 - e) + (4.0 + 5.0 * d - 3.0 * (4.0 - d) * e) * c / 1024.0
    )
    kappa_k = (d - 1.0) / d * (
        1.0
        + 0.5 * (1.0 + p_star) * c
        + 3.0 * 2.0 ** (d - 3) / (d + 2.0) * phi * chi * (1.0 + e) ** 2
        * (2.0 * e - 1.0 + (0.5 * (1.0 + e) - (d + 2.0) / (d * (1.0 + e))) * c)
    ) / (nu_kappa - 2.0 * zeta0)
    kappa = kappa_k * (1.0 + 3.0 * 2.0 ** (d - 2) / (d + 2.0) * phi * chi * (1.0 + e)) + (
        2.0 ** (2 * d + 1) * (d - 1.0) / ((d + 2.0) ** 2 * math.pi) * phi**2 * chi * (1.0 + e) * (1.0 + 7.0 * c / 32.0)
    )
    return dict(c=c, zeta0=zeta0, p=p_star, nu_eta=nu_eta, eta_k=eta_k, gamma=gamma, eta=eta,
                nu_kappa=nu_kappa, kappa_k=kappa_k, kappa=kappa)


def eta0_coefficient(material, d):
    r"""η0/√Θ: (5/96)ρ_p d√π (spheres) or (√π/8)ρ_p d (disks) [kg m⁻² s⁰ per m s⁻¹ of √Θ]."""
    if d == 3:
        return 5.0 * SQRT_PI / 96.0 * material.density * material.diameter
    return SQRT_PI / 8.0 * material.density * material.diameter


class _GD(PowerOfTheta):
    def __post_init__(self):
        object.__setattr__(self, "dimension", _dimension(self.dimension))


@dataclass(frozen=True)
class GarzoDuftyPressure(_GD):
    r"""p = ρ_p φ Θ p*, p* = 1 + 2^(d−2)(1 + e)φχ [Pa; N m⁻¹ for disks] (MFIX ``press_star``)."""

    dimension: int = 3
    theta_power = 1.0
    quantity = "pressure"
    units = "Pa"

    def _coefficient(self, phi, m, radial):
        return m.density * phi * (1.0 + 2.0 ** (self.dimension - 2) * (1.0 + m.restitution) * phi * radial._g0(phi))


@dataclass(frozen=True)
class GarzoDuftyViscosity(_GD):
    r"""Shear viscosity μ = η0 η* [Pa s] (MFIX ``Mu_s_v = Mu_star*eta_star``, granular flow)."""

    dimension: int = 3
    theta_power = 0.5
    quantity = "viscosity"
    units = "Pa s"

    def _coefficient(self, phi, m, radial):
        r = reduced(phi, radial._g0(phi), m.restitution, self.dimension)
        return eta0_coefficient(m, self.dimension) * r["eta"]


@dataclass(frozen=True)
class GarzoDuftyBulkViscosity(_GD):
    r"""Bulk viscosity μ_b = η0 γ* [Pa s] (MFIX ``Mu_b_v = Mu_star*gamma_star``)."""

    dimension: int = 3
    theta_power = 0.5
    quantity = "bulk viscosity"
    units = "Pa s"

    def _coefficient(self, phi, m, radial):
        r = reduced(phi, radial._g0(phi), m.restitution, self.dimension)
        return eta0_coefficient(m, self.dimension) * r["gamma"]


@dataclass(frozen=True)
class GarzoDuftyConductivity(_GD):
    r"""Conductivity κ = κ0 κ*, κ0 = (d(d + 2)/(2(d − 1))) η0 [kg m⁻¹ s⁻¹] (MFIX ``Kth_s``; 15/4 for d = 3)."""

    dimension: int = 3
    theta_power = 0.5
    quantity = "conductivity"
    units = "kg/(m s)"

    def _coefficient(self, phi, m, radial):
        d = self.dimension
        r = reduced(phi, radial._g0(phi), m.restitution, d)
        return d * (d + 2.0) / (2.0 * (d - 1.0)) * eta0_coefficient(m, d) * r["kappa"]


@dataclass(frozen=True)
class GarzoDuftyDufour(_GD):
    r"""φ-gradient heat-flux coefficient μ_φ, q = −κ∇Θ − μ_φ∇φ [kg m s⁻³], d = 3.

    MFIX ``GT_PDE_GD``:

    .. math::

        μ_k^* = 2\big[(1 + φX)ζ_0^*κ_k^* + (p^*/3 + \tfrac23 φ(1+e)(χ + φχ'))c^*
                − \tfrac45 φχ(1 + \tfrac{φ}{2}X)(1+e)(e(1−e) + \tfrac14(\tfrac43 + e(1−e))c^*)\big]
                /(2ν_κ^* − 3ζ_0^*),

        μ^* = μ_k^*(1 + \tfrac65 φχ(1+e)),\qquad μ_φ = Θ κ_0 μ^*/φ,

    with X = χ′ as MFIX writes it (``dufour_form="mfix"``), or X = χ′/χ = ∂ln χ/∂φ
    (``"log-derivative"``, the form of the paper as we read it). MFIX stores
    ``Kphi_s = Θ κ0 μ*/n`` and multiplies it by ∇n (number density); μ_φ∇φ is the same
    flux. MFIX always takes χ′ from Carnahan–Starling (``DG_0DNU``); here χ′ is the radial
    model's own. Diverges as 1/φ at φ → 0 (μ* stays finite there).
    """

    dimension: int = 3
    dufour_form: str = "mfix"
    theta_power = 1.5
    quantity = "dufour coefficient"
    units = "kg m/s^3"

    def __post_init__(self):
        super().__post_init__()
        if self.dimension != 3:
            raise InputError("dimension", "3 for the Garzó–Dufty φ-gradient coefficient (d = 2 is not implemented)", self.dimension)
        object.__setattr__(self, "dufour_form", choice("dufour_form", self.dufour_form, ("mfix", "log-derivative")))

    def _coefficient(self, phi, m, radial):
        e = m.restitution
        chi, dchi = radial._g0(phi), radial._dg0(phi)
        r = reduced(phi, chi, e, 3)
        x = dchi if self.dufour_form == "mfix" else dchi / chi
        mu_k = 2.0 * (
            (1.0 + phi * x) * r["zeta0"] * r["kappa_k"]
            + (r["p"] / 3.0 + 2.0 / 3.0 * phi * (1.0 + e) * (chi + phi * dchi)) * r["c"]
            - 0.8 * phi * chi * (1.0 + 0.5 * phi * x) * (1.0 + e) * (e * (1.0 - e) + 0.25 * (4.0 / 3.0 + e * (1.0 - e)) * r["c"])
        ) / (2.0 * r["nu_kappa"] - 3.0 * r["zeta0"])
        mu_star = mu_k * (1.0 + 1.2 * phi * chi * (1.0 + e))
        kappa0 = 15.0 / 4.0 * eta0_coefficient(m, 3)
        return kappa0 * mu_star / phi


@dataclass(frozen=True)
class GarzoDuftyDissipation(_GD):
    r"""Collisional dissipation Γ = (d/2) ρ_p φ Θ ν0 ζ0* [W m⁻³], ν0 = p_k/η0.

    d = 3: Γ = 12(1 − e²) φ² χ ρ_p Θ^(3/2)/(d√π) (1 + 3c*/32), MFIX ``kintheory_mod.f``
    ``EDT_s_ip = (3/2) ROP_s nu0 zeta0_star`` with ``nu0 = (96/5)(φ/d)√(Θ/π)``. d = 2:
    Γ = (4/√π)(1 − e²) φ² χ ρ_p Θ^(3/2)/d (1 + 3c*/32). Lun's Γ times (1 + 3c*/32). The
    ζ1 ∇·u part of the cooling rate (MFIX ``EDvel_sM_ip``) vanishes in a channel and is
    not included.
    """

    dimension: int = 3
    theta_power = 1.5
    quantity = "dissipation"
    units = "W/m^3"

    def _coefficient(self, phi, m, radial):
        e, d = m.restitution, self.dimension
        pre = 12.0 if d == 3 else 4.0
        return pre * (1.0 - e * e) * phi**2 * radial._g0(phi) * m.density / (m.diameter * SQRT_PI) * (1.0 + 3.0 * c_star(e, d) / 32.0)

    def cooling_rate(self, phi, theta, material, radial):
        """ζ0 = Γ/((d/2) ρ_p φ Θ) [s⁻¹] (φ > 0)."""
        gamma = self.value(phi, theta, material, radial)
        return gamma / (0.5 * self.dimension * material.density * phi * theta)
