r"""Physical units: a channel of real grains in, wall pressure, profiles and discharge in SI out.

Inputs are quantities with units (pint strings such as ``"1 mm"``, ``"2500 kg/m^3"``
or pint Quantities); units are checked, never assumed: a length given as a bare
number, or in kilograms, is an error naming the parameter.

From them (grain diameter d, channel width h, grain material density ρ_s, grain–grain
restitution ε, wall restitution e_w, gravity g, and either the free space ΔH or the
mean solid fraction ν̄ with a maximum packing fraction ν_max):

* δ = d/h and γ = b(1 − ε²) ([2] of the paper; b = 1 by default);
* the bulk density of the model, ρ = m/(s + d)³ → ν_max ρ_s for s ≪ d: the pressure,
  stresses and discharge scales use ρ = ν_max ρ_s;
* the solid fraction ν = ν_max (1 + s/d)⁻³ (the model's own density law), so its channel
  mean is ν̄ = ν_max ∫(1 + s/d)⁻³ dY = ν_max (1 − (3/δ)∫S dY + O((s/d)²)) = ν_max (1 − ΔH):
  **ΔH = 1 − ν̄/ν_max** to first order in s/d (with [15] as corrected in docs/model.md).
  The neglected term is 6∫(s/d)² dY, i.e. a relative error of about 2 s/d in ΔH;
  every solution reports the solid fraction the profile actually has, so the error
  is measured, not guessed.

Outputs: wall pressure p = P0 ρ g h and wall shear stress Σ0 ρ g h (Pa); thermal and
flow velocity v̄ = V√(gh), u = U√(gh) (m/s); granular temperature T = v̄²/3 (m²/s², taking
v̄ as the rms fluctuation speed: one third per component); solid fraction ν(y); discharge
per unit channel depth Q = ρ_s ∫ν u dy (kg s⁻¹ m⁻¹); mean velocity ∫u dy/h; shear-band
thickness in m and in grain diameters.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .errors import InputError
from .problem import ChannelProblem, check_parameter
from .solution import ChannelSolution, solve_steady
from .validate import Interval, real, to_float


@lru_cache(maxsize=1)
def registry():
    """The shared pint UnitRegistry."""
    import pint

    return pint.UnitRegistry()


def quantity(name: str, value, dimension: str, example: str, what: str):
    """``value`` as a pint Quantity of ``dimension`` (e.g. '[length]'); InputError naming ``name`` otherwise."""
    import pint

    ureg = registry()
    allowed = f"a quantity with units of {what} (e.g. '{example}')"
    if not isinstance(value, (str, ureg.Quantity)) or (isinstance(value, str) and not value.isascii()):
        raise InputError(name, allowed, value)  # a bare number, a boolean, full-width digits: no units to read
    try:
        q = value if isinstance(value, ureg.Quantity) else ureg.Quantity(value.strip())
        float(q.magnitude)
    except (pint.errors.PintError, ValueError, TypeError, AttributeError, SyntaxError, KeyError, OverflowError):
        raise InputError(name, allowed, value) from None
    if q.dimensionless and dimension != "[]":
        raise InputError(name, allowed, value, "units are missing")
    if not q.check(dimension):
        raise InputError(name, allowed, value, f"it has units of {q.dimensionality}")
    mag = float(q.to_base_units().magnitude)
    if not math.isfinite(mag) or mag <= 0:
        raise InputError(name, allowed.replace("a quantity", "a positive finite quantity"), value)
    return q


def _number(name, value) -> float:
    """A dimensionless input: a number by the rules of :mod:`grainflow.validate`, or a dimensionless pint Quantity."""
    ureg = registry()
    if isinstance(value, ureg.Quantity):
        if not value.dimensionless:
            raise InputError(name, "a dimensionless number", value, f"it has units of {value.dimensionality}")
        value = float(value.to("dimensionless").magnitude)
    v = to_float(name, value, "a finite dimensionless number")
    if not math.isfinite(v):
        raise InputError(name, "a finite dimensionless number", value)
    return v


@dataclass(frozen=True, kw_only=True)
class PhysicalChannel:
    r"""A vertical channel of real grains, in SI quantities (immutable, validated).

    Parameters
    ----------
    grain_diameter, channel_width : str or Quantity
        d and h (lengths), d < h.
    grain_density : str or Quantity
        Material density ρ_s of the grains (mass / volume).
    restitution : float
        Grain–grain normal restitution ε in [0, 1]; γ = b(1 − ε²).
    wall_restitution : float
        Grain–wall restitution e_w in [0, 1].
    free_space : float, optional
        ΔH = Δh/h; give it or ``solid_fraction``.
    solid_fraction : float, optional
        Mean solid fraction ν̄ in (0, ν_max): ΔH = 1 − ν̄/ν_max (first order in s/d).
    max_packing : float
        ν_max, the solid fraction at s = 0 (default π/6, the cubic cell of the model's
        density law ρ = m/(s + d)³).
    gravity : str or Quantity
        g (acceleration), default 9.81 m/s².
    b, t, q, r, a : float
        Model constants (γ = b(1 − ε²); the others as in ChannelProblem).
    slip_length : float
        Slip length of the walls in grain diameters, u = c du/dy (0: no slip), as in ChannelProblem.
    wall_restitution_right, a_right, slip_length_right : float, optional
        The wall at y = h, when it differs from the wall at y = 0.

    Every dimensionless value goes through the same checks as :class:`ChannelProblem`'s
    (:mod:`grainflow.validate`); a range the channel breaks in its dimensionless form (δ = d/h,
    γ, ΔH) is reported under the physical input that sets it.
    """

    grain_diameter: object
    channel_width: object
    grain_density: object
    restitution: float
    wall_restitution: float
    free_space: float | None = None
    solid_fraction: float | None = None
    max_packing: float = math.pi / 6
    gravity: object = "9.81 m/s^2"
    b: float = 1.0
    t: float = 1.0
    q: float = 1.0
    r: float = 1.0
    a: float = 1.0
    slip_length: float = 0.0
    wall_restitution_right: float | None = None
    a_right: float | None = None
    slip_length_right: float | None = None

    def __post_init__(self):
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731 (frozen dataclass)
        set_("grain_diameter", quantity("grain_diameter", self.grain_diameter, "[length]", "1 mm", "length"))
        set_("channel_width", quantity("channel_width", self.channel_width, "[length]", "5 cm", "length"))
        set_("grain_density", quantity("grain_density", self.grain_density, "[mass] / [length] ** 3", "2500 kg/m^3",
                                       "mass per volume"))
        set_("gravity", quantity("gravity", self.gravity, "[length] / [time] ** 2", "9.81 m/s^2", "acceleration"))
        set_("restitution", real("restitution", _number("restitution", self.restitution), Interval(0.0, 1.0)))
        set_("max_packing", real("max_packing", _number("max_packing", self.max_packing),
                                 Interval(0.0, 0.75, lo_open=True)))
        if (self.free_space is None) == (self.solid_fraction is None):
            raise InputError("free_space/solid_fraction", "one of the two (not both, not neither)",
                             (self.free_space, self.solid_fraction))
        if self.solid_fraction is not None:
            nmax = self.max_packing
            set_("solid_fraction", real("solid_fraction", _number("solid_fraction", self.solid_fraction),
                                        Interval(0.0, nmax, lo_open=True, hi_open=True)))
        else:
            set_("free_space", check_parameter("free_space", _number("free_space", self.free_space)))
        set_("b", real("b", _number("b", self.b), Interval(1e-4, 1e4)))
        for name in ("wall_restitution", "t", "q", "r", "a", "slip_length"):
            set_(name, check_parameter(name, _number(name, getattr(self, name))))
        for name in ("wall_restitution_right", "a_right", "slip_length_right"):
            v = getattr(self, name)
            set_(name, None if v is None else check_parameter(name, _number(name, v)))
        d, h = self.grain_diameter.to("m").magnitude, self.channel_width.to("m").magnitude
        if not d < h:
            raise InputError("grain_diameter", "smaller than channel_width", f"{self.grain_diameter:~}")
        try:
            self.problem  # the dimensionless problem: ranges of delta, gamma and Delta H, the walls together
        except InputError as exc:
            raise self._physical_error(exc) from None

    def _physical_error(self, exc: InputError) -> InputError:
        """An error of the dimensionless problem under the physical input behind it."""
        from .problem import PARAMETERS

        if exc.parameter == "delta":
            lo, hi = PARAMETERS["delta"].interval.lo, 1.0
            return InputError("channel_width", f"between {1 / hi:g} and {1 / lo:g} grain diameters (d/h in "
                              f"{PARAMETERS['delta'].allowed})", f"{self.channel_width:~}",
                              f"d/h = {exc.value:.3g} with grain_diameter = {self.grain_diameter:~}")
        if exc.parameter == "gamma":
            return InputError("restitution", f"such that gamma = b (1 - eps^2) is in {PARAMETERS['gamma'].allowed}",
                              self.restitution, f"gamma = {exc.value:.3g} with b = {self.b:g}")
        if exc.parameter == "free_space" and self.solid_fraction is not None:
            return InputError("solid_fraction", f"such that Delta H = 1 - nu/nu_max is in "
                              f"{PARAMETERS['free_space'].allowed}", self.solid_fraction,
                              f"Delta H = {exc.value:.3g} with max_packing = {self.max_packing:.6g}")
        return exc

    @property
    def delta(self) -> float:
        """δ = d/h."""
        return float((self.grain_diameter / self.channel_width).to("dimensionless").magnitude)

    @property
    def gamma(self) -> float:
        """γ = b(1 − ε²)."""
        return self.b * (1.0 - self.restitution**2)

    @property
    def free_space_parameter(self) -> float:
        """ΔH, given or from the solid fraction: 1 − ν̄/ν_max."""
        return self.free_space if self.free_space is not None else 1.0 - self.solid_fraction / self.max_packing

    @property
    def problem(self) -> ChannelProblem:
        """The dimensionless :class:`ChannelProblem` of this channel."""
        return ChannelProblem(gamma=self.gamma, delta=self.delta, free_space=self.free_space_parameter,
                              wall_restitution=self.wall_restitution, t=self.t, q=self.q, r=self.r, a=self.a,
                              slip_length=self.slip_length, wall_restitution_right=self.wall_restitution_right,
                              a_right=self.a_right, slip_length_right=self.slip_length_right)

    @property
    def bulk_density(self):
        """ρ = ν_max ρ_s, the model's density scale."""
        return self.max_packing * self.grain_density


