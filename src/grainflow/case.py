r"""Case files: one TOML file holds a whole case; ``section.key=value`` arguments override it.

The schema below is the single description of every key: its default, what it means,
and (through :class:`~grainflow.problem.ChannelProblem` and
:class:`~grainflow.units.PhysicalChannel`) its validation. ``grainflow init`` writes
it out as an annotated default case; ``grainflow run case.toml`` reads one back.
Unknown sections and keys are errors naming them.

A case is dimensionless (``[channel]``) unless ``[si] enabled = true``: then the
grains and the channel are given in physical units, γ, δ and ΔH follow from them
(``channel.gamma``, ``delta`` and ``free_space`` are not used) and ``[channel]``
supplies only the model constants. Channel and wall values may be lists or ranges
(``"1e-3:1:20:log"``): the case is then a parameter sweep (``grainflow sweep``).

``[closure] name`` switches the model: unset (the default), the case is Haff's model,
solved exactly by the eigen-solver as above; a closure of :func:`grainflow.closures.available`
(``"lun"``, ``"garzo-dufty"``, …) makes it the general kinetic-theory channel of
:mod:`grainflow.steady.kinetic`, which takes the channel in physical units (``[si]``,
``solid_fraction``), its g0 and frictional stress from ``[closure]`` and each wall's law
from ``law`` in ``[wall]`` / ``[wall_right]``. Keys that the chosen model does not use are
errors naming them and why (:meth:`Case.refuse_unused`).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from .dem.channel import DEFAULT_FIT, DemChannel, DemNumerics
from .errors import InputError

# ---- the keys of a kinetic-theory closure, from the registries of grainflow.closures ----------------------
#: what an option of a closure, or a field of a radial or frictional model, is (the registries give the names)
_FIELD_TEXT = {
    "alpha": "alpha of the Lun viscosity",
    "length": "macroscopic length L, with units (e.g. '5 cm')",
    "dufour_form": "form of the phi-gradient heat flux: mfix (the default for spheres) or log-derivative (the default, "
                   "and the only form, for disks)",
    "phi_max": "the frictional model's packing phi_max (keep it near the g0's max_packing)",
    "constants": "constants: mfix or paper",
    "phi_freeze": "freezing solid fraction",
    "froude": "frictional pressure constant Fr [Pa]",
    "n": "exponent n of max(phi - phi_min, 0)^n",
    "p": "exponent p of max(phi_max - phi, delta_min)^-p",
    "friction_angle_degrees": "internal friction angle in degrees, in [0, 90)",
    "phi_min": "solid fraction where the frictional stress starts",
    "delta_min": "smallest phi_max - phi of the frictional pressure (OpenFOAM's alphaDeltaMin)",
    "viscosity_form": "frictional viscosity: openfoam (linear in the shear rate, (0.5 s) p_f sin(angle)) or coulomb "
                      "(a yield stress p_f sin(angle))",
    "openfoam_time_scale": "time scale of the linear frictional viscosity [s]",
    "coefficient": "frictional pressure constant A [Pa]",
    "exponent": "exponent of max(phi - phi_min, 0)",
}
#: options of the closures' builders that are not [closure] keys: Haff's closure takes the model's constants
_HAFF_FROM = {"t": "channel.t", "q": "channel.q", "r": "channel.r", "b": "si.b", "cell_packing": "closure.max_packing"}
#: closure options that are lengths: quantities with units, like the lengths of [si]
_LENGTH_OPTIONS = ("length",)
#: [wall] / [wall_right] key -> the keyword of the wall laws (grainflow.closures.wall_law)
_WALL_ARG = {"restitution": "wall_restitution", "a": "a", "slip_length": "slip_length_grains",
             "specularity": "specularity", "friction": "wall_friction",
             "specularity_at_zero_slip": "specularity_at_zero_slip", "packing": "packing"}
#: the wall keys of the kinetic wall laws (Haff's model has restitution, a and slip_length)
KINETIC_WALL_KEYS = ("law", "specularity", "friction", "specularity_at_zero_slip", "packing")


def _closure_builders() -> dict:
    """name -> the function that builds the closure registered under it."""
    from .closures import bundle

    return {name: entry[0] for name, entry in bundle._REGISTRY.items()}


@functools.cache
def _closure_options() -> dict:
    """name -> {option: default} of each registered closure (its keywords but dimension, radial, frictional)."""
    import inspect

    return {name: {p.name: p.default for p in inspect.signature(build).parameters.values()
                   if p.name not in ("dimension", "radial", "frictional")}
            for name, build in _closure_builders().items()}


def _fields(cls) -> dict:
    """The dataclass fields of ``cls`` and their defaults."""
    return {f.name: f.default for f in dataclasses.fields(cls)}


def _radial_key(field: str) -> str:
    return "max_packing" if field == "phi_max" else f"radial_{field}"


def _frictional_key(field: str) -> str:
    return "friction_angle" if field == "friction_angle_degrees" else f"frictional_{field}"


def _radial_models() -> dict:
    from .closures.radial import RADIAL_MODELS

    return RADIAL_MODELS


def _frictional_models() -> dict:
    from .closures.frictional import FRICTIONAL_MODELS

    return FRICTIONAL_MODELS


def _fmt(v, field="") -> str:
    if field in _LENGTH_OPTIONS:
        return f"'{v:g} m'"
    return repr(v) if isinstance(v, str) else f"{v:g}" if isinstance(v, float) else str(v)


def _users(models: dict, field: str) -> str:
    """'a 0.5, b 0.62': the models with ``field`` and their defaults."""
    return ", ".join(name if fields[field] is None else f"{name} {_fmt(fields[field], field)}"
                     for name, fields in models.items() if field in fields)


@functools.cache
def _law_keys(law: str) -> tuple:
    """The [wall] keys the wall law ``law`` takes (probed through the registry with its defaults)."""
    from .closures.walls import WALL_LAWS, wall_law

    defaults = _fields(WALL_LAWS[law])
    out = []
    for key, arg in _WALL_ARG.items():
        if arg not in defaults:
            continue
        try:
            wall_law(law, **{arg: defaults[arg]})
        except InputError:
            continue
        out.append(key)
    return tuple(out)


def _closure_section() -> dict:
    """The keys of [closure]: the closure, its options, its g0 and its frictional stress (all unset by default)."""
    from .closures import available

    options = _closure_options()
    keys = {"name": (None, (f"kinetic-theory closure: {', '.join(available())} (unset: Haff's model, solved "
                            "exactly by the eigen-solver)")),
            "dimension": (None, "2 (disks) or 3 (spheres, the default); the spheres-only closures refuse 2")}
    seen = {}
    for name in available():
        for opt, default in options[name].items():
            if opt not in _HAFF_FROM:
                seen.setdefault(opt, {})[name] = {opt: default}
    for opt, users in seen.items():
        keys[opt] = (None, f"{_FIELD_TEXT.get(opt, opt)} (closure and default: {_users(users, opt)})")
    radial = {name: _fields(cls) for name, cls in _radial_models().items()}
    keys["radial"] = (None, f"g0 at contact: {', '.join(radial)} (default: the closure's own)")
    keys["max_packing"] = (None, ("g0's phi_max, where it diverges (carnahan-starling and henderson: the cap of phi, "
                                 "their pole is 1); the haff closure: its cell packing nu_cell (default: "
                                 f"si.max_packing where it is not its default, else the model's: {_users(radial, 'phi_max')})"))
    for field in dict.fromkeys(f for fields in radial.values() for f in fields if f != "phi_max"):
        keys[_radial_key(field)] = (None, f"g0's {_FIELD_TEXT.get(field, field)} (default: {_users(radial, field)})")
    friction = {name: _fields(cls) for name, cls in _frictional_models().items()}
    keys["frictional"] = (None, f"frictional (enduring-contact) stress: {', '.join(friction)} (default none)")
    for field in dict.fromkeys(f for fields in friction.values() for f in fields):
        keys[_frictional_key(field)] = (None, (f"{_FIELD_TEXT.get(field, field)} (default: "
                                              f"{_users(friction, field)})"))
    from .dense.case import closure_keys as _dense_keys

    keys["name"] = (None, keys["name"][1].replace(" (unset:", "; the dense rheologies mu-i, nonlocal (unset:"))
    keys.update(_dense_keys())
    return keys


def _wall_keys(side: str) -> dict:
    """The kinetic wall-law keys of [wall] (side "") or [wall_right] (side "right")."""
    from .closures.walls import WALL_LAWS, available_wall_laws

    def users(key):
        arg = _WALL_ARG[key]
        return _users({law: {key: _fields(WALL_LAWS[law])[arg]} for law in available_wall_laws()
                       if key in _law_keys(law)}, key)

    if side:
        return {"law": (None, "wall law of the wall at Y = 1, if it differs (default: as [wall])"),
                **{k: (None, f"{k} of the wall at Y = 1") for k in KINETIC_WALL_KEYS[1:]}}
    return {
        "law": (None, (f"wall law with a kinetic closure: {', '.join(available_wall_laws())} (default: haff, or hui where "
                      "slip_length > 0, with the haff closure; johnson-jackson with the others); Haff's model has its "
                      "own wall: restitution, a, slip_length")),
        "specularity": (None, f"specularity coefficient phi' in [0, 1] (law and default: {users('specularity')})"),
        "friction": (None, f"wall friction coefficient mu_w = tan phi_w, > 0 (law and default: {users('friction')})"),
        "specularity_at_zero_slip": (None, ("specularity phi'_0 at zero slip, in (0, 1] (law and default: "
                                           f"{users('specularity_at_zero_slip')}: MFIX's fit of the wall friction)")),
        "packing": (None, ("phi_max of the wall law's phi/phi_max factor, in (0, 1] (law and default: "
                          f"{users('packing')}: the g0's max_packing)")),
    }

#: defaults of the [dem] section: those of the DEM's own problem and numerics objects
_DEM = {f.name: f.default for cls in (DemChannel, DemNumerics) for f in dataclasses.fields(cls)
        if f.default is not dataclasses.MISSING}

#: section -> key -> (default, description); None: not set
SCHEMA = {
    "closure": _closure_section(),
    "channel": {
        "gamma": (0.1, "inelasticity gamma = b (1 - eps^2), >= 0 (not used when si.enabled = true)"),
        "delta": (0.01, "grain diameter / channel width d/h, in (0, 1) (not used when si.enabled = true)"),
        "free_space": (0.1, "free space Delta H = Delta h / h, in (0, 1) (not used when si.enabled = true)"),
        "t": (1.0, "pressure constant t of [4]"),
        "q": (1.0, "viscosity constant q of [5]"),
        "r": (1.0, "conductivity constant r of [6]"),
    },
    "wall": {
        "restitution": (0.69, "grain-wall restitution e_w of the wall at Y = 0 (and of both walls by default)"),
        "a": (1.0, "wall-loss constant a of [12]"),
        "slip_length": (0.0, ("slip length in grain diameters, u = c du/dy (0: no slip; q (2 - f)/(2 f) for a diffuse "
                             "fraction f)")),
        **_wall_keys(""),
    },
    "wall_right": {
        "restitution": (None, "the wall at Y = 1, if it differs (default: as [wall])"),
        "a": (None, "wall-loss constant of the wall at Y = 1"),
        "slip_length": (None, "slip length of the wall at Y = 1"),
        **_wall_keys("right"),
    },
    "si": {
        "enabled": (False, "true: give the channel in physical units below instead of gamma, delta, free_space"),
        "grain_diameter": ("1 mm", "grain diameter with units"),
        "channel_width": ("5 cm", "channel width with units"),
        "grain_density": ("2500 kg/m^3", "grain material density with units"),
        "restitution": (0.9, "grain-grain restitution eps; gamma = b (1 - eps^2)"),
        "b": (1.0, "constant b of gamma = b (1 - eps^2)"),
        "solid_fraction": (0.47, "mean solid fraction; Delta H = 1 - solid_fraction / max_packing"),
        "free_space": (None, "or the free space Delta H itself (then solid_fraction is not used)"),
        "max_packing": (math.pi / 6, "maximum solid fraction (default pi/6, the model's cubic cell)"),
        "gravity": ("9.81 m/s^2", "gravity with units"),
    },
    "numerics": {
        "method": ("fast", "steady method: fast, magnus or shooting"),
        "points": (201, "output grid points across the channel"),
        "plug_threshold": (0.01, "plug where V < plug_threshold * max V"),
        "chunk_size": (20000, "points per chunk of a sweep"),
        "intervals": (None, ("Chebyshev intervals n of a kinetic closure's solver (n + 1 points, refined where the "
                            "profiles need more), in [8, 1024] (default 64)")),
    },
    "transient": {
        "enabled": (False, "true: `grainflow run` integrates in time (docs/model.md, Transient flow) instead of solving the steady state"),
        "t_end": (1000.0, "last time, in units sqrt(h/g) (the run stops earlier at the steady state)"),
        "initial": ("rest", "rest (U = 0, uniform V) or steady (the steady solver's state)"),
        "initial_thermal_velocity": (None, "uniform V of a start from rest, units sqrt(gh) (default: the V of the steady pressure)"),
        "points": (None, "Chebyshev intervals, even, in [8, 512] (default: about 8 per Airy length of the band)"),
        "rtol": (1e-4, "local error tolerance of the time steps"),
        "output_times": (None, "snapshot times: a list or range 'start:stop:num[:log]' (default: 0 and 60 log-spaced)"),
        "stop_at_steady": (True, "stop when the profiles change by less than 1e-10 per unit time"),
        "out": ("transient", "output folder: transient.nc, transient.png, the animation, checkpoint.npz, case.toml"),
        "animation": ("gif", "gif, mp4 (needs ffmpeg) or none"),
        "checkpoint_every": (30.0, "seconds of wall time between checkpoints (also written at every snapshot)"),
    },
    "dem": {
        "dimension": (_DEM["dimension"], "2: disks (fast default) or 3: a slab of spheres periodic in depth (`grainflow dem`)"),
        "length": (_DEM["length"], "periodic length along the flow, in grain diameters"),
        "depth": (_DEM["depth"], "slab depth of a 3D run, in grain diameters"),
        "wall_gap": (_DEM["wall_gap"], "gap between neighbouring frozen wall grains, in grain diameters, in [0, 0.9] (roughness)"),
        "friction": (_DEM["friction"], "Coulomb friction coefficient of the contacts (0: frictionless)"),
        "solid_fraction": (None, ("mean solid fraction of the DEM (default: nu_cell (1 - D Delta H / 3), nu_cell = pi/4 "
                                 "for disks (D = 2), pi/6 for spheres (D = 3), the model's density law; "
                                 "si.solid_fraction for a 3D si case); when given, the model's Delta H follows "
                                 "from it, (3/D) (1 - solid_fraction / nu_cell)")),
        "stiffness": (_DEM["stiffness"], "Hookean normal stiffness k_n in m g / d"),
        "steps_per_contact": (_DEM["steps_per_contact"], "time steps per binary contact"),
        "initial_temperature": (_DEM["initial_temperature"], "hot start: granular temperature per component, units g d"),
        "seed": (_DEM["seed"], "random seed of the start"),
        "t_max": (_DEM["t_max"], "longest development time before the run is called unsteady, units sqrt(d/g)"),
        "segment": (_DEM["segment"], "simulated time between restart files and steady-state checks, a whole number of block_time, units sqrt(d/g)"),
        "window": (_DEM["window"], "steady-state window, units sqrt(d/g)"),
        "drift_tolerance": (_DEM["drift_tolerance"], "steady: mean velocity drifts less than this fraction over the window"),
        "balance_tolerance": (_DEM["balance_tolerance"], "steady: wall shear force = weight within this fraction over the window"),
        "average_time": (_DEM["average_time"], "averaging time after the steady state is found, units sqrt(d/g)"),
        "block_time": (_DEM["block_time"], "averaging block length (error bars), units sqrt(d/g)"),
        "sample_interval": (_DEM["sample_interval"], "time between samples, units sqrt(d/g)"),
        "bin_width": (_DEM["bin_width"], "bin width across the channel, grain diameters"),
        "np": (_DEM["mpi_ranks"], "MPI ranks per run"),
        "fit": (",".join(DEFAULT_FIT), "model constants fitted to the DEM profiles (comma-separated, or none)"),
        "closures": (None, ("kinetic-theory closures beside the DEM, the same grains and no fitting: comma-separated "
                            "names of grainflow.closures.available(), or all (default: none); kinetic.md, "
                            "summary.txt and compare.png")),
        "specularity": (None, "Johnson-Jackson specularity of both walls for dem.closures, in [0, 1] (default 0.5)"),
        "out": ("dem.out", "output folder: dem.nc, profiles.csv, compare.png, series.png, table.csv, LAMMPS files"),
    },
    "output": {
        "format": ("summary", "summary, json or csv (a sweep writes NetCDF)"),
        "path": ("", "output file ('' : standard output; a sweep needs a path ending in .nc)"),
    },
}
SWEEPABLE = {("channel", k): k for k in ("gamma", "delta", "free_space", "t", "q", "r")}
SWEEPABLE.update({("wall", "restitution"): "wall_restitution", ("wall", "a"): "a", ("wall", "slip_length"): "slip_length",
                  ("wall_right", "restitution"): "wall_restitution_right", ("wall_right", "a"): "a_right",
                  ("wall_right", "slip_length"): "slip_length_right"})


#: parameter names of ChannelProblem / PhysicalChannel -> case keys, for error messages
_KEY_OF = {"gamma": "channel.gamma", "delta": "channel.delta", "free_space": "channel.free_space", "t": "channel.t",
           "q": "channel.q", "r": "channel.r", "wall_restitution": "wall.restitution", "a": "wall.a",
           "slip_length": "wall.slip_length", "wall_restitution_right": "wall_right.restitution",
           "a_right": "wall_right.a", "slip_length_right": "wall_right.slip_length", "method": "numerics.method",
           "n_points": "numerics.points", "plug_threshold": "numerics.plug_threshold",
           "chunk_size": "numerics.chunk_size"}
_KEY_OF_SI = {k: f"si.{k}" for k in ("grain_diameter", "channel_width", "grain_density", "restitution", "b",
                                     "solid_fraction", "max_packing", "gravity", "free_space")}
_KEY_OF_SI.update(t="channel.t", q="channel.q", r="channel.r")


def _suggest(name, known) -> str:
    from .validate import suggest

    return suggest(name, known)


def _renamed(exc: InputError, si: bool) -> InputError:
    return exc.renamed((_KEY_OF_SI.get(exc.parameter) if si else None) or _KEY_OF.get(exc.parameter, exc.parameter))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _section_notes(sec: str) -> list:
    """Comment lines at the top of a section in ``grainflow init``: [closure] lists the registries' names."""
    if sec != "closure":
        return []
    return ["# The model. Leave name unset for Haff's model, solved exactly (the eigen-solver, [channel] and [wall]).",
            "# A closure name solves the general kinetic-theory channel instead: it takes the channel in physical",
            "# units ([si] enabled = true and its solid_fraction), each wall's law from law in [wall] / [wall_right]",
            "# (specularity, friction, ...), and the options below; keys the model does not use are errors.",
            "# The haff closure takes [channel] t, q, r, [si] b and [wall] a. Example: name = \"lun\" with",
            "# [wall] law = \"johnson-jackson\", specularity = 0.5 and [si] enabled = true.",
            *_kinetic_sweep_note()]


