r"""Frictional (enduring-contact) stresses of dense flow: p_f(φ) and μ_f.

Sources: OpenFOAM ``kineticTheoryModels/frictionalStressModel/{JohnsonJackson/
JohnsonJacksonFrictionalStress.C, Schaeffer/SchaefferFrictionalStress.C}`` (identical in
OpenFOAM-dev twoPhaseEulerFoam and the ESI reactingTwoPhaseEulerFoam tree); MFIX
``model/calc_mu_s.f`` (``FRICTION_SCHAEFFER``) and ``model/calc_p_star.f``.

The strain-rate argument is √I_2D, the root of the second invariant of the deviatoric
strain rate, √((tr D)²/3 − II(D)) in OpenFOAM's notation; in simple shear u(y),
√I_2D = |du/dy|/2.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..validate import Interval, choice, real
from ._common import NON_NEGATIVE, POSITIVE, number, plain

_FRACTION = Interval(0.0, 1.0, hi_open=True)
_ANGLE = Interval(0.0, 90.0, hi_open=True)


def _phi(phi):
    return number("solid_fraction", phi, Interval(0.0, 1.0, hi_open=True))


def _rate(rate):
    return number("strain_rate", rate, NON_NEGATIVE)


@dataclass(frozen=True)
class NoFriction:
    """No frictional stress: p_f = 0, μ_f = 0."""

    name = "none"

    def pressure(self, phi):
        return plain(0.0 * np.asarray(_phi(phi)))

    def dpressure_dphi(self, phi):
        return plain(0.0 * np.asarray(_phi(phi)))

    def viscosity(self, phi, strain_rate):
        return plain(0.0 * np.asarray(_phi(phi)) * np.asarray(_rate(strain_rate)))


@dataclass(frozen=True)
class JohnsonJacksonFriction:
    r"""Johnson & Jackson (1987) frictional pressure, with OpenFOAM's viscosity or the Coulomb one.

    .. math::

        p_f = F_r \frac{\max(φ − φ_{min}, 0)^n}{\max(φ_{max} − φ, δ_{min})^p}\quad[\mathrm{Pa}],

    exactly OpenFOAM ``JohnsonJacksonFrictionalStress.C`` (``Fr_``, ``eta_`` = n, ``p_``,
    ``alphaDeltaMin_`` = δ_min). The viscosity, by ``viscosity_form``:

    * ``"openfoam"`` (default): μ_f = τ_OF p_f sin ϕ with τ_OF = 0.5 s — OpenFOAM's
      ``dimensionedScalar(dimTime, 0.5)*pf*sin(phi_)``, a dimensional constant that makes
      μ_f independent of the shear rate;
    * ``"coulomb"``: μ_f = p_f sin ϕ/(2√I_2D), the frictional stress p_f sin ϕ of
      Johnson & Jackson's Coulomb yield (the Schaeffer form, as in MFIX).

    Defaults are OpenFOAM's usual fluidised-bed values (Fr = 0.05 Pa, n = 2, p = 5,
    ϕ = 28.5°, δ_min = 0.05, φ_min = 0.5, φ_max = 0.62).
    """

    froude: float = 0.05
    n: float = 2.0
    p: float = 5.0
    friction_angle_degrees: float = 28.5
    phi_min: float = 0.5
    phi_max: float = 0.62
    delta_min: float = 0.05
    viscosity_form: str = "openfoam"
    openfoam_time_scale: float = 0.5
    name = "johnson-jackson"

    def __post_init__(self):
        s = object.__setattr__
        s(self, "froude", real("froude", self.froude, POSITIVE))
        s(self, "n", real("n", self.n, Interval(1.0, 100.0)))
        s(self, "p", real("p", self.p, Interval(0.0, 100.0)))
        s(self, "friction_angle_degrees", real("friction_angle_degrees", self.friction_angle_degrees, _ANGLE))
        s(self, "phi_min", real("phi_min", self.phi_min, _FRACTION))
        s(self, "phi_max", real("phi_max", self.phi_max, Interval(self.phi_min, 1.0, lo_open=True)))
        s(self, "delta_min", real("delta_min", self.delta_min, Interval(0.0, 1.0, lo_open=True)))
        s(self, "viscosity_form", choice("viscosity_form", self.viscosity_form, ("openfoam", "coulomb")))
        s(self, "openfoam_time_scale", real("openfoam_time_scale", self.openfoam_time_scale, POSITIVE))

    @property
    def sin_friction(self) -> float:
        return math.sin(math.radians(self.friction_angle_degrees))

    def pressure(self, phi):
        """p_f [Pa]."""
        phi = np.asarray(_phi(phi), dtype=float)
        top = np.maximum(phi - self.phi_min, 0.0) ** self.n
        return plain(self.froude * top / np.maximum(self.phi_max - phi, self.delta_min) ** self.p)

    def dpressure_dphi(self, phi):
        r"""dp_f/dφ [Pa], the derivative of :meth:`pressure` on both sides of the δ_min cap.

        Where φ_max − φ > δ_min this is OpenFOAM's ``frictionalPressurePrime``,
        Fr [n x^(n−1)(φ_max − φ) + p xⁿ]/(φ_max − φ)^(p+1), x = φ − φ_min; beyond the cap
        OpenFOAM keeps that formula with the capped denominator, here it is Fr n x^(n−1)/δ_min^p.
        """
        phi = np.asarray(_phi(phi), dtype=float)
        x = np.maximum(phi - self.phi_min, 0.0)
        gap = self.phi_max - phi
        free = self.froude * (self.n * x ** (self.n - 1.0) * gap + self.p * x**self.n) / np.where(gap > self.delta_min, gap, 1.0) ** (self.p + 1.0)
        capped = self.froude * self.n * x ** (self.n - 1.0) / self.delta_min**self.p
        return plain(np.where(gap > self.delta_min, free, capped))

    def viscosity(self, phi, strain_rate):
        """μ_f [Pa s] (``strain_rate`` = √I_2D [s⁻¹] is used by the Coulomb form only)."""
        pf = np.asarray(self.pressure(phi))
        rate = np.asarray(_rate(strain_rate), dtype=float)
        if self.viscosity_form == "openfoam":
            return plain(self.openfoam_time_scale * pf * self.sin_friction + 0.0 * rate)
        with np.errstate(divide="ignore", invalid="ignore"):
            return plain(np.where(pf > 0, pf * self.sin_friction / (2.0 * rate), 0.0))


@dataclass(frozen=True)
class SchaefferFriction:
    r"""Schaeffer (1987): p_f = A max(φ − φ_min, 0)^10, μ_f = p_f sin ϕ/(2√I_2D).

    OpenFOAM ``SchaefferFrictionalStress.C``: A = 10²⁴ Pa (its ``frictionalPressurePrime``
    is 10²⁵ (φ − φ_min)⁹, the derivative) and ``nu = 0.5*pf*sin(phi)/sqrt(I2D)`` for
    φ > φ_min. MFIX ``calc_p_star.f``/``FRICTION_SCHAEFFER`` use the same 10²⁴ Pa
    (10²⁵ dyn cm⁻² in CGS) with φ_min the packing 1 − EP_STAR.
    """

    friction_angle_degrees: float = 28.5
    phi_min: float = 0.5
    coefficient: float = 1e24
    exponent: float = 10.0
    name = "schaeffer"

    def __post_init__(self):
        s = object.__setattr__
        s(self, "friction_angle_degrees", real("friction_angle_degrees", self.friction_angle_degrees, _ANGLE))
        s(self, "phi_min", real("phi_min", self.phi_min, _FRACTION))
        s(self, "coefficient", real("coefficient", self.coefficient, POSITIVE))
        s(self, "exponent", real("exponent", self.exponent, Interval(1.0, 100.0)))

    @property
    def sin_friction(self) -> float:
        return math.sin(math.radians(self.friction_angle_degrees))

    def pressure(self, phi):
        phi = np.asarray(_phi(phi), dtype=float)
        return plain(self.coefficient * np.maximum(phi - self.phi_min, 0.0) ** self.exponent)

    def dpressure_dphi(self, phi):
        phi = np.asarray(_phi(phi), dtype=float)
        return plain(self.coefficient * self.exponent * np.maximum(phi - self.phi_min, 0.0) ** (self.exponent - 1.0))

    def viscosity(self, phi, strain_rate):
        pf = np.asarray(self.pressure(phi))
        rate = np.asarray(_rate(strain_rate), dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            return plain(np.where(pf > 0, pf * self.sin_friction / (2.0 * rate), 0.0))


FRICTIONAL_MODELS = {"none": NoFriction, "johnson-jackson": JohnsonJacksonFriction, "schaeffer": SchaefferFriction}
