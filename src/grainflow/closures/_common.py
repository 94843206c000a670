r"""What every closure shares: the grain material, the state check and the φ-derivative.

Conventions used throughout :mod:`grainflow.closures`
------------------------------------------------------

* φ is the solid (volume, or for disks area) fraction, Θ the granular temperature per
  degree of freedom [m² s⁻²] (Θ = ⟨C²⟩/D for grains in D dimensions), ρ_p the density of
  the grains' material [kg m⁻³; for disks kg m⁻²], d the grain diameter [m], e the
  grain–grain restitution coefficient, η = (1 + e)/2.
* The fluctuation-energy balance these coefficients enter is the one of MFIX and
  OpenFOAM::

      (D/2) ρ_p φ DΘ/Dt = −∇·q − p ∇·u + τ:∇u − Γ,      q = −κ ∇Θ (− μ_φ ∇φ),

  so κ multiplies ∇Θ (units kg m⁻¹ s⁻¹, i.e. W m⁻¹ per m² s⁻² of Θ), and Γ is the
  collisional dissipation rate per volume [W m⁻³].
* Stresses are Pa (N m⁻¹ for disks), viscosities Pa s: the *dynamic* viscosity of the
  whole stress, τ = 2 μ S. (OpenFOAM returns a "nu" with ρ_p divided out; here it is
  multiplied back, μ = ρ_p ν, as OpenFOAM's ``kineticTheoryModel.C`` does in its stress.)

Derivatives
-----------
Every coefficient is C(φ) Θⁿ with a known power n, so ∂/∂Θ = n C/Θ is analytic. The
φ-derivative is the complex-step derivative Im f(φ + ih)/h with h = 1e-30 (exact to
rounding: no subtraction, no truncation error), because the formulas are written with
operations that accept complex φ; the radial distributions also carry analytic g0′.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InputError
from ..validate import Interval, real, real_array

#: step of the complex-step derivative (any tiny step works: no subtraction cancels)
COMPLEX_STEP = 1e-30

POSITIVE = Interval(0.0, math.inf, lo_open=True, hi_open=True)
NON_NEGATIVE = Interval(0.0, math.inf, hi_open=True)
UNIT = Interval(0.0, 1.0)


@dataclass(frozen=True)
class Material:
    r"""The grains: material density ρ_p, diameter d and restitution e (immutable, validated).

    Parameters
    ----------
    density : float
        ρ_p in (0, inf) [kg m⁻³] (for disks, kg m⁻²: mass per area of a disk).
    diameter : float
        d in (0, inf) [m].
    restitution : float
        e in [0, 1], the grain–grain normal coefficient of restitution.
    """

    density: float
    diameter: float
    restitution: float

    def __post_init__(self):
        object.__setattr__(self, "density", real("density", self.density, POSITIVE))
        object.__setattr__(self, "diameter", real("diameter", self.diameter, POSITIVE))
        object.__setattr__(self, "restitution", real("restitution", self.restitution, UNIT))

    @property
    def eta(self) -> float:
        """η = (1 + e)/2, Lun et al.'s (and MFIX's ``Eta``) restitution parameter."""
        return 0.5 * (1.0 + self.restitution)


def check_material(material) -> Material:
    if not isinstance(material, Material):
        raise InputError("material", "a grainflow.closures.Material", material)
    return material


def number(name: str, value, interval: Interval):
    """A real number or an array of them, each in ``interval`` (float or float ndarray)."""
    if isinstance(value, (np.ndarray, list, tuple)):
        return real_array(name, value, interval)
    return real(name, value, interval)


def solid_fraction(value, phi_max: float = 1.0):
    """φ in [0, φ_max) (InputError naming ``solid_fraction`` otherwise)."""
    return number("solid_fraction", value, Interval(0.0, phi_max, hi_open=True))


def temperature(value):
    """Θ in [0, inf) [m² s⁻²]."""
    return number("granular_temperature", value, NON_NEGATIVE)


def dimension(value) -> int:
    """D = 2 (disks) or 3 (spheres); booleans and other numbers refused."""
    if isinstance(value, (bool, np.bool_)) or value not in (2, 3) or not float(value).is_integer():
        raise InputError("dimension", "2 (disks) or 3 (spheres)", value)
    return int(value)


def complex_step(function, phi):
    """∂f/∂φ at real φ by the complex step: Im f(φ + ih)/h."""
    return np.imag(function(np.asarray(phi, dtype=complex) + 1j * COMPLEX_STEP)) / COMPLEX_STEP


def plain(x):
    """A 0-d result as a Python float, arrays unchanged."""
    x = np.real_if_close(x) if np.iscomplexobj(x) else x
    return float(x) if np.ndim(x) == 0 else np.asarray(x, dtype=float)


class PowerOfTheta:
    r"""Base of a coefficient C(φ) Θⁿ: value, ∂/∂φ (complex step) and ∂/∂Θ (analytic).

    Subclasses set ``theta_power`` (n) and implement ``_coefficient(phi, material, radial)``,
    the Θ-free factor C(φ), with operations that accept complex φ.
    """

    theta_power: float = 1.0
    quantity: str = ""
    units: str = ""

    def _coefficient(self, phi, material, radial):  # pragma: no cover - abstract
        raise NotImplementedError

    def _checked(self, phi, theta, material, radial):
        material = check_material(material)
        phi = solid_fraction(phi, getattr(radial, "phi_max", 1.0))
        theta = temperature(theta)
        return phi, theta, material

    def value(self, phi, theta, material, radial):
        """The quantity at (φ, Θ) for ``material``, g0 from ``radial`` (SI units, see ``units``)."""
        phi, theta, material = self._checked(phi, theta, material, radial)
        return plain(self._coefficient(phi, material, radial) * np.power(theta, self.theta_power))

    def d_dphi(self, phi, theta, material, radial):
        """∂/∂φ at fixed Θ (complex-step derivative, exact to rounding)."""
        phi, theta, material = self._checked(phi, theta, material, radial)
        dc = complex_step(lambda p: self._coefficient(p, material, radial), phi)
        return plain(dc * np.power(theta, self.theta_power))

    def d_dtheta(self, phi, theta, material, radial):
        """∂/∂Θ at fixed φ: n C(φ) Θⁿ⁻¹ (analytic; infinite at Θ = 0 when n < 1)."""
        phi, theta, material = self._checked(phi, theta, material, radial)
        n = self.theta_power
        with np.errstate(divide="ignore"):
            return plain(n * self._coefficient(phi, material, radial) * np.power(theta, n - 1.0))
