r"""Garzó & Dufty (1999), "Dense fluid transport for inelastic hard spheres", Phys. Rev. E 59, 5895.

The Enskog transport coefficients of a dense granular gas to first order in gradients, in
the first Sonine approximation with the Sonine coefficient a₂ = c*/2 of the homogeneous
cooling state, for grains in d = 3 (spheres) and d = 2 (disks). χ is g0 of the radial
model, L = ∂ln χ/∂φ, e the restitution.

Sources and checks
------------------
d = 3 is MFIX 21.3.2 ``model/calc_mu_s.f`` subroutine ``GT_PDE_GD`` (``press_star``,
``c_star``, ``zeta0_star``, ``nu_eta_star``, ``gamma_star``, ``eta_k_star``, ``eta_star``,
``eta0``, ``kappa0``, ``nu_kappa_star``, ``kappa_k_star``, ``kappa_star``, ``qmu_k_star``,
``qmu_star``, ``Kphi_s``) and ``model/kintheory_mod.f`` ``CALC_GD_99_ENERGY_DISSIPATION_SS``
(``nu0``, ``zeta0_star``) term by term (the tests write MFIX's expressions out). OpenFOAM
v1912 has no Garzó–Dufty model. For d = 2 no code implements the theory; the paper's text
was not available here, so the d-dimensional forms below (the 2^(d−2), 2^(2d+1)/(π(d + 2)),
… structure of GD99) were checked by re-deriving the coefficients from the Enskog
equation, computed exactly with a₂ to first order: for d = 2 the collision frequencies
ν_η*, ν_κ* and the collisional-transfer moments of the first-order Chapman–Enskog sources
of η_k*, κ_k*, μ_k* and of the fluxes behind γ* and κ*; for d = 3 ν_κ*, the same moments
of η_k*, κ_k* and μ_k* and the 7c*/32 of κ*, which reproduce MFIX's terms (and at e = 1 the
elastic limits, Gass's disks at d = 2); see ``docs/closures.md``. It fixed two points of
the earlier d-dimensional transcription:

* κ_k*: the c* part of the collisional transfer is (1 + e)c*/2 inside the bracket once
  MFIX's ½(p* − 1)c* and −(5/(3(1 + e)))c* pieces are combined (they cancel exactly at
  d = 3, and the combination, not either piece, is what the Enskog equation gives);
  the earlier transcription −(d + 2)/(d(1 + e)) was wrong by −¼(1 + e)φχc* for disks.
* μ (the Dufour-like coefficient) in d dimensions, with the constant k_d of its c* term
  (k_3 = 2/3, MFIX's ¼·(4/3); k_2 = 3).

The reduced coefficients (a₂ = c*/2, A = 3·2^(d−3)/(d + 2)):

* c* = 32(1 − e)(1 − 2e²)/(9 + 24d − e(41 − 8d) + 30e²(1 − e)),
* ζ0* = ((d + 2)/(4d)) χ (1 − e²)(1 + 3c*/32),
* p* = 1 + 2^(d−2)(1 + e)φχ,
* ν_η* = (3/(4d)) χ (1 − e + 2d/3)(1 + e)(1 − c*/64),
* η_k* = [1 − (2^(d−2)/(d + 2))(1 + e)(1 − 3e)φχ]/(ν_η* − ζ0*/2),
* γ* = (2^(2d+1)/(π(d + 2))) φ²χ (1 + e)(1 − c*/32),
* η* = η_k*[1 + (2^(d−1)/(d + 2))φχ(1 + e)] + (d/(d + 2))γ*,
* ν_κ* = ((1 + e)/d) χ [(d − 1)/2 + (3/16)(d + 8)(1 − e) + (4 + 5d − 3(4 − d)e)c*/1024],
* κ_k* = ((d − 1)/d)[1 + c* + A φχ(1 + e)²(2e − 1 + (1 + e)c*/2)]/(ν_κ* − 2ζ0*)
  (= MFIX's ⅔[1 + ½(1 + p*)c* + ⅗φχ(1 + e)²(2e − 1 + ((1 + e)/2 − 5/(3(1 + e)))c*)]/(…) at d = 3),
* κ* = κ_k*[1 + 2A φχ(1 + e)] + (2^(2d+1)(d − 1)/((d + 2)²π)) φ²χ(1 + e)(1 + 7c*/32),
* μ_k* = 2[(1 + φL)ζ0*κ_k* + ((d − 1)/d){a₂ + (1 + ½φL)φχ(1 + e)[2^d a₂/(d − 1)
  − 2A(e(1 − e) + (k_d + ½e(1 − e))a₂)]}]/(2ν_κ* − 3ζ0*),
* μ* = μ_k*[1 + 2A φχ(1 + e)].

Dimensional coefficients: η0 = ((d + 2)Γ(d/2)/(8π^((d−1)/2))) m√Θ/σ^(d−1), i.e.
(5/96)ρ_p d√(πΘ) for spheres (MFIX ``eta0 = 5 M_PM √(Θ/π)/(16 D_PM²)``) and (√π/8)ρ_p d√Θ
for disks (ρ_p their mass per area); κ0 = (d(d + 2)/(2(d − 1))) η0 (15/4 for spheres,
4 for disks: MFIX's ``kappa0``); ν0 = ρ_pφΘ/η0. Then μ_s = η0η*, μ_b = η0γ*, κ = κ0κ*,
μ_φ = Θκ0μ*/φ, Γ = (d/2)ρ_pφΘν0ζ0*, p = ρ_pφΘp*.

Limits (tested): at e = 1, c* = 0 and the d = 3 set is Lun et al.'s with α = 1 (the
elastic Enskog values of Chapman & Cowling), the d = 2 set Gass's (1971) Enskog disks;
at φ → 0 with e = 1 they are the Chapman–Enskog dilute values η0, κ0. For e < 1 the two
theories differ (GD carry c* and ζ0* in η_k*, κ_k*; Lun's inelastic corrections are of
another form), so GD → Lun only at e = 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..validate import choice
from ._common import PowerOfTheta, dimension as _dimension

SQRT_PI = math.sqrt(math.pi)

#: k_d of the a₂ term of μ_k* (k_3 = 2/3: MFIX's ¼·(4/3)c* = (2/3)a₂; k_2 = 3 from the derivation)
_K_DUFOUR = {2: 3.0, 3: 2.0 / 3.0}


def c_star(restitution, dimension=3):
    r"""c* = 32(1 − e)(1 − 2e²)/(9 + 24d − e(41 − 8d) + 30e²(1 − e)) [-] (= 2a₂, van Noije & Ernst 1998).

    d = 3: MFIX ``GT_PDE_GD`` ``c_star`` (denominator 81 − 17e + 30e²(1 − e)); d = 2:
    denominator 57 − 25e + 30e²(1 − e). Zero at e = 1 and at e = 1/√2.
    """
    e, d = restitution, dimension
    return 32.0 * (1.0 - e) * (1.0 - 2.0 * e * e) / (9.0 + 24.0 * d - e * (41.0 - 8.0 * d) + 30.0 * e * e * (1.0 - e))


def reduced(phi, chi, e, d):
    """The reduced coefficients as a dict (complex-safe in φ and χ); see the module docstring."""
    c = c_star(e, d)
    a = 3.0 * 2.0 ** (d - 3) / (d + 2.0)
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
        1.0 + c + a * phi * chi * (1.0 + e) ** 2 * (2.0 * e - 1.0 + 0.5 * (1.0 + e) * c)
    ) / (nu_kappa - 2.0 * zeta0)
    kappa = kappa_k * (1.0 + 2.0 * a * phi * chi * (1.0 + e)) + (
        2.0 ** (2 * d + 1) * (d - 1.0) / ((d + 2.0) ** 2 * math.pi) * phi**2 * chi * (1.0 + e) * (1.0 + 7.0 * c / 32.0)
    )
    return dict(c=c, a=a, zeta0=zeta0, p=p_star, nu_eta=nu_eta, eta_k=eta_k, gamma=gamma, eta=eta,
                nu_kappa=nu_kappa, kappa_k=kappa_k, kappa=kappa)


def dufour_star(phi, chi, dchi, e, d, form="log-derivative"):
    r"""μ* (reduced Dufour-like coefficient) [-]; ``form`` "mfix" is MFIX's ``qmu_star`` (d = 3 only)."""
    r = reduced(phi, chi, e, d)
    c, zeta0, kappa_k, nu_kappa = r["c"], r["zeta0"], r["kappa_k"], r["nu_kappa"]
    if form == "mfix":  # MFIX GT_PDE_GD qmu_k_star, literally (X = dχ/dφ where the paper has ∂lnχ/∂φ)
        x = dchi
        mu_k = 2.0 * (
            (1.0 + phi * x) * zeta0 * kappa_k
            + (r["p"] / 3.0 + 2.0 / 3.0 * phi * (1.0 + e) * (chi + phi * dchi)) * c
            - 0.8 * phi * chi * (1.0 + 0.5 * phi * x) * (1.0 + e) * (e * (1.0 - e) + 0.25 * (4.0 / 3.0 + e * (1.0 - e)) * c)
        ) / (2.0 * nu_kappa - 3.0 * zeta0)
    else:
        a2, log_d = 0.5 * c, dchi / chi
        bracket = 2.0**d * a2 / (d - 1.0) - 2.0 * r["a"] * (e * (1.0 - e) + (_K_DUFOUR[d] + 0.5 * e * (1.0 - e)) * a2)
        mu_k = 2.0 * (
            (1.0 + phi * log_d) * zeta0 * kappa_k
            + (d - 1.0) / d * (a2 + (1.0 + 0.5 * phi * log_d) * phi * chi * (1.0 + e) * bracket)
        ) / (2.0 * nu_kappa - 3.0 * zeta0)
    return mu_k * (1.0 + 2.0 * r["a"] * phi * chi * (1.0 + e))


