"""Outputs of a transient run: NetCDF, a figure, an animation, resumable checkpoints.

``grainflow transient`` and ``grainflow run`` (with ``transient.enabled = true``)
both come here through a :class:`~grainflow.case.Case`.
"""

from __future__ import annotations

import math
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import InputError
from .style import LABELS, PAGE, figure_style, new_figure, plain_log_ticks, save_figure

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
        from .sweep import parse_values

        def time_value(name, v):
            # a time in [0, t_end], checked here: no private helper of another module is needed for it
            try:
                x = math.nan if isinstance(v, bool) else float(v)
            except (TypeError, ValueError):
                x = math.nan
            if not (math.isfinite(x) and 0 <= x <= opts["t_end"]):
                raise InputError(name, f"times in [0, t_end = {opts['t_end']:g}]", v)
            return x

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
    """A finished transient case: the solution, the files written and those kept as they were.

    Attributes
    ----------
    solution : TransientSolution
    paths : list of Path
        Every output of the run (written now or kept).
    kept : tuple of Path
        Outputs that were already up to date (a finished run run again) and were not rewritten.
    si_scales : dict or None
        For a case in SI units, the scales of the dimensionless results (:func:`si_scales`).
    """

    solution: object
    paths: list
    kept: tuple = ()
    si_scales: dict | None = None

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
        if self.si_scales is not None:
            ts, us = self.si_scales["time_scale_s"], self.si_scales["velocity_scale_m_per_s"]
            dev = (f"{s.development_time * ts:.6g} s" if math.isfinite(s.development_time) else "-")
            lines.append(f"in SI units (time scale √(h/g) = {ts:.6g} s, velocity scale √(gh) = {us:.6g} m/s): "
                         f"outcome at {s.outcome_time * ts:.6g} s, development time {dev}, "
                         f"final mean velocity {ser['mean_flow_velocity'][-1] * us:.6g} m/s, "
                         f"centre velocity {ser['center_flow_velocity'][-1] * us:.6g} m/s")
        lines += [f"up to date, kept {p}" if p in self.kept else f"wrote {p}" for p in self.paths]
        return "\n".join(lines)


def si_scales(channel) -> dict:
    """The SI scales of a transient run of a :class:`~grainflow.units.PhysicalChannel`.

    Times are in units of √(h/g) and velocities in units of √(gh) (h the channel width,
    g gravity), so a result in SI is the dimensionless value times its scale.

    Returns
    -------
    dict
        ``time_scale_s`` (√(h/g), s), ``velocity_scale_m_per_s`` (√(gh), m/s),
        ``channel_width_m``, ``grain_diameter_m``, ``gravity_m_per_s2``,
        ``grain_density_kg_per_m3`` and ``max_packing``.
    """
    h = float(channel.channel_width.to("m").magnitude)
    g = float(channel.gravity.to("m/s^2").magnitude)
    return {"time_scale_s": math.sqrt(h / g), "velocity_scale_m_per_s": math.sqrt(g * h), "channel_width_m": h,
            "grain_diameter_m": float(channel.grain_diameter.to("m").magnitude), "gravity_m_per_s2": g,
            "grain_density_kg_per_m3": float(channel.grain_density.to("kg/m^3").magnitude),
            "max_packing": float(channel.max_packing)}


def _write_netcdf(sol, path: Path, scales: dict | None = None):
    ds = sol.to_dataset()
    if scales is not None:
        # a case in SI: the data stay dimensionless (one file format for every run); the scales convert them
        ds.attrs.update({f"si_{k}": v for k, v in scales.items()})
    ds.attrs = {k: (int(v) if isinstance(v, bool) else v) for k, v in ds.attrs.items()}
    tmp = path.with_name(path.name + ".tmp")
    try:
        ds.to_netcdf(tmp, engine="scipy")
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def _snapshot_indices(sol, k=8):
    """About k snapshots spread evenly in log time (the first and last included)."""
    t = sol.times
    if len(t) <= k:
        return list(range(len(t)))
    pos = np.geomspace(max(t[1], 1e-12), t[-1], k - 1)
    idx = [0] + [int(np.argmin(np.abs(np.log(np.maximum(t[1:], 1e-300)) - np.log(p)))) + 1 for p in pos]
    return sorted(set(idx))


def _problem_text(p) -> str:
    """The parameters of a problem in mathtext, for a title."""
    ew = f"{p.wall_restitution:g}" + ("" if p.symmetric else f"/{p.restitution_right:g}")
    return (f"$\\gamma = {p.gamma:g}$, $\\delta = {p.delta:g}$, $\\Delta H = {p.free_space:g}$, "
            f"$e_w = {ew}$")


