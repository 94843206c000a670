"""``grainflow sweep`` and ``grainflow map``: parameter studies solved in chunks that a run again resumes."""

from __future__ import annotations

from .common import (
    DEST_KEY,
    RIGHT_WALL,
    SLIP,
    Command,
    add_constant_flags,
    add_param_flags,
    case_from_flags,
    out_folder,
    refuse_kinetic,
)

_RESUME_HINT = "; finished chunks are kept: run the same command again to resume"


def _add_sweep(w):
    """Add the flags of ``grainflow sweep``: each parameter a value, list or range."""
    add_param_flags(w, " (required unless --case)", metavar="SPEC")
    add_constant_flags(w, metavar="SPEC")
    for flag, (name, hlp) in (*SLIP.items(), *RIGHT_WALL.items()):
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


def _cmd_sweep(args) -> int:
    """Solve the product of the parameter values into NetCDF (and CSV) and print what was written."""
    from ..sweep import run_sweep

    case = case_from_flags(args, "sweep")
    refuse_kinetic(args, "a sweep of a kinetic closure runs from its case file: grainflow run", case)
    spec = case.sweep_spec()
    res = run_sweep(spec, args.out, csv=args.csv, workers=args.workers, scheduler=args.scheduler,
                    progress=args.progress, overwrite=args.overwrite)
    dims = " x ".join(f"{d}[{len(spec.values[d])}]" for d in spec.dims) or "one point"
    print(f"wrote {res.path}: {res.n_points} points ({dims}), {res.n_failed} failed, "
          f"{res.computed_chunks} chunks computed, {res.reused_chunks} reused, {res.seconds:.1f} s")
    if res.csv_path:
        print(f"wrote {res.csv_path}")
    return 0


def _add_map(mp):
    """Add the flags of ``grainflow map``."""
    mp.add_argument("--out", default="maps", help="output folder (default: maps)")
    mp.add_argument("--gamma", default="1e-4:1:81:log", metavar="SPEC", help="gamma range of the map (default 1e-4:1:81:log)")
    mp.add_argument("--delta", default="1e-4:0.3:81:log", metavar="SPEC", help="delta range of the map (default 1e-4:0.3:81:log)")
    mp.add_argument("--scaling-delta", dest="scaling_delta", default="1e-5,1e-4,1e-3,1e-2", metavar="LIST",
                    help="grain sizes of the scaling figure (default 1e-5,1e-4,1e-3,1e-2)")
    mp.add_argument("--case", metavar="FILE", help="take the fixed parameters from this case file (flags override)")
    mp.add_argument("--free-space", dest="free_space", default=None, metavar="X", help="free space Delta H (default 0.1)")
    mp.add_argument("--wall-restitution", dest="wall_restitution", default=None, metavar="X",
                    help="grain-wall restitution e_w (default 0.66, the paper's Fig. 2, unless a --case file gives it)")
    add_constant_flags(mp)
    mp.add_argument("--workers", metavar="N", help="local threads (default: all cores)")
    mp.add_argument("--scheduler", metavar="ADDRESS", help="run on this Dask distributed scheduler")
    mp.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")


def _cmd_map(args) -> int:
    """Write the regime map and the shear-band scaling figure and print their paths."""
    from ..case import Case
    from ..maps import band_scaling, regime_map

    out_folder(args.out)
    # the fixed parameters come through the case path like every other command's
    if args.wall_restitution is None and not args.case:
        args.wall_restitution = "0.66"
    overrides = [f"{DEST_KEY[d]}={getattr(args, d)}" for d in ("free_space", "wall_restitution", "t", "q", "r", "a")
                 if getattr(args, d) is not None]
    case = Case.load(args.case, overrides) if args.case else Case.from_mapping({}, overrides)
    refuse_kinetic(args, "it does not apply: the regime map is of Haff's model", case)
    v = case.values
    common = {"free_space": v["channel"]["free_space"], "wall_restitution": v["wall"]["restitution"],
              "t": v["channel"]["t"], "q": v["channel"]["q"], "r": v["channel"]["r"], "a": v["wall"]["a"],
              "progress": args.progress, "scheduler": args.scheduler, "workers": args.workers}
    for path in regime_map(args.out, gamma=args.gamma, delta=args.delta, **common):
        print(path)
    for path in band_scaling(args.out, deltas=args.scaling_delta, **common):
        print(path)
    return 0


SWEEP = Command("sweep", "parameter study over the product of lists and ranges, to NetCDF", _add_sweep, _cmd_sweep,
                description="Each parameter is a value X, a list A,B,C or a range START:STOP:NUM[:log]. "
                            "The full product is solved; interrupted runs resume with the same command.",
                interrupt_hint=_RESUME_HINT, names_case_flags=True,
                flags={"chunk_size": "--chunk-size", "workers": "--workers", "plug_threshold": "--plug-threshold",
                       "out": "--out", "scheduler": "--scheduler", "csv": "--csv"})
MAP = Command("map", "regime map over (gamma, delta) and the shear-band scaling figure (PNG, PDF, NetCDF)",
              _add_map, _cmd_map, interrupt_hint=_RESUME_HINT, names_case_flags=True,
              flags={"gamma/delta": "--gamma/--delta", "scaling_delta": "--scaling-delta", "workers": "--workers",
                     "scheduler": "--scheduler", "out": "--out"})
