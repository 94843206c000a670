"""Outputs of a transient run: NetCDF, a figure, an animation, resumable checkpoints.

``grainflow transient`` and ``grainflow run`` (with ``transient.enabled = true``)
both come here through a :class:`~grainflow.case.Case`.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError

ANIMATIONS = ("gif", "mp4", "none")


def transient_options(case) -> dict:
    """The [transient] section of a case as keyword arguments of :func:`~grainflow.transient.solve_transient`.

    Errors name the case key (``transient.<key>``).
    """
    from .transient import _check_numerics, _default_output_times

    tr = case.values["transient"]

    def number(key, allowed, integer=False):
        v = tr[key]
        ok = isinstance(v, int) if integer else isinstance(v, (int, float))
        if isinstance(v, bool) or not ok:
            raise InputError(f"transient.{key}", allowed, v)
        return v

    t_end = number("t_end", "a number in (0, 1e12]")
    if not (math.isfinite(t_end) and 0 < t_end <= 1e12):
        raise InputError("transient.t_end", "a number in (0, 1e12]", t_end)
    opts = dict(t_end=float(t_end), rtol=float(number("rtol", "a number in (1e-13, 0.1]")))
    if tr["initial"] not in ("rest", "steady"):
        raise InputError("transient.initial", "rest or steady", tr["initial"])
    opts["initial"] = tr["initial"]
    if tr["initial_thermal_velocity"] is not None:
        v0 = number("initial_thermal_velocity", "a number in (0, 1e6]")
        if not (math.isfinite(v0) and 0 < v0 <= 1e6):
            raise InputError("transient.initial_thermal_velocity", "a number in (0, 1e6]", v0)
        opts["initial_thermal_velocity"] = float(v0)
    if tr["points"] is not None:
        opts["points"] = number("points", "an even integer in [8, 512]", integer=True)
    if not isinstance(tr["stop_at_steady"], bool):
        raise InputError("transient.stop_at_steady", "true or false", tr["stop_at_steady"])
    opts["stop_at_steady"] = tr["stop_at_steady"]
    ce = number("checkpoint_every", "a number of seconds > 0")
    if not (math.isfinite(ce) and ce > 0):
        raise InputError("transient.checkpoint_every", "a number of seconds > 0", ce)
    opts["checkpoint_every"] = float(ce)
    ot = tr["output_times"]
    if ot is None or ot == "":
        opts["output_times"] = _default_output_times(opts["t_end"])
    else:
        from .problem import _real
        from .sweep import parse_values

        def time_value(name, v):
            v = _real(name, v, "[0, t_end]")
            if not 0 <= v <= opts["t_end"]:
                raise InputError(name, f"times in [0, t_end = {opts['t_end']:g}]", v)
            return v

        try:
            opts["output_times"] = np.unique(np.asarray(parse_values("output_times", ot, check=time_value), dtype=float))
        except InputError as exc:
            raise InputError("transient.output_times", "a list or range start:stop:num[:log] of times in [0, t_end]",
                             ot, str(exc)) from None
    try:
        _check_numerics(opts.get("points", 64), opts["t_end"], opts["rtol"], 1e-9, 1e-4, 1.0, None, 1e-10, 1e-6,
                        opts["output_times"])
    except InputError as exc:
        raise InputError(f"transient.{exc.parameter}", exc.allowed, exc.value) from None
    if tr["animation"] not in ANIMATIONS:
        raise InputError("transient.animation", "gif, mp4 or none", tr["animation"])
    if not isinstance(tr["out"], str) or not tr["out"]:
        raise InputError("transient.out", "a folder name", tr["out"])
    return opts


@dataclass(frozen=True)
class TransientRun:
    """A finished transient case: the solution and the files written."""

    solution: object
    paths: list

    def summary(self) -> str:
        s = self.solution
        ser = s.series
        lines = [f"outcome: {s.outcome} at τ = {s.outcome_time:.6g} √(h/g) ({s.stats['steps']} steps, "
                 f"{s.stats['rejected']} rejected{', resumed from a checkpoint' if s.stats['resumed'] else ''})",
                 "development time (discharge within 1 % of steady): "
                 + (f"{s.development_time:.6g} √(h/g)" if math.isfinite(s.development_time) else
                    "none (no steady state)" if s.steady is None else "not reached"),
                 f"final: P = {ser['pressure'][-1]:.10g}, mean U = {ser['mean_flow_velocity'][-1]:.10g}, "
                 f"centre U = {ser['center_flow_velocity'][-1]:.10g}"]
        if s.comparison:
            lines.append("relative difference from the steady solver: "
                         + ", ".join(f"{k} {v:.2e}" for k, v in s.comparison.items()))
        lines.append(f"energy budget residual (max over the run): {np.max(np.abs(ser['budget_residual'])):.2e}")
        lines += [f"wrote {p}" for p in self.paths]
        return "\n".join(lines)


def _write_netcdf(sol, path: Path):
    ds = sol.to_dataset()
    ds.attrs = {k: (int(v) if isinstance(v, bool) else v) for k, v in ds.attrs.items()}
    tmp = path.with_name(path.name + ".tmp")
    ds.to_netcdf(tmp, engine="scipy")
    os.replace(tmp, path)


def _snapshot_indices(sol, k=8):
    """About k snapshots spread evenly in log time (the first and last included)."""
    t = sol.times
    if len(t) <= k:
        return list(range(len(t)))
    pos = np.geomspace(max(t[1], 1e-12), t[-1], k - 1)
    idx = [0] + [int(np.argmin(np.abs(np.log(np.maximum(t[1:], 1e-300)) - np.log(p)))) + 1 for p in pos]
    return sorted(set(idx))


def plot_transient(sol, path):
    """Profiles at a few times, discharge and pressure against time, and the energy budget (PNG)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    ser = sol.series
    fig, axes = plt.subplots(2, 2, figsize=(10, 7.2), constrained_layout=True)
    idx = _snapshot_indices(sol)
    cmap = plt.get_cmap("viridis")
    yy = np.linspace(0, 1, 401)
    for j, i in enumerate(idx):
        ev = sol.evaluate(yy, i)
        c = cmap(j / max(1, len(idx) - 1))
        lab = f"τ = {sol.times[i]:.3g}"
        axes[0, 0].plot(yy, ev["flow_velocity"], color=c, label=lab)
        axes[0, 1].plot(yy, ev["thermal_velocity"], color=c, label=lab)
    if sol.steady is not None:
        ev = sol.steady.evaluate(yy)
        axes[0, 0].plot(yy, ev["flow_velocity"], "k--", lw=1, label="steady solver")
        axes[0, 1].plot(yy, ev["thermal_velocity"], "k--", lw=1, label="steady solver")
    axes[0, 0].set(xlabel="$Y = y/h$", ylabel="flow velocity $U = u/\\sqrt{gh}$", xlim=(0, 1))
    axes[0, 1].set(xlabel="$Y = y/h$", ylabel="thermal velocity $V = \\bar v/\\sqrt{gh}$", xlim=(0, 1))
    axes[0, 1].set_yscale("log")
    axes[0, 0].legend(fontsize=7, ncols=2, loc="upper left", framealpha=0.9)
    t = ser["time"][1:]
    ax = axes[1, 0]
    ax.semilogx(t, ser["mean_flow_velocity"][1:], "C0", label="discharge $\\int U\\,dY$")
    ax.semilogx(t, ser["pressure"][1:], "C3", label="wall pressure $P$")
    if sol.steady is not None:
        ax.axhline(sol.steady.scalars["mean_flow_velocity"], color="C0", ls=":", lw=1)
        ax.axhline(sol.steady.scalars["pressure"], color="C3", ls=":", lw=1)
    if math.isfinite(sol.development_time):
        ax.axvline(sol.development_time, color="0.4", ls="--", lw=1,
                   label=f"development time {sol.development_time:.3g}")
    ax.set(xlabel="time $\\tau$ [$\\sqrt{h/g}$]", title=f"outcome: {sol.outcome} at τ = {sol.outcome_time:.3g}")
    ax.legend(fontsize=8)
    ax = axes[1, 1]
    ax.loglog(t, ser["kinetic_energy"][1:], "C0", label="kinetic $\\int U^2/2$")
    ax.loglog(t, ser["fluctuation_energy"][1:], "C3", label="fluctuation $\\int V^2/2$")
    res = np.abs(ser["budget_residual"][1:])
    ax.loglog(t, np.where(res > 0, res, np.nan), "k", lw=0.8, label="|budget residual|")
    ax.set(xlabel="time $\\tau$ [$\\sqrt{h/g}$]", ylabel="energy [$\\rho g h^2$]")
    ax.legend(fontsize=8)
    p = sol.problem
    fig.suptitle(f"transient channel: γ = {p.gamma:g}, δ = {p.delta:g}, ΔH = {p.free_space:g}, "
                 f"e_w = {p.wall_restitution:g}" + ("" if p.symmetric else f" / {p.restitution_right:g}"), fontsize=11)
    tmp = path.with_name(path.stem + ".tmp.png")
    fig.savefig(tmp, dpi=130)
    plt.close(fig)
    os.replace(tmp, path)
    return path