def _legend_above(ax, ncols):
    """A legend in rows above the axes: it never covers a curve (constrained layout makes room).

    It must be no wider than the axes: a wider one, anchored at the axes' left edge, widens the
    margin, which narrows the axes, which widens the overhang, at every layout pass.
    """
    ax.legend(loc="lower left", bbox_to_anchor=(0.0, 1.01), ncols=ncols, borderaxespad=0.0, frameon=False,
              handlelength=1.6, columnspacing=1.2)


def plot_transient(sol, path):
    """Profiles at a few times, discharge and pressure against time, and the energy budget (PNG).

    The snapshot times are a colour scale shared by the two profile panels; legends sit
    above their panels, so that no legend covers a curve.

    Parameters
    ----------
    sol : TransientSolution
    path : path
        The PNG file (written under a temporary name and renamed).

    Returns
    -------
    Path
    """
    import matplotlib
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import BoundaryNorm, ListedColormap

    path = Path(path)
    ser = sol.series
    idx = _snapshot_indices(sol)
    yy = np.linspace(0, 1, 401)
    with figure_style():
        fig, axes = new_figure(2, 2, width=PAGE, height=5.6)
        colours = matplotlib.colormaps["viridis"](np.linspace(0, 0.92, len(idx)))
        for c, i in zip(colours, idx):
            ev = sol.evaluate(yy, i)
            axes[0, 0].plot(yy, ev["flow_velocity"], color=c)
            axes[0, 1].plot(yy, ev["thermal_velocity"], color=c)
        if sol.steady is not None:
            ev = sol.steady.evaluate(yy)
            axes[0, 0].plot(yy, ev["flow_velocity"], "--", color="C3", lw=1.0, label="steady solver")
            axes[0, 1].plot(yy, ev["thermal_velocity"], "--", color="C3", lw=1.0, label="steady solver")
            _legend_above(axes[0, 0], 1)
            _legend_above(axes[0, 1], 1)
        axes[0, 0].set(xlabel=LABELS["Y"], ylabel=LABELS["U"], xlim=(0, 1))
        axes[0, 1].set(xlabel=LABELS["Y"], ylabel=LABELS["V"], xlim=(0, 1))
        axes[0, 1].set_yscale("log")
        vs = sol.thermal_velocity[idx]
        plain_log_ticks(axes[0, 1].yaxis, float(vs.min()), float(vs.max()))
        # one colour per snapshot: a discrete colour bar labelled with the times
        sm = ScalarMappable(norm=BoundaryNorm(np.arange(len(idx) + 1) - 0.5, len(idx)), cmap=ListedColormap(colours))
        cb = fig.colorbar(sm, ax=axes[0, :], location="right", ticks=np.arange(len(idx)), aspect=30, pad=0.01)
        cb.ax.set_yticklabels([f"{sol.times[i]:.3g}" for i in idx])
        cb.set_label("snapshot " + LABELS["tau"])
        cb.ax.minorticks_off()

        t = ser["time"][1:]
        ax = axes[1, 0]
        if sol.steady is not None:
            # both relative to the steady state: one dimensionless axis, both curves end at 1
            q_ref, p_ref = sol.steady.scalars["mean_flow_velocity"], sol.steady.scalars["pressure"]
            ax.semilogx(t, ser["mean_flow_velocity"][1:] / q_ref, "C0", label="discharge $Q/Q_\\mathrm{steady}$")
            ax.semilogx(t, ser["pressure"][1:] / p_ref, "C3", label="wall pressure $P/P_\\mathrm{steady}$")
            ax.axhline(1.0, color="0.5", ls=":", lw=0.8)
            ax.set_ylabel("$Q/Q_\\mathrm{steady}$, $P/P_\\mathrm{steady}$ (steady solver)")
        else:
            ax.loglog(t, ser["mean_flow_velocity"][1:], "C0", label=LABELS["Q"])
            ax.loglog(t, ser["pressure"][1:], "C3", label=LABELS["P"])
            ax.set_ylabel("$Q$ [$\\sqrt{gh}$], $P$ [$\\rho g h$]")
        if math.isfinite(sol.development_time):
            ax.axvline(sol.development_time, color="0.4", ls="--", lw=0.9,
                       label=f"development time $\\tau_\\mathrm{{dev}} = {sol.development_time:.3g}$")
        ax.set_xlabel(LABELS["tau"])
        _legend_above(ax, 1)
        ax = axes[1, 1]
        ax.loglog(t, ser["kinetic_energy"][1:], "C0", label="kinetic $\\int_0^1 U^2/2\\,\\mathrm{d}Y$")
        ax.loglog(t, ser["fluctuation_energy"][1:], "C3", label="fluctuation $\\int_0^1 V^2/2\\,\\mathrm{d}Y$")
        res = np.abs(ser["budget_residual"][1:])
        ax.loglog(t, np.where(res > 0, res, np.nan), "k", lw=0.7, label="|budget residual|")
        ax.set(xlabel=LABELS["tau"], ylabel=LABELS["energy"])
        _legend_above(ax, 1)
        start = {"rest": "rest", "steady": "the steady state"}.get(sol.numerics.get("initial"), "a given state")
        fig.suptitle(f"Transient channel from {start}: {_problem_text(sol.problem)}; "
                     f"outcome {sol.outcome.replace('_', ' ')} at $\\tau = {sol.outcome_time:.3g}$")
        save_figure(fig, path)
    return path


