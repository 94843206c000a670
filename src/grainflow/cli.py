"""The ``grainflow`` command: a thin layer over the public API.

Exit status: 0 success, 1 solver failure (one line on stderr), 2 bad input
(one line on stderr naming the flag and its allowed range), 130 interrupted.
No command prints a traceback: an unexpected exception is one line too (set
``GRAINFLOW_DEBUG=1`` to see the traceback).
"""

from __future__ import annotations

import argparse
import os
import sys

from . import validate
from .errors import InputError, SolverError, one_line
from .problem import PARAMETERS

_R = {name: par.allowed for name, par in PARAMETERS.items()}  # the ranges the help states: those enforced
_PARAMS = {  # CLI flag -> (API name, help)
    "--gamma": ("gamma", f"grain-grain inelasticity gamma = b(1 - eps^2), in {_R['gamma']}"),
    "--delta": ("delta", f"grain diameter / channel width d/h, in {_R['delta']}"),
    "--free-space": ("free_space", f"free-space parameter Delta H = Delta h / h, in {_R['free_space']}"),
    "--wall-restitution": ("wall_restitution", "grain-wall restitution e_w in [0, 1] (1: adiabatic wall, needs "
                                               "gamma > 0)"),
}
_CONSTANTS = {"--t": "t", "--q": "q", "--r": "r", "--a": "a"}
_CONSTANT_HELP = f"model constant %s, in {_R['t']} (default 1)"
_SI = {  # --si flags -> (PhysicalChannel name, help)
    "--grain-diameter": ("grain_diameter", "grain diameter with units, e.g. '1 mm' (required)"),
    "--channel-width": ("channel_width", "channel width with units, e.g. '5 cm' (required)"),
    "--grain-density": ("grain_density", "grain material density with units, e.g. '2500 kg/m^3' (required)"),
    "--restitution": ("restitution", "grain-grain restitution eps in [0, 1]; gamma = b (1 - eps^2) (required)"),
    "--solid-fraction": ("solid_fraction", "mean solid fraction (instead of --free-space): Delta H = 1 - nu/nu_max"),
    "--max-packing": ("max_packing", "maximum solid fraction nu_max (default pi/6)"),
    "--gravity": ("gravity", "gravity with units (default '9.81 m/s^2')"),
    "--b": ("b", "constant b of gamma = b (1 - eps^2) (default 1)"),
}
_SLIP = {"--slip-length": ("slip_length", "wall slip length in grain diameters, u = c du/dy (default 0: no slip; "
                                          "q (2 - f)/(2 f) for a fraction f of diffuse wall collisions: see "
                                          "--diffuse-fraction)")}
_RIGHT_WALL = {  # CLI flag -> (API name, help): the wall at Y = 1 when it differs
    "--wall-restitution-right": ("wall_restitution_right", "restitution of the wall at Y = 1 (default: as --wall-restitution)"),
    "--a-right": ("a_right", "wall-loss constant a of the wall at Y = 1 (default: as --a)"),
    "--slip-length-right": ("slip_length_right", "slip length of the wall at Y = 1 (default: as --slip-length)"),
}


_TRANSIENT = {  # CLI flag -> (destination, metavar, help) of grainflow transient
    "--t-end": ("t_end", "T", "last time in units sqrt(h/g) (default 1000; the run stops at the steady state)"),
    "--initial": ("initial", "{rest,steady}", "rest (U = 0, uniform V; default) or steady"),
    "--initial-thermal-velocity": ("initial_thermal_velocity", "V",
                                   "uniform V of the start from rest (default: the V of the steady pressure)"),
    "--points": ("transient_points", "N",
                 "Chebyshev intervals, even, in [8, 512] (default: from the band's Airy length)"),
    "--rtol": ("rtol", "TOL", "local error tolerance of the time steps, in (1e-13, 0.1] (default 1e-4)"),
    "--output-times": ("output_times", "TIMES", "snapshot times: list A,B,C or range START:STOP:NUM[:log] "
                                                "(default: 0 and 60 log-spaced up to --t-end)"),
    "--animation": ("animation", "{gif,mp4,none}", "gif (default), mp4 (needs ffmpeg) or none"),
    "--out": ("transient_out", "DIR", "output folder (default: transient)"),
}


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line, exit 2, no usage dump
        self.exit(2, f"{self.prog}: error: {one_line(message)}\n")


