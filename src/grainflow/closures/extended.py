r"""Jenkins' extended kinetic theory: dissipation over a correlation length L ≥ d.

SedFoam ``solver/kineticTheoryModels/kineticTheoryModel/kineticTheoryModel.C``
(``extended_``, "extended kinetic theory Jenkins (2007)"; read at SedFoam/sedfoam commit
0073c615; neither MFIX nor OpenFOAM v1912 has it):

.. math::

    L = d\,\max\!\left(1,\ \tfrac12\left[\frac{30}{1 + π/12}(1 − e)φ^2 g_0\right]^{1/3}\right),\qquad
    Γ = 3(1 − e^2)φ^2 ρ_p g_0 Θ\left[\frac{4\sqrt{Θ}}{\sqrt{π} L} − ∇·u\right].

SedFoam writes 30/(1 + sqr(sqrtPi)/12), i.e. 1 + π/12. With L = d and ∇·u = 0 this is
Lun's Γ. The ∇·u part vanishes in a channel and is not included. Later versions (Jenkins
& Berzi 2010; Berzi 2014) use another L (with (φ g0)^(2/9) and a c-factor); not implemented.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._common import PowerOfTheta, check_material, plain, solid_fraction

SQRT_PI = math.sqrt(math.pi)


def _length_over_d(phi, e, g0):
    core = 0.5 * (30.0 / (1.0 + math.pi / 12.0) * (1.0 - e) * phi**2 * g0) ** (1.0 / 3.0)
    return np.where(np.real(core) > 1.0, core, 1.0 + 0.0 * core)


@dataclass(frozen=True)
class JenkinsExtendedDissipation(PowerOfTheta):
    r"""Γ = 12(1 − e²) φ² g0 ρ_p Θ^(3/2)/(√π L), L from :func:`correlation_length` [W m⁻³]."""

    theta_power = 1.5
    quantity = "dissipation"
    units = "W/m^3"

    def _coefficient(self, phi, m, radial):
        g0 = radial._g0(phi)
        length = m.diameter * _length_over_d(phi, m.restitution, g0)
        return 12.0 * (1.0 - m.restitution**2) * phi**2 * g0 * m.density / (length * SQRT_PI)

    def correlation_length(self, phi, material, radial):
        """L [m] (d where the bracket is below 1)."""
        material = check_material(material)
        phi = solid_fraction(phi, radial.phi_max)
        return plain(material.diameter * _length_over_d(phi, material.restitution, radial._g0(phi)))