#: frames per second of the animation
FPS = 6
#: resolution of the animation (dots per inch of its 6.4 x 2.7 in figure): a screen's, not a print's
ANIMATION_DPI = 120


def _animation_figure(sol, yy):
    """The animation's figure: U and V across the channel, the steady state dashed, a time stamp.

    Returns the figure, its two axes and the artists that change from frame to frame
    (U line, V line, time stamp), with their data at the first snapshot.
    """
    frames = [sol.evaluate(yy, i) for i in range(len(sol.times))]
    umax = max(float(np.max(f["flow_velocity"])) for f in frames) * 1.05 or 1.0
    umin = min(0.0, min(float(np.min(f["flow_velocity"])) for f in frames))
    vmax = max(float(np.max(f["thermal_velocity"])) for f in frames) * 1.05
    fig, (a1, a2) = new_figure(1, 2, width=6.4, height=2.7)
    (lu,) = a1.plot(yy, frames[0]["flow_velocity"], "C0", lw=1.6)
    (lv,) = a2.plot(yy, frames[0]["thermal_velocity"], "C3", lw=1.6)
    if sol.steady is not None:
        ev = sol.steady.evaluate(yy)
        a1.plot(yy, ev["flow_velocity"], "k--", lw=0.8, label="steady solver")
        a2.plot(yy, ev["thermal_velocity"], "k--", lw=0.8, label="steady solver")
        _legend_above(a1, 1)
        _legend_above(a2, 1)
    a1.set(xlim=(0, 1), ylim=(umin, umax), xlabel=LABELS["Y"], ylabel=LABELS["U"])
    a2.set(xlim=(0, 1), ylim=(0, vmax), xlabel=LABELS["Y"], ylabel=LABELS["V"])
    fig.suptitle(_problem_text(sol.problem))
    stamp = fig.text(0.99, 0.99, "", ha="right", va="top")
    return fig, (a1, a2), (lu, lv, stamp), frames


