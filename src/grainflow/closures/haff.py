r"""Haff (1983) as a closure: his [4]–[7] written in (φ, Θ) for the library's interface.

grainflow's :mod:`grainflow.model` states Haff's relations in the gap s, the bulk density
ρ and the thermal velocity v̄: p = t d ρ v̄²/s [4], η = q d² ρ v̄/s [5], κ_H = r d² v̄/s [6]
(a diffusivity of ½ρv̄²), I = γρv̄³/s [7] with γ = b(1 − e²). With the density law of
:mod:`grainflow.density`, ν = ν_cell (1 + s/d)^(−D), and ρ = ρ_p φ, v̄² = D Θ:

.. math::

    \frac{s}{d} = \left(\frac{ν_{cell}}{φ}\right)^{1/D} − 1,\qquad
    p = t ρ_p φ DΘ \frac{d}{s},\qquad μ = q ρ_p φ d \sqrt{DΘ}\frac{d}{s},

    κ = \frac{D}{2} r ρ_p φ d \sqrt{DΘ}\frac{d}{s},\qquad
    Γ = b(1 − e^2) ρ_p φ \frac{(DΘ)^{3/2}}{d}\frac{d}{s}.

κ is the coefficient of ∇Θ: Haff's flux κ_H ∇(½ρv̄²) = κ_H ρ (D/2)∇Θ at constant ρ, the
leading order in s/d that grainflow keeps (the ∇φ part is dropped, as there). The factor
d/s plays the role of g0: :class:`HaffGap` is the "radial model" of this closure, with
φ_max = ν_cell (π/6 spheres, π/4 disks; s = 0 there).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..density import CELL_PACKING
from ..validate import Interval, real
from ._common import POSITIVE, PowerOfTheta, dimension as _dimension, plain, solid_fraction


@dataclass(frozen=True)
class HaffGap:
    r"""Haff's gap law s/d = (ν_cell/φ)^(1/D) − 1 and its reciprocal d/s, which takes g0's place."""

    dimension: int = 3
    cell_packing: float | None = None
    name = "haff-gap"

    def __post_init__(self):
        d = _dimension(self.dimension)
        object.__setattr__(self, "dimension", d)
        packing = CELL_PACKING[d] if self.cell_packing is None else self.cell_packing
        object.__setattr__(self, "cell_packing", real("cell_packing", packing, Interval(0.0, 1.0, True, True)))

    @property
    def phi_max(self) -> float:
        return self.cell_packing

    def gap_over_diameter(self, phi):
        """s/d [-] for φ in [0, ν_cell) (infinite at φ = 0)."""
        phi = solid_fraction(phi, self.phi_max)
        with np.errstate(divide="ignore"):
            return plain((self.cell_packing / np.asarray(phi, dtype=float)) ** (1.0 / self.dimension) - 1.0)

    def _g0(self, phi):
        # d/s = 1/((ν_cell/φ)^(1/D) − 1) = φ^(1/D)/(ν_cell^(1/D) − φ^(1/D)): finite (0) at φ = 0
        root = phi ** (1.0 / self.dimension)
        return root / (self.cell_packing ** (1.0 / self.dimension) - root)

    def _dg0(self, phi):
        root = phi ** (1.0 / self.dimension)
        c = self.cell_packing ** (1.0 / self.dimension)
        return c * root / (self.dimension * phi * (c - root) ** 2)

    def g0(self, phi):
        """d/s [-]."""
        return plain(self._g0(solid_fraction(phi, self.phi_max)))

    def dg0_dphi(self, phi):
        return plain(self._dg0(solid_fraction(phi, self.phi_max)))


class _Haff(PowerOfTheta):
    def __post_init__(self):
        object.__setattr__(self, "dimension", _dimension(self.dimension))
        for name in self._constants:
            object.__setattr__(self, name, real(name, getattr(self, name), POSITIVE))


@dataclass(frozen=True)
class HaffPressure(_Haff):
    """p = t ρ_p φ DΘ d/s [Pa] (Haff [4])."""

    t: float = 1.0
    dimension: int = 3
    _constants = ("t",)
    theta_power = 1.0
    quantity = "pressure"
    units = "Pa"

    def _coefficient(self, phi, m, gap):
        return self.t * m.density * phi * self.dimension * gap._g0(phi)


@dataclass(frozen=True)
class HaffViscosity(_Haff):
    """μ = q ρ_p φ d √(DΘ) d/s [Pa s] (Haff [5])."""

    q: float = 1.0
    dimension: int = 3
    _constants = ("q",)
    theta_power = 0.5
    quantity = "viscosity"
    units = "Pa s"

    def _coefficient(self, phi, m, gap):
        return self.q * m.density * phi * m.diameter * math.sqrt(self.dimension) * gap._g0(phi)


@dataclass(frozen=True)
class HaffConductivity(_Haff):
    """κ = (D/2) r ρ_p φ d √(DΘ) d/s [kg m⁻¹ s⁻¹] (Haff [6] as a coefficient of ∇Θ)."""

    r: float = 1.0
    dimension: int = 3
    _constants = ("r",)
    theta_power = 0.5
    quantity = "conductivity"
    units = "kg/(m s)"

    def _coefficient(self, phi, m, gap):
        return 0.5 * self.dimension * self.r * m.density * phi * m.diameter * math.sqrt(self.dimension) * gap._g0(phi)


@dataclass(frozen=True)
class HaffDissipation(_Haff):
    """Γ = b(1 − e²) ρ_p φ (DΘ)^(3/2)/d · d/s [W m⁻³] (Haff [7], γ = b(1 − e²))."""

    b: float = 1.0
    dimension: int = 3
    _constants = ("b",)
    theta_power = 1.5
    quantity = "dissipation"
    units = "W/m^3"

    def _coefficient(self, phi, m, gap):
        return self.b * (1.0 - m.restitution**2) * m.density * phi * self.dimension**1.5 / m.diameter * gap._g0(phi)
