r"""Granular (kinetic + collisional) pressure p(φ, Θ) [Pa].

Sources (checked against): OpenFOAM v1912 (tag ``OpenFOAM-v1912.200626``, the Debian
``openfoam`` 1912.200626 package's source) ``kineticTheoryModels/granularPressureModel/
{Lun/LunPressure.C, SyamlalRogersOBrien/SyamlalRogersOBrienPressure.C}``
(``granularPressureCoeff`` is p/Θ; ``granularPressureCoeffPrime`` its φ-derivative at
fixed g0′); MFIX 21.3.2 ``model/calc_mu_s.f`` (``GT_PDE_LUN``: ``P_s_v``).
"""

from __future__ import annotations

from dataclasses import dataclass

from ._common import PowerOfTheta


@dataclass(frozen=True)
class LunPressure(PowerOfTheta):
    r"""Lun et al. (1984): p = ρ_p φ Θ [1 + 2(1 + e) φ g0] [Pa].

    OpenFOAM v1912 ``LunPressure.C``: ``rho1*alpha1*(1 + 2*(1 + e)*alpha1*g0)`` times Θ;
    MFIX 21.3.2 ``calc_mu_s.f`` ``GT_PDE_LUN``: ``ROP_s*(1 + 4*Eta*SUM_EpsGo)*Theta_m``
    (4η = 2(1 + e); one solids phase, SUM_EpsGo = φ g0).
    """

    theta_power = 1.0
    quantity = "pressure"
    units = "Pa"

    def _coefficient(self, phi, m, radial):
        return m.density * phi * (1.0 + 2.0 * (1.0 + m.restitution) * phi * radial._g0(phi))


@dataclass(frozen=True)
class SyamlalRogersOBrienPressure(PowerOfTheta):
    r"""Syamlal, Rogers & O'Brien (1993): p = 2 ρ_p (1 + e) φ² g0 Θ [Pa] (collisional part only).

    OpenFOAM v1912 ``SyamlalRogersOBrienPressure.C``: ``2*rho1*(1 + e)*sqr(alpha1)*g0``.
    The kinetic part ρ_p φ Θ is absent, as in OpenFOAM (MFIX has no such model).
    """

    theta_power = 1.0
    quantity = "pressure"
    units = "Pa"

    def _coefficient(self, phi, m, radial):
        return 2.0 * m.density * (1.0 + m.restitution) * phi**2 * radial._g0(phi)


PRESSURE_MODELS = {"lun": LunPressure, "syamlal-rogers-obrien": SyamlalRogersOBrienPressure}
