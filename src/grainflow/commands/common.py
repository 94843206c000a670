"""What the commands share: the command record, the parser class, the flag tables and the case behind the flags."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field

from .. import validate
from ..errors import InputError, one_line
from ..problem import PARAMETERS


@dataclass(frozen=True)
class Command:
    """One ``grainflow`` command: its name and help, how it adds its flags and how it runs."""

    name: str
    help: str
    add_arguments: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace], int]  # the exit status; errors are raised, main turns them into statuses
    description: str | None = None
    # appended to "interrupted" on Ctrl-C: what a run again can resume from
    interrupt_hint: str = ""
    # the flags are overrides of case keys, so an error about a case key is reported under the flag behind it
    names_case_flags: bool = False
    # parameter names in the errors of this command's API calls -> the flag to print; looked up for every
    # command, because `grainflow run` runs the same API calls from a case file
    flags: Mapping[str, str] = field(default_factory=dict)


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line, exit 2, no usage dump."""

    def error(self, message):
        """Print ``message`` on one line and exit with status 2."""
        self.exit(2, f"{self.prog}: error: {one_line(message)}\n")


_R = {name: par.allowed for name, par in PARAMETERS.items()}  # the ranges the help states: those enforced
PARAMS = {  # CLI flag -> (API name, help)
    "--gamma": ("gamma", f"grain-grain inelasticity gamma = b(1 - eps^2), in {_R['gamma']}"),
    "--delta": ("delta", f"grain diameter / channel width d/h, in {_R['delta']}"),
    "--free-space": ("free_space", f"free-space parameter Delta H = Delta h / h, in {_R['free_space']}"),
    "--wall-restitution": ("wall_restitution", ("grain-wall restitution e_w in [0, 1] (1: adiabatic wall, needs "
                                                "gamma > 0)")),
}
CONSTANTS = {"--t": "t", "--q": "q", "--r": "r", "--a": "a"}
CONSTANT_HELP = f"model constant %s, in {_R['t']} (default 1)"
SI = {  # --si flags -> (PhysicalChannel name, help)
    "--grain-diameter": ("grain_diameter", "grain diameter with units, e.g. '1 mm' (required)"),
    "--channel-width": ("channel_width", "channel width with units, e.g. '5 cm' (required)"),
    "--grain-density": ("grain_density", "grain material density with units, e.g. '2500 kg/m^3' (required)"),
    "--restitution": ("restitution", "grain-grain restitution eps in [0, 1]; gamma = b (1 - eps^2) (required)"),
    "--solid-fraction": ("solid_fraction", "mean solid fraction (instead of --free-space): Delta H = 1 - nu/nu_max"),
    "--max-packing": ("max_packing", "maximum solid fraction nu_max (default pi/6)"),
    "--gravity": ("gravity", "gravity with units (default '9.81 m/s^2')"),
    "--b": ("b", "constant b of gamma = b (1 - eps^2) (default 1)"),
}
SLIP = {"--slip-length": ("slip_length", ("wall slip length in grain diameters, u = c du/dy (default 0: no slip; "
                                          "q (2 - f)/(2 f) for a fraction f of diffuse wall collisions: see "
                                          "--diffuse-fraction)"))}
RIGHT_WALL = {  # CLI flag -> (API name, help): the wall at Y = 1 when it differs
    "--wall-restitution-right": ("wall_restitution_right", "restitution of the wall at Y = 1 (default: as --wall-restitution)"),
    "--a-right": ("a_right", "wall-loss constant a of the wall at Y = 1 (default: as --a)"),
    "--slip-length-right": ("slip_length_right", "slip length of the wall at Y = 1 (default: as --slip-length)"),
}
#: parameter names of errors that several commands raise -> their flag (the command records add their own)
FLAGS = {"free_space/solid_fraction": "--free-space/--solid-fraction", "diffuse_fraction": "--diffuse-fraction"}

