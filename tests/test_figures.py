"""Every figure grainflow makes, in the shared style: the files, the panels, and what a journal checks.

Each figure function runs on a small case; its figures are caught as they are saved
(``Figure.savefig`` records its figure) and checked:

* the expected number of panels;
* every visible axis labelled, in mathtext (``$``), with no symbol left in plain text
  (``sqrt(``, ``T_xx``, ``e_w`` outside ``$...$``) and with the units of the quantities that
  have them (times in √(h/g) or √(d/g), velocities in √(gh) or √(gd), pressure and energy
  in ρgh...);
* titles without references to design notes or issue numbers;
* no text outside the figure or on another text or another panel, no legend over the
  data, tick labels of an axis and its twin apart, fonts of at least 6 pt;
* PNG at 150 dpi or more.
"""

from __future__ import annotations

import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.text import Text

from grainflow.errors import InputError
from grainflow.style import COLUMN, LABELS, PAGE, STYLE, figure_style
from grainflow.style import OBSERVABLE_LABELS as STYLE_LABELS

FIG6 = dict(gamma=0.1, delta=0.05, free_space=0.1, wall_restitution=0.62)


# ---------------------------------------------------------------------------------------------
# Catching and checking figures
# ---------------------------------------------------------------------------------------------
#: figure -> what was measured on it just after it was written as PNG: whether its layout had settled
#: (the axes where the pass before the file left them) and the first layout problem found, if any
SAVED_PNG = {}


@pytest.fixture
def figures(monkeypatch):
    """(figure, file name, savefig keywords) of every figure saved during the test, in order.

    Each PNG is measured right after it is drawn, in the state it was drawn in: a PDF saved
    after it leaves positions at 72 dpi behind, and a new layout pass could differ from the file's.
    """
    saved = []
    original = Figure.savefig

    def record(self, fname, *args, **kwargs):
        saved.append((self, str(fname), dict(kwargs)))
        before = [a.get_position().extents.copy() for a in self.axes]
        out = original(self, fname, *args, **kwargs)
        if kwargs.get("format", "png") == "png":
            after = [a.get_position().extents.copy() for a in self.axes]
            try:
                check_layout(self, self._get_renderer())
                problem = None
            except AssertionError as exc:
                problem = str(exc)
            SAVED_PNG[id(self)] = (np.allclose(before, after, atol=2e-3), problem)
        return out

    monkeypatch.setattr(Figure, "savefig", record)
    yield saved
    SAVED_PNG.clear()


@pytest.fixture(autouse=True)
def _no_warnings():
    # a figure command prints no RuntimeWarning (numpy), no UserWarning (matplotlib: missing glyph, failed layout)
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)
        warnings.simplefilter("error", UserWarning)
        yield


def unique(saved):
    out = []
    for fig, _, _ in saved:
        if all(fig is not f for f in out):
            out.append(fig)
    return out


def data_axes(fig):
    return [a for a in fig.axes if a.get_label() != "<colorbar>" and a.get_visible()]


def colorbars(fig):
    return [a for a in fig.axes if a.get_label() == "<colorbar>"]


def outside_math(text: str) -> str:
    """The parts of ``text`` outside $...$."""
    return "".join(text.split("$")[0::2])


#: a quantity named in a label -> what its units must look like
UNITS = {"time": r"sqrt\{[hd]/g\}", "velocity": r"sqrt\{g[hd]\}", "pressure": r"rho g h", "energy": r"rho g h"}


def check_label(text: str, where: str):
    assert text.strip(), f"{where}: no label"
    assert "$" in text, f"{where}: no mathtext symbol in {text!r}"
    plain = outside_math(text)
    for bad in ("sqrt(", "_", "^", "√"):
        assert bad not in plain, f"{where}: {bad!r} in plain text in {text!r}"
    for word, unit in UNITS.items():
        if word in plain.lower():
            assert re.search(unit, text), f"{where}: {word} without its units in {text!r}"


