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
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from .dem.channel import DEFAULT_FIT, DemChannel, DemNumerics
from .errors import InputError

#: defaults of the [dem] section: those of the DEM's own problem and numerics objects
_DEM = {f.name: f.default for cls in (DemChannel, DemNumerics) for f in dataclasses.fields(cls)
        if f.default is not dataclasses.MISSING}

#: section -> key -> (default, description); None: not set
SCHEMA = {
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
        "slip_length": (0.0, "slip length in grain diameters, u = c du/dy (0: no slip; q (2 - f)/(2 f) for a diffuse "
                             "fraction f)"),
    },
    "wall_right": {
        "restitution": (None, "the wall at Y = 1, if it differs (default: as [wall])"),
        "a": (None, "wall-loss constant of the wall at Y = 1"),
        "slip_length": (None, "slip length of the wall at Y = 1"),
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
        "solid_fraction": (None, "mean solid fraction of the DEM (default: nu_cell (1 - D Delta H / 3), nu_cell = pi/4 "
                                 "for disks (D = 2), pi/6 for spheres (D = 3), the model's density law; "
                                 "si.solid_fraction for a 3D si case); when given, the model's Delta H follows "
                                 "from it, (3/D) (1 - solid_fraction / nu_cell)"),
        "stiffness": (_DEM["stiffness"], "Hookean normal stiffness k_n in m g / d"),
        "steps_per_contact": (_DEM["steps_per_contact"], "time steps per binary contact"),
        "initial_temperature": (_DEM["initial_temperature"], "hot start: granular temperature per component, units g d"),
        "seed": (_DEM["seed"], "random seed of the start"),
        "t_max": (_DEM["t_max"], "longest development time before the run is called unsteady, units sqrt(d/g)"),
        "segment": (_DEM["segment"], "simulated time between restart files and steady-state checks, units sqrt(d/g)"),
        "window": (_DEM["window"], "steady-state window, units sqrt(d/g)"),
        "drift_tolerance": (_DEM["drift_tolerance"], "steady: mean velocity drifts less than this fraction over the window"),
        "balance_tolerance": (_DEM["balance_tolerance"], "steady: wall shear force = weight within this fraction over the window"),
        "average_time": (_DEM["average_time"], "averaging time after the steady state is found, units sqrt(d/g)"),
        "block_time": (_DEM["block_time"], "averaging block length (error bars), units sqrt(d/g)"),
        "sample_interval": (_DEM["sample_interval"], "time between samples, units sqrt(d/g)"),
        "bin_width": (_DEM["bin_width"], "bin width across the channel, grain diameters"),
        "np": (_DEM["mpi_ranks"], "MPI ranks per run"),
        "fit": (",".join(DEFAULT_FIT), "model constants fitted to the DEM profiles (comma-separated, or none)"),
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


def init_text() -> str:
    """The annotated default case (what ``grainflow init`` writes)."""
    lines = ["# grainflow case file: Haff's kinetic grain flow in a vertical channel.",
             "# Run it with `grainflow run case.toml`; override any key with section.key=value.",
             "# Channel and wall values may be lists or ranges \"start:stop:num[:log]\": the case is then a sweep.",
             ""]
    for sec, keys in SCHEMA.items():
        lines.append(f"[{sec}]")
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
        multi = [(s, k) for s, keys in self.values.items() for k, v in keys.items()
                 if s in ("channel", "wall", "wall_right") and self._is_multi(v)]
        for s, k in multi:
            if (s, k) not in SWEEPABLE or self.values["si"]["enabled"]:
                raise InputError(f"{s}.{k}", "a single value (sweeps are dimensionless: they take the keys of "
                                 "[channel], [wall] and [wall_right])", self.values[s][k])
        return bool(multi)

    def problem(self):
        """The validated ChannelProblem (or PhysicalChannel with si.enabled) of a single case."""
        try:
            return self._problem()
        except InputError as exc:
            raise _renamed(exc, self.values["si"]["enabled"]) from None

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

            return run_transient_case(self, progress=progress)
        from .validate import choice

        choice("output.format", out["format"], ("summary", "json", "csv"))
        if not isinstance(out["path"], str):
            raise InputError("output.path", "a file name ('' for standard output)", out["path"])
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
            lines.append(f"[{sec}]")
            for k, v in keys.items():
                if v is not None:
                    text = "[" + ", ".join(_toml_value(x) for x in v) + "]" if isinstance(v, list) else _toml_value(v)
                    lines.append(f"{k} = {text}")
            lines.append("")
        return "\n".join(lines)
