r"""Shear viscosity μ(φ, Θ) [Pa s] of the whole stress τ = 2 μ S (and Lun's bulk viscosity).

OpenFOAM's ``viscosityModel::nu`` returns μ/ρ_p; OpenFOAM's ``kineticTheoryModel.C``
builds the stress as ``rho*(2.0*nut_*D + ...)``, so μ = ρ_p ν is what it uses, and what is
returned here. Sources (checked against): OpenFOAM v1912 (tag ``OpenFOAM-v1912.200626``)
``kineticTheoryModels/viscosityModel/{Gidaspow,Syamlal,HrenyaSinclair}/*Viscosity.C``
(``nu``); MFIX 21.3.2 ``model/calc_mu_s.f`` (``GT_PDE_LUN``) and ``model/constant_mod.f``
(``ALPHA = 1.6d0``). OpenFOAM has no Lun viscosity, MFIX no Gidaspow, Syamlal or
Hrenya–Sinclair one in its PDE kinetic theories.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..validate import Interval, real
from ._common import POSITIVE, PowerOfTheta

SQRT_PI = math.sqrt(math.pi)


@dataclass(frozen=True)
class LunViscosity(PowerOfTheta):
    r"""Lun et al. (1984) as MFIX ``GT_PDE_LUN`` writes it, with MFIX's α [Pa s].

    .. math::

        μ_0 = \tfrac{5}{96} ρ_p d \sqrt{πΘ},\qquad μ_b = \tfrac{256}{5π} μ_0 φ^2 g_0,

        μ = \frac{2 + α}{3}\left[\frac{μ_0}{η(2 − η) g_0}(1 + 1.6 η φ g_0)
            (1 + 1.6 η (3η − 2) φ g_0) + 0.6 η μ_b\right].

    MFIX 21.3.2 ``calc_mu_s.f`` ``GT_PDE_LUN`` (``Mu_s_v``, ``Mu_b_v``, shear viscosity
    with ``ALPHA``). α = 1.6 is MFIX's default (``constant_mod.f``); α = 1 drops the factor
    (2 + α)/3, the form of the paper. Granular flow only (MFIX's ``Mu_star = Mu_s_v``
    branch: no gas). As φ → 0, μ → ((2 + α)/3) μ_0/(η(2 − η)); at e = 1, α = 1 that is the
    Chapman–Enskog (5/16)√(mT/π)/σ².

    Parameters
    ----------
    alpha : float
        MFIX's α in [0, 10] (1.6; 1 for the paper's form).
    """

    alpha: float = 1.6
    theta_power = 0.5
    quantity = "viscosity"
    units = "Pa s"

    def __post_init__(self):
        object.__setattr__(self, "alpha", real("alpha", self.alpha, Interval(0.0, 10.0)))

    def _coefficient(self, phi, m, radial):
        eta = m.eta
        g0 = radial._g0(phi)
        mu0 = 5.0 * SQRT_PI * m.diameter * m.density / 96.0
        mu_b = 256.0 * mu0 * phi**2 * g0 / (5.0 * math.pi)
        kinetic = mu0 / (eta * (2.0 - eta) * g0) * (1.0 + 1.6 * eta * phi * g0) * (1.0 + 1.6 * eta * (3.0 * eta - 2.0) * phi * g0)
        return (2.0 + self.alpha) / 3.0 * (kinetic + 0.6 * mu_b * eta)


@dataclass(frozen=True)
class LunBulkViscosity(PowerOfTheta):
    r"""Bulk viscosity λ = (4/3) ρ_p d φ² g0 (1 + e) √(Θ/π) [Pa s] (Lun et al. 1984, p. 45).

    OpenFOAM v1912 ``kineticTheoryModel.C``: ``lambda_ = (4.0/3.0)*sqr(alpha)*da*gs0_*(1 + e_)*
    ThetaSqrt/sqrtPi`` (times ρ_p in the stress). It equals MFIX's η μ_b of ``GT_PDE_LUN``.
    Not needed in a channel (∇·u = 0); here for completeness.
    """

    theta_power = 0.5
    quantity = "bulk viscosity"
    units = "Pa s"

    def _coefficient(self, phi, m, radial):
        return 4.0 / 3.0 * m.density * m.diameter * phi**2 * radial._g0(phi) * (1.0 + m.restitution) / SQRT_PI


@dataclass(frozen=True)
class GidaspowViscosity(PowerOfTheta):
    r"""Gidaspow (1994) as OpenFOAM v1912 ``GidaspowViscosity.C`` (``nu`` × ρ_p) [Pa s].

    .. math::

        μ = ρ_p d \sqrt{Θ}\left[\tfrac45 φ^2 g_0 (1 + e)/\sqrt{π} + \tfrac1{15}\sqrt{π} g_0 (1 + e) φ^2
            + \tfrac16 \sqrt{π} φ + \tfrac{10}{96}\sqrt{π}/((1 + e) g_0)\right],

    the expansion of (4/5)φ²ρ_p d g0(1+e)√(Θ/π) + (10ρ_p d√(πΘ)/(96(1+e)g0))[1 + (4/5)g0φ(1+e)]².
    """

    theta_power = 0.5
    quantity = "viscosity"
    units = "Pa s"

    def _coefficient(self, phi, m, radial):
        e, g0 = m.restitution, radial._g0(phi)
        return m.density * m.diameter * (
            0.8 * phi**2 * g0 * (1.0 + e) / SQRT_PI
            + SQRT_PI / 15.0 * g0 * (1.0 + e) * phi**2
            + SQRT_PI / 6.0 * phi
            + 10.0 / 96.0 * SQRT_PI / ((1.0 + e) * g0)
        )


@dataclass(frozen=True)
class SyamlalViscosity(PowerOfTheta):
    r"""Syamlal, Rogers & O'Brien (1993) as OpenFOAM v1912 ``SyamlalViscosity.C`` (``nu`` × ρ_p) [Pa s].

    .. math::

        μ = ρ_p d \sqrt{Θ}\left[\tfrac45 φ^2 g_0 (1 + e)/\sqrt{π}
            + \tfrac1{15}\sqrt{π} g_0 (1 + e)(3e − 1) φ^2/(3 − e) + \tfrac16 φ \sqrt{π}/(3 − e)\right].

    It vanishes as φ → 0 (no dilute limit).
    """

    theta_power = 0.5
    quantity = "viscosity"
    units = "Pa s"

    def _coefficient(self, phi, m, radial):
        e, g0 = m.restitution, radial._g0(phi)
        return m.density * m.diameter * (
            0.8 * phi**2 * g0 * (1.0 + e) / SQRT_PI
            + SQRT_PI / 15.0 * g0 * (1.0 + e) * (3.0 * e - 1.0) * phi**2 / (3.0 - e)
            + SQRT_PI / 6.0 * phi / (3.0 - e)
        )


def hrenya_sinclair_lambda(phi, diameter, length):
    r"""Hrenya & Sinclair's mean-free-path factor λ = 1 + d/(6√2 (φ + 10⁻⁵) L) (OpenFOAM's 10⁻⁵ kept)."""
    return 1.0 + diameter / (6.0 * math.sqrt(2.0) * (phi + 1.0e-5)) / length


@dataclass(frozen=True)
class HrenyaSinclairViscosity(PowerOfTheta):
    r"""Hrenya & Sinclair (1997) as OpenFOAM v1912 ``HrenyaSinclairViscosity.C`` (``nu`` × ρ_p) [Pa s].

    With λ = 1 + d/(6√2(φ + 10⁻⁵)L), L a macroscopic length (the channel width) [m]
    (OpenFOAM's ``L_``, read from ``HrenyaSinclairCoeffs``):

    .. math::

        μ = ρ_p d\sqrt{Θ}\Big[\tfrac45 φ^2 g_0(1+e)/\sqrt{π}
            + \tfrac1{15}\sqrt{π} g_0(1+e)(3e−1)φ^2/(3−e)
            + \tfrac16\sqrt{π} φ (λ/2 + (3e−1)/4)/((3−e)λ/2)
            + \tfrac{10}{96}\sqrt{π}/((1+e)(3−e) g_0 λ/2)\Big].

    Parameters
    ----------
    length : float
        L in (0, inf) [m].
    """

    length: float = 1.0
    theta_power = 0.5
    quantity = "viscosity"
    units = "Pa s"

    def __post_init__(self):
        object.__setattr__(self, "length", real("length", self.length, POSITIVE))

    def _coefficient(self, phi, m, radial):
        e, g0 = m.restitution, radial._g0(phi)
        lam = hrenya_sinclair_lambda(phi, m.diameter, self.length)
        return m.density * m.diameter * (
            0.8 * phi**2 * g0 * (1.0 + e) / SQRT_PI
            + SQRT_PI / 15.0 * g0 * (1.0 + e) * (3.0 * e - 1.0) * phi**2 / (3.0 - e)
            + SQRT_PI / 6.0 * phi * (0.5 * lam + 0.25 * (3.0 * e - 1.0)) / (0.5 * (3.0 - e) * lam)
            + 10.0 / 96.0 * SQRT_PI / ((1.0 + e) * 0.5 * (3.0 - e) * g0 * lam)
        )


VISCOSITY_MODELS = {
    "lun": LunViscosity,
    "gidaspow": GidaspowViscosity,
    "syamlal": SyamlalViscosity,
    "hrenya-sinclair": HrenyaSinclairViscosity,
}