def check_titles(fig):
    texts = [fig._suptitle.get_text() if fig._suptitle else ""] + [a.get_title() for a in fig.axes]
    for leg in legends(fig):
        texts += [t.get_text() for t in leg.get_texts()]
    for t in texts:
        assert "DESIGN" not in t and "../shared" not in t, t
        assert not re.search(r"issue|#\d", t, re.IGNORECASE), t
        for bad in ("sqrt(", "e_w", "T_xx", "[18]", "1e-0"):
            assert bad not in outside_math(t), f"{bad!r} in plain text in {t!r}"


def legends(fig):
    out = list(fig.legends)
    for a in fig.axes:
        if a.get_legend() is not None:
            out.append(a.get_legend())
    return out


def drawn(fig):
    """The figure laid out and drawn (in the style, at its resolution, without rasterizing): a renderer."""
    with figure_style():
        fig.draw_without_rendering()
    return fig._get_renderer()


def line_points(line: Line2D, per_segment=30):
    """Display coordinates along a drawn line (its segments sampled, not just its vertices)."""
    xy = np.asarray(line.get_xydata(), float)
    if len(xy) == 0:
        return np.zeros((0, 2))
    with np.errstate(all="ignore"):
        pts = line.get_transform().transform(xy)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < 2 or len(pts) > 400:
        return pts
    s = np.linspace(0, 1, per_segment, endpoint=False)[:, None]
    dense = [p0 + s * (p1 - p0) for p0, p1 in zip(pts[:-1], pts[1:])]
    return np.vstack(dense + [pts[-1:]])


def text_boxes(fig, renderer):
    """(name, bbox, owner axes or None) of every visible, non-empty text but tick labels and data labels."""
    boxes = []
    if fig._suptitle is not None and fig._suptitle.get_text():
        boxes.append(("suptitle", fig._suptitle.get_window_extent(renderer), None))
    for ax in fig.axes:
        for name, t in (("xlabel", ax.xaxis.label), ("ylabel", ax.yaxis.label), ("title", ax.title),
                        ("left title", ax._left_title), ("right title", ax._right_title)):
            if t.get_visible() and t.get_text() and (name != "xlabel" or ax.xaxis.get_visible()) \
                    and (name != "ylabel" or ax.yaxis.get_visible()):
                boxes.append((f"{name} {t.get_text()!r}", t.get_window_extent(renderer), ax))
    for leg in legends(fig):
        boxes.append((f"legend {[t.get_text() for t in leg.get_texts()][:2]}", leg.get_window_extent(renderer),
                      leg.axes if leg.axes is not None and leg in [a.get_legend() for a in fig.axes] else None))
    return boxes


def shrink(bb, px=1.0):
    from matplotlib.transforms import Bbox

    return Bbox.from_extents(bb.x0 + px, bb.y0 + px, bb.x1 - px, bb.y1 - px)


def ink(bb):
    """The box of a tick label's digits: its text box less the descent below and the line spacing above."""
    from matplotlib.transforms import Bbox

    h = bb.height
    return Bbox.from_extents(bb.x0 + 0.5, bb.y0 + 0.2 * h, bb.x1 - 0.5, bb.y1 - 0.17 * h)


def tick_boxes(ax, axis, renderer):
    """Boxes of the drawn tick labels of ``axis`` (matplotlib also keeps labels of ticks outside the view)."""
    frame = ax.get_window_extent(renderer)
    lo, hi = (frame.x0, frame.x1) if axis is ax.xaxis else (frame.y0, frame.y1)
    out = []
    for t in axis.get_ticklabels():
        if t.get_visible() and t.get_text():
            bb = t.get_window_extent(renderer)
            c = 0.5 * (bb.x0 + bb.x1) if axis is ax.xaxis else 0.5 * (bb.y0 + bb.y1)
            if lo - 2 <= c <= hi + 2:
                out.append(bb)
    return out