def _flag_of(parameter: str) -> str:
    for flag, (name, _) in _PARAMS.items():
        if name == parameter:
            return flag
    for flag, name in _CONSTANTS.items():
        if name == parameter:
            return flag
    for flag, (name, _) in (*_RIGHT_WALL.items(), *_SLIP.items()):
        if name == parameter:
            return flag
    for flag, (name, _) in _SI.items():
        if name == parameter:
            return flag
    return {"n_points": "--points", "method": "--method", "free_space/solid_fraction": "--free-space/--solid-fraction",
            "wall_thermal_velocity": "--target-wall-velocity", "mean_flow_velocity": "--target-mean-velocity",
            "fit": "--fit", "diffuse_fraction": "--diffuse-fraction", "chunk_size": "--chunk-size", "workers": "--workers",
            "plug_threshold": "--plug-threshold", "out": "--out", "gamma/delta": "--gamma/--delta",
            "scheduler": "--scheduler", "stop_at_steady": "--no-stop-at-steady", "csv": "--csv", "jobs": "--jobs",
            "np": "--np", "scaling_delta": "--scaling-delta",
            **{dest: flag for flag, (dest, _, _) in _TRANSIENT.items()}}.get(parameter, parameter)


def _add_constant_and_wall_flags(parser, slip_note=""):
    """Model constants, slip and the wall at Y = 1: the same flags for solve and transient."""
    for flag, name in _CONSTANTS.items():
        parser.add_argument(flag, dest=name, default=None, metavar="X", help=_CONSTANT_HELP % name)
    for flag, (name, hlp) in _SLIP.items():
        parser.add_argument(flag, dest=name, default=None, metavar="X", help=hlp + slip_note)
    parser.add_argument("--diffuse-fraction", dest="diffuse_fraction", default=None, metavar="F",
                        help="instead of --slip-length: fraction f in (0, 1] of diffuse wall collisions, "
                             "c/d = q (2 - f)/(2 f)")
    for flag, (name, hlp) in _RIGHT_WALL.items():
        parser.add_argument(flag, dest=name, default=None, metavar="X", help=hlp)