@dataclass(frozen=True, eq=False)
class PhysicalSolution:
    """SI view of a :class:`ChannelSolution`: quantities (pint) and profiles on ``y`` (m)."""

    channel: PhysicalChannel
    solution: ChannelSolution
    quantities: dict
    profiles: dict

    def __getattr__(self, name):
        d = self.__dict__
        for key in ("quantities", "profiles"):
            if name in d.get(key, {}):
                return d[key][name]
        raise AttributeError(name)

    def to_dict(self) -> dict:
        """Magnitudes with a ``units`` map (Pa, m/s, m^2/s^2, kg/s/m, mm, m); JSON-ready."""
        def clean(x):
            x = float(x)
            return x if math.isfinite(x) else None

        out = {"units": {}, "dimensionless": self.solution.problem.to_dict()}
        for k, q in {**self.quantities, **self.profiles}.items():
            mag = np.asarray(getattr(q, "magnitude", q), dtype=float)
            out[k] = clean(mag) if mag.ndim == 0 else [clean(v) for v in mag]
            out["units"][k] = (f"{q.units:~}" or "1") if hasattr(q, "units") else "1"
        out["warnings"] = list(self.solution.warnings)
        return out

    def to_csv(self, path) -> None:
        r"""Profiles in SI as CSV columns with their units in the header (``y [m]``, ``flow_velocity [m / s]``, ...).

        Leading comment lines say how the file was made: ``# parameter <name> = <value>`` for
        every input of the channel (quantities with their units, e.g. ``0.05 m``) and the
        method; ``# model <name> = <value>`` for the dimensionless problem they give (γ, δ,
        ΔH, both walls); then the quantities as ``# <name> = <value> <unit>``. ``grainflow fit``
        reads the file as it is: the recorded channel gives the start values and the scale
        (h, g) that converts the profiles to the model's variables. ``pandas.read_csv(path,
        comment="#")`` reads the profiles.
        """
        import csv
        import dataclasses

        def text(v):
            if v is None:
                return "none"
            if hasattr(v, "units"):  # a pint Quantity: exact magnitude and its unit (none if dimensionless)
                return f"{float(v.magnitude)!r} {v.units:~}".rstrip()
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                return str(v)
            return repr(float(v))

        p = self.solution.problem
        model = {f.name: getattr(p, f.name) for f in dataclasses.fields(p)}
        model.update(wall_restitution_right=p.restitution_right, a_right=p.a_right_wall, slip_length_right=p.slip_right)
        d = self.to_dict()
        names = list(self.profiles)
        with open(path, "w", newline="") as fh:
            fh.write("# grainflow steady channel in SI: the profiles across the channel, y from the wall y = 0\n")
            for f in dataclasses.fields(self.channel):
                fh.write(f"# parameter {f.name} = {text(getattr(self.channel, f.name))}\n")
            fh.write(f"# parameter method = {self.solution.method}\n")
            for k, v in model.items():
                fh.write(f"# model {k} = {text(v)}\n")
            for k, q in self.quantities.items():
                fh.write(f"# {k} = {text(q)}\n")
            w = csv.writer(fh)
            w.writerow([f"{n} [{d['units'][n]}]" for n in names])
            for row in zip(*(np.asarray(self.profiles[n].magnitude) for n in names)):
                w.writerow([repr(float(x)) for x in row])

    def summary(self) -> str:
        c = self.channel
        p = c.problem
        walls = f"e_w = {c.wall_restitution:g}" + ("" if p.symmetric else
                                                   f" / {p.restitution_right:g} (wall at y = h)")
        if p.slip_length or p.slip_right:
            walls += f", slip {p.slip_length:g} d" + ("" if p.slip_right == p.slip_length else f" / {p.slip_right:g} d")
        lines = [f"grainflow channel in SI: d = {c.grain_diameter:~P}, h = {c.channel_width:~P}, "
                 f"rho_s = {c.grain_density:~P}, eps = {c.restitution:g}, {walls} "
                 f"(delta = {c.delta:.6g}, gamma = {c.gamma:.6g}, Delta H = {c.free_space_parameter:.6g})"]
        width = max(len(k) for k in self.quantities)
        for k, q in self.quantities.items():
            lines.append(f"  {k:{width}s}  {float(q.magnitude):>13.6g} {q.units:~P}")
        lines += [f"  WARNING: {w}" for w in self.solution.warnings]
        return "\n".join(lines)


