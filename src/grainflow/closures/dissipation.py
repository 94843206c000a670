r"""Collisional dissipation rate Γ(φ, Θ) [W m⁻³] of granular temperature.

Sources (checked against): OpenFOAM v1912 (tag ``OpenFOAM-v1912.200626``)
``kineticTheoryModels/kineticTheoryModel/kineticTheoryModel.C`` (``gammaCoeff``, times Θ);
MFIX 21.3.2 ``model/source_granular_energy.f`` (``S4_lhs``, times Θ) for Lun; MFIX 21.3.2
``model/kintheory_mod.f`` (``CALC_GD_99_ENERGY_DISSIPATION_SS``) for Garzó–Dufty; SedFoam
``solver/kineticTheoryModels/kineticTheoryModel/kineticTheoryModel.C`` for the extended
theory (see :mod:`.extended`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ._common import PowerOfTheta
from .extended import JenkinsExtendedDissipation
from .garzo_dufty import GarzoDuftyDissipation

SQRT_PI = math.sqrt(math.pi)


@dataclass(frozen=True)
class LunDissipation(PowerOfTheta):
    r"""Lun et al. (1984): Γ = 12 (1 − e²) φ² g0 ρ_p Θ^(3/2)/(d √π) [W m⁻³].

    OpenFOAM v1912 ``kineticTheoryModel.C``: ``gammaCoeff = 12*(1 - sqr(e_))*max(sqr(alpha),
    residualAlpha_)*rho*gs0_*(1.0/da)*ThetaSqrt/sqrtPi`` (times Θ; the residualAlpha floor
    is not applied here); MFIX 21.3.2 ``source_granular_energy.f``
    ``S4_lhs = (48/√π) ETA (1 − ETA) ROP_S SUM_EpsGo √Θ/D_P`` (48η(1 − η) = 12(1 − e²)).
    """

    theta_power = 1.5
    quantity = "dissipation"
    units = "W/m^3"

    def _coefficient(self, phi, m, radial):
        return 12.0 * (1.0 - m.restitution**2) * phi**2 * radial._g0(phi) * m.density / (m.diameter * SQRT_PI)


DISSIPATION_MODELS = {
    "lun": LunDissipation,
    "garzo-dufty": GarzoDuftyDissipation,
    "jenkins-extended": JenkinsExtendedDissipation,
}
