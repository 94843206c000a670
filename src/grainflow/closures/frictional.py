r"""Frictional (enduring-contact) stresses of dense flow: p_f(φ), dp_f/dφ, μ_f and the simple-shear stress.

Sources: OpenFOAM v1912 ``kineticTheoryModels/frictionalStressModel/{JohnsonJackson/
JohnsonJacksonFrictionalStress.C, JohnsonJacksonSchaeffer/JohnsonJacksonSchaefferFrictionalStress.C,
Schaeffer/SchaefferFrictionalStress.C}`` (the same in the ``twoPhaseEulerFoam`` and the
``reactingTwoPhaseEulerFoam`` trees of the v1912 tag); MFIX 21.3.2 ``model/calc_mu_s.f``
(``FRICTION_SCHAEFFER``), ``model/solids_pressure_mod.f`` (``NEG_H``: a_ps = 10²⁵, b_ps = 10)
and ``model/calc_p_star.f``.

Conventions (what a Newton solver gets)
---------------------------------------
* ``pressure(phi)`` p_f [Pa] and ``dpressure_dphi(phi)`` dp_f/dφ [Pa] (analytic).
* ``viscosity(phi, strain_rate)`` μ_f [Pa s] of the stress τ_f = 2μ_f D, the *dynamic*
  viscosity. OpenFOAM's ``nu`` is called with p_f/ρ and returns a kinematic ν_f; its
  ``kineticTheoryModel.C`` multiplies by ρ in the stress, so μ_f = ρν_f is what is
  returned here. ``strain_rate`` is √I_2D, the root of the second invariant of the
  deviatoric strain rate, √((tr D)²/3 − II(D)) in OpenFOAM's notation (MFIX's
  ``I2_devD_s`` is I_2D); in simple shear u(y), D_xy = γ̇/2 and √I_2D = |γ̇|/2.
* ``shear_stress(phi, shear_rate)`` τ_f = μ_f γ̇ [Pa] for simple shear at the shear rate
  γ̇ = du/dy [s⁻¹] (signed), and ``shear_stress_dphi``/``shear_stress_drate``.

The factors, which differ between the codes:

* Schaeffer (OpenFOAM ``Schaeffer``, MFIX ``FRICTION_SCHAEFFER``): μ_f = p_f sin ϕ/(2√I_2D),
  OpenFOAM's ``0.5*pf*sin(phi)/sqrt(I2D)`` = MFIX's ``P_star Sin2_Phi/√(4 Sin2_Phi I2_devD_s)``;
  in simple shear τ_f = p_f sin ϕ sign(γ̇), independent of |γ̇| (a Coulomb stress). MFIX
  caps μ_f at 1000 P = 100 Pa s and OpenFOAM at ``maxNut`` (neither cap applied here).
* Johnson–Jackson, OpenFOAM ``JohnsonJackson``: ν_f = ``dimensionedScalar("1/2", dimTime, 0.5)``
  ·p_f/ρ·sin ϕ: a hard-coded 0.5 **second**, so μ_f = (0.5 s) p_f sin ϕ does not depend on
  the shear rate and τ_f = (0.5 s) p_f sin ϕ γ̇ is *linear* in γ̇ (``viscosity_form="openfoam"``).
* Johnson–Jackson with Schaeffer's viscosity, OpenFOAM ``JohnsonJacksonSchaeffer``:
  μ_f = p_f sin ϕ/(2√I_2D), τ_f = p_f sin ϕ sign(γ̇) (``viscosity_form="coulomb"``; Johnson &
  Jackson's own Coulomb yield).
* OpenFOAM evaluates ν_f on walls with |∂u/∂n| in place of 2√I_2D (``snGrad``), the same
  thing in simple shear.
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


def _shear(rate):
    return number("shear_rate", rate, Interval(-math.inf, math.inf, True, True))


class _Coulomb:
    """Simple-shear stress τ_f = p_f sin ϕ sign(γ̇) of a Schaeffer-type viscosity p_f sin ϕ/(2√I_2D)."""

    def _coulomb_stress(self, phi, shear_rate):
        return plain(np.asarray(self.pressure(phi)) * self.sin_friction * np.sign(np.asarray(_shear(shear_rate), dtype=float)))

    def _coulomb_stress_dphi(self, phi, shear_rate):
        return plain(np.asarray(self.dpressure_dphi(phi)) * self.sin_friction * np.sign(np.asarray(_shear(shear_rate), dtype=float)))

    def _coulomb_stress_drate(self, phi, shear_rate):
        """0 where γ̇ ≠ 0 (the jump at γ̇ = 0 is not a derivative)."""
        return plain(0.0 * np.asarray(self.pressure(phi)) * np.asarray(_shear(shear_rate), dtype=float))


@dataclass(frozen=True)
class NoFriction:
    """No frictional stress: p_f = 0, μ_f = 0."""

    name = "none"

    def pressure(self, phi):
        return plain(0.0 * np.asarray(_phi(phi)))

    def dpressure_dphi(self, phi):
        return plain(0.0 * np.asarray(_phi(phi)))

    def _pressure_pair(self, phi):
        """(p_f, dp_f/dφ) at a float array of valid φ, unchecked (the solvers' inner loop)."""
        return np.zeros(phi.shape), np.zeros(phi.shape)

    def viscosity(self, phi, strain_rate):
        return plain(0.0 * np.asarray(_phi(phi)) * np.asarray(_rate(strain_rate)))

    def shear_stress(self, phi, shear_rate):
        return plain(0.0 * np.asarray(_phi(phi)) * np.asarray(_shear(shear_rate)))

    def shear_stress_dphi(self, phi, shear_rate):
        return self.shear_stress(phi, shear_rate)

    def shear_stress_drate(self, phi, shear_rate):
        return self.shear_stress(phi, shear_rate)


@dataclass(frozen=True)
class JohnsonJacksonFriction(_Coulomb):
    r"""Johnson & Jackson (1987) frictional pressure, with OpenFOAM's viscosity or the Coulomb one.

    .. math::

        p_f = F_r \frac{\max(φ − φ_{min}, 0)^n}{\max(φ_{max} − φ, δ_{min})^p}\quad[\mathrm{Pa}],

    exactly OpenFOAM ``JohnsonJacksonFrictionalStress.C`` (``Fr_``, ``eta_`` = n, ``p_``,
    ``alphaDeltaMin_`` = δ_min). The viscosity, by ``viscosity_form``:

    * ``"openfoam"`` (default): μ_f = τ_OF p_f sin ϕ with τ_OF = 0.5 s — OpenFOAM's
      ``dimensionedScalar(dimTime, 0.5)*pf*sin(phi_)``, a dimensional constant that makes
      μ_f independent of the shear rate;
    * ``"coulomb"``: μ_f = p_f sin ϕ/(2√I_2D), the frictional stress p_f sin ϕ of
      Johnson & Jackson's Coulomb yield: OpenFOAM v1912 ``JohnsonJacksonSchaeffer``
      (``0.5*pf*sin(phi)/(sqrt(I2D) + SMALL)`` for φ > φ_min).

    Defaults are OpenFOAM's usual fluidised-bed values (Fr = 0.05 Pa, n = 2, p = 5,
    ϕ = 28.5°, δ_min = 0.05, φ_min = 0.5, φ_max = 0.62). OpenFOAM takes φ_min
    (``alphaMinFriction``) and φ_max (``alphaMax``) from the kinetic-theory dictionary; here
    they are this model's own (keep φ_max equal to the radial model's).

    Parameters
    ----------
    froude : float
        Fr in (0, inf) [Pa].
    n, p : float
        The exponents, n in [1, 100], p in [0, 100].
    friction_angle_degrees : float
        ϕ in [0, 90) degrees.
    phi_min, phi_max : float
        φ_min in [0, 1), φ_max in (φ_min, 1].
    delta_min : float
        δ_min in (0, 1] (OpenFOAM ``alphaDeltaMin``).
    viscosity_form : str
        "openfoam" or "coulomb".
    openfoam_time_scale : float
        OpenFOAM's dimensional 0.5 [s] in (0, inf).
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
        return plain(self._pressure(np.asarray(_phi(phi), dtype=float)))

    def _pressure(self, phi):
        top = np.maximum(phi - self.phi_min, 0.0) ** self.n
        return self.froude * top / np.maximum(self.phi_max - phi, self.delta_min) ** self.p

    def _pressure_pair(self, phi):
        """(p_f, dp_f/dφ) at a float array of valid φ, unchecked (the solvers' inner loop)."""
        return self._pressure(phi), self._slope(phi)

    def dpressure_dphi(self, phi):
        r"""dp_f/dφ [Pa], the derivative of :meth:`pressure` on both sides of the δ_min cap.

        Where φ_max − φ > δ_min this is OpenFOAM's ``frictionalPressurePrime``,
        Fr [n x^(n−1)(φ_max − φ) + p xⁿ]/(φ_max − φ)^(p+1), x = φ − φ_min; beyond the cap
        OpenFOAM keeps that formula with the capped denominator, here it is Fr n x^(n−1)/δ_min^p.
        """
        return plain(self._slope(np.asarray(_phi(phi), dtype=float)))

    def _slope(self, phi):
        x = np.maximum(phi - self.phi_min, 0.0)
        gap = self.phi_max - phi
        free = self.froude * (self.n * x ** (self.n - 1.0) * gap + self.p * x**self.n) / np.where(gap > self.delta_min, gap, 1.0) ** (self.p + 1.0)
        capped = self.froude * self.n * x ** (self.n - 1.0) / self.delta_min**self.p
        return np.where(gap > self.delta_min, free, capped)

    def viscosity(self, phi, strain_rate):
        """μ_f [Pa s] (``strain_rate`` = √I_2D [s⁻¹] is used by the Coulomb form only)."""
        pf = np.asarray(self.pressure(phi))
        rate = np.asarray(_rate(strain_rate), dtype=float)
        if self.viscosity_form == "openfoam":
            return plain(self.openfoam_time_scale * pf * self.sin_friction + 0.0 * rate)
        with np.errstate(divide="ignore", invalid="ignore"):
            return plain(np.where(pf > 0, pf * self.sin_friction / (2.0 * rate), 0.0))

    def shear_stress(self, phi, shear_rate):
        """τ_f [Pa] in simple shear: (0.5 s) p_f sin ϕ γ̇ ("openfoam") or p_f sin ϕ sign(γ̇) ("coulomb")."""
        if self.viscosity_form == "coulomb":
            return self._coulomb_stress(phi, shear_rate)
        rate = np.asarray(_shear(shear_rate), dtype=float)
        return plain(self.openfoam_time_scale * np.asarray(self.pressure(phi)) * self.sin_friction * rate)

    def shear_stress_dphi(self, phi, shear_rate):
        """∂τ_f/∂φ [Pa]."""
        if self.viscosity_form == "coulomb":
            return self._coulomb_stress_dphi(phi, shear_rate)
        rate = np.asarray(_shear(shear_rate), dtype=float)
        return plain(self.openfoam_time_scale * np.asarray(self.dpressure_dphi(phi)) * self.sin_friction * rate)

    def shear_stress_drate(self, phi, shear_rate):
        """∂τ_f/∂γ̇ [Pa s]: (0.5 s) p_f sin ϕ ("openfoam"), 0 ("coulomb", γ̇ ≠ 0)."""
        if self.viscosity_form == "coulomb":
            return self._coulomb_stress_drate(phi, shear_rate)
        rate = np.asarray(_shear(shear_rate), dtype=float)
        return plain(self.openfoam_time_scale * np.asarray(self.pressure(phi)) * self.sin_friction + 0.0 * rate)


@dataclass(frozen=True)
class SchaefferFriction(_Coulomb):
    r"""Schaeffer (1987): p_f = A max(φ − φ_min, 0)^10, μ_f = p_f sin ϕ/(2√I_2D).

    OpenFOAM v1912 ``SchaefferFrictionalStress.C``: A = 10²⁴ Pa (its
    ``frictionalPressurePrime`` is 10²⁵ (φ − φ_min)⁹, the derivative) and
    ``nu = 0.5*pf*sin(phi)/(sqrt(I2D) + SMALL)`` for φ > φ_min. MFIX 21.3.2
    ``solids_pressure_mod.f`` ``NEG_H`` (``to_SI*a_ps*max(0, EP_g_blend_end − EP_g)**b_ps``,
    a_ps = 10²⁵ dyn cm⁻² = 10²⁴ Pa, b_ps = 10) and ``calc_mu_s.f`` ``FRICTION_SCHAEFFER``
    (μ_f = P* sin²ϕ/√(4 sin²ϕ I_2D) = P* sin ϕ/(2√I_2D)), φ_min = 1 − EP_g_blend_end (the
    packing). In simple shear τ_f = p_f sin ϕ sign(γ̇).

    Parameters
    ----------
    friction_angle_degrees : float
        ϕ in [0, 90) degrees.
    phi_min : float
        φ_min in [0, 1).
    coefficient : float
        A in (0, inf) [Pa] (10²⁴).
    exponent : float
        The power in [1, 100] (10).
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
        return plain(self._pressure_pair(np.asarray(_phi(phi), dtype=float))[0])

    def dpressure_dphi(self, phi):
        return plain(self._pressure_pair(np.asarray(_phi(phi), dtype=float))[1])

    def _pressure_pair(self, phi):
        """(p_f, dp_f/dφ) at a float array of valid φ, unchecked (the solvers' inner loop)."""
        x = np.maximum(phi - self.phi_min, 0.0)
        return (self.coefficient * x**self.exponent,
                self.coefficient * self.exponent * x ** (self.exponent - 1.0))

    def viscosity(self, phi, strain_rate):
        """μ_f = p_f sin ϕ/(2√I_2D) [Pa s] (0 where p_f = 0)."""
        pf = np.asarray(self.pressure(phi))
        rate = np.asarray(_rate(strain_rate), dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            return plain(np.where(pf > 0, pf * self.sin_friction / (2.0 * rate), 0.0))

    def shear_stress(self, phi, shear_rate):
        """τ_f = p_f sin ϕ sign(γ̇) [Pa] in simple shear."""
        return self._coulomb_stress(phi, shear_rate)

    def shear_stress_dphi(self, phi, shear_rate):
        return self._coulomb_stress_dphi(phi, shear_rate)

    def shear_stress_drate(self, phi, shear_rate):
        return self._coulomb_stress_drate(phi, shear_rate)


FRICTIONAL_MODELS = {"none": NoFriction, "johnson-jackson": JohnsonJacksonFriction, "schaeffer": SchaefferFriction}