def check_layout(fig, renderer, legend_tolerance=0.02):
    """Nothing outside the figure, no text on another text or panel, no legend over the data."""
    figbox = fig.bbox
    boxes = text_boxes(fig, renderer)
    frames = [(a, a.get_window_extent(renderer)) for a in fig.axes if a.get_visible()]
    for name, bb, _ in boxes:
        assert bb.x0 >= figbox.x0 - 1 and bb.x1 <= figbox.x1 + 1 and bb.y0 >= figbox.y0 - 1 \
            and bb.y1 <= figbox.y1 + 1, f"{name} is cut by the edge of the figure"
    for i, (n1, b1, _) in enumerate(boxes):
        for n2, b2, _ in boxes[i + 1:]:
            assert not shrink(b1).overlaps(shrink(b2)), f"{n1} overlaps {n2}"
    for name, bb, owner in boxes:
        for ax, frame in frames:
            if owner is not None and (ax is owner or np.allclose(frame.extents, owner.get_window_extent(
                    renderer).extents)):
                continue  # its own panel (or its twin)
            assert not shrink(bb, 1.5).overlaps(frame), f"{name} overlaps another panel"
    # the entries of a legend apart from each other: no text on another text or on another entry's handle
    for leg in legends(fig):
        texts = [t.get_window_extent(renderer) for t in leg.get_texts()]
        handles = [h.get_window_extent(renderer) if h is not None else None for h in leg.legend_handles]
        handles = [b if b is not None and np.all(np.isfinite(b.extents)) else None for b in handles]
        for i, b1 in enumerate(texts):
            for j, b2 in enumerate(texts[i + 1:] + handles[:i] + handles[i + 1:]):
                assert b2 is None or not shrink(b1).overlaps(shrink(b2)), \
                    f"legend entry {leg.get_texts()[i].get_text()!r} overlaps another entry"
    # legends against every line of every panel
    for leg in legends(fig):
        lb = shrink(leg.get_window_extent(renderer))
        for ax in data_axes(fig):
            for line in ax.get_lines():
                pts = line_points(line) if line.get_visible() else np.zeros((0, 2))
                if len(pts) == 0:
                    continue
                inside = (pts[:, 0] > lb.x0) & (pts[:, 0] < lb.x1) & (pts[:, 1] > lb.y0) & (pts[:, 1] < lb.y1)
                assert inside.mean() <= legend_tolerance, \
                    f"legend {[t.get_text() for t in leg.get_texts()][:2]} covers {inside.mean():.0%} of a line"
    # an axis label clear of its own tick labels
    for k, a in enumerate(fig.axes):
        for axis in (a.xaxis, a.yaxis):
            if not (axis.get_visible() and axis.label.get_visible() and axis.label.get_text()):
                continue
            lb = axis.label.get_window_extent(renderer)
            for bb in tick_boxes(a, axis, renderer):
                assert not shrink(lb).overlaps(shrink(bb)), f"axes {k}: {axis.label.get_text()!r} on its tick labels"
    # the tick labels of an axis and of its twin (sharing the frame) apart
    for a in fig.axes:
        xt = tick_boxes(a, a.xaxis, renderer)
        for b in fig.axes:
            if np.allclose(a.get_position().extents, b.get_position().extents):
                yt = tick_boxes(b, b.yaxis, renderer)
                for bx in xt:
                    for by in yt:
                        assert not ink(bx).overlaps(ink(by)), "an x and a y tick label overlap"