def _kinetic_sweep_note() -> list:
    """The line on sweeps of a kinetic closure (when grainflow.kinetic_sweep is there to run them)."""
    import importlib.util

    if importlib.util.find_spec("grainflow.kinetic_sweep") is None:
        return ["# Sweeps of a kinetic closure: not yet (its values are single values)."]
    return ["# With a closure the numbers of [si], [wall], [wall_right] and [closure] may be lists or ranges",
            "# (quantities too: \"2 cm:6 cm:5\"): the case is then a kinetic sweep to the NetCDF file output.path."]


def init_text() -> str:
    """The annotated default case (what ``grainflow init`` writes)."""
    lines = ["# grainflow case file: Haff's kinetic grain flow in a vertical channel.",
             "# Run it with `grainflow run case.toml`; override any key with section.key=value.",
             "# Channel and wall values may be lists or ranges \"start:stop:num[:log]\": the case is then a sweep.",
             ""]
    for sec, keys in SCHEMA.items():
        lines.append(f"[{sec}]")
        lines += _section_notes(sec)
        for key, (default, desc) in keys.items():
            if default is None:
                lines.append(f"# {key} = ...  # {desc}")
            else:
                lines.append(f"{key} = {_toml_value(default)}  # {desc}")
        lines.append("")
    return "\n".join(lines)