def animate_transient(sol, path, fmt="gif"):
    """An animation of U and V developing across the channel, one frame per snapshot."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib import animation

    path = Path(path)
    if fmt == "mp4" and not animation.FFMpegWriter.isAvailable():
        raise InputError("animation", "gif or none (ffmpeg, needed for mp4, was not found)", fmt)
    yy = np.linspace(0, 1, 201)
    frames = [sol.evaluate(yy, i) for i in range(len(sol.times))]
    umax = max(float(np.max(f["flow_velocity"])) for f in frames) * 1.05 or 1.0
    umin = min(0.0, min(float(np.min(f["flow_velocity"])) for f in frames))
    vmax = max(float(np.max(f["thermal_velocity"])) for f in frames) * 1.05
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(8, 3.6), constrained_layout=True)
    (lu,) = a1.plot(yy, frames[0]["flow_velocity"], "C0")
    (lv,) = a2.plot(yy, frames[0]["thermal_velocity"], "C3")
    if sol.steady is not None:
        ev = sol.steady.evaluate(yy)
        a1.plot(yy, ev["flow_velocity"], "k--", lw=0.8, label="steady")
        a2.plot(yy, ev["thermal_velocity"], "k--", lw=0.8, label="steady")
        a1.legend(fontsize=8, loc="lower center")
    a1.set(xlim=(0, 1), ylim=(umin, umax), xlabel="$Y$", ylabel="$U$")
    a2.set(xlim=(0, 1), ylim=(0, vmax), xlabel="$Y$", ylabel="$V$")
    title = fig.suptitle("")

    def draw(i):
        lu.set_ydata(frames[i]["flow_velocity"])
        lv.set_ydata(frames[i]["thermal_velocity"])
        title.set_text(f"τ = {sol.times[i]:.4g} √(h/g)")
        return lu, lv, title

    anim = animation.FuncAnimation(fig, draw, frames=len(frames), blit=False)
    writer = animation.PillowWriter(fps=6) if fmt == "gif" else animation.FFMpegWriter(fps=6)
    tmp = path.with_name(path.stem + ".tmp" + path.suffix)
    anim.save(tmp, writer=writer, dpi=90)
    plt.close(fig)
    os.replace(tmp, path)
    return path


def run_transient_case(case, progress: bool = True, overwrite: bool = False) -> TransientRun:
    """Integrate a case in time and write its outputs into ``transient.out``.

    The checkpoint ``checkpoint.npz`` in that folder makes an interrupted run resume
    where it stopped (same command); a checkpoint of a different run is refused
    unless ``overwrite``.
    """
    from .transient import solve_transient

    opts = transient_options(case)
    problem = case.problem()
    if not hasattr(problem, "delta"):
        raise InputError("si.enabled", "false for a transient run (dimensionless only)", True)
    tr = case.values["transient"]
    out = Path(tr["out"])
    out.mkdir(parents=True, exist_ok=True)
    ck = out / "checkpoint.npz"
    if overwrite and ck.exists():
        ck.unlink()
    (out / "case.toml").write_text(case.to_toml())
    try:
        sol = solve_transient(problem, checkpoint=ck, progress=progress, **opts)
    except InputError as exc:
        if exc.parameter == "checkpoint":
            raise InputError("transient.out", "a folder without a checkpoint of another run (or pass --overwrite)",
                             str(out)) from None
        raise
    paths = [out / "case.toml"]
    _write_netcdf(sol, out / "transient.nc")
    paths.append(out / "transient.nc")
    paths.append(plot_transient(sol, out / "transient.png"))
    if tr["animation"] != "none":
        paths.append(animate_transient(sol, out / f"transient.{tr['animation']}", tr["animation"]))
    paths.append(ck)
    return TransientRun(sol, paths)


# ---------------------------------------------------------------------------------------------
# Startup study: development time against δ, γ and ΔH
# ---------------------------------------------------------------------------------------------
STUDY_BASE = dict(gamma=0.1, delta=0.02, free_space=0.1, wall_restitution=0.62)
STUDY_VALUES = {"delta": (0.01, 0.02, 0.05, 0.1, 0.2), "gamma": (0.003, 0.01, 0.03, 0.1, 0.3, 1.0),
                "free_space": (0.02, 0.05, 0.1, 0.2, 0.4)}


def _study_point(kw):
    from .problem import ChannelProblem
    from .transient import solve_transient

    sol = solve_transient(ChannelProblem(**kw), 1e3, output_times=[0.0])
    return dict(development_time=sol.development_time, outcome=sol.outcome, outcome_time=sol.outcome_time,
                steps=sol.stats["steps"], points=len(sol.y) - 1,
                max_relative_difference=max(abs(v) for v in sol.comparison.values()))


def startup_study(out="startup", base=None, values=None, workers=None, progress=True):
    """Development time from rest (discharge within 1 % of steady) against δ, γ and ΔH.

    Each parameter is varied about ``base`` (default :data:`STUDY_BASE`) over
    ``values`` (default :data:`STUDY_VALUES`); runs go one per core. Writes
    ``startup.nc``, ``startup.png`` and ``startup.pdf`` (with local power-law
    exponents) into ``out`` and returns the paths.
    """
    import concurrent.futures as cf

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker
    import xarray as xr

    base = dict(STUDY_BASE if base is None else base)
    values = dict(STUDY_VALUES if values is None else values)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(name, v, {**base, name: v}) for name, vals in values.items() for v in vals]
    results = {}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(jobs), unit="run", desc="startup")
    with cf.ProcessPoolExecutor(max_workers=workers or os.cpu_count()) as pool:
        futs = {pool.submit(_study_point, kw): (name, v) for name, v, kw in jobs}
        for f in cf.as_completed(futs):
            results[futs[f]] = f.result()
            if bar is not None:
                bar.update()
    if bar is not None:
        bar.close()
    ds = xr.Dataset(attrs={f"base_{k}": v for k, v in base.items()} | {
        "title": "development time from rest (discharge within 1 % of steady), grainflow transient"})
    fig, axes = plt.subplots(1, len(values), figsize=(4.2 * len(values), 3.8), constrained_layout=True)
    labels = {"delta": "grain size $\\delta = d/h$", "gamma": "inelasticity $\\gamma$",
              "free_space": "free space $\\Delta H$"}
    for ax, (name, vals) in zip(np.atleast_1d(axes), values.items()):
        x = np.array(vals, dtype=float)
        y = np.array([results[(name, v)]["development_time"] for v in vals])
        ds[f"development_time_vs_{name}"] = ((name,), y, {"long_name": "development time", "units": "sqrt(h/g)"})
        ds[f"steps_vs_{name}"] = ((name,), np.array([results[(name, v)]["steps"] for v in vals]))
        ds[f"points_vs_{name}"] = ((name,), np.array([results[(name, v)]["points"] for v in vals]))
        ds[f"max_relative_difference_vs_{name}"] = ((name,), np.array(
            [results[(name, v)]["max_relative_difference"] for v in vals]),
            {"long_name": "final state vs steady solver, max over P, centre U, discharge"})
        ok = np.isfinite(y)
        ax.loglog(x[ok], y[ok], "o-", color="C0")
        slopes = np.diff(np.log(y)) / np.diff(np.log(x))
        for i, s_ in enumerate(slopes):
            if np.isfinite(s_):
                ax.annotate(f"{s_:.2f}", (math.sqrt(x[i] * x[i + 1]), math.sqrt(y[i] * y[i + 1])), fontsize=8,
                            color="C3", xytext=(0, 6), textcoords="offset points", ha="center")
        ax.axvline(base[name], color="0.6", ls=":", lw=1)
        ax.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        ax.set(xlabel=labels.get(name, name), ylabel="development time [$\\sqrt{h/g}$]")
        ax.set_title("red: local exponent d ln τ/d ln x", fontsize=9)
    b = base
    fig.suptitle(f"startup from rest: base γ = {b['gamma']:g}, δ = {b['delta']:g}, ΔH = {b['free_space']:g}, "
                 f"e_w = {b['wall_restitution']:g}", fontsize=11)
    paths = []
    for ext in ("png", "pdf"):
        fig.savefig(out / f"startup.{ext}", dpi=140)
        paths.append(out / f"startup.{ext}")
    plt.close(fig)
    ds.to_netcdf(out / "startup.nc", engine="scipy")
    paths.append(out / "startup.nc")
    return paths