def check_figure(fig, panels, *, colorbars_expected=0):
    """The checks of the module docstring on one figure; returns a renderer to measure it with.

    A figure saved as PNG is judged by what was measured on the PNG (:func:`figures`); one
    never saved is laid out and drawn here.
    """
    renderer = fig._get_renderer() if id(fig) in SAVED_PNG else drawn(fig)
    axes = data_axes(fig)
    assert len(axes) == panels, f"{len(axes)} panels, expected {panels}"
    assert len(colorbars(fig)) == colorbars_expected
    w, h = fig.get_size_inches()
    assert w <= PAGE + 1e-9, "wider than a page: its fonts would shrink in print"
    for k, ax in enumerate(axes):
        if ax.xaxis.get_visible() and any(t.get_visible() and t.get_text() for t in ax.get_xticklabels()):
            check_label(ax.get_xlabel(), f"panel {k} x")
        if ax.yaxis.get_visible() and any(t.get_visible() and t.get_text() for t in ax.get_yticklabels()):
            check_label(ax.get_ylabel(), f"panel {k} y")
    for cb in colorbars(fig):
        check_label(cb.get_xlabel() or cb.get_ylabel(), "colour bar")
    for t in fig.findobj(Text):
        if t.get_visible() and t.get_text():
            assert t.get_fontsize() >= 6.0, f"{t.get_text()!r} at {t.get_fontsize()} pt"
    # drawn in the shared style throughout: tick labels at its size, not matplotlib's default
    for a in fig.axes:
        for t in a.get_xticklabels() + a.get_yticklabels():
            if t.get_text():
                assert t.get_fontsize() == STYLE["xtick.labelsize"], f"tick label {t.get_text()!r} not in the style"
    check_titles(fig)
    if id(fig) in SAVED_PNG:
        settled, problem = SAVED_PNG[id(fig)]
        assert settled, "the layout of the PNG had not settled: another pass moves the axes"
        assert problem is None, problem
    else:
        check_layout(fig, renderer)
    return renderer


def check_png(path, fig, dpi=150):
    from PIL import Image

    with Image.open(path) as im:
        assert im.size[0] / fig.get_size_inches()[0] >= dpi - 1


# ---------------------------------------------------------------------------------------------
# The figures
# ---------------------------------------------------------------------------------------------
def test_paper_figures(tmp_path, figures):
    from grainflow.plots import paper_figures

    written = paper_figures(tmp_path)
    names = ["fig2_dimple", "fig3_thermal_velocity", "fig4_flow_velocity", "fig5_density", "fig6_large_grains"]
    assert {p.name for p in written} == {f"{n}.{e}" for n in names for e in ("png", "pdf", "csv")}
    for p in written:
        assert p.stat().st_size > (100 if p.suffix == ".csv" else 1000)
    figs = unique(figures)
    assert len(figs) == 5
    for fig, n, panels in zip(figs, names, (2, 1, 1, 2, 2)):  # figs 2 and 6: V and U on twin axes
        check_figure(fig, panels)
        check_png(tmp_path / f"{n}.png", fig)
    fig2, fig3, fig4, fig5, fig6 = figs
    # Fig. 4 says its parameters, as Fig. 3 does
    for fig in (fig3, fig4):
        assert all(s in fig.axes[0].get_title() for s in ("\\gamma", "\\delta", "\\Delta H"))
    # Fig. 5: both panels in grain diameters (no s/h beside an s/d)
    ylabels = [a.get_ylabel() for a in fig5.axes]
    assert all("s/d" in y for y in ylabels) and not any("s/h" in y for y in ylabels)
    # Fig. 6: the rescaled profile says to what
    entries = [t.get_text() for t in fig6.legends[0].get_texts()]
    assert any("rescaled" in e or "scaled to the same centreline" in e for e in entries)