def animate_transient(sol, path, fmt="gif", progress=False):
    """An animation of U and V developing across the channel, one frame per snapshot.

    The figure is laid out and drawn once; each frame then redraws only the two curves
    and the time stamp on a copy of that background (blitting), which makes a frame
    cost milliseconds instead of a full draw.

    Parameters
    ----------
    sol : TransientSolution
    path : path
        The GIF or MP4 file (written under a temporary name and renamed).
    fmt : {"gif", "mp4"}
        MP4 needs ffmpeg.
    progress : bool
        A tqdm bar over the frames on stderr.

    Returns
    -------
    Path
    """
    from matplotlib import animation
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    path = Path(path)
    if fmt == "mp4" and not animation.FFMpegWriter.isAvailable():
        raise InputError("animation", "gif or none (ffmpeg, needed for mp4, was not found)", fmt)
    yy = np.linspace(0, 1, 201)
    tmp = path.with_name(f".{path.name}.tmp{path.suffix}")
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(sol.times), unit="frame", desc="animation", file=sys.stderr)
    try:
        with figure_style():
            fig, axes, (lu, lv, stamp), frames = _animation_figure(sol, yy)
            canvas = FigureCanvasAgg(fig)
            fig.set_dpi(ANIMATION_DPI)
            for art in (lu, lv, stamp):
                art.set_animated(True)  # left out of the background
            canvas.draw()
            fig.set_layout_engine("none")  # the layout of the first draw stays: no frame moves an axis
            background = canvas.copy_from_bbox(fig.bbox)

            def update(i):
                lu.set_ydata(frames[i]["flow_velocity"])
                lv.set_ydata(frames[i]["thermal_velocity"])
                # plain text: a mathtext stamp would be parsed anew in every frame
                stamp.set_text(f"τ = {sol.times[i]:.4g} √(h/g)")

            if fmt == "gif":
                from PIL import Image

                images, palette = [], None
                for i in range(len(frames)):
                    update(i)
                    canvas.restore_region(background)
                    axes[0].draw_artist(lu)
                    axes[1].draw_artist(lv)
                    fig.draw_artist(stamp)
                    rgb = Image.fromarray(np.asarray(canvas.buffer_rgba())[..., :3].copy())
                    if palette is None:
                        # one palette for all frames, from the first (every colour of the figure is in it):
                        # mapping onto it is 20 times faster than an adaptive palette per frame
                        palette = rgb.quantize(colors=128, method=Image.Quantize.MEDIANCUT)
                    images.append(rgb.quantize(palette=palette, dither=Image.Dither.NONE))
                    if bar is not None:
                        bar.update()
                images[0].save(tmp, format="GIF", save_all=True, append_images=images[1:],
                               duration=int(1000 / FPS), loop=0)
            else:
                # ffmpeg takes what savefig gives: a full draw per frame (still without the layout)
                for art in (lu, lv, stamp):
                    art.set_animated(False)
                writer = animation.FFMpegWriter(fps=FPS)
                with writer.saving(fig, tmp, ANIMATION_DPI):
                    for i in range(len(frames)):
                        update(i)
                        writer.grab_frame()
                        if bar is not None:
                            bar.update()
        os.replace(tmp, path)
    finally:
        if bar is not None:
            bar.close()
        if tmp.exists():
            tmp.unlink()
    return path


def _finished_checkpoint(ck: Path):
    """(mtime_ns, atime_ns, τ, steps) of a readable checkpoint ``ck``, or None."""
    try:
        st = ck.stat()
        with np.load(ck, allow_pickle=False) as z:
            return st.st_mtime_ns, st.st_atime_ns, float(z["tau"]), int(z["counters"][0])
    except Exception:  # noqa: BLE001 (missing, torn or foreign: not a finished run)
        return None


def run_transient_case(case, progress: bool = True, overwrite: bool = False) -> TransientRun:
    """Integrate a case in time and write its outputs into ``transient.out``.

    The checkpoint ``checkpoint.npz`` in that folder makes an interrupted run resume
    where it stopped (same command); a checkpoint of a different run is refused
    unless ``overwrite``. A finished run run again (its checkpoint complete: resuming
    takes no step) keeps each output that exists and is newer than the checkpoint;
    the others are written again. Every output is written under a temporary name and
    renamed, so a half-written file is never taken for a finished one.

    Parameters
    ----------
    case : Case
    progress : bool
        Progress bars (the integration, the animation) on stderr.
    overwrite : bool
        Discard a checkpoint of another run in the folder.

    Returns
    -------
    TransientRun
    """
    from .transient import solve_transient

    from .units import PhysicalChannel

    opts = transient_options(case)
    problem = case.problem()
    scales = None
    if isinstance(problem, PhysicalChannel):
        # the transient equations are solved in their dimensionless form; the SI scales go with the results
        scales = si_scales(problem)
        problem = problem.problem
    tr = case.values["transient"]
    out = Path(tr["out"])
    out.mkdir(parents=True, exist_ok=True)
    ck = out / "checkpoint.npz"
    if overwrite and ck.exists():
        ck.unlink()
    (out / "case.toml").write_text(case.to_toml())
    before = _finished_checkpoint(ck)
    try:
        sol = solve_transient(problem, checkpoint=ck, progress=progress, **opts)
    except InputError as exc:
        if exc.parameter == "checkpoint":
            raise InputError("transient.out", "a folder without a checkpoint of another run (or pass --overwrite)",
                             str(out)) from None
        raise
    finished_before = (before is not None and sol.stats["resumed"] and sol.stats["steps"] == before[3]
                       and sol.outcome_time == before[2])
    if finished_before:
        # the solver saved the unchanged state again: the checkpoint keeps the time of that state
        os.utime(ck, ns=(before[1], before[0]))

    def up_to_date(p: Path) -> bool:
        return finished_before and p.exists() and p.stat().st_mtime_ns > before[0]

    writers = [(out / "transient.nc", lambda p: _write_netcdf(sol, p, scales)),
               (out / "transient.png", lambda p: plot_transient(sol, p))]
    if tr["animation"] != "none":
        writers.append((out / f"transient.{tr['animation']}",
                        lambda p: animate_transient(sol, p, tr["animation"], progress=progress)))
    paths, kept = [out / "case.toml"], []
    for p, write in writers:
        if up_to_date(p):
            kept.append(p)
        else:
            write(p)
        paths.append(p)
    paths.append(ck)
    return TransientRun(sol, paths, tuple(kept), scales)