def _parser() -> argparse.ArgumentParser:
    from . import __version__

    p = _Parser(prog="grainflow", description="Kinetic grain flow in a vertical channel (Haff's model).",
                epilog="Run 'grainflow COMMAND --help' for the options of a command.")
    p.add_argument("--version", action="version", version=f"grainflow {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", title="commands", parser_class=_Parser)

    s = sub.add_parser("solve", help="steady, fully developed channel (dimensionless, or --si)")
    for flag, (name, hlp) in _PARAMS.items():
        s.add_argument(flag, dest=name, default=None, metavar="X", help=hlp + " (required unless --si)")
    s.add_argument("--case", metavar="FILE", help="start from this case file; the flags override it")
    si = s.add_argument_group("physical units (--si)")
    si.add_argument("--si", action="store_true", help="give the channel in physical units (the flags below)")
    for flag, (name, hlp) in _SI.items():
        si.add_argument(flag, dest=name, default=None, metavar="Q", help=hlp)
    _add_constant_and_wall_flags(s)
    s.add_argument("--method", default=None, metavar="{fast,magnus,shooting}",
                   help="steady method: fast (default, compiled), magnus (pure numpy) or shooting (Haff's)")
    s.add_argument("--points", dest="n_points", default=None, metavar="N",
                   help="output grid points, in [3, 1000001] (default 201)")
    fmt = s.add_mutually_exclusive_group()
    fmt.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    fmt.add_argument("--csv", metavar="FILE", help="write the profiles to FILE as CSV")

    w = sub.add_parser("sweep", help="parameter study over the product of lists and ranges, to NetCDF",
                       description="Each parameter is a value X, a list A,B,C or a range START:STOP:NUM[:log]. "
                                   "The full product is solved; interrupted runs resume with the same command.")
    for flag, (name, hlp) in _PARAMS.items():
        w.add_argument(flag, dest=name, default=None, metavar="SPEC", help=hlp + " (required unless --case)")
    for flag, name in _CONSTANTS.items():
        w.add_argument(flag, dest=name, default=None, metavar="SPEC", help=_CONSTANT_HELP % name)
    for flag, (name, hlp) in (*_SLIP.items(), *_RIGHT_WALL.items()):
        w.add_argument(flag, dest=name, default=None, metavar="SPEC", help=hlp)
    w.add_argument("--case", metavar="FILE", help="start from this case file; the flags override it")
    w.add_argument("--out", default="sweep.nc", help="NetCDF output file (default sweep.nc)")
    w.add_argument("--csv", metavar="FILE", help="also write a CSV table, one row per point")
    w.add_argument("--workers", metavar="N", help="local threads, at least 1 (default: all cores)")
    w.add_argument("--scheduler", metavar="ADDRESS", help="run the chunks on this Dask distributed scheduler")
    w.add_argument("--chunk-size", dest="chunk_size", default=None, metavar="N",
                   help="points per chunk, the unit of work and of resumption (default 20000)")
    w.add_argument("--plug-threshold", dest="plug_threshold", default=None, metavar="X",
                   help="plug where V < X max V (default 0.01)")
    w.add_argument("--overwrite", action="store_true", help="replace an output file that holds another sweep")
    w.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")

    mp = sub.add_parser("map", help="regime map over (gamma, delta) and the shear-band scaling figure (PNG, PDF, NetCDF)")
    mp.add_argument("--out", default="maps", help="output folder (default: maps)")
    mp.add_argument("--gamma", default="1e-4:1:81:log", metavar="SPEC", help="gamma range of the map (default 1e-4:1:81:log)")
    mp.add_argument("--delta", default="1e-4:0.3:81:log", metavar="SPEC", help="delta range of the map (default 1e-4:0.3:81:log)")
    mp.add_argument("--scaling-delta", dest="scaling_delta", default="1e-5,1e-4,1e-3,1e-2", metavar="LIST",
                    help="grain sizes of the scaling figure (default 1e-5,1e-4,1e-3,1e-2)")
    mp.add_argument("--case", metavar="FILE", help="take the fixed parameters from this case file (flags override)")
    mp.add_argument("--free-space", dest="free_space", default=None, metavar="X", help="free space Delta H (default 0.1)")
    mp.add_argument("--wall-restitution", dest="wall_restitution", default=None, metavar="X",
                    help="grain-wall restitution e_w (default 0.66, the paper's Fig. 2, unless a --case file gives it)")
    for flag, name in _CONSTANTS.items():
        mp.add_argument(flag, dest=name, default=None, metavar="X", help=_CONSTANT_HELP % name)
    mp.add_argument("--workers", metavar="N", help="local threads (default: all cores)")
    mp.add_argument("--scheduler", metavar="ADDRESS", help="run on this Dask distributed scheduler")
    mp.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")

    iv = sub.add_parser("invert", help="find e_w for a wall thermal velocity, or Delta H for a discharge")
    tg = iv.add_mutually_exclusive_group(required=True)
    tg.add_argument("--target-wall-velocity", dest="target_v0", metavar="V0",
                    help="wanted V at the walls (dimensionless): solve for the wall restitution e_w")
    tg.add_argument("--target-mean-velocity", dest="target_u", metavar="U",
                    help="wanted mean flow velocity = dimensionless discharge: solve for the free space Delta H")
    iv.add_argument("--case", metavar="FILE", help="start from this case file; the flags override it")
    for flag, (name, hlp) in _PARAMS.items():
        iv.add_argument(flag, dest=name, default=None, metavar="X", help=hlp)
    for flag, name in _CONSTANTS.items():
        iv.add_argument(flag, dest=name, default=None, metavar="X", help=_CONSTANT_HELP % name)
    iv.add_argument("--json", action="store_true", help="print the solution as one JSON object")

    ft = sub.add_parser("fit", help="fit model constants to measured or computed profiles by weighted least squares",
                        description="Fit constants of the model to profiles across the channel: a CSV (y and any of "
                                    "flow_velocity, thermal_velocity, granular_temperature, gap, gap_over_diameter, "
                                    "solid_fraction, each with an optional <name>_err; units in the header as "
                                    "'y [mm]' or by --units), the CSV of grainflow solve (also --si) or grainflow dem, "
                                    "or the transient.nc of grainflow transient. The start and fixed values come "
                                    "from the file's recorded inputs unless flags or --case give them.")
    ft.add_argument("data", help="profile file: CSV, or the NetCDF file of grainflow transient")
    ft.add_argument("--fit", dest="fit_names", required=True, metavar="NAMES",
                    help="comma-separated constants to fit among q, r, a, b, wall_restitution, slip_length, "
                         "a_right, wall_restitution_right, slip_length_right (the wall at Y = 1) and free_space "
                         "(with density data: q, r, b, a and Delta H scale together); t is not determined by "
                         "profiles")
    ft.add_argument("--observables", metavar="NAMES",
                    help="comma-separated columns to fit (default: flow_velocity, one of granular_temperature / "
                         "thermal_velocity and one of solid_fraction / gap_over_diameter / gap, a column with error "
                         "bars first)")
    ft.add_argument("--units", dest="data_units", metavar="NAME=UNIT,...",
                    help="units of columns whose header gives none, e.g. y=mm,flow_velocity=m/s")
    ft.add_argument("--y-unit", dest="y_unit", metavar="UNIT", help="unit of the column y, e.g. mm (as --units y=UNIT)")
    ft.add_argument("--time", dest="snapshot_time", metavar="T",
                    help="NetCDF file of grainflow transient: the snapshot nearest to time T (default: the last)")
    ft.add_argument("--plot", metavar="FILE", help="write data against model to FILE (.png, .pdf or .svg)")
    ft.add_argument("--dimension", metavar="D", default=None,
                    help="2 (disks) or 3 (spheres): the density law nu = nu_cell (1 + s/d)^-D and T = V^2/D of the "
                         "data (default: as a grainflow dem file records, else 3)")
    ft.add_argument("--case", metavar="FILE", help="start from this case file; the flags override it")
    for flag, (name, hlp) in _PARAMS.items():
        ft.add_argument(flag, dest=name, default=None, metavar="X",
                        help=hlp + " (default: as the data file records)")
    fsi = ft.add_argument_group("physical units (--si): the channel of SI data, and the start")
    fsi.add_argument("--si", action="store_true", help="give the channel in physical units (the flags below)")
    for flag, (name, hlp) in _SI.items():
        fsi.add_argument(flag, dest=name, default=None, metavar="Q", help=hlp)
    _add_constant_and_wall_flags(ft)

    ru = sub.add_parser("run", help="run a TOML case file (a single solve, or a sweep if values are ranges)")
    ru.add_argument("case", help="the case file (write one with `grainflow init`)")
    ru.add_argument("overrides", nargs="*", metavar="section.key=value", help="override keys of the file")
    ru.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar (sweeps)")
    ini = sub.add_parser("init", help="write an annotated default case file")
    ini.add_argument("path", nargs="?", default="case.toml", help="where (default case.toml)")
    ini.add_argument("--force", action="store_true", help="overwrite an existing file")

    tr = sub.add_parser("transient", help="integrate in time from rest (or the steady state): NetCDF, figure, animation",
                        description="Unsteady channel flow (docs/model.md, 'Transient flow'). The run writes checkpoints into "
                                    "--out; an interrupted run resumes with the same command.")
    for flag, (name, hlp) in _PARAMS.items():
        tr.add_argument(flag, dest=name, default=None, metavar="X", help=hlp + " (required unless --case)")
    tr.add_argument("--case", metavar="FILE", help="start from this case file ([channel], [wall], [transient]); "
                                                   "the flags override it")
    _add_constant_and_wall_flags(tr, slip_note="; inf: a frictionless wall")
    tsi = tr.add_argument_group("physical units (--si): the channel in SI, integrated in its dimensionless form")
    tsi.add_argument("--si", action="store_true", help="give the channel in physical units (the flags below)")
    for flag, (name, hlp) in _SI.items():
        tsi.add_argument(flag, dest=name, default=None, metavar="Q", help=hlp)
    for flag, (dest, metavar, hlp) in _TRANSIENT.items():
        tr.add_argument(flag, dest=dest, default=None, metavar=metavar, help=hlp)
    tr.add_argument("--no-stop-at-steady", dest="stop_at_steady", action="store_const", const="false", default=None,
                    help="integrate to --t-end even after the steady state is reached")
    tr.add_argument("--overwrite", action="store_true", help="discard a checkpoint of another run in --out")
    tr.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")

    su = sub.add_parser("startup", help="development time from rest against delta, gamma and Delta H (figure, NetCDF)")
    su.add_argument("--out", default="startup", help="output folder (default: startup)")
    su.add_argument("--workers", metavar="N", help="runs at once (default: all cores)")
    su.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")

    dm = sub.add_parser("dem", help="the same channel as a LAMMPS particle simulation, compared with the model",
                        description="Discrete-element simulation (LAMMPS) of the case's channel: frozen-grain walls, "
                                    "steady-state detection, block-averaged profiles, the model side by side (figure, "
                                    "table, fit). Runs resume from their restart files: run the same command again.")
    dm.add_argument("items", nargs="*", metavar="CASE.toml | section.key=value",
                    help="case files (several run side by side) and overrides applied to every case, "
                         "e.g. dem.dimension=3 wall.restitution=0.8")
    dm.add_argument("--out", metavar="DIR", help="output folder (default: dem.out; with several cases DIR/<case name>)")
    dm.add_argument("--np", dest="np", metavar="N", help="MPI ranks per run (default: dem.np, 1)")
    dm.add_argument("--jobs", metavar="J", help="cases at once (default: one per core, at most the number of cases)")
    dm.add_argument("--overwrite", action="store_true", help="discard a run of other parameters in the output folder")
    dm.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bars")

    f = sub.add_parser("paper", help="reproduce the paper's Figures 2-6 (PNG, PDF and CSV tables)")
    f.add_argument("--out", default="paper-figures", help="output folder (default: paper-figures)")
    return p


