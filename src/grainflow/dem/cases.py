"""One case file, both ways: the DEM channel of a :class:`~grainflow.case.Case`, its run and its outputs.

The grains and walls come from the same keys as the continuum solver: the width in grain
diameters is 1/δ (or channel_width/grain_diameter with ``[si]``), the restitution is
ε = √(1 − γ/b) (or ``si.restitution``), the wall restitutions are ``wall.restitution`` and
``wall_right.restitution``, and the solid fraction follows from the free space ΔH (or is
given in ``[dem]``). ``[dem]`` holds what only a particle simulation needs.
"""

from __future__ import annotations

import json
import math
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ..errors import InputError, SolverError
from .channel import CELL_PACKING, DemChannel, DemNumerics

_NUMERICS = ("steps_per_contact", "initial_temperature", "seed", "t_max", "segment", "window", "drift_tolerance",
             "balance_tolerance", "average_time", "block_time", "sample_interval", "bin_width")


def _renamed(exc: InputError, si: bool) -> InputError:
    """Name the case key behind a DemChannel / DemNumerics parameter."""
    return exc.renamed({"restitution": "si.restitution" if si else "channel.gamma", "wall_restitution": "wall.restitution",
                        "wall_restitution_right": "wall_right.restitution"}.get(exc.parameter, f"dem.{exc.parameter}"))


def dem_setup(case):
    """(DemChannel, DemNumerics, ChannelProblem) of a case; errors name the case key."""
    problem = case.problem()  # validates the continuum side and gives delta, gamma, Delta H
    si = case.values["si"]["enabled"]
    base = problem.problem if si else problem
    d = case.values["dem"]
    dim = d["dimension"]
    if isinstance(dim, bool) or dim not in (2, 3):
        raise InputError("dem.dimension", "2 (disks) or 3 (spheres)", dim)
    if si:
        eps = float(case.values["si"]["restitution"])
    else:
        if base.gamma >= 1:
            raise InputError("channel.gamma", "below 1 for a DEM run (restitution = sqrt(1 - gamma) > 0)", base.gamma)
        eps = math.sqrt(1.0 - base.gamma)
    nu = d["solid_fraction"]
    if nu is None:
        if si and dim == 3 and case.values["si"]["free_space"] is None:
            nu = float(case.values["si"]["solid_fraction"])
        else:
            nu = CELL_PACKING[dim] * (1.0 - base.free_space)
    width = 1.0 / base.delta
    if not 3 <= width <= 2000:
        if si:
            raise InputError("si.channel_width", "3 to 2000 grain diameters for a DEM run", case.values["si"]["channel_width"])
        raise InputError("channel.delta", "in [5e-4, 1/3] for a DEM run (1/delta = 3 to 2000 grains across)", base.delta)
    right = case.values["wall_right"]["restitution"]
    try:
        channel = DemChannel(width=width, restitution=eps, wall_restitution=base.wall_restitution,
                             wall_restitution_right=right, solid_fraction=nu, dimension=dim, length=d["length"],
                             depth=d["depth"], wall_gap=d["wall_gap"], friction=d["friction"],
                             stiffness=d["stiffness"])
        numerics = DemNumerics(**{k: d[k] for k in _NUMERICS}, mpi_ranks=d["np"])
    except InputError as exc:
        raise _renamed(exc, si) from None
    return channel, numerics, base


def run_dem_case(case, out=None, *, progress=True, overwrite=False, label=None, lammps=None, position=None):
    """Run a case's DEM (resuming its folder), compare with the model and write every output.

    Writes into ``out`` (default ``dem.out``): ``dem.nc`` (profiles, series, scalars), ``profiles.csv``
    (the fit's CSV format), ``series.png``, and for a steady run ``compare.png``, ``table.csv``,
    ``table.md``, ``fit.json``, plus ``case.toml`` and ``summary.txt``.

    Returns
    -------
    (DemResult, Comparison or None)
    """
    from .compare import compare, pick_fit_names, plot_comparison, plot_series
    from .run import run_dem

    channel, numerics, problem = dem_setup(case)
    fit_names = pick_fit_names(case.values["dem"]["fit"])
    out = Path(out if out is not None else case.values["dem"]["out"])
    out.mkdir(parents=True, exist_ok=True)
    (out / "case.toml").write_text(case.to_toml())
    result = run_dem(channel, numerics, out / "lammps", progress=progress, overwrite=overwrite,
                     label=label or out.name, lammps=lammps, position=position)
    ds = result.to_dataset()
    ds.to_netcdf(out / "dem.nc")
    cmp = None
    text = [result.summary()]
    if result.outcome != "steady":
        plot_series(result, out / "series.png")
    else:
        _write_profiles_csv(result, out / "profiles.csv")
        cmp = compare(result, problem, fit_names)
        plot_comparison(cmp, out / "compare.png")
        plot_series(result, out / "series.png", cmp.startup)
        cmp.write_table(out / "table.csv")
        (out / "table.md").write_text(cmp.table_markdown() + "\n")
        if cmp.fit is not None:
            f = cmp.fit
            (out / "fit.json").write_text(json.dumps({"values": f.values, "standard_errors": {
                k: (None if math.isnan(v) else v) for k, v in f.standard_errors.items()}, "reduced_chi2": f.reduced_chi2,
                "unidentifiable": f.unidentifiable, "at_bounds": cmp.fit_at_bounds,
                "rise_time_dem": None if cmp.startup is None else cmp.startup["rise_time_dem"],
                "rise_time_model": None if cmp.startup is None else cmp.startup["rise_time_model"]},
                indent=1))
        text.append(cmp.summary())
    (out / "summary.txt").write_text("\n".join(text) + "\n")
    return result, cmp


def _write_profiles_csv(result, path):
    """Bins inside the channel in the CSV format of ``grainflow fit`` (y, U, T = V²/3, ν with errors)."""
    import pandas as pd

    p = result.profiles
    inside = (p["Y"] >= -1e-9) & (p["Y"] <= 1 + 1e-9)
    v, ve = p["thermal_velocity"][inside], p["thermal_velocity_err"][inside]
    pd.DataFrame({"y": p["Y"][inside].clip(0, 1), "flow_velocity": p["flow_velocity"][inside],
                  "flow_velocity_err": p["flow_velocity_err"][inside], "granular_temperature": v**2 / 3,
                  "granular_temperature_err": 2 * v * ve / 3}).to_csv(path, index=False)


def run_dem_cases(cases, outs, *, jobs=1, progress=True, overwrite=False):
    """Several independent cases, ``jobs`` at a time (one per core); each resumes its own folder.

    Returns a list of (DemResult, Comparison or None) or the exception of a failed case, in order.
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise InputError("jobs", "an integer >= 1", jobs)
    for case in cases:  # every case is checked before any runs
        dem_setup(case)

    def one(i):
        try:
            return run_dem_case(cases[i], outs[i], progress=progress, overwrite=overwrite, label=Path(outs[i]).name,
                                position=i if len(cases) > 1 else None)
        except (SolverError, InputError, OSError) as exc:
            return exc

    if jobs == 1 or len(cases) == 1:
        return [one(i) for i in range(len(cases))]
    # LAMMPS runs in its own processes: threads here only wait for them
    with ThreadPoolExecutor(max_workers=jobs) as pool:
        return list(pool.map(one, range(len(cases))))