def eta0_coefficient(material, d):
    r"""η0/√Θ [kg m⁻² (kg m⁻¹ for disks) per m s⁻¹ of √Θ]: (5/96)ρ_p d√π (spheres), (√π/8)ρ_p d (disks)."""
    if d == 3:
        return 5.0 * SQRT_PI / 96.0 * material.density * material.diameter
    return SQRT_PI / 8.0 * material.density * material.diameter


def kappa0_over_eta0(d):
    """κ0/η0 = d(d + 2)/(2(d − 1)): 15/4 (spheres), 4 (disks)."""
    return d * (d + 2.0) / (2.0 * (d - 1.0))


class _GD(PowerOfTheta):
    def __post_init__(self):
        object.__setattr__(self, "dimension", _dimension(self.dimension))


@dataclass(frozen=True)
class GarzoDuftyPressure(_GD):
    r"""Garzó–Dufty pressure p = ρ_p φ Θ p*, p* = 1 + 2^(d−2)(1 + e)φχ [Pa; N m⁻¹ for disks].

    MFIX 21.3.2 ``calc_mu_s.f`` ``GT_PDE_GD``: ``P_s_v = ROP_sM*Theta_m*press_star``,
    ``press_star = 1 + 2(1 + C_E) EP_SM Chi`` (d = 3); GD99's p* for d = 2.

    Parameters
    ----------
    dimension : int
        2 (disks) or 3 (spheres).
    """

    dimension: int = 3
    theta_power = 1.0
    quantity = "pressure"
    units = "Pa"

    def _coefficient(self, phi, m, radial):
        return m.density * phi * (1.0 + 2.0 ** (self.dimension - 2) * (1.0 + m.restitution) * phi * radial._g0(phi))