# ---------------------------------------------------------------------------------------------
# Startup study: development time against δ, γ and ΔH
# ---------------------------------------------------------------------------------------------
STUDY_BASE = dict(gamma=0.1, delta=0.02, free_space=0.1, wall_restitution=0.62)
STUDY_VALUES = {"delta": (0.01, 0.02, 0.05, 0.1, 0.2), "gamma": (0.003, 0.01, 0.03, 0.1, 0.3, 1.0),
                "free_space": (0.02, 0.05, 0.1, 0.2, 0.4)}
#: the run of every point of the study: from rest to the steady state (at most this τ)
STUDY_T_END = 1e3
#: long names and units of the parameters a study can vary (its NetCDF coordinates)
_PARAMETER_ATTRS = {"gamma": ("grain-grain inelasticity gamma", "1"),
                    "delta": ("grain diameter over channel width delta = d/h", "1"),
                    "free_space": ("free space Delta H = Delta h/h", "1"),
                    "wall_restitution": ("grain-wall restitution e_w", "1")}


def _study_point(kw):
    from .problem import ChannelProblem
    from .transient import solve_transient

    sol = solve_transient(ChannelProblem(**kw), STUDY_T_END, output_times=[0.0])
    return dict(development_time=sol.development_time, outcome=sol.outcome, outcome_time=sol.outcome_time,
                steps=sol.stats["steps"], points=len(sol.y) - 1,
                max_relative_difference=max(abs(v) for v in sol.comparison.values()))


def _exponent_labels(ax, x, y):
    """The local exponents d ln y/d ln x at the midpoints of the segments, set off the line.

    Each number is moved 9 points along the segment's normal (in display space, so after
    the axes' scales and limits are set), to the side away from the curve's bend.
    """
    ax.figure.draw_without_rendering()  # the layout: the display transform of the final axes
    slopes = np.diff(np.log(y)) / np.diff(np.log(x))
    pts = ax.transData.transform(np.c_[x, y])
    for i, s_ in enumerate(slopes):
        if not np.isfinite(s_):
            continue
        d = pts[i + 1] - pts[i]
        n = np.array([-d[1], d[0]]) / max(np.hypot(*d), 1e-12)  # the left normal
        if n[1] < 0:
            n = -n  # above the segment...
        # ...unless the curve bends up there (a minimum): then below
        nb = [j for j in (i - 1, i + 2) if 0 <= j < len(pts)]
        mid = 0.5 * (pts[i] + pts[i + 1])
        if any(np.dot(pts[j] - mid, n) > 1.0 for j in nb):  # more than a pixel: not just rounding
            n = -n
        ax.annotate(f"{s_:.2f}".replace("-", "\u2212"),  # a minus sign, not a hyphen
                    (math.sqrt(x[i] * x[i + 1]), math.sqrt(y[i] * y[i + 1])), xytext=9 * n,
                    textcoords="offset points", ha="center", va="center", fontsize=6.5, color="C3")


