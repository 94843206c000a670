"""``grainflow run`` and ``grainflow init``: TOML case files."""

from __future__ import annotations

from ..errors import InputError
from .common import Command, emit


def _add_run(ru):
    """Add the arguments of ``grainflow run``."""
    ru.add_argument("case", help="the case file (write one with `grainflow init`)")
    ru.add_argument("overrides", nargs="*", metavar="section.key=value", help="override keys of the file")
    ru.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar (sweeps)")


def _cmd_run(args) -> int:
    """Run a case file: a transient, a sweep or a single solve, and print or write its result."""
    from ..case import Case

    case = Case.load(args.case, args.overrides)
    res = case.run(progress=args.progress)
    if hasattr(res, "paths"):  # a transient case
        print(res.summary())
        return 0
    if case.is_sweep:
        print(f"wrote {res.path}: {res.n_points} points, {res.n_failed} failed, {res.computed_chunks} chunks computed, "
              f"{res.reused_chunks} reused")
        return 0
    emit(res, case.values["output"]["format"], case.values["output"]["path"])
    return 0


def _add_init(ini):
    """Add the arguments of ``grainflow init``."""
    ini.add_argument("path", nargs="?", default="case.toml", help="where (default case.toml)")
    ini.add_argument("--force", action="store_true", help="overwrite an existing file")


def _cmd_init(args) -> int:
    """Write the annotated default case file."""
    from pathlib import Path

    from ..case import init_text

    p = Path(args.path)
    if p.exists() and not args.force:
        raise InputError("path", "a new file (or pass --force)", str(p), "it exists")
    p.write_text(init_text())
    print(f"wrote {p}")
    return 0


# a case file may hold a transient run, which resumes from its checkpoint
RUN = Command("run", "run a TOML case file (a single solve, or a sweep if values are ranges)", _add_run, _cmd_run,
              interrupt_hint="; the last checkpoint is kept: run the same command again to resume")
INIT = Command("init", "write an annotated default case file", _add_init, _cmd_init)