def solve_si(channel: PhysicalChannel | None = None, *, n_points=201, method="fast", plug_threshold=0.01,
             **params) -> PhysicalSolution:
    """Solve a channel given in physical units (a :class:`PhysicalChannel` or its parameters).

    Equal or unequal walls, with or without slip; quantities ending in ``_right`` belong to
    the wall at y = h (the others to the wall at y = 0).
    """
    if channel is not None and not isinstance(channel, PhysicalChannel):
        raise InputError("channel", "a grainflow.units.PhysicalChannel", type(channel).__name__)
    ch = channel if channel is not None else PhysicalChannel(**params)
    sol = solve_steady(ch.problem, method=method, n_points=n_points, plug_threshold=plug_threshold)
    ureg = registry()
    g = ch.gravity.to("m/s^2")
    h = ch.channel_width.to("m")
    d = ch.grain_diameter.to("m")
    rho = ch.bulk_density.to("kg/m^3")
    vscale = (g * h) ** 0.5
    pscale = (rho * g * h).to("Pa")
    y = sol.y * h
    nu = ch.max_packing * (1.0 + sol.gap_over_diameter) ** -3
    v = sol.thermal_velocity * vscale
    u = sol.flow_velocity * vscale
    # discharge and mean solid fraction on a fine grid (Simpson), independent of the output grid
    yf = np.linspace(0.0, 1.0, 4001)
    e = sol.evaluate(yf)
    nuf = ch.max_packing * (1.0 + e["gap"] / ch.delta) ** -3
    from scipy.integrate import simpson

    mean_nu = float(simpson(nuf, x=yf))
    discharge = (ch.grain_density * simpson(nuf * e["flow_velocity"], x=yf) * vscale * h).to("kg/s/m")
    s = sol.scalars
    # the walls carry the weight of the grains: rho_s nu_bar g h per unit wall area, with the mean solid
    # fraction as given (exact by the force balance). The model's own momentum balance uses its leading-order
    # density nu_max rho_s, heavier by the factor nu_max / nu_bar = 1/(1 - Delta H): an O(Delta H) difference
    nu_given = ch.solid_fraction if ch.solid_fraction is not None else ch.max_packing * (1 - ch.free_space)
    wscale = (ch.grain_density * nu_given * g * h).to("Pa")
    quantities = {
        "wall_pressure": s["pressure"] * pscale,
        "wall_shear_stress": s["zero_stress_position"] * wscale,
        "wall_shear_stress_right": (1.0 - s["zero_stress_position"]) * wscale,
        "wall_thermal_velocity": s["wall_thermal_velocity"] * vscale,
        "wall_thermal_velocity_right": s["wall_thermal_velocity_right"] * vscale,
        "center_flow_velocity": s["center_flow_velocity"] * vscale,
        "max_flow_velocity": s["max_flow_velocity"] * vscale,
        "mean_flow_velocity": s["mean_flow_velocity"] * vscale,
        "wall_slip_velocity": s["wall_slip_velocity"] * vscale,
        "wall_slip_velocity_right": s["wall_slip_velocity_right"] * vscale,
        "discharge_per_depth": discharge,
        "wall_granular_temperature": (s["wall_thermal_velocity"] * vscale) ** 2 / 3,
        "shear_band_thickness": (s["shear_band_thickness"] * h).to("mm"),
        "shear_band_thickness_right": (s["shear_band_thickness_right"] * h).to("mm"),
        "shear_band_thickness_grains": s["shear_band_thickness_grains"] * ureg.dimensionless,
        "zero_stress_position": (s["zero_stress_position"] * h).to("mm"),
        "plug_width": (s["plug_fraction"] * h).to("mm"),
        "damping_length": (s["damping_length"] * h).to("mm") if math.isfinite(s["damping_length"]) else math.inf * ureg.mm,
        "mean_solid_fraction": mean_nu * ureg.dimensionless,
        "solid_fraction_first_order_error": (mean_nu - nu_given) * ureg.dimensionless,
        "max_gap_over_diameter": s["max_gap_over_diameter"] * ureg.dimensionless,
        "grain_diameter": d.to("mm"),
    }
    profiles = {
        "y": y.to("m"),
        "thermal_velocity": v.to("m/s"),
        "flow_velocity": u.to("m/s"),
        "granular_temperature": (v**2 / 3).to("m^2/s^2"),
        "solid_fraction": nu * ureg.dimensionless,
        "gap": (sol.gap_over_diameter * d).to("m"),
    }
    return PhysicalSolution(channel=ch, solution=sol, quantities=quantities, profiles=profiles)
