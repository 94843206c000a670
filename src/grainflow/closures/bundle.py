r"""The :class:`Closure` bundle (one sub-model per role) and the registry of named closures."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import InputError
from ..validate import suggest
from . import conductivity as _k, dissipation as _g, frictional as _f, pressure as _p, radial as _r, viscosity as _v
from ._common import PowerOfTheta, dimension as _dimension
from .extended import JenkinsExtendedDissipation
from .garzo_dufty import (
    GarzoDuftyConductivity,
    GarzoDuftyDissipation,
    GarzoDuftyDufour,
    GarzoDuftyPressure,
    GarzoDuftyViscosity,
)
from .haff import HaffConductivity, HaffDissipation, HaffGap, HaffPressure, HaffViscosity

_ROLES = ("pressure", "viscosity", "conductivity", "dissipation", "dufour")


@dataclass(frozen=True)
class ZeroCoefficient(PowerOfTheta):
    r"""A coefficient that is identically zero (the Dufour role of closures without one) [SI]."""

    theta_power = 1.5
    quantity = "dufour coefficient"
    units = "kg m/s^3"

    def _coefficient(self, phi, m, radial):
        return 0.0 * phi


@dataclass(frozen=True)
class Closure:
    r"""A complete kinetic-theory closure: g0, p, μ, κ, μ_φ, Γ and the frictional stress (immutable).

    Every method takes (φ, Θ, material) and returns SI values; ``*_dphi``/``*_dtheta`` are
    the partial derivatives (see :mod:`grainflow.closures._common`). The fluctuation-energy
    balance these enter is (D/2)ρ_pφ DΘ/Dt = −∇·q + τ:∇u − p∇·u − Γ with the heat flux
    q = −κ∇Θ − μ_φ∇φ; :meth:`dufour` is μ_φ, identically zero except for Garzó–Dufty.

    Parameters
    ----------
    radial, pressure_model, viscosity_model, conductivity_model, dissipation_model, frictional
        The sub-models (see :func:`available`).
    dimension : int
        2 (disks) or 3 (spheres); every sub-model with a ``dimension`` must agree, and the
        spheres-only theories (Lun, Gidaspow, …) refuse 2.
    name : str
        The registry name, or "" for a hand-made bundle.
    dufour_model : PowerOfTheta or None
        The φ-gradient heat-flux coefficient μ_φ (None: zero).
    """

    radial: object
    pressure_model: PowerOfTheta
    viscosity_model: PowerOfTheta
    conductivity_model: PowerOfTheta
    dissipation_model: PowerOfTheta
    frictional: object = _f.NoFriction()
    dimension: int = 3
    name: str = ""
    dufour_model: PowerOfTheta | None = None

    def __post_init__(self):
        d = _dimension(self.dimension)
        object.__setattr__(self, "dimension", d)
        if self.dufour_model is None:
            object.__setattr__(self, "dufour_model", ZeroCoefficient())
        if not hasattr(self.radial, "_g0"):
            raise InputError("radial", "a radial distribution of grainflow.closures.radial", self.radial)
        if getattr(self.radial, "dimension", 3) != d:
            allowed = "a disk g0 (Henderson, HaffGap(2))" if d == 2 else "a sphere g0 (not Henderson's disks)"
            raise InputError("radial", f"{allowed} for dimension {d}", type(self.radial).__name__)
        for role in _ROLES:
            model = getattr(self, role + "_model")
            if not isinstance(model, PowerOfTheta):
                raise InputError(role, "a grainflow.closures sub-model", model)
            own = d if isinstance(model, ZeroCoefficient) else getattr(model, "dimension", 3)
            if own != d:
                raise InputError("dimension", f"{own}, the dimension of the {role} model {type(model).__name__}", d)
        if not all(hasattr(self.frictional, a) for a in ("pressure", "dpressure_dphi", "viscosity", "shear_stress")):
            raise InputError("frictional", "a frictional model of grainflow.closures.frictional", self.frictional)

    @property
    def phi_max(self) -> float:
        return self.radial.phi_max

    def g0(self, phi):
        return self.radial.g0(phi)

    def _call(self, role, what, phi, theta, material):
        model = getattr(self, role + "_model")
        return getattr(model, what)(phi, theta, material, self.radial)

    def pressure(self, phi, theta, material):
        """Kinetic + collisional pressure [Pa] (frictional part separate: :meth:`frictional_pressure`)."""
        return self._call("pressure", "value", phi, theta, material)

    def pressure_dphi(self, phi, theta, material):
        return self._call("pressure", "d_dphi", phi, theta, material)

    def pressure_dtheta(self, phi, theta, material):
        return self._call("pressure", "d_dtheta", phi, theta, material)

    def viscosity(self, phi, theta, material):
        """Shear viscosity [Pa s]."""
        return self._call("viscosity", "value", phi, theta, material)

    def viscosity_dphi(self, phi, theta, material):
        return self._call("viscosity", "d_dphi", phi, theta, material)

    def viscosity_dtheta(self, phi, theta, material):
        return self._call("viscosity", "d_dtheta", phi, theta, material)

    def conductivity(self, phi, theta, material):
        """Conductivity of Θ [kg m⁻¹ s⁻¹]."""
        return self._call("conductivity", "value", phi, theta, material)

    def conductivity_dphi(self, phi, theta, material):
        return self._call("conductivity", "d_dphi", phi, theta, material)

    def conductivity_dtheta(self, phi, theta, material):
        return self._call("conductivity", "d_dtheta", phi, theta, material)

    def dufour(self, phi, theta, material):
        """φ-gradient heat-flux coefficient μ_φ, q = −κ∇Θ − μ_φ∇φ [kg m s⁻³] (zero unless Garzó–Dufty)."""
        return self._call("dufour", "value", phi, theta, material)

    def dufour_dphi(self, phi, theta, material):
        return self._call("dufour", "d_dphi", phi, theta, material)

    def dufour_dtheta(self, phi, theta, material):
        return self._call("dufour", "d_dtheta", phi, theta, material)

    def dissipation(self, phi, theta, material):
        """Collisional dissipation [W m⁻³]."""
        return self._call("dissipation", "value", phi, theta, material)

    def dissipation_dphi(self, phi, theta, material):
        return self._call("dissipation", "d_dphi", phi, theta, material)

    def dissipation_dtheta(self, phi, theta, material):
        return self._call("dissipation", "d_dtheta", phi, theta, material)

    def frictional_pressure(self, phi):
        """p_f(φ) [Pa] of the frictional model (see :mod:`grainflow.closures.frictional`)."""
        return self.frictional.pressure(phi)

    def frictional_pressure_dphi(self, phi):
        """dp_f/dφ [Pa]."""
        return self.frictional.dpressure_dphi(phi)

    def frictional_viscosity(self, phi, strain_rate):
        """μ_f [Pa s] at √I_2D = ``strain_rate`` [s⁻¹] (simple shear: |du/dy|/2)."""
        return self.frictional.viscosity(phi, strain_rate)

    def frictional_shear_stress(self, phi, shear_rate):
        """τ_f [Pa] in simple shear at the signed shear rate du/dy [s⁻¹]."""
        return self.frictional.shear_stress(phi, shear_rate)

    def frictional_shear_stress_dphi(self, phi, shear_rate):
        return self.frictional.shear_stress_dphi(phi, shear_rate)

    def frictional_shear_stress_drate(self, phi, shear_rate):
        return self.frictional.shear_stress_drate(phi, shear_rate)


def _spheres(dimension, name):
    if _dimension(dimension) != 3:
        raise InputError("dimension", f"3 for the {name} closure (spheres only)", dimension)


def _lun(dimension=3, alpha=1.6, radial=None, frictional=None):
    _spheres(dimension, "lun")
    return Closure(radial or _r.CarnahanStarling(), _p.LunPressure(), _v.LunViscosity(alpha=alpha),
                   _k.LunConductivity(), _g.LunDissipation(), frictional or _f.NoFriction(), 3, "lun")


def _gidaspow(dimension=3, radial=None, frictional=None):
    _spheres(dimension, "gidaspow")
    return Closure(radial or _r.CarnahanStarling(), _p.LunPressure(), _v.GidaspowViscosity(),
                   _k.GidaspowConductivity(), _g.LunDissipation(), frictional or _f.NoFriction(), 3, "gidaspow")


def _syamlal(dimension=3, radial=None, frictional=None):
    _spheres(dimension, "syamlal")
    return Closure(radial or _r.CarnahanStarling(), _p.SyamlalRogersOBrienPressure(), _v.SyamlalViscosity(),
                   _k.SyamlalConductivity(), _g.LunDissipation(), frictional or _f.NoFriction(), 3, "syamlal")


def _hrenya_sinclair(dimension=3, length=1.0, radial=None, frictional=None):
    _spheres(dimension, "hrenya-sinclair")
    return Closure(radial or _r.CarnahanStarling(), _p.LunPressure(), _v.HrenyaSinclairViscosity(length=length),
                   _k.HrenyaSinclairConductivity(length=length), _g.LunDissipation(), frictional or _f.NoFriction(), 3,
                   "hrenya-sinclair")


def _garzo_dufty(dimension=3, radial=None, frictional=None, dufour_form=None):
    d = _dimension(dimension)
    default = _r.CarnahanStarling() if d == 3 else _r.Henderson()
    return Closure(radial or default, GarzoDuftyPressure(d), GarzoDuftyViscosity(d), GarzoDuftyConductivity(d),
                   GarzoDuftyDissipation(d), frictional or _f.NoFriction(), d, "garzo-dufty",
                   GarzoDuftyDufour(d, dufour_form))


def _extended(dimension=3, alpha=1.6, radial=None, frictional=None):
    _spheres(dimension, "extended")
    return Closure(radial or _r.CarnahanStarling(), _p.LunPressure(), _v.LunViscosity(alpha=alpha),
                   _k.LunConductivity(), JenkinsExtendedDissipation(), frictional or _f.NoFriction(), 3, "extended")


def _haff(dimension=3, t=1.0, q=1.0, r=1.0, b=1.0, cell_packing=None, frictional=None):
    d = _dimension(dimension)
    return Closure(HaffGap(d, cell_packing), HaffPressure(t, d), HaffViscosity(q, d), HaffConductivity(r, d),
                   HaffDissipation(b, d), frictional or _f.NoFriction(), d, "haff")


_REGISTRY = {
    "lun": (_lun, "Lun et al. 1984 (MFIX GT_PDE_LUN): Carnahan–Starling g0, α = 1.6"),
    "gidaspow": (_gidaspow, "Gidaspow 1994 viscosity and conductivity (OpenFOAM), Lun pressure and dissipation"),
    "syamlal": (_syamlal, "Syamlal–Rogers–O'Brien 1993 pressure, viscosity, conductivity (OpenFOAM), Lun dissipation"),
    "hrenya-sinclair": (_hrenya_sinclair, "Hrenya & Sinclair 1997 (OpenFOAM), needs length= the macroscopic length L"),
    "garzo-dufty": (_garzo_dufty, "Garzó & Dufty 1999 with c* (MFIX GT_PDE_GD), dimension 3 (spheres) or 2 (disks)"),
    "extended": (_extended, "Lun closure with Jenkins' extended-kinetic-theory dissipation (SedFoam)"),
    "haff": (_haff, "Haff 1983 [4]-[7] in (φ, Θ) via ν = ν_cell(1 + s/d)^-D; constants t, q, r, b"),
}


def available() -> dict:
    """The registered closures: name -> one-line description."""
    return {name: text for name, (_, text) in _REGISTRY.items()}


def closure(name: str, **options) -> Closure:
    """The closure registered under ``name`` (see :func:`available`), built with ``options``.

    Examples: ``closure("lun")``, ``closure("lun", alpha=1.0)``,
    ``closure("garzo-dufty", dimension=2)``, ``closure("hrenya-sinclair", length=0.05)``,
    ``closure("haff", dimension=2, t=1.2)``, ``closure("gidaspow", radial=SinclairJackson(0.63))``.
    """
    if not isinstance(name, str) or name not in _REGISTRY:
        raise InputError("closure", "one of " + ", ".join(_REGISTRY), name, suggest(str(name), _REGISTRY))
    build = _REGISTRY[name][0]
    try:
        return build(**options)
    except TypeError as exc:  # an option the closure does not take
        raise InputError("options", f"keywords accepted by the {name} closure", sorted(options), str(exc)) from None