def _parse_override(text: str):
    if "=" not in text:
        raise InputError("override", "section.key=value", text)
    lhs, rhs = text.split("=", 1)
    if "." not in lhs:
        raise InputError("override", "section.key=value", text)
    sec, key = (s.strip() for s in lhs.split(".", 1))
    try:
        value = tomllib.loads(f"v = {rhs.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        value = rhs.strip()  # a bare word or a range string
    return sec, key, value


def _renaming(names: dict, build, *args, **kw):
    """``build(*args, **kw)``, its InputError renamed by ``names`` (an API parameter -> the case key behind it)."""
    try:
        return build(*args, **kw)
    except InputError as exc:
        raise exc.renamed(names.get(exc.parameter, exc.parameter)) from None


_QUANTITIES = {  # [si] key -> (pint dimension, example, what, SI unit); disks' density is per area
    "grain_diameter": ("[length]", "1 mm", "length", "m"),
    "channel_width": ("[length]", "5 cm", "length", "m"),
    "grain_density": ("[mass] / [length] ** 3", "2500 kg/m^3", "mass per volume", "kg/m^3"),
    "grain_density_2d": ("[mass] / [length] ** 2", "2.5 kg/m^2", "mass per area (disks)", "kg/m^2"),
    "gravity": ("[length] / [time] ** 2", "9.81 m/s^2", "acceleration", "m/s^2"),
    "length": ("[length]", "5 cm", "length", "m"),
}


def si_material(si: dict, disks: bool):
    """The grains of a case's ``[si]`` section (density per area for disks), errors naming its keys."""
    from .closures import Material

    return _renaming({"density": "si.grain_density", "diameter": "si.grain_diameter",
                      "restitution": "si.restitution"}, Material,
                     density=_si("si.grain_density", si["grain_density"],
                                 "grain_density_2d" if disks else "grain_density"),
                     diameter=_si("si.grain_diameter", si["grain_diameter"], "grain_diameter"),
                     restitution=si["restitution"])


def _si(key: str, value, kind: str) -> float:
    """A quantity with units of the case (``kind`` in :data:`_QUANTITIES`) as a float in SI units."""
    if isinstance(value, str):
        return _si_of_text(key, value, kind)
    from .units import quantity

    dim, example, what, unit = _QUANTITIES[kind]
    return float(quantity(key, value, dim, example, what).to(unit).magnitude)


@functools.lru_cache(maxsize=512)
def _si_of_text(key: str, value: str, kind: str) -> float:
    # pint's parse costs about a millisecond a quantity, and a case is made anew for every solve of the
    # explorer and every point of a sweep; a refused text raises each time (exceptions are not cached)
    from .units import quantity

    dim, example, what, unit = _QUANTITIES[kind]
    return float(quantity(key, value, dim, example, what).to(unit).magnitude)


def _number(key: str, value) -> float:
    from .validate import to_float

    return to_float(key, value, "a number")


def _is_positive(value) -> bool:
    """``value`` > 0, or not a number (the wall law that takes it reports it)."""
    try:
        return _number("", value) > 0
    except InputError:
        return True


def _first_item(v):
    """The first value of a list, a range "start:stop:num[:log]" or a list "a,b,c" (a number where it is one)."""
    first = v[0] if isinstance(v, list) else str(v).split(":")[0] if ":" in str(v) else str(v).split(",")[0]
    if isinstance(first, str):
        first = first.strip()
        try:
            return _number("", first)
        except InputError:
            return first
    return first


def _quantity_values(key: str, v, kind: str) -> list:
    """The values, in SI units, of a list or range of quantities: ["2 cm", "4 cm"], "2 cm,4 cm", "2 cm:6 cm:5"."""
    import numpy as np

    from .validate import integer

    if isinstance(v, str) and ":" in v:
        parts = v.split(":")
        if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3] not in ("log", "lin")):
            raise InputError(key, "a list of quantities or a range 'start:stop:num[:log]' of quantities with units "
                             "(e.g. '2 cm:6 cm:5')", v)
        a, b = _si(key, parts[0], kind), _si(key, parts[1], kind)
        n = integer(key, parts[2].strip(), 2, 10**6, "a number of values")
        grid = np.geomspace(a, b, n) if len(parts) == 4 and parts[3] == "log" else np.linspace(a, b, n)
        return [float(x) for x in grid]
    items = v if isinstance(v, list) else [x.strip() for x in str(v).split(",")]
    return [_si(key, x, kind) for x in items]