@dataclass(frozen=True)
class GarzoDuftyViscosity(_GD):
    r"""Garzó–Dufty shear viscosity μ = η0 η* [Pa s; kg s⁻¹ for disks], d = 2 or 3.

    η* = η_k*[1 + (2^(d−1)/(d + 2))φχ(1 + e)] + (d/(d + 2))γ* with η_k*, γ*, ν_η*, ζ0*, c*
    of the module docstring; η0 = (5/96)ρ_p d√(πΘ) (spheres) or (√π/8)ρ_p d√Θ (disks).
    d = 3: MFIX 21.3.2 ``calc_mu_s.f`` ``GT_PDE_GD`` ``Mu_s_v = Mu_star*eta_star`` (granular
    flow, ``Mu_star = eta0``); d = 2: GD99's d-dimensional η*, re-derived (module docstring).
    """

    dimension: int = 3
    theta_power = 0.5
    quantity = "viscosity"
    units = "Pa s"

    def _coefficient(self, phi, m, radial):
        r = reduced(phi, radial._g0(phi), m.restitution, self.dimension)
        return eta0_coefficient(m, self.dimension) * r["eta"]


@dataclass(frozen=True)
class GarzoDuftyBulkViscosity(_GD):
    r"""Garzó–Dufty bulk viscosity μ_b = η0 γ*, γ* = (2^(2d+1)/(π(d + 2)))φ²χ(1 + e)(1 − c*/32) [Pa s].

    MFIX 21.3.2 ``GT_PDE_GD`` ``Mu_b_v = Mu_star*gamma_star`` (d = 3).
    """

    dimension: int = 3
    theta_power = 0.5
    quantity = "bulk viscosity"
    units = "Pa s"

    def _coefficient(self, phi, m, radial):
        r = reduced(phi, radial._g0(phi), m.restitution, self.dimension)
        return eta0_coefficient(m, self.dimension) * r["gamma"]


