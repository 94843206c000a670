"""``grainflow transient`` and ``grainflow startup``: the channel integrated in time."""

from __future__ import annotations

from .. import validate
from .common import (
    Command,
    add_closure_flag,
    add_constant_and_wall_flags,
    add_param_flags,
    add_si_flags,
    case_from_flags,
    out_folder,
    refuse_kinetic,
)

#: why a kinetic closure is refused by grainflow transient
_HAFF_ONLY = "it does not apply: the transient solver is Haff's model only"

_TRANSIENT = {  # CLI flag -> (destination, metavar, help) of grainflow transient
    "--t-end": ("t_end", "T", "last time in units sqrt(h/g) (default 1000; the run stops at the steady state)"),
    "--initial": ("initial", "{rest,steady}", "rest (U = 0, uniform V; default) or steady"),
    "--initial-thermal-velocity": ("initial_thermal_velocity", "V",
                                   "uniform V of the start from rest (default: the V of the steady pressure)"),
    "--points": ("transient_points", "N",
                 "Chebyshev intervals, even, in [8, 512] (default: from the band's Airy length)"),
    "--rtol": ("rtol", "TOL", "local error tolerance of the time steps, in (1e-13, 0.1] (default 1e-4)"),
    "--output-times": ("output_times", "TIMES", ("snapshot times: list A,B,C or range START:STOP:NUM[:log] "
                                                 "(default: 0 and 60 log-spaced up to --t-end)")),
    "--animation": ("animation", "{gif,mp4,none}", "gif (default), mp4 (needs ffmpeg) or none"),
    "--out": ("transient_out", "DIR", "output folder (default: transient)"),
}


def _add_transient(tr):
    """Add the flags of ``grainflow transient``."""
    add_param_flags(tr, " (required unless --case)")
    tr.add_argument("--case", metavar="FILE", help="start from this case file ([channel], [wall], [transient]); "
                                                   "the flags override it")
    add_constant_and_wall_flags(tr, slip_note="; inf: a frictionless wall")
    add_si_flags(tr, "physical units (--si): the channel in SI, integrated in its dimensionless form")
    for flag, (dest, metavar, hlp) in _TRANSIENT.items():
        tr.add_argument(flag, dest=dest, default=None, metavar=metavar, help=hlp)
    tr.add_argument("--no-stop-at-steady", dest="stop_at_steady", action="store_const", const="false", default=None,
                    help="integrate to --t-end even after the steady state is reached")
    tr.add_argument("--overwrite", action="store_true", help="discard a checkpoint of another run in --out")
    tr.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    add_closure_flag(tr, "does not apply (the transient solver is Haff's model only)")


def _cmd_transient(args) -> int:
    """Integrate the channel in time and print the summary of the run."""
    from ..transient_output import run_transient_case

    refuse_kinetic(args, _HAFF_ONLY)
    if args.transient_out is not None:
        out_folder(args.transient_out)
    if args.output_times is not None:  # a list or range stays a string for the case
        args.output_times = '"' + args.output_times.replace('"', "") + '"'
    for dest in ("initial", "animation", "transient_out"):
        if getattr(args, dest) is not None:
            setattr(args, dest, '"' + getattr(args, dest).replace('"', "") + '"')
    case = case_from_flags(args, "transient")
    refuse_kinetic(args, _HAFF_ONLY, case)
    print(run_transient_case(case, progress=args.progress, overwrite=args.overwrite).summary())
    return 0


def _add_startup(su):
    """Add the flags of ``grainflow startup``."""
    su.add_argument("--out", default="startup", help="output folder (default: startup)")
    su.add_argument("--workers", metavar="N", help="runs at once (default: all cores)")
    su.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")


def _cmd_startup(args) -> int:
    """Run the start-up study and print the paths of its figure and NetCDF file."""
    from ..transient_output import startup_study

    workers = None if args.workers is None else validate.integer("workers", args.workers, 1, 1024)
    for path in startup_study(out_folder(args.out), workers=workers, progress=args.progress):
        print(path)
    return 0


TRANSIENT = Command("transient", "integrate in time from rest (or the steady state): NetCDF, figure, animation",
                    _add_transient, _cmd_transient,
                    description="Unsteady channel flow (docs/model.md, 'Transient flow'). The run writes checkpoints "
                                "into --out; an interrupted run resumes with the same command.",
                    interrupt_hint="; the last checkpoint is kept: run the same command again to resume",
                    names_case_flags=True,
                    flags={"stop_at_steady": "--no-stop-at-steady",
                           **{dest: flag for flag, (dest, _, _) in _TRANSIENT.items()}})
STARTUP = Command("startup", "development time from rest against delta, gamma and Delta H (figure, NetCDF)",
                  _add_startup, _cmd_startup, flags={"workers": "--workers", "out": "--out"})