def _check_law_fits(sec: str, law: str, material, clo):
    """Refuse a wall law that does not work with the closure (Haff's walls need the haff closure's gap law)."""
    from .closures import available_wall_laws, wall_law

    def refusal(w):
        try:
            w.energy_flux(0.5 * min(clo.phi_max, 1.0), 1.0, 0.0, material, clo)
        except InputError as exc:
            if exc.parameter == "closure":
                return f"the {law} wall law needs {exc.allowed}"
        return None

    reason = refusal(wall_law(law))
    if reason is not None:
        fits = [name for name in available_wall_laws() if refusal(wall_law(name)) is None]
        raise InputError(f"{sec}.law", f"one of {', '.join(fits)} for the {clo.name} closure", law, reason)


#: roles of a closure that hold real constants (kinetic sweeps reach them as closure.<role>.<field>)
_ROLES = ("radial", "pressure_model", "viscosity_model", "conductivity_model", "dissipation_model", "frictional",
          "dufour_model")
#: [si] key -> (the parameter path of a kinetic sweep, the quantity kind or None for a number)
_SI_PATHS = {"solid_fraction": ("mean_solid_fraction", None), "channel_width": ("channel_width", "channel_width"),
             "gravity": ("gravity", "gravity"), "grain_diameter": ("material.diameter", "grain_diameter"),
             "grain_density": ("material.density", "grain_density"), "restitution": ("material.restitution", None)}