def startup_study(out="startup", base=None, values=None, workers=None, progress=True):
    """Development time from rest (discharge within 1 % of steady) against δ, γ and ΔH.

    Each parameter is varied about ``base`` (default :data:`STUDY_BASE`) over
    ``values`` (default :data:`STUDY_VALUES`); runs go one per core.

    Parameters
    ----------
    out : path
        Output folder: ``startup.nc`` (one coordinate per varied parameter, the base
        parameters in its attributes), ``startup.png`` and ``startup.pdf`` (with the
        local power-law exponents).
    base : dict, optional
        The parameters held fixed while one is varied.
    values : dict, optional
        Parameter name -> the values it takes.
    workers : int, optional
        Processes (default: one per core).
    progress : bool
        A tqdm bar over the runs.

    Returns
    -------
    list of Path
    """
    import concurrent.futures as cf

    import xarray as xr

    from . import __version__

    base = dict(STUDY_BASE if base is None else base)
    values = dict(STUDY_VALUES if values is None else values)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    jobs = [(name, v, {**base, name: v}) for name, vals in values.items() for v in vals]
    # the base point is in every parameter's values (by default): each distinct run is made once
    runs = {}
    for name, v, kw in jobs:
        runs.setdefault(tuple(sorted(kw.items())), kw)
    done = {}
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(runs), unit="run", desc="startup", file=sys.stderr)
    with cf.ProcessPoolExecutor(max_workers=workers or os.cpu_count()) as pool:
        futs = {pool.submit(_study_point, kw): key for key, kw in runs.items()}
        for f in cf.as_completed(futs):
            done[futs[f]] = f.result()
            if bar is not None:
                bar.update()
    if bar is not None:
        bar.close()
    results = {(name, v): done[tuple(sorted(kw.items()))] for name, v, kw in jobs}
    ds = xr.Dataset(attrs={
        "title": "development time from rest (discharge within 1 % of steady), grainflow transient",
        "method": f"grainflow.transient.solve_transient from rest (uniform V carrying the steady pressure) to "
                  f"the steady state, at most tau = {STUDY_T_END:g} sqrt(h/g); default numerics; each parameter "
                  "varied alone about the base parameters",
        "grainflow_version": __version__,
        "varied": ", ".join(values),
        **{f"base_{k}": v for k, v in base.items()}})
    with figure_style():
        fig, axes = new_figure(1, len(values), width=PAGE, height=2.7, squeeze=False, sharey=True)
        curves = []
        for k, (ax, (name, vals)) in enumerate(zip(axes[0], values.items())):
            x = np.array(vals, dtype=float)
            y = np.array([results[(name, v)]["development_time"] for v in vals])
            long_name, units = _PARAMETER_ATTRS.get(name, (name, "1"))
            ds = ds.assign_coords({name: ((name,), x, {"long_name": long_name, "units": units})})
            ds[f"development_time_vs_{name}"] = ((name,), y, {"long_name": "development time", "units": "sqrt(h/g)"})
            ds[f"steps_vs_{name}"] = ((name,), np.array([results[(name, v)]["steps"] for v in vals]),
                                      {"long_name": "accepted time steps"})
            ds[f"points_vs_{name}"] = ((name,), np.array([results[(name, v)]["points"] for v in vals]),
                                       {"long_name": "Chebyshev intervals across the channel"})
            ds[f"max_relative_difference_vs_{name}"] = ((name,), np.array(
                [results[(name, v)]["max_relative_difference"] for v in vals]),
                {"long_name": "final state vs steady solver, max over P, centre U, discharge", "units": "1"})
            ok = np.isfinite(y) & (y > 0)
            curves.append((x[ok], y[ok]))
            ax.loglog(x[ok], y[ok], "o-", color="C0", ms=3.5)
            if name in base:
                ax.axvline(base[name], color="0.6", ls=":", lw=0.9)
            ax.set_xlabel(LABELS.get(name, f"${name}$"))
            plain_log_ticks(ax.xaxis, x.min(), x.max())
            ax.margins(x=0.08, y=0.12)
            ax.set_title(f"({chr(ord('a') + k)}) against {LABELS.get(name, name).split(' $')[0]}")
        ys = np.concatenate([c[1] for c in curves] + [np.zeros(0)])
        plain_log_ticks(axes[0, 0].yaxis, *((float(ys.min()), float(ys.max())) if len(ys) else (1.0, 10.0)))
        axes[0, 0].set_ylabel(LABELS["development_time"])
        for ax, (x, y) in zip(axes[0], curves):
            _exponent_labels(ax, x, y)
        b = base
        fig.suptitle(f"Start-up from rest about $\\gamma = {b['gamma']:g}$, $\\delta = {b['delta']:g}$, "
                     f"$\\Delta H = {b['free_space']:g}$, $e_w = {b['wall_restitution']:g}$ (dotted); "
                     "red: local exponent $\\mathrm{d}\\ln\\tau_\\mathrm{dev}/\\mathrm{d}\\ln x$")
        paths = [save_figure(fig, out / f"startup.{ext}") for ext in ("png", "pdf")]
    tmp = out / ".startup.nc.tmp"
    ds.to_netcdf(tmp, engine="scipy")
    os.replace(tmp, out / "startup.nc")
    paths.append(out / "startup.nc")
    return paths