#: CLI destinations -> case keys: the flags are overrides of a case (grainflow.case), one parameter path
DEST_KEY = {
    "gamma": "channel.gamma", "delta": "channel.delta", "free_space": "channel.free_space", "t": "channel.t",
    "q": "channel.q", "r": "channel.r", "wall_restitution": "wall.restitution", "a": "wall.a",
    "slip_length": "wall.slip_length", "wall_restitution_right": "wall_right.restitution", "a_right": "wall_right.a",
    "slip_length_right": "wall_right.slip_length", "method": "numerics.method", "n_points": "numerics.points",
    "plug_threshold": "numerics.plug_threshold", "chunk_size": "numerics.chunk_size",
    "grain_diameter": "si.grain_diameter", "channel_width": "si.channel_width", "grain_density": "si.grain_density",
    "restitution": "si.restitution", "solid_fraction": "si.solid_fraction", "max_packing": "si.max_packing",
    "gravity": "si.gravity", "b": "si.b",
    "t_end": "transient.t_end", "initial": "transient.initial",
    "initial_thermal_velocity": "transient.initial_thermal_velocity", "transient_points": "transient.points",
    "rtol": "transient.rtol", "output_times": "transient.output_times", "animation": "transient.animation",
    "transient_out": "transient.out", "stop_at_steady": "transient.stop_at_steady",
}
#: the wall-law keys of a kinetic closure -> their flags (the wall at Y = 1: the flag + "-right")
KINETIC_WALL_FLAGS = {"law": "--wall-law", "specularity": "--specularity", "friction": "--wall-friction",
                      "specularity_at_zero_slip": "--specularity-at-zero-slip", "packing": "--wall-packing"}


def _kinetic_flags() -> dict:
    """CLI flag -> (destination, case key, help) of a kinetic closure (--closure), from the case schema."""
    from ..case import SCHEMA

    out = {}
    for key, (_, hlp) in SCHEMA["closure"].items():
        if key == "max_packing":  # the SI flag --max-packing sets the g0's packing with --closure
            continue
        flag = "--closure" if key == "name" else "--" + key.replace("_", "-")
        out[flag] = (f"closure_{key}", f"closure.{key}", hlp + ("; needs --si" if key == "name" else ""))
    for key, flag in KINETIC_WALL_FLAGS.items():
        out[flag] = (f"wall_{key}", f"wall.{key}", SCHEMA["wall"][key][1])
        out[flag + "-right"] = (f"wall_{key}_right", f"wall_right.{key}",
                                f"{key.replace('_', ' ')} of the wall at Y = 1 (default: as {flag})")
    out["--intervals"] = ("kinetic_intervals", "numerics.intervals", SCHEMA["numerics"]["intervals"][1])
    return out


#: flags of a kinetic closure: CLI flag -> (destination, case key, help)
KINETIC = _kinetic_flags()
DEST_KEY.update({dest: key for dest, key, _ in KINETIC.values()})
#: destinations of the kinetic flags -> the flag (for the errors that name them)
KINETIC_DEST_FLAG = {dest: flag for flag, (dest, _, _) in KINETIC.items()}
#: case keys -> CLI destinations
KEY_DEST = {key: dest for dest, key in DEST_KEY.items()}
KEY_DEST["closure.max_packing"] = "max_packing"  # --max-packing with --closure


def add_param_flags(parser, suffix="", metavar="X"):
    """Add the channel flags --gamma, --delta, --free-space, --wall-restitution, their help ending in ``suffix``."""
    for flag, (name, hlp) in PARAMS.items():
        parser.add_argument(flag, dest=name, default=None, metavar=metavar, help=hlp + suffix)


def add_constant_flags(parser, metavar="X"):
    """Add the model-constant flags --t, --q, --r, --a."""
    for flag, name in CONSTANTS.items():
        parser.add_argument(flag, dest=name, default=None, metavar=metavar, help=CONSTANT_HELP % name)


def add_si_flags(parser, title):
    """Add --si and the channel in physical units, as the argument group ``title``."""
    group = parser.add_argument_group(title)
    group.add_argument("--si", action="store_true", help="give the channel in physical units (the flags below)")
    for flag, (name, hlp) in SI.items():
        group.add_argument(flag, dest=name, default=None, metavar="Q", help=hlp)