@dataclass(frozen=True)
class Case:
    """A whole case: the values of every schema key (defaults filled in), and where they came from."""

    values: dict
    source: str = "defaults"

    @classmethod
    def from_mapping(cls, data: dict, overrides=(), source="mapping"):
        """Validate section/key names, fill defaults, apply ``section.key=value`` overrides."""
        values = {sec: {k: d for k, (d, _) in keys.items()} for sec, keys in SCHEMA.items()}
        if not isinstance(data, dict):
            raise InputError("case", "a mapping of sections to keys", type(data).__name__)
        items = []
        for sec, kv in data.items():
            if sec not in SCHEMA:
                raise InputError(str(sec), "a section: " + ", ".join(SCHEMA), "(unknown section)",
                                 _suggest(str(sec), SCHEMA))
            if not isinstance(kv, dict):
                raise InputError(str(sec), f"a section [{sec}] of key = value lines, not a value", kv)
            items += [(sec, key, v) for key, v in kv.items()]
        items += [_parse_override(o) for o in overrides]
        for sec, key, v in items:
            if sec not in SCHEMA:
                raise InputError(str(sec), "a section: " + ", ".join(SCHEMA), "(unknown section)",
                                 _suggest(str(sec), SCHEMA))
            if key not in SCHEMA[sec]:
                raise InputError(f"{sec}.{key}", f"a key of [{sec}]: " + ", ".join(SCHEMA[sec]), "(unknown key)",
                                 _suggest(str(key), SCHEMA[sec]))
            values[sec][key] = v
        if not isinstance(values["si"]["enabled"], bool):
            raise InputError("si.enabled", "true or false", values["si"]["enabled"])
        return cls(values=values, source=source)

    @classmethod
    def load(cls, path, overrides=()):
        """Read a TOML case file (UTF-8; an empty file is refused rather than run with every default)."""
        path = Path(path)
        try:
            raw = path.read_bytes()
        except OSError as exc:
            raise InputError("case", "a readable TOML case file", str(path), exc.strerror or type(exc).__name__) from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise InputError("case", "a TOML case file in UTF-8 text", str(path),
                             f"byte {exc.start} is not UTF-8: a binary file, or another encoding") from None
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise InputError("case", "a valid TOML file", str(path), str(exc)) from None
        if not data and not overrides:
            raise InputError("case", "a case file with at least one [section]", str(path),
                             "it is empty: it would run every default; `grainflow init` writes an annotated case")
        return cls.from_mapping(data, overrides, source=str(path))

    # ---- what the case describes --------------------------------------------------------
    def _is_multi(self, v):
        return isinstance(v, list) or (isinstance(v, str) and ":" in v) or (isinstance(v, str) and "," in v)

    @property
    def is_sweep(self) -> bool:
        if self.is_kinetic:
            return bool(self._kinetic_multi())
        multi = [(s, k) for s, keys in self.values.items() for k, v in keys.items()
                 if s in ("channel", "wall", "wall_right") and self._is_multi(v)]
        for s, k in multi:
            if (s, k) not in SWEEPABLE or self.values["si"]["enabled"]:
                raise InputError(f"{s}.{k}", "a single value (sweeps are dimensionless: they take the keys of "
                                 "[channel], [wall] and [wall_right])", self.values[s][k])
        return bool(multi)

    def problem(self):
        """The validated ChannelProblem (or PhysicalChannel with si.enabled) of a single case."""
        if self.is_kinetic:
            raise InputError("closure.name", "unset for Haff's model's problem (Case.kinetic_problem() is the problem "
                             "of a kinetic closure)", self.values["closure"]["name"])
        self.refuse_unused()
        try:
            return self._problem()
        except InputError as exc:
            raise _renamed(exc, self.values["si"]["enabled"]) from None

    # ---- a kinetic-theory closure ---------------------------------------------------------
    @property
    def is_kinetic(self) -> bool:
        """A kinetic-theory closure (``closure.name`` set), not Haff's model solved exactly."""
        return self.values["closure"]["name"] is not None

    def _closure_name(self) -> str:
        from .closures import available
        from .dense import DENSE_NAMES

        name = self.values["closure"]["name"]
        names = {**available(), **DENSE_NAMES}
        if not isinstance(name, str) or name not in names:
            raise InputError("closure.name", "one of " + ", ".join(names) + " (or unset: Haff's model)", name,
                             _suggest(str(name), names))
        return name

    @property
    def is_dense(self) -> bool:
        """A dense rheology (``closure.name`` mu-i or nonlocal: :mod:`grainflow.dense`)."""
        from .dense import DENSE_NAMES

        return self.values["closure"]["name"] in DENSE_NAMES

    def _laws(self) -> tuple:
        """The wall laws of the wall at Y = 0 and of the wall at Y = 1 (named or by default)."""
        from .closures import available_wall_laws

        w, wr = self.values["wall"], self.values["wall_right"]
        haff = self._closure_name() == "haff"
        for sec, v in (("wall", w["law"]), ("wall_right", wr["law"])):
            if v is not None and (not isinstance(v, str) or v not in available_wall_laws()):
                raise InputError(f"{sec}.law", "one of " + ", ".join(available_wall_laws()), v,
                                 _suggest(str(v), available_wall_laws()))

        def default(slip):  # the haff closure's walls are Haff's model's: no slip, or Hui's slip law
            return ("hui" if _is_positive(slip) else "haff") if haff else "johnson-jackson"

        left = w["law"] or default(w["slip_length"])
        right_slip = w["slip_length"] if wr["slip_length"] is None else wr["slip_length"]
        right = wr["law"] or w["law"] or default(right_slip)
        return left, right

    def _radial_name(self):
        """The g0's registry name: closure.radial, or the closure's own (None for the haff closure's gap law)."""
        from .closures import closure

        c = self.values["closure"]
        if self._closure_name() == "haff":
            return None
        if c["radial"] is not None:
            if not isinstance(c["radial"], str) or c["radial"] not in _radial_models():
                raise InputError("closure.radial", "one of " + ", ".join(_radial_models()), c["radial"],
                                 _suggest(str(c["radial"]), _radial_models()))
            return c["radial"]
        opts = {} if c["dimension"] is None else {"dimension": c["dimension"]}
        return _renaming({"dimension": "closure.dimension"}, closure, self._closure_name(), **opts).radial.name

    def _frictional_name(self) -> str:
        v = self.values["closure"]["frictional"]
        if v is None:
            return "none"
        if not isinstance(v, str) or v not in _frictional_models():
            raise InputError("closure.frictional", "one of " + ", ".join(_frictional_models()), v,
                             _suggest(str(v), _frictional_models()))
        return v

    def unused_reason(self, key: str):
        """Why the case key ``key`` ("section.key") does not apply to this case's model, or None if it does."""
        sec, k = key.split(".", 1)
        if not self.is_kinetic:
            if sec == "closure" or (sec in ("wall", "wall_right") and k in KINETIC_WALL_KEYS) or key == \
                    "numerics.intervals":
                return "a key of the kinetic-theory closures: set closure.name (--closure)"
            return None
        name = self._closure_name()
        if self.is_dense:
            from .dense.case import unused_reason

            return unused_reason(self, key)
        haff = name == "haff"
        if sec == "channel" and k in ("t", "q", "r") or key == "si.b":
            return None if haff else f"Haff's model constant {k}; of the closures only haff takes it"
        if key == "si.free_space":
            return "Haff's free space Delta H; a kinetic closure takes the mean solid fraction, si.solid_fraction"
        if sec == "numerics":
            return {"method": "the method of Haff's eigen-solver; a kinetic closure has one solver",
                    "points": "Haff's output grid; a kinetic closure's solver takes Chebyshev intervals, "
                              "numerics.intervals (--intervals)",
                    "plug_threshold": "Haff's plug threshold; a kinetic solution's plug is where V < 0.01 max V",
                    "chunk_size": "the chunks of Haff's sweeps"}.get(k)
        if sec in ("wall", "wall_right"):
            if k == "law":
                return None
            left, right = self._laws()
            if sec == "wall_right":
                return None if k in _law_keys(right) else \
                    f"not a key of the {right} wall law (its keys: {', '.join(_law_keys(right))})"
            inherited = self.values["wall_right"][k] is None and k in _law_keys(right)
            if k in _law_keys(left) or inherited:
                return None
            laws = left if left == right else f"{left} and {right}"
            return f"not a key of the {laws} wall law (its keys: {', '.join(_law_keys(left))})"
        if sec == "closure":
            return self._closure_key_reason(name, k)
        return None

    def _closure_key_reason(self, name, k):
        from .dense.case import DENSE_KEYS

        if k in DENSE_KEYS:
            return "a constant of the dense rheologies (closure.name mu-i or nonlocal)"
        if k in ("name", "dimension", "radial", "frictional"):
            if k == "radial" and name == "haff":
                return "the haff closure's g0 is its own gap law"
            return None
        options = _closure_options()
        if k in {o for opts in options.values() for o in opts}:
            if k in options[name]:
                return None
            users = [n for n, opts in options.items() if k in opts]
            return f"an option of the closures {', '.join(users)}, not of {name}"
        if k == "max_packing":
            return None  # the g0's phi_max, or the haff closure's cell packing
        if k.startswith("radial_"):
            if name == "haff":
                return "the haff closure's g0 is its own gap law"
            radial = self._radial_name()
            field = k.removeprefix("radial_")
            if field in _fields(_radial_models()[radial]):
                return None
            return f"not a parameter of the {radial} g0"
        model = self._frictional_name()
        fields = _fields(_frictional_models()[model])
        if any(_frictional_key(f) == k for f in fields):
            return None
        return f"not a parameter of the frictional model {model}" + (" (set closure.frictional, --frictional)" if model == "none"
                                                                      else "")

    def refuse_unused(self, keys=None):
        """Raise InputError for a key the model does not use: among ``keys`` (given explicitly, as on the command
        line: refused whatever their value), or (None) every key whose value is not its default."""
        if keys is None:
            sections = ("closure", "channel", "wall", "wall_right", "si", "numerics")
            keys = [f"{s}.{k}" for s in sections for k, v in self.values[s].items() if v != SCHEMA[s][k][0]]
        for key in keys:
            reason = self.unused_reason(key)
            if reason is not None:
                sec, k = key.split(".", 1)
                model = f"the {self.values['closure']['name']} closure" if self.is_kinetic else \
                    "Haff's model (no closure.name)"
                raise InputError(key, f"left out for {model}", self.values[sec][k], reason)

    def _max_packing(self) -> tuple:
        """(the g0's phi_max or None, its key): closure.max_packing, else si.max_packing where not its default."""
        if self.values["closure"]["max_packing"] is not None:
            return self.values["closure"]["max_packing"], "closure.max_packing"
        if self.values["si"]["max_packing"] != SCHEMA["si"]["max_packing"][0]:
            return self.values["si"]["max_packing"], "si.max_packing"
        return None, "closure.max_packing"

    def kinetic_closure(self):
        """The :class:`~grainflow.closures.Closure` of ``[closure]`` (and, for the haff closure, Haff's constants)."""
        from .closures import closure

        c, name = self.values["closure"], self._closure_name()
        packing, packing_key = self._max_packing()
        c = {**c, "max_packing": packing}
        opts, names = {}, {"dimension": "closure.dimension", "radial": "closure.radial"}
        if c["dimension"] is not None:
            opts["dimension"] = c["dimension"]
        for opt in _closure_options()[name]:
            if opt in _HAFF_FROM:
                sec, key = _HAFF_FROM[opt].split(".")
                value = packing if opt == "cell_packing" else self.values[sec][key]
                names[opt] = packing_key if opt == "cell_packing" else _HAFF_FROM[opt]
            else:
                value = c[opt]
                names[opt] = f"closure.{opt}"
            if value is not None:
                opts[opt] = _si(f"closure.{opt}", value, opt) if opt in _LENGTH_OPTIONS else value
        radial = self._radial_name()
        given = {f: c[_radial_key(f)] for f in _fields(_radial_models()[radial]) if c[_radial_key(f)] is not None} \
            if radial is not None else {}
        if c["radial"] is not None or given:
            opts["radial"] = _renaming({f: packing_key if f == "phi_max" else f"closure.{_radial_key(f)}"
                                        for f in given}, _radial_models()[radial], **given)
        model = self._frictional_name()
        given = {f: c[_frictional_key(f)] for f in _fields(_frictional_models()[model])
                 if c[_frictional_key(f)] is not None}
        if c["frictional"] is not None:
            opts["frictional"] = _renaming({f: f"closure.{_frictional_key(f)}" for f in given},
                                           _frictional_models()[model], **given)
        return _renaming(names, closure, name, **opts)

    def _wall(self, law, sec, inherit=None):
        """The wall law ``law`` with the keys of [sec] (and, where those are unset, of [inherit])."""
        from .closures import wall_law

        kw, names = {}, {}
        for key in _law_keys(law):
            where = sec
            v = self.values[sec][key]
            if v is None and inherit is not None:
                where, v = inherit, self.values[inherit][key]
            if v is not None:
                kw[_WALL_ARG[key]] = v
                names[_WALL_ARG[key]] = f"{where}.{key}"
        return _renaming(names, wall_law, law, **kw)

    def kinetic_problem(self):
        """The validated :class:`~grainflow.steady.kinetic.KineticProblem` of a kinetic case (``closure.name`` set)."""
        from .steady.kinetic import KineticProblem
        from .validate import switch

        name = self._closure_name()
        if self.is_dense:
            raise InputError("closure.name", "a kinetic-theory closure here", name,
                             "the dense rheologies solve one channel (grainflow solve, grainflow run)")
        si = self.values["si"]
        if not switch("si.enabled", si["enabled"]):
            raise InputError("si.enabled", f"true for the {name} closure (a kinetic closure takes the channel in "
                             "physical units: [si] grain_diameter, channel_width, grain_density, restitution, "
                             "solid_fraction)", False)
        self.refuse_unused()
        clo = self.kinetic_closure()
        disks = clo.dimension == 2
        material = si_material(si, disks)
        left, right = self._laws()
        symmetric = all(v is None for v in self.values["wall_right"].values())
        for sec, law in (("wall", left),) if symmetric else (("wall", left), ("wall_right", right)):
            _check_law_fits(sec, law, material, clo)
        wall = self._wall(left, "wall")
        wall_right = None if symmetric else self._wall(right, "wall_right", "wall")
        return _renaming({"channel_width": "si.channel_width", "mean_solid_fraction": "si.solid_fraction",
                          "gravity": "si.gravity", "wall": "wall.law", "wall_right": "wall_right.law"},
                         KineticProblem, clo, material,
                         channel_width=_si("si.channel_width", si["channel_width"], "channel_width"),
                         mean_solid_fraction=si["solid_fraction"], wall=wall, wall_right=wall_right,
                         gravity=_si("si.gravity", si["gravity"], "gravity"))

    @property
    def kinetic_intervals(self) -> int:
        """numerics.intervals: the Chebyshev intervals of the kinetic solver (default 64)."""
        from .validate import integer

        v = self.values["numerics"]["intervals"]
        return 64 if v is None else integer("numerics.intervals", v, 8, 1024)

    def _kinetic_multi(self) -> list:
        sections = ("closure", "channel", "wall", "wall_right", "si", "numerics")
        return [(s, k) for s in sections for k, v in self.values[s].items() if self._is_multi(v)]

    def kinetic_sweep_inputs(self):
        """(base problem, axes {parameter path: values}, {path: case key}) of a kinetic case with lists or ranges.

        The base problem takes the first value of every axis; the paths are those of
        :mod:`grainflow.kinetic_sweep` (``mean_solid_fraction``, ``walls.specularity``,
        ``closure.frictional.friction_angle_degrees``, ...), the values in SI units.
        """
        from .sweep import parse_values

        multi = self._kinetic_multi()
        for sec, k in multi:
            numeric = (sec == "si" and (k in _SI_PATHS or k in ("b", "max_packing"))) or (sec in ("wall", "wall_right") and k in _WALL_ARG) \
                or (sec == "closure" and k not in ("name", "dimension", "radial", "frictional")) \
                or (sec == "channel" and k in ("t", "q", "r"))
            if not numeric:
                raise self._single_value(sec, k)
        values = {s: dict(keys) for s, keys in self.values.items()}
        for sec, k in multi:
            values[sec][k] = _first_item(self.values[sec][k])
        single = Case(values=values, source=self.source)
        base = single.kinetic_problem()
        axes, keys = {}, {}
        for sec, k in multi:
            key, v = f"{sec}.{k}", self.values[sec][k]
            path = single._sweep_path(sec, k, base, v)
            kind = _SI_PATHS[k][1] if sec == "si" and k in _SI_PATHS else None
            if kind == "grain_density" and base.closure.dimension == 2:
                kind = "grain_density_2d"
            axes[path] = parse_values(key, v, check=_number) if kind is None else _quantity_values(key, v, kind)
            keys[path] = key
        return base, axes, keys

    def _single_value(self, sec, k, value=None) -> InputError:
        return InputError(f"{sec}.{k}", "a single value (a kinetic sweep takes the numbers of [si], of the walls, of "
                          "[closure] and Haff's t, q, r, b with the haff closure)",
                          self.values[sec][k] if value is None else value)

    def _sweep_path(self, sec, k, base, value) -> str:
        """The kinetic sweep's parameter path of the case key sec.k (``value``: its list or range, for errors)."""
        key = f"{sec}.{k}"
        single = self._single_value(sec, k, value)
        if sec == "si" and k != "b":
            if k not in _SI_PATHS and k != "max_packing":
                raise single
            if k in _SI_PATHS:
                return _SI_PATHS[k][0]
        if sec in ("wall", "wall_right"):
            if k not in _WALL_ARG:
                raise single
            arg = _WALL_ARG[k]
            left, right = self._laws()
            if sec == "wall_right":
                return f"wall_right.{arg}"
            both = base.wall_right is None or (self.values["wall_right"][k] is None and k in _law_keys(right))
            return f"walls.{arg}" if both and k in _law_keys(left) else f"wall.{arg}"
        field, roles = k, _ROLES
        if key in ("closure.max_packing", "si.max_packing"):
            field, roles = ("cell_packing" if self._closure_name() == "haff" else "phi_max"), ("radial",)
        elif k.startswith("radial_"):
            field, roles = k.removeprefix("radial_"), ("radial",)
        elif sec == "closure" and (k.startswith("frictional_") or k == "friction_angle"):
            field = next((f for f in _fields(_frictional_models()[self._frictional_name()])
                          if _frictional_key(f) == k), k)
            roles = ("frictional",)
        roles = [r for r in roles if dataclasses.is_dataclass(getattr(base.closure, r))
                 and field in _fields(type(getattr(base.closure, r)))]
        if sec not in ("closure", "channel", "si") or len(roles) != 1:
            raise single
        return f"closure.{roles[0]}.{field}"

    def _run_kinetic(self, progress):
        from .steady.kinetic import solve_kinetic

        out = self.values["output"]
        if self.is_dense:
            from .dense.case import run_dense

            return run_dense(self)
        if self.is_sweep:
            try:
                from .kinetic_sweep import run_kinetic_sweep
            except ImportError:
                sec, k = self._kinetic_multi()[0]
                raise InputError(f"{sec}.{k}", "a single value (sweeps of kinetic closures: not yet)",
                                 self.values[sec][k]) from None
            if not str(out["path"]).endswith(".nc"):
                raise InputError("output.path", "a .nc file for a sweep", out["path"])
            base, axes, keys = self.kinetic_sweep_inputs()
            return _renaming({**keys, "out": "output.path", "n_points": "numerics.intervals"}, run_kinetic_sweep,
                             base, axes, out["path"], n_points=self.kinetic_intervals, progress=progress)
        problem = self.kinetic_problem()
        return _renaming({"n_points": "numerics.intervals"}, solve_kinetic, problem, n_points=self.kinetic_intervals)

    def _problem(self):
        c, w, wr, si = (self.values[k] for k in ("channel", "wall", "wall_right", "si"))
        if si["enabled"]:
            from .units import PhysicalChannel

            return PhysicalChannel(grain_diameter=si["grain_diameter"], channel_width=si["channel_width"],
                                   grain_density=si["grain_density"], restitution=si["restitution"],
                                   wall_restitution=w["restitution"],
                                   solid_fraction=si["solid_fraction"] if si["free_space"] is None else None,
                                   free_space=si["free_space"],
                                   max_packing=si["max_packing"], gravity=si["gravity"], b=si["b"],
                                   t=c["t"], q=c["q"], r=c["r"], a=w["a"], slip_length=w["slip_length"],
                                   wall_restitution_right=wr["restitution"], a_right=wr["a"],
                                   slip_length_right=wr["slip_length"])
        from .problem import ChannelProblem

        return ChannelProblem(gamma=c["gamma"], delta=c["delta"], free_space=c["free_space"],
                              wall_restitution=w["restitution"], t=c["t"], q=c["q"], r=c["r"], a=w["a"],
                              slip_length=w["slip_length"], wall_restitution_right=wr["restitution"],
                              a_right=wr["a"], slip_length_right=wr["slip_length"])

    def sweep_spec(self):
        from .sweep import SweepSpec

        n = self.values["numerics"]
        if self.is_kinetic:
            raise InputError("closure.name", "unset for a sweep of Haff's model (a kinetic closure's sweep: "
                             "Case.kinetic_sweep_inputs())", self.values["closure"]["name"])
        self.refuse_unused()
        if self.values["si"]["enabled"]:
            raise InputError("si.enabled", "false for a sweep (sweeps are dimensionless)", True)
        params = {name: self.values[s][k] for (s, k), name in SWEEPABLE.items()}
        try:
            return SweepSpec.from_inputs(plug_threshold=n["plug_threshold"], chunk_size=n["chunk_size"], **params)
        except InputError as exc:
            raise _renamed(exc, False) from None

    def run(self, progress=True):
        """Solve (or sweep) the case and write its output; returns the solution or SweepResult."""
        n, out = self.values["numerics"], self.values["output"]
        from .validate import switch

        switch("transient.enabled", self.values["transient"]["enabled"])
        if self.values["transient"]["enabled"]:
            from .transient_output import run_transient_case

            if self.is_kinetic:
                raise InputError("closure.name", "unset for a transient run", self.values["closure"]["name"],
                                 "the transient solver is Haff's model only")
            return run_transient_case(self, progress=progress)
        from .validate import choice

        choice("output.format", out["format"], ("summary", "json", "csv"))
        if not isinstance(out["path"], str):
            raise InputError("output.path", "a file name ('' for standard output)", out["path"])
        if self.is_kinetic:
            return self._run_kinetic(progress)
        if self.is_sweep:
            from .sweep import run_sweep

            if not str(out["path"]).endswith(".nc"):
                raise InputError("output.path", "a .nc file for a sweep", out["path"])
            return run_sweep(self.sweep_spec(), out["path"], csv=None, progress=progress)
        prob = self.problem()
        try:  # the numerics are checked by the solver (and named here by their keys)
            if self.values["si"]["enabled"]:
                from .units import solve_si

                return solve_si(prob, n_points=n["points"], method=n["method"], plug_threshold=n["plug_threshold"])
            from .solution import solve_steady

            return solve_steady(prob, method=n["method"], n_points=n["points"], plug_threshold=n["plug_threshold"])
        except InputError as exc:
            raise _renamed(exc, self.values["si"]["enabled"]) from None

    def to_toml(self) -> str:
        """The full case (every key, defaults included) as TOML: what ran, reproducibly."""
        lines = [f"# grainflow case (from {self.source})", ""]
        for sec, keys in self.values.items():
            if sec == "closure" and all(v is None for v in keys.values()):
                continue  # Haff's model: its cases read as before the closures
            lines.append(f"[{sec}]")
            for k, v in keys.items():
                if v is not None:
                    text = "[" + ", ".join(_toml_value(x) for x in v) + "]" if isinstance(v, list) else _toml_value(v)
                    lines.append(f"{k} = {text}")
            lines.append("")
        return "\n".join(lines)
