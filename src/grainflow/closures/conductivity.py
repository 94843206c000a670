r"""Conductivity κ(φ, Θ) of granular temperature [kg m⁻¹ s⁻¹]: q = −κ ∇Θ.

With the balance (3/2) ρ_p φ DΘ/Dt = −∇·q + … of MFIX and OpenFOAM, κ∇Θ is a heat flux
[W m⁻²]. Sources (checked against): MFIX 21.3.2 ``model/calc_mu_s.f`` (``GT_PDE_LUN``:
``Kth``, ``Kth_s``); OpenFOAM v1912 (tag ``OpenFOAM-v1912.200626``)
``kineticTheoryModels/conductivityModel/{Gidaspow,Syamlal,HrenyaSinclair}/*Conductivity.C``
(``kappa``, which already contains ρ_p).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..validate import real
from ._common import POSITIVE, PowerOfTheta
from .viscosity import hrenya_sinclair_lambda

SQRT_PI = math.sqrt(math.pi)


@dataclass(frozen=True)
class LunConductivity(PowerOfTheta):
    r"""Lun et al. (1984) as MFIX 21.3.2 ``calc_mu_s.f`` ``GT_PDE_LUN`` (``Kth``, ``Kth_s``) [kg m⁻¹ s⁻¹].

    .. math::

        κ_0 = \frac{75 ρ_p d \sqrt{πΘ}}{48 η (41 − 33η)},\qquad
        κ = \frac{κ_0}{g_0}\Big[(1 + \tfrac{12}{5} η φ g_0)(1 + \tfrac{12}{5} η^2 (4η − 3) φ g_0)
            + \tfrac{64}{25π}(41 − 33η)(η φ g_0)^2\Big].

    As φ → 0 with e = 1, κ → (75/384) ρ_p d √(πΘ), the Chapman–Enskog (75/64)√(T/(πm)) m/σ².
    """

    theta_power = 0.5
    quantity = "conductivity"
    units = "kg/(m s)"

    def _coefficient(self, phi, m, radial):
        eta, g0 = m.eta, radial._g0(phi)
        k0 = 75.0 * m.density * m.diameter * SQRT_PI / (48.0 * eta * (41.0 - 33.0 * eta))
        return k0 / g0 * (
            (1.0 + 2.4 * eta * phi * g0) * (1.0 + 2.4 * eta**2 * (4.0 * eta - 3.0) * phi * g0)
            + 64.0 / (25.0 * math.pi) * (41.0 - 33.0 * eta) * (eta * phi * g0) ** 2
        )


@dataclass(frozen=True)
class GidaspowConductivity(PowerOfTheta):
    r"""Gidaspow (1994) as OpenFOAM v1912 ``GidaspowConductivity.C`` (``kappa``) [kg m⁻¹ s⁻¹].

    .. math::

        κ = ρ_p d\sqrt{Θ}\left[2φ^2 g_0(1+e)/\sqrt{π} + \tfrac98\sqrt{π} g_0 \tfrac12(1+e)φ^2
            + \tfrac{15}{16}\sqrt{π}φ + \tfrac{25}{64}\sqrt{π}/((1+e)g_0)\right].
    """

    theta_power = 0.5
    quantity = "conductivity"
    units = "kg/(m s)"

    def _coefficient(self, phi, m, radial):
        e, g0 = m.restitution, radial._g0(phi)
        return m.density * m.diameter * (
            2.0 * phi**2 * g0 * (1.0 + e) / SQRT_PI
            + 9.0 / 8.0 * SQRT_PI * g0 * 0.5 * (1.0 + e) * phi**2
            + 15.0 / 16.0 * SQRT_PI * phi
            + 25.0 / 64.0 * SQRT_PI / ((1.0 + e) * g0)
        )


@dataclass(frozen=True)
class SyamlalConductivity(PowerOfTheta):
    r"""Syamlal et al. (1993) as OpenFOAM v1912 ``SyamlalConductivity.C`` (``kappa``) [kg m⁻¹ s⁻¹].

    .. math::

        κ = ρ_p d\sqrt{Θ}\left[2φ^2 g_0(1+e)/\sqrt{π}
            + \tfrac98\sqrt{π} g_0 \tfrac14(1+e)^2(2e−1)φ^2/(\tfrac{49}{16} − \tfrac{33}{16}e)
            + \tfrac{15}{32}\sqrt{π}φ/(\tfrac{49}{16} − \tfrac{33}{16}e)\right].
    """

    theta_power = 0.5
    quantity = "conductivity"
    units = "kg/(m s)"

    def _coefficient(self, phi, m, radial):
        e, g0 = m.restitution, radial._g0(phi)
        den = 49.0 / 16.0 - 33.0 * e / 16.0
        return m.density * m.diameter * (
            2.0 * phi**2 * g0 * (1.0 + e) / SQRT_PI
            + 9.0 / 8.0 * SQRT_PI * g0 * 0.25 * (1.0 + e) ** 2 * (2.0 * e - 1.0) * phi**2 / den
            + 15.0 / 32.0 * SQRT_PI * phi / den
        )


@dataclass(frozen=True)
class HrenyaSinclairConductivity(PowerOfTheta):
    r"""Hrenya & Sinclair (1997) as OpenFOAM v1912 ``HrenyaSinclairConductivity.C`` (``kappa``) [kg m⁻¹ s⁻¹].

    With λ = 1 + d/(6√2(φ + 10⁻⁵)L) and D_e = 49/16 − 33e/16:

    .. math::

        κ = ρ_p d\sqrt{Θ}\Big[2φ^2 g_0(1+e)/\sqrt{π}
            + \tfrac98\sqrt{π} g_0\tfrac14(1+e)^2(2e−1)φ^2/D_e
            + \tfrac{15}{16}\sqrt{π}φ(\tfrac12 e^2 + \tfrac14 e − \tfrac34 + λ)/(D_e λ)
            + \tfrac{25}{64}\sqrt{π}/((1+e) D_e λ g_0)\Big].

    Parameters
    ----------
    length : float
        L in (0, inf) [m] (OpenFOAM's ``L_``).
    """

    length: float = 1.0
    theta_power = 0.5
    quantity = "conductivity"
    units = "kg/(m s)"

    def __post_init__(self):
        object.__setattr__(self, "length", real("length", self.length, POSITIVE))

    def _coefficient(self, phi, m, radial):
        e, g0 = m.restitution, radial._g0(phi)
        lam = hrenya_sinclair_lambda(phi, m.diameter, self.length)
        den = 49.0 / 16.0 - 33.0 * e / 16.0
        return m.density * m.diameter * (
            2.0 * phi**2 * g0 * (1.0 + e) / SQRT_PI
            + 9.0 / 8.0 * SQRT_PI * g0 * 0.25 * (1.0 + e) ** 2 * (2.0 * e - 1.0) * phi**2 / den
            + 15.0 / 16.0 * SQRT_PI * phi * (0.5 * e**2 + 0.25 * e - 0.75 + lam) / (den * lam)
            + 25.0 / 64.0 * SQRT_PI / ((1.0 + e) * den * lam * g0)
        )


CONDUCTIVITY_MODELS = {
    "lun": LunConductivity,
    "gidaspow": GidaspowConductivity,
    "syamlal": SyamlalConductivity,
    "hrenya-sinclair": HrenyaSinclairConductivity,
}