def add_constant_and_wall_flags(parser, slip_note=""):
    """Add the model constants, slip and the wall at Y = 1: the same flags for solve, fit and transient."""
    add_constant_flags(parser)
    for flag, (name, hlp) in SLIP.items():
        parser.add_argument(flag, dest=name, default=None, metavar="X", help=hlp + slip_note)
    parser.add_argument("--diffuse-fraction", dest="diffuse_fraction", default=None, metavar="F",
                        help="instead of --slip-length: fraction f in (0, 1] of diffuse wall collisions, "
                             "c/d = q (2 - f)/(2 f)")
    for flag, (name, hlp) in RIGHT_WALL.items():
        parser.add_argument(flag, dest=name, default=None, metavar="X", help=hlp)


def add_kinetic_flags(parser):
    """Add --closure, its options and the wall laws of a kinetic closure, as two argument groups."""
    closure = parser.add_argument_group(
        "kinetic-theory closure (--closure NAME with --si: the general kinetic solver instead of Haff's model; "
        "--max-packing is then the g0's phi_max)")
    walls = parser.add_argument_group("wall laws of a kinetic closure (with --wall-restitution, --slip-length, --a "
                                      "where the law takes them)")
    for flag, (dest, key, hlp) in KINETIC.items():
        group = walls if key.startswith("wall") else closure
        group.add_argument(flag, dest=dest, default=None, metavar="NAME" if flag in (
            "--closure", "--radial", "--frictional", "--wall-law", "--wall-law-right") else "X", help=hlp)


def add_closure_flag(parser, why):
    """Add --closure to a command that takes Haff's model only (it is refused, saying ``why``)."""
    parser.add_argument("--closure", dest="closure_name", default=None, metavar="NAME",
                        help=f"a kinetic-theory closure: {why}")


def kinetic_given(args) -> list:
    """Return the case keys of the flags given on the command line."""
    keys = [key for dest, key in DEST_KEY.items() if getattr(args, dest, None) is not None]
    return ["si.free_space" if k == "channel.free_space" and getattr(args, "si", False) else k for k in keys]


def check_kinetic_flags(args, case, given):
    """Refuse the flags ``given`` (case keys) that the case's model does not use, naming the flag and why."""
    if case.is_kinetic:  # --max-packing is the g0's
        given = ["closure.max_packing" if k == "si.max_packing" else k for k in given]
        for key in given:
            if key in ("channel.gamma", "channel.delta", "channel.free_space"):
                raise InputError(key, f"left out for the {case.values['closure']['name']} closure",
                                 case.values["channel"][key.split(".")[1]],
                                 "Haff's dimensionless channel; a kinetic closure takes the channel in SI")
    elif not any(case.unused_reason(k) for k in given):
        return
    if getattr(args, "diffuse_fraction", None) is not None:
        reason = case.unused_reason("wall.slip_length")
        if reason is not None:  # the slip length follows from it
            raise InputError("diffuse_fraction", f"left out for the {case.values['closure']['name']} closure",
                             args.diffuse_fraction, reason.replace("not a key", "--slip-length is not a key"))
    try:
        case.refuse_unused(given)
    except InputError as exc:  # --free-space with --si is si.free_space
        raise (exc.renamed("free_space") if exc.parameter == "si.free_space" else exc) from None


def refuse_kinetic(args, why, case=None):
    """Raise InputError for --closure (or, with ``case``, a case of a kinetic closure): ``why`` it is refused."""
    name = getattr(args, "closure_name", None)
    if name is not None:
        raise InputError("--closure", "left out", name, why)
    if case is not None and case.is_kinetic:
        raise InputError("--case", "a case of Haff's model (no closure.name)", case.source,
                         f"closure.name = {case.values['closure']['name']!r}: {why}")


def to_float(name, text, allowed):
    """Return a number typed on the command line (the rules of grainflow.validate); the caller checks its range."""
    v = validate.to_float(name, text, allowed)
    if not math.isfinite(v):
        raise InputError(name, allowed, text)
    return v