@dataclass(frozen=True)
class GarzoDuftyConductivity(_GD):
    r"""Garzó–Dufty conductivity κ = κ0 κ*, κ0 = (d(d + 2)/(2(d − 1))) η0 [kg m⁻¹ s⁻¹; kg s⁻¹ for disks].

    κ* = κ_k*[1 + 2Aφχ(1 + e)] + (2^(2d+1)(d − 1)/((d + 2)²π))φ²χ(1 + e)(1 + 7c*/32), A = 3·2^(d−3)/(d + 2),
    κ_k* = ((d − 1)/d)[1 + c* + Aφχ(1 + e)²(2e − 1 + (1 + e)c*/2)]/(ν_κ* − 2ζ0*).
    d = 3: MFIX 21.3.2 ``GT_PDE_GD`` ``Kth_s = Kth_star*kappa_star``, ``kappa0 = (15/4) eta0``
    (its κ_k* bracket, ½(1 + p*)c* + ⅗φχ(1 + e)²(… − 5c*/(3(1 + e))), is algebraically the one
    above); d = 2: re-derived from the Enskog equation (module docstring).
    """

    dimension: int = 3
    theta_power = 0.5
    quantity = "conductivity"
    units = "kg/(m s)"

    def _coefficient(self, phi, m, radial):
        d = self.dimension
        r = reduced(phi, radial._g0(phi), m.restitution, d)
        return kappa0_over_eta0(d) * eta0_coefficient(m, d) * r["kappa"]


@dataclass(frozen=True)
class GarzoDuftyDufour(_GD):
    r"""Garzó–Dufty Dufour-like coefficient μ_φ of the heat flux q = −κ∇Θ − μ_φ∇φ [kg m s⁻³; kg s⁻³ for disks].

    .. math::

        μ_φ = \frac{Θ κ_0 μ^*}{φ},\qquad μ^* = μ_k^*\,[1 + 2Aφχ(1 + e)],

    μ_k* of the module docstring. MFIX 21.3.2 ``calc_mu_s.f`` ``GT_PDE_GD``:
    ``Kphi_s = (Θ Kth_star/NU_PM) qmu_star`` multiplies ∇n (number density n); since
    ∇n = n∇φ/φ, Kphi_s∇n = μ_φ∇φ. ``dufour_form``:

    * ``"mfix"`` (default for d = 3): MFIX's ``qmu_k_star`` literally, with X = dχ/dφ in the
      factors (1 + φX) and (1 + φX/2);
    * ``"log-derivative"`` (default, and the only form, for d = 2): X = ∂ln χ/∂φ there, the
      form the Enskog equation gives (the cooling rate ζ0 ∝ nχ, so n∂ζ0/∂n = ζ0(1 + φ∂lnχ/∂φ),
      and the χ(r ± σ/2) expansion gives 1 + ½φ∂lnχ/∂φ); MFIX's own (p*/3 + ⅔φ(1 + e)(χ + φχ′))c*
      term is of this form. The two differ by φχ′(1 − 1/χ) in those factors.

    MFIX takes χ′ from ``DG_0DNU`` (Carnahan–Starling or Ma–Ahmadi, its ``RDF_TYPE``); here
    χ′ is the radial model's own. Diverges as 1/φ at φ → 0 (μ* stays finite): infinite at φ = 0.
    """

    dimension: int = 3
    dufour_form: str | None = None
    theta_power = 1.5
    quantity = "dufour coefficient"
    units = "kg m/s^3"

    def __post_init__(self):
        super().__post_init__()
        form = self.dufour_form
        if form is None:
            form = "mfix" if self.dimension == 3 else "log-derivative"
        form = choice("dufour_form", form, ("mfix", "log-derivative"))
        if form == "mfix" and self.dimension != 3:
            raise InputError("dufour_form", "'log-derivative' for disks (MFIX's form exists for d = 3 only)", form)
        object.__setattr__(self, "dufour_form", form)

    def _coefficient(self, phi, m, radial):
        d = self.dimension
        chi, dchi = radial._g0(phi), radial._dg0(phi)
        mu_star = dufour_star(phi, chi, dchi, m.restitution, d, self.dufour_form)
        with np.errstate(divide="ignore", invalid="ignore"):  # 1/φ: infinite at φ = 0
            return kappa0_over_eta0(d) * eta0_coefficient(m, d) * mu_star / np.asarray(phi)


@dataclass(frozen=True)
class GarzoDuftyDissipation(_GD):
    r"""Garzó–Dufty collisional dissipation Γ = (d/2) ρ_p φ Θ ν0 ζ0* [W m⁻³; W m⁻² for disks].

    ν0 = ρ_pφΘ/η0: d = 3: Γ = 12(1 − e²)φ²χρ_pΘ^(3/2)/(d√π)·(1 + 3c*/32), MFIX 21.3.2
    ``kintheory_mod.f`` ``CALC_GD_99_ENERGY_DISSIPATION_SS`` (``nu0 = (96/5)(EP_SM/D_PM)√(Θ/π)``,
    ``zeta0_star``), used as (3/2)``ROP_s``·``EDT_s_ip`` in ``source_granular_energy.f``;
    d = 2: Γ = (4/√π)(1 − e²)φ²χρ_pΘ^(3/2)/d·(1 + 3c*/32). Lun's Γ times (1 + 3c*/32) at d = 3.
    The ζ1∇·u part of the cooling rate (MFIX ``EDvel_sM_ip``) vanishes in a channel and is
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