def _float(name, text, allowed):
    """A number typed on the command line (the rules of grainflow.validate), range checked by the caller."""
    import math

    v = validate.to_float(name, text, allowed)
    if not math.isfinite(v):
        raise InputError(name, allowed, text)
    return v


#: CLI destinations -> case keys: the flags are overrides of a case (grainflow.case), one parameter path
_DEST_KEY = {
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


def _case_from_flags(args, command):
    """The case of a ``solve`` or ``sweep`` command line: its --case file (or the defaults) overridden by the flags."""
    from .case import Case

    si = getattr(args, "si", False)
    if si:
        for name in ("gamma", "delta"):
            if getattr(args, name) is not None:
                raise InputError(name, "not given with --si (it follows from --restitution, --grain-diameter and "
                                 "--channel-width)", getattr(args, name))
    overrides = ["si.enabled=true"] if si else []
    if getattr(args, "diffuse_fraction", None) is not None:
        from .model import slip_length_from_diffuse_fraction

        if args.slip_length is not None:
            raise InputError("diffuse_fraction", "given without --slip-length", args.diffuse_fraction)
        q = _float("q", args.q, "in (0, inf)") if args.q is not None else 1.0
        args.slip_length = repr(slip_length_from_diffuse_fraction(_float("diffuse_fraction", args.diffuse_fraction,
                                                                         "in (0, 1]"), q))
    for dest, key in _DEST_KEY.items():
        v = getattr(args, dest, None)
        if v is None:
            continue
        if si and dest == "free_space":
            key = "si.free_space"
        overrides.append(f"{key}={v}")
    if getattr(args, "case", None):
        return Case.load(args.case, overrides)
    # without a case file the channel must be given in full on the command line
    required = ("grain_diameter", "channel_width", "grain_density", "restitution", "wall_restitution") if si else \
        tuple(name for name, _ in _PARAMS.values())
    for name in required:
        if getattr(args, name, None) is None:
            raise InputError(name, "given" + ("" if command == "sweep" else " (required unless --si or --case)"), None)
    if si and args.free_space is None and args.solid_fraction is None:
        raise InputError("free_space/solid_fraction", "one of the two (not both, not neither)", None)
    if not si:
        for dest in ("grain_diameter", "channel_width", "grain_density", "restitution", "solid_fraction",
                     "max_packing", "gravity", "b"):
            if getattr(args, dest, None) is not None:
                raise InputError(dest, "used only with --si", getattr(args, dest))
    return Case.from_mapping({}, overrides, source="command line")


def _emit(res, fmt, path):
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


def _run_case(args) -> int:
    from .case import Case

    case = Case.load(args.case, args.overrides)
    res = case.run(progress=args.progress)
    if hasattr(res, "paths"):  # a transient case
        print(res.summary())
        return 0
    if case.is_sweep:
        print(f"wrote {res.path}: {res.n_points} points, {res.n_failed} failed, {res.computed_chunks} chunks computed, "
              f"{res.reused_chunks} reused")
        return 0
    _emit(res, case.values["output"]["format"], case.values["output"]["path"])
    return 0


def _run_dem(args) -> int:
    import os
    from pathlib import Path

    from .case import Case
    from .dem.cases import run_dem_cases

    files = [x for x in args.items if "=" not in x]
    overrides = [x for x in args.items if "=" in x]
    if not files:  # a particle simulation takes minutes to hours: never start one that was not asked for by name
        print(_parser()._subparsers._group_actions[0].choices["dem"].format_usage().rstrip(), file=sys.stderr)
        print("grainflow dem: error: give a case file (e.g. examples/dem/ci.toml, about 10 s; "
              "write one with grainflow init); a run takes minutes to hours", file=sys.stderr)
        return 2
    if args.np is not None:
        overrides.append(f"dem.np={validate.integer('np', args.np, 1, 4096)}")
    cases = [Case.load(f, overrides) for f in files]
    for c in cases:
        if c.is_sweep:
            raise InputError("case", "single values for a DEM run (no lists or ranges)", c.source)
    if len(cases) == 1:
        outs = [Path(args.out or cases[0].values["dem"]["out"])]
    else:
        stems = [Path(f).stem for f in files]
        if len(set(stems)) < len(stems):
            raise InputError("case", "files with different names (each gets the folder <out>/<name>)", files)
        outs = [Path(args.out or "dem") / s for s in stems]
    if args.out is not None:
        _out_folder(args.out)
    for out in outs:
        _out_folder(out)
    if args.jobs is None:
        ranks = max(c.values["dem"]["np"] if isinstance(c.values["dem"]["np"], int) else 1 for c in cases)
        jobs = max(1, min(len(cases), (os.cpu_count() or 1) // max(1, ranks)))
    else:
        jobs = validate.integer("jobs", args.jobs, 1, 1024)
    results = run_dem_cases(cases, outs, jobs=jobs, progress=args.progress, overwrite=args.overwrite)
    status = 0
    for out, res in zip(outs, results):
        if isinstance(res, InputError):
            raise res
        if isinstance(res, Exception):
            print(f"grainflow dem: {out}: failed: {res}", file=sys.stderr)
            status = 1
            continue
        result, cmp = res
        print(f"== {out}")
        print(result.summary())
        if cmp is not None:
            print(cmp.summary())
        print(f"wrote {out}/ (dem.nc, series.png" + (", compare.png, table.csv, profiles.csv" if cmp else "") + ")")
    return status


def _out_folder(path, flag="--out"):
    """An output folder: it may exist (as a folder) or not yet; a file of that name is an error (exit 2)."""
    from pathlib import Path

    path = Path(path)
    if path.exists() and not path.is_dir():
        raise InputError(flag, "a folder (it is created if missing)", str(path), "a file of that name exists")
    return path


def _out_file(path, flag):
    """An output file: not a folder, in an existing folder (exit 2 otherwise)."""
    from .sweep import check_output_file

    try:
        return check_output_file(flag, path)
    except InputError as exc:
        raise exc.renamed(flag) from None


def main(argv=None) -> int:
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:  # no command: the usage and the list of commands
        parser.print_help(sys.stderr)
        return 2
    try:
        return _dispatch(args)
    except InputError as exc:
        msg = str(exc)
        flag = _flag_of(exc.parameter)
        if args.command in ("solve", "sweep", "invert", "fit", "transient", "map"):
            dest = {k: d for d, k in _DEST_KEY.items()}.get(exc.parameter)
            if dest is not None:  # name the flag the user typed, not the case key behind it
                if getattr(args, "si", False) and exc.parameter == "si.free_space":
                    dest = "free_space"
                flag = _flag_of(dest)
        if flag.startswith("--") and msg.startswith(exc.parameter + " "):
            msg = flag + msg[len(exc.parameter):]  # "--gamma must be ..."
        print(f"grainflow {args.command}: error: {one_line(msg)}", file=sys.stderr)
        return 2
    except SolverError as exc:
        print(f"grainflow {args.command}: solver failed: {one_line(str(exc))}", file=sys.stderr)
        return 1
    except BrokenPipeError:  # the reader went away (| head): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1
    except OSError as exc:
        print(f"grainflow {args.command}: error: {one_line(str(exc))}", file=sys.stderr)
        return 2
    except MemoryError:
        print(f"grainflow {args.command}: error: out of memory (ask for fewer points or a smaller study)",
              file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        hint = ""
        if args.command in ("sweep", "map"):
            hint = "; finished chunks are kept: run the same command again to resume"
        elif args.command == "dem":
            hint = "; finished segments are kept: run the same command again to resume from the last restart file"
        elif args.command == "transient" or (args.command == "run" and getattr(args, "case", None)):
            hint = "; the last checkpoint is kept: run the same command again to resume"
        print(f"grainflow {args.command}: interrupted{hint}", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 (a bug: one line for the user, the traceback on request)
        if os.environ.get("GRAINFLOW_DEBUG"):
            raise
        print(f"grainflow {args.command}: internal error: {type(exc).__name__}: {one_line(str(exc), 300)} "
              "(please report it; GRAINFLOW_DEBUG=1 shows the traceback)", file=sys.stderr)
        return 1


def _dispatch(args) -> int:
    """Run the command of parsed ``args`` (errors are turned into exit statuses by :func:`main`)."""
    if args.command == "solve":
        if args.csv:
            _out_file(args.csv, "--csv")  # before the work
        case = _case_from_flags(args, "solve")
        if case.is_sweep:
            raise InputError("solve", "single values (use grainflow sweep for lists and ranges)", "a range")
        res = case.run()
        _emit(res, "json" if args.json else "csv" if args.csv else "summary", args.csv)
    elif args.command == "sweep":
        from .sweep import run_sweep

        spec = _case_from_flags(args, "sweep").sweep_spec()
        res = run_sweep(spec, args.out, csv=args.csv, workers=args.workers, scheduler=args.scheduler,
                        progress=args.progress, overwrite=args.overwrite)
        dims = " x ".join(f"{d}[{len(spec.values[d])}]" for d in spec.dims) or "one point"
        print(f"wrote {res.path}: {res.n_points} points ({dims}), {res.n_failed} failed, "
              f"{res.computed_chunks} chunks computed, {res.reused_chunks} reused, {res.seconds:.1f} s")
        if res.csv_path:
            print(f"wrote {res.csv_path}")
    elif args.command == "map":
        from .case import Case
        from .maps import band_scaling, regime_map

        _out_folder(args.out)
        # the fixed parameters come through the case path like every other command's
        if args.wall_restitution is None and not args.case:
            args.wall_restitution = "0.66"
        overrides = [f"{_DEST_KEY[d]}={getattr(args, d)}" for d in ("free_space", "wall_restitution", "t", "q", "r", "a")
                     if getattr(args, d) is not None]
        case = Case.load(args.case, overrides) if args.case else Case.from_mapping({}, overrides)
        v = case.values
        common = dict(free_space=v["channel"]["free_space"], wall_restitution=v["wall"]["restitution"],
                      t=v["channel"]["t"], q=v["channel"]["q"], r=v["channel"]["r"], a=v["wall"]["a"],
                      progress=args.progress, scheduler=args.scheduler, workers=args.workers)
        for path in regime_map(args.out, gamma=args.gamma, delta=args.delta, **common):
            print(path)
        for path in band_scaling(args.out, deltas=args.scaling_delta, **common):
            print(path)
    elif args.command == "invert":
        import json

        from .inverse import free_space_for, wall_restitution_for

        # the unknown itself need not be given: a placeholder, replaced by the solution
        if args.target_v0 is not None and args.wall_restitution is None:
            args.wall_restitution = "0.5"
        if args.target_u is not None and args.free_space is None:
            args.free_space = "0.1"
        case = _case_from_flags(args, "invert")
        problem = case.problem()
        if args.target_v0 is not None:
            value, sol = wall_restitution_for(problem, _float("wall_thermal_velocity", args.target_v0,
                                                              "a positive number"))
            line = f"wall_restitution = {value!r}"
        else:
            value, sol = free_space_for(problem, _float("mean_flow_velocity", args.target_u, "a positive number"))
            line = f"free_space = {value!r}"
        print(json.dumps({**sol.to_dict(), "solved_for": line}) if args.json else line + "\n" + sol.summary())
    elif args.command == "fit":
        import math

        from .fitting import ChannelScale, check_plot_path, fit_constants, plot_fit, read_profiles

        # errors about the data file, the recorded inputs and the fit's own options are printed as they are
        # (they name the file, row and column, or the option); the others name their flag below
        own = {"plot": "--plot", "units": "--units", "y_unit": "--y-unit", "time": "--time",
               "observables": "--observables", "dimension": "--dimension"}
        given = [f for f, (d, _) in {**_PARAMS, **_SI, **_SLIP, **_RIGHT_WALL}.items()
                 if getattr(args, d, None) is not None]
        given += [f for f, d in _CONSTANTS.items() if getattr(args, d, None) is not None]
        given += ["--diffuse-fraction"] if args.diffuse_fraction is not None else []
        filled = {}  # flag destination -> where the data file records the value given to it
        try:
            if args.plot:
                check_plot_path(args.plot)  # before any work
            units = {}
            for item in (args.data_units or "").split(","):
                if item.strip():
                    k, sep, u = item.partition("=")
                    if not sep or not k.strip() or not u.strip():
                        raise InputError("units", "NAME=UNIT[,NAME=UNIT...], e.g. y=mm,flow_velocity=m/s", item)
                    units[k.strip()] = u.strip()
            if args.y_unit is not None:
                if "y" in units and units["y"] != args.y_unit:
                    raise InputError("y_unit", "the unit of y given once (here also by --units)", args.y_unit)
                units["y"] = args.y_unit
            table = read_profiles(args.data, time=args.snapshot_time, units=units)
            # without --case the file's recorded inputs fill every flag not given (flags override them)
            if not args.case:
                si = bool(args.si) or (table.records_si_channel and args.gamma is None and args.delta is None)
                rec = table.recorded_inputs(si=si)
                args.si = si
                if si and (args.free_space is not None or args.solid_fraction is not None):
                    rec.pop("free_space", None), rec.pop("solid_fraction", None)
                if args.diffuse_fraction is not None:
                    rec.pop("slip_length", None)
                for n, text in rec.items():
                    if getattr(args, n, "no such flag") is None:
                        setattr(args, n, text)
                        filled[n] = table.recorded_where(n)
                required = ("grain_diameter", "channel_width", "grain_density", "restitution",
                            "wall_restitution") if si else tuple(name for name, _ in _PARAMS.values())
                for name in required:
                    if getattr(args, name) is None:
                        raise InputError(name, "given: by its flag, a --case file or the data file's recorded "
                                         "inputs", None)
                if si and args.free_space is None and args.solid_fraction is None:
                    raise InputError("free_space/solid_fraction", "given (one of the two): by its flag, a --case "
                                     "file or the data file's recorded inputs", None)
            # the density law and b of a dimensionless fit: flags, else what an SI file records
            extra = {}
            if not args.si:
                si_rec = table.recorded_inputs(si=True)
                for n in ("max_packing", "b"):
                    extra[n] = getattr(args, n) if getattr(args, n) is not None else si_rec.get(n)
                    setattr(args, n, None)
            try:
                prob = _case_from_flags(args, "fit").problem()
            except InputError as exc:
                dest = "free_space" if exc.parameter == "si.free_space" else \
                    {k: d for d, k in _DEST_KEY.items()}.get(exc.parameter, exc.parameter)
                if dest in filled:  # a bad value recorded in the file: say where it is
                    raise InputError(filled[dest], exc.allowed, exc.value, exc.reason) from None
                raise
            if hasattr(prob, "problem"):  # a PhysicalChannel
                for n in ("slip_length", "wall_restitution_right", "a_right", "slip_length_right"):
                    v = getattr(args, n, None)
                    have = getattr(prob.problem, n)
                    if v is not None and (have is None or float(have) != _float(n, v, "a number")):
                        raise InputError(n, "used only without --si (the SI channel has two equal walls "
                                         "without slip)", v)
                start, b0, packing = prob.problem, prob.b, prob.max_packing
                origin = f"--case {args.case}" if args.case else \
                    "the data file's recorded channel" if "channel_width" in filled else "the --si flags"
                scale = ChannelScale.from_channel(prob, origin)
            else:
                start, scale = prob, None  # SI columns then need the channel the file records
                b0 = _float("b", extra["b"], "a positive number") if extra.get("b") is not None else 1.0
                packing = _float("max_packing", extra["max_packing"], "in (0, 1)") \
                    if extra.get("max_packing") is not None else None
            dim_text = args.dimension if args.dimension is not None else \
                table.recorded.get("dem_dimension", ("3",))[0]
            if str(dim_text).strip() not in ("2", "3"):
                raise InputError("dimension", "2 (disks) or 3 (spheres)", dim_text)
            data = table.data(scale=scale, observables=args.observables)
            fit = fit_constants(start, data, args.fit_names, b=b0, max_packing=packing,
                                dimension=int(str(dim_text).strip()))
        except InputError as exc:
            if exc.parameter in own:
                print(f"grainflow fit: error: {own[exc.parameter]}: {exc}", file=sys.stderr)
                return 2
            if exc.parameter in filled:  # e.g. the infinite slip of a recorded frictionless wall
                exc = InputError(filled[exc.parameter], exc.allowed, exc.value, exc.reason)
            if exc.parameter.startswith(str(args.data)) or exc.parameter == "channel":
                print(f"grainflow fit: error: {exc}", file=sys.stderr)
                return 2
            raise
        print(data.describe())
        sources = ([f"--case {args.case}"] if args.case else []) + \
            ([f"the data file's recorded inputs ({', '.join(filled)})"] if filled else []) + \
            ([f"the flags {' '.join(given)}"] if given else [])
        print("start and fixed values from " + ("; ".join(sources) or "the defaults"))
        print(fit.summary())
        if args.plot:
            print(f"wrote {plot_fit(fit, data, args.plot)}")
    elif args.command == "init":
        from pathlib import Path

        from .case import init_text

        p = Path(args.path)
        if p.exists() and not args.force:
            raise InputError("path", "a new file (or pass --force)", str(p), "it exists")
        p.write_text(init_text())
        print(f"wrote {p}")
    elif args.command == "transient":
        from .transient_output import run_transient_case

        if args.transient_out is not None:
            _out_folder(args.transient_out)
        if args.output_times is not None:  # a list or range stays a string for the case
            args.output_times = '"' + args.output_times.replace('"', "") + '"'
        for dest in ("initial", "animation", "transient_out"):
            if getattr(args, dest) is not None:
                setattr(args, dest, '"' + getattr(args, dest).replace('"', "") + '"')
        case = _case_from_flags(args, "transient")
        print(run_transient_case(case, progress=args.progress, overwrite=args.overwrite).summary())
    elif args.command == "startup":
        from .transient_output import startup_study

        workers = None if args.workers is None else validate.integer("workers", args.workers, 1, 1024)
        for path in startup_study(_out_folder(args.out), workers=workers, progress=args.progress):
            print(path)
    elif args.command == "run":
        return _run_case(args)
    elif args.command == "dem":
        return _run_dem(args)
    elif args.command == "paper":
        from .plots import paper_figures

        for path in paper_figures(_out_folder(args.out)):
            print(path)
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