def case_from_flags(args, command):
    """Return the case of a command line: its --case file (or the defaults) overridden by the flags."""
    from ..case import Case

    si = getattr(args, "si", False)
    if si:
        for name in ("gamma", "delta"):
            if getattr(args, name) is not None:
                raise InputError(name, "not given with --si (it follows from --restitution, --grain-diameter and "
                                 "--channel-width)", getattr(args, name))
    overrides = ["si.enabled=true"] if si else []
    if getattr(args, "diffuse_fraction", None) is not None:
        from ..model import slip_length_from_diffuse_fraction

        if args.slip_length is not None:
            raise InputError("diffuse_fraction", "given without --slip-length", args.diffuse_fraction)
        q = to_float("q", args.q, "in (0, inf)") if args.q is not None else 1.0
        args.slip_length = repr(slip_length_from_diffuse_fraction(to_float("diffuse_fraction", args.diffuse_fraction,
                                                                           "in (0, 1]"), q))
    kinetic = _kinetic_command_line(args, si)
    for dest, key in DEST_KEY.items():
        v = getattr(args, dest, None)
        if v is None:
            continue
        if si and dest == "free_space":
            key = "si.free_space"
        if kinetic and dest == "max_packing":
            key = "closure.max_packing"  # the g0's phi_max
        overrides.append(f"{key}={v}")
    if getattr(args, "case", None):
        return Case.load(args.case, overrides)
    _check_channel_given(args, command, si)
    return Case.from_mapping({}, overrides, source="command line")


def _kinetic_command_line(args, si) -> bool:
    """True if the command line (--closure, or its --case file) names a kinetic closure; --closure needs --si."""
    from ..case import Case

    name = getattr(args, "closure_name", None)
    case_si = False
    if getattr(args, "case", None) and (getattr(args, "max_packing", None) is not None or (name is not None
                                                                                         and not si)):
        try:  # what the file says (its errors are reported when it is read with the overrides)
            file = Case.load(args.case)
        except InputError:
            file = None
        if file is not None:
            name = name if name is not None else file.values["closure"]["name"]
            case_si = file.values["si"]["enabled"] is True
    if name is not None and not (si or case_si) and hasattr(args, "grain_diameter"):
        raise InputError("--si", "given with a kinetic closure (it takes the channel in physical units: "
                         "--grain-diameter, --channel-width, --grain-density, --restitution, --solid-fraction)",
                         f"--closure {name}", "without --si")
    return name is not None


def _check_channel_given(args, command, si):
    """Raise unless the flags give the channel in full (dimensionless or SI, not a mix): there is no case file."""
    required = ("grain_diameter", "channel_width", "grain_density", "restitution", "wall_restitution") if si else \
        tuple(name for name, _ in PARAMS.values())
    for name in required:
        if getattr(args, name, None) is None:
            # (with --si the SI flags are the required ones: "unless --si" would point the wrong way)
            unless = "" if command == "sweep" else " (required with --si unless --case)" if si else \
                " (required unless --si or --case)"
            raise InputError(name, "given" + unless, None)
    if si and args.free_space is None and args.solid_fraction is None:
        raise InputError("free_space/solid_fraction", "one of the two (not both, not neither)", None)
    if not si:
        for dest in ("grain_diameter", "channel_width", "grain_density", "restitution", "solid_fraction",
                     "max_packing", "gravity", "b"):
            if getattr(args, dest, None) is not None:
                raise InputError(dest, "used only with --si", getattr(args, dest))


def emit(res, fmt, path):
    """Print or write a single solution as summary, JSON or CSV (ChannelSolution or PhysicalSolution)."""
    import json

    if fmt == "csv":
        if not path:
            raise InputError("output.path", "a file name for csv output", path)
        res.to_csv(path)  # ChannelSolution, or PhysicalSolution (SI, units in the header)
        print(f"wrote {path}")
        return
    text = res.summary() if fmt == "summary" else json.dumps(res.to_dict(), allow_nan=False)
    if path:
        with open(path, "w") as fh:
            fh.write(text + "\n")
        print(f"wrote {path}")
    else:
        print(text)


def out_folder(path, flag="--out"):
    """Return an output folder: it may exist (as a folder) or not yet; a file of that name is an error (exit 2)."""
    from pathlib import Path

    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(flag, "a folder (it is created if missing)", str(path), "a file of that name exists")
    return path


def out_file(path, flag):
    """Return an output file: not a folder, in an existing folder (exit 2 otherwise)."""
    from ..sweep import check_output_file

    try:
        return check_output_file(flag, path)
    except InputError as exc:
        raise exc.renamed(flag) from None