def test_map_axes_are_positive_sorted_and_two_or_more(tmp_path, capsys):
    from grainflow import cli
    from grainflow.maps import regime_map

    for bad, why in (("1:0:5", "positive"), ("0.1", "at least 2")):
        with pytest.raises(InputError) as exc:
            regime_map(tmp_path / "bad", gamma=bad, delta="1e-3:0.1:3:log", progress=False)
        assert exc.value.parameter == "gamma" and why in str(exc.value)
    assert not (tmp_path / "bad").exists()  # refused before any work
    # the command line: one line, exit 2, the flag named
    assert cli.main(["map", "--out", str(tmp_path / "bad"), "--gamma", "1:0:5", "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--gamma" in err[0] and "positive" in err[0]


def test_regime_map_and_band_scaling(tmp_path, figures):
    import xarray as xr

    from grainflow.maps import _log_axis, band_scaling, regime_map

    paths = regime_map(tmp_path / "up", gamma="1e-3:1:6:log", delta="1e-3:0.1:5:log", progress=False)
    assert [p.name for p in paths] == ["regime_map.nc", "regime_map.png", "regime_map.pdf"]
    (fig,) = unique(figures)
    check_figure(fig, 3, colorbars_expected=3)
    check_png(tmp_path / "up" / "regime_map.png", fig)
    # the band contours are drawn and labelled in units of h, on a box that keeps them readable
    labels = [t for t in fig.axes[0].texts if t.get_text().startswith("$w =")]
    assert labels and all(t.get_bbox_patch() is not None for t in labels)
    renderer = fig._get_renderer()
    frame = fig.axes[0].get_window_extent(renderer)
    for t in labels:  # whole, not cut by the panel's edge (the text's box, placed in data coordinates)
        bb = t.get_window_extent(renderer).expanded(1.1, 1.3)  # with the pad of its white box
        assert frame.x0 <= bb.x0 and bb.x1 <= frame.x1 and frame.y0 <= bb.y0 and bb.y1 <= frame.y1, t.get_text()
    # the colour scale of the band spans the data, not a fixed range
    mesh = fig.axes[0].collections[0]
    data = np.asarray(mesh.get_array(), float)
    assert mesh.norm.vmin == pytest.approx(np.nanmin(data)) and mesh.norm.vmax == pytest.approx(np.nanmax(data))
    # a descending range is the same map: the same (sorted) axis values, so the same sweep and file
    assert _log_axis("gamma", "1:1e-3:6:log") == _log_axis("gamma", "1e-3:1:6:log")
    assert _log_axis("delta", [0.1, 0.01, 0.001]) == (0.001, 0.01, 0.1)
    with xr.open_dataset(tmp_path / "up" / "regime_map.nc") as ds:
        assert np.all(np.diff(ds["gamma"].values) > 0) and np.all(np.diff(ds["delta"].values) > 0)

    figures.clear()
    band_scaling(tmp_path / "up", gamma="1e-3:1:6:log", deltas="1e-2,1e-4", progress=False)
    (fig,) = unique(figures)
    check_figure(fig, 2)
    entries = [t.get_text() for t in fig.legends[0].get_texts()]
    assert entries[:2] == ["$\\delta = $$10^{-4}$", "$\\delta = $$10^{-2}$"]  # ascending, powers of ten
    assert any("Haff 1983, eq. 18" in e for e in entries)


def _case(out, **transient):
    from grainflow.case import Case

    tr = dict(enabled=True, t_end=1.0, points=8, output_times="0:1:5", animation="gif", out=str(out))
    tr.update(transient)
    return Case.from_mapping({"channel": {"gamma": FIG6["gamma"], "delta": FIG6["delta"],
                                          "free_space": FIG6["free_space"]},
                              "wall": {"restitution": FIG6["wall_restitution"]}, "transient": tr})


def test_transient_figure_animation_and_no_rerendering(tmp_path, figures, capsys):
    import os

    from PIL import Image

    from grainflow.transient_output import _animation_figure, run_transient_case

    out = tmp_path / "run"
    run = run_transient_case(_case(out), progress=True)
    err = capsys.readouterr().err
    # the bars end cleanly: the integration at 100 % with its outcome, no empty field; the animation's bar
    last = [seg for seg in err.replace("\n", "\r").split("\r") if seg.startswith("transient")][-1]
    assert "100%" in last and "end time" in last and ", ," not in last, last
    assert any(seg.startswith("animation") and "100%" in seg for seg in err.replace("\n", "\r").split("\r"))
    sol = run.solution
    (fig,) = unique(figures)
    check_figure(fig, 4, colorbars_expected=1)
    check_png(out / "transient.png", fig)
    with Image.open(out / "transient.gif") as im:
        assert im.n_frames == len(sol.times) == 5  # 0, 0.25, ..., 1 (the last is the final state)
    with figure_style():
        afig, axes, _, _ = _animation_figure(sol, np.linspace(0, 1, 11))
        check_figure(afig, 2)
    # run again: finished, so nothing is drawn again and the files stay as they are
    outputs = [out / n for n in ("transient.nc", "transient.png", "transient.gif")]
    before = {p: p.stat().st_mtime_ns for p in outputs}
    figures.clear()
    again = run_transient_case(_case(out), progress=False)
    assert set(again.kept) == set(outputs) and not figures
    assert {p: p.stat().st_mtime_ns for p in outputs} == before
    assert "up to date, kept" in again.summary()
    # a missing output, and one older than the checkpoint (e.g. of an earlier run), are written again; the rest stays
    (out / "transient.gif").unlink()
    os.utime(out / "transient.png", ns=(1, 1))
    third = run_transient_case(_case(out), progress=False)
    assert set(third.kept) == {out / "transient.nc"}
    assert (out / "transient.gif").exists() and (out / "transient.png").stat().st_mtime_ns > 1
    assert (out / "transient.nc").stat().st_mtime_ns == before[out / "transient.nc"]
    assert not list(out.glob(".*tmp*")), "a temporary file was left behind"


def test_transient_progress_bar_ends_at_the_steady_state(capsys):
    from grainflow.problem import ChannelProblem
    from grainflow.transient import solve_transient

    sol = solve_transient(ChannelProblem(**FIG6), 1e3, points=16, output_times=[0.0], progress=True)
    assert sol.outcome == "steady"
    err = capsys.readouterr().err
    last = [seg for seg in err.replace("\n", "\r").split("\r") if seg.startswith("transient")][-1]
    assert "100%" in last and "steady before t_end = 1000" in last and ", ," not in last, last


def _fake_point(kw):
    """A development time τ = 3 δ⁻¹ γ^0.3 ΔH^0.5 without a run (the runs are tested in test_transient.py)."""
    return dict(development_time=3.0 / kw["delta"] * kw["gamma"] ** 0.3 * kw["free_space"] ** 0.5, outcome="steady",
                outcome_time=10.0, steps=100, points=48, max_relative_difference=1e-8)


def test_startup_figure_and_file(tmp_path, figures, monkeypatch):
    import xarray as xr

    import grainflow.transient_output as tro
    from grainflow.transient_output import startup_study

    # the figure and the file need development times, not the physics behind them (fork: the pool sees this)
    monkeypatch.setattr(tro, "_study_point", _fake_point)
    base = dict(FIG6)
    values = {"delta": (0.05, 0.1), "gamma": (0.1, 0.3), "free_space": (0.1, 0.2)}
    paths = startup_study(tmp_path, base=base, values=values, workers=1, progress=False)
    assert {p.name for p in paths} == {"startup.png", "startup.pdf", "startup.nc"}
    fig = unique(figures)[0]
    renderer = check_figure(fig, 3)
    check_png(tmp_path / "startup.png", fig)
    titles = [a.get_title() for a in fig.axes]
    assert len(set(titles)) == 3
    for ax in fig.axes:
        # plain numbers on the log axes, not 6×10⁰
        for t in ax.get_xticklabels() + ax.get_yticklabels():
            assert "times" not in t.get_text() and "×" not in t.get_text(), t.get_text()
        # the local exponents beside the line, not on it
        pts = line_points(ax.get_lines()[0])
        exps = [t for t in ax.texts if re.fullmatch(r"\u2212?\d+\.\d\d", t.get_text())]  # a minus sign, not "-"
        assert [float(t.get_text().replace("\u2212", "-")) for t in exps] in ([-1.0], [0.3], [0.5])
        for t in exps:
            bb = t.get_window_extent(renderer)
            assert not np.any((pts[:, 0] > bb.x0) & (pts[:, 0] < bb.x1) & (pts[:, 1] > bb.y0) & (pts[:, 1] < bb.y1))
    # the file alone says how it was made: a coordinate per swept parameter, the base parameters
    with xr.open_dataset(tmp_path / "startup.nc", engine="scipy") as ds:
        for name, vals in values.items():
            assert np.allclose(ds[name].values, vals) and name in ds.coords
            assert ds[name].attrs["long_name"] and ds[name].attrs["units"] == "1"
            assert ds[f"development_time_vs_{name}"].dims == (name,)
        for k, v in base.items():
            assert ds.attrs[f"base_{k}"] == v
        assert "from rest" in ds.attrs["method"]


def _dem_result():
    """A DEM result without LAMMPS: the model's own profiles, with scatter, and a start-up series."""
    from grainflow import solve_steady
    from grainflow.dem.channel import CELL_PACKING, DemChannel, DemNumerics
    from grainflow.dem.run import DemResult
    from grainflow.problem import ChannelProblem

    ch = DemChannel(width=20, restitution=0.9, wall_restitution=0.9, solid_fraction=0.6, length=20)
    problem = ChannelProblem(gamma=0.19, delta=0.05, free_space=0.2, wall_restitution=0.9, q=0.1, r=0.3)
    rng = np.random.default_rng(3)
    Y = np.linspace(-0.025, 1.025, 22)
    e = solve_steady(problem, n_points=3).evaluate(np.clip(Y, 0, 1))
    prof = {"y": Y * 20 + 0.5, "Y": Y}
    nu = CELL_PACKING[2] * (1 + e["gap"] / problem.delta) ** -2
    for k, v in (("flow_velocity", e["flow_velocity"]), ("thermal_velocity", e["thermal_velocity"]),
                 ("solid_fraction", nu), ("anisotropy", 1.0 + 0.3 * np.cos(2 * np.pi * Y))):
        prof[k] = v * (1 + 0.01 * rng.standard_normal(len(Y)))
        prof[k + "_err"] = 0.01 * np.abs(v) + 1e-3
    t = np.arange(0, 300, 0.5)
    u = 2.5 * math.sqrt(20) * (1 - np.exp(-t / 15))
    series = {"time": t, "mean_velocity": u * (1 + 0.01 * rng.standard_normal(len(t))),
              "load": (1 - np.exp(-t / 15)) * (1 + 0.1 * rng.standard_normal(len(t))),
              "wall_pressure": np.ones_like(t), "fluctuation_energy": np.ones_like(t)}
    res = DemResult(channel=ch, numerics=DemNumerics(), outcome="steady", steady_time=150.0, series=series,
                    profiles=prof, scalars={})
    return res, problem, t, u


def _fit(problem, **values):
    import dataclasses

    from grainflow.fitting import FitResult

    return FitResult(names=tuple(values), values=values, standard_errors={k: 0.01 for k in values},
                     correlation=np.eye(len(values)), chi2=1.0, reduced_chi2=1.0, unidentifiable=[],
                     problem=dataclasses.replace(problem, **values), success=True, message="")


def test_dem_figures(tmp_path, figures):
    import dataclasses

    from grainflow.dem.compare import Comparison, plot_comparison, plot_series

    res, problem, t, u = _dem_result()
    fit = _fit(problem, q=0.12, r=0.25)
    cmp = Comparison(result=res, problem=dataclasses.replace(problem, q=1.0, r=1.0), rows={}, fit=fit, fit_error=None,
                     startup={"time": t, "mean_velocity": 0.95 * u})
    plot_comparison(cmp, tmp_path / "compare.png")
    plot_series(res, tmp_path / "series.png", cmp.startup)
    plot_series(dataclasses.replace(res, outcome="free_fall", steady_time=None, profiles=None),
                tmp_path / "freefall.png")
    compare_fig, series_fig, freefall_fig = unique(figures)
    check_figure(compare_fig, 4)
    check_png(tmp_path / "compare.png", compare_fig)
    # one legend for the four panels, the ν panel's curves in it
    (leg,) = compare_fig.legends
    entries = [x.get_text() for x in leg.get_texts()]
    assert entries[:3] == ["DEM (block means ± standard error)", "model, case constants", "model, fitted constants"]
    assert "T_{xx}/T_{yy}" in compare_fig.axes[3].get_ylabel()
    for fig in (series_fig, freefall_fig):
        check_figure(fig, 2)
        title = fig._suptitle.get_text()
        assert "steady, steady" not in title
    assert "free fall" in freefall_fig._suptitle.get_text()
    check_png(tmp_path / "series.png", series_fig)


@pytest.mark.parametrize("observables", [("flow_velocity", "granular_temperature"),
                                         ("flow_velocity", "thermal_velocity", "granular_temperature",
                                          "solid_fraction")])
def test_plot_fit(tmp_path, figures, observables):
    import grainflow.fitting as fitting
    from grainflow import solve_steady
    from grainflow.problem import ChannelProblem

    problem = ChannelProblem(**FIG6)
    y = np.linspace(0, 1, 15)
    e = solve_steady(problem, n_points=3).evaluate(y)
    all_values = {"flow_velocity": e["flow_velocity"], "thermal_velocity": e["thermal_velocity"],
                  "granular_temperature": e["thermal_velocity"] ** 2 / 3,
                  "solid_fraction": math.pi / 6 * (1 + e["gap"] / problem.delta) ** -3}
    values = {k: all_values[k] for k in observables}
    data = fitting.ProfileData(y=y, values=values, errors={k: 0.02 * np.abs(v) + 1e-4 for k, v in values.items()})
    path = fitting.plot_fit(_fit(problem, q=1.1), data, tmp_path / "fit.png")
    assert Path(path).stat().st_size > 1000
    (fig,) = unique(figures)
    check_figure(fig, len(observables))
    check_png(tmp_path / "fit.png", fig)
    labels = {**STYLE_LABELS, **getattr(fitting, "OBSERVABLE_LABELS", {})}
    assert [a.get_ylabel() for a in fig.axes] == [labels[k] for k in observables]


def test_figures_drawn_in_threads_keep_the_style(tmp_path, figures):
    # grainflow dem --jobs 2 draws its cases' figures in threads: each in the style, and the user's rcParams back
    import threading

    import matplotlib

    from grainflow.dem.compare import plot_series

    before = dict(matplotlib.rcParams)
    res, _, t, u = _dem_result()
    start = threading.Barrier(2)

    def draw(k):
        start.wait()
        for i in range(2):
            plot_series(res, tmp_path / f"series-{k}-{i}.png", {"time": t, "mean_velocity": u})

    threads = [threading.Thread(target=draw, args=(k,)) for k in range(2)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    figs = unique(figures)
    assert len(figs) == 4
    for fig in figs:
        check_figure(fig, 2)
    assert dict(matplotlib.rcParams) == before


def test_style_leaves_the_users_matplotlib_alone():
    import matplotlib

    before = dict(matplotlib.rcParams)
    backend = matplotlib.get_backend()
    import grainflow.dem.compare  # noqa: F401
    import grainflow.maps  # noqa: F401
    import grainflow.plots  # noqa: F401
    import grainflow.transient_output  # noqa: F401

    with figure_style():
        assert matplotlib.rcParams["figure.dpi"] >= 150 and matplotlib.rcParams["savefig.dpi"] == "figure"
        assert matplotlib.rcParams["figure.constrained_layout.use"]
    assert dict(matplotlib.rcParams) == before and matplotlib.get_backend() == backend
    assert COLUMN < PAGE and "$" in LABELS["U"] and "sqrt{gh}" in LABELS["U"]
