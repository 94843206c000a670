r"""Regime maps over the (γ, δ) plane and the scaling of the shear-band thickness.

Both figures are computed with :func:`grainflow.sweep.run_sweep` (so their data
are NetCDF files next to the figures, and an interrupted run resumes).

Regimes of the flow profile (stated criterion, on the sweep's scalars), with the
bluntness :math:`B = \bar U/U_c` (mean over centreline flow velocity: 2/3 for a
parabola, 1 for plug flow):

* **plug**: a central plug exists, V < 1 % of its maximum on the centreline
  (``plug_fraction > 0``): there grains are in lasting contact;
* **blunt**: no plug and :math:`B \ge 3/4`;
* **rounded**: :math:`B < 3/4`. The paper's Fig. 2 (B = 0.73, "rounded") and Fig. 6
  (B = 0.73, "rounded to somewhat blunt") sit just below the line, its Figs 3-5 are plugs.

Shear-band thickness. The paper ([18] and its discussion of Savage's
experiments) expects the band to scale with the grain diameter through the
damping length :math:`\Lambda = \delta\sqrt{r/\gamma}`. In the thin-band limit
the eigenproblem :math:`\phi'' = (\beta - \mu\xi^2)\phi` has, near the wall
(:math:`\eta = 1/2 - \xi`), :math:`\phi'' \approx (\mu\eta - E)\phi` with
:math:`\mu \approx 4\beta`: an Airy layer of width :math:`(4\beta)^{-1/3}`, i.e.

.. math:: \ell_A = \Big(\frac{r\delta^2}{4\gamma}\Big)^{1/3},

because the shear stress, and with it the heating, falls linearly from the wall
towards the centre. The scaling figure shows which of the two lengths the
computed thickness follows.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .errors import InputError
from .style import LABELS, PAGE, figure_style, halo, new_figure, power_of_ten, save_figure
from .sweep import SweepSpec, open_sweep, parse_values, run_sweep

#: regime codes and names
REGIMES = {0: "rounded", 1: "blunt", 2: "plug"}
BLUNT = 0.75
#: (γ, δ) of the paper's Figs 2-6, marked on the map
PAPER_POINTS = ((0.01, 0.01), (0.1, 0.01), (0.1, 0.05))


def _save(fig, out: Path, name: str):
    return [save_figure(fig, out / f"{name}.{ext}") for ext in ("png", "pdf")]


def _log_axis(name: str, text, minimum: int = 2) -> tuple:
    """The values of a parameter on a logarithmic figure axis, ascending.

    Raises
    ------
    InputError
        Naming the parameter, for a value that is not positive (a log axis has no room for
        it) or fewer than ``minimum`` values.
    """
    if isinstance(text, str) and text.count(":") in (2, 3):
        # a descending range start:stop:num is the ascending one: computed from the low end, its values are
        # those of the ascending range to the last bit (np.geomspace from the other end differs in the last)
        parts = text.strip().split(":")
        try:
            if float(parts[0]) > float(parts[1]):
                parts[0], parts[1] = parts[1], parts[0]
                text = ":".join(parts)
        except ValueError:
            pass  # malformed: parse_values says so
    values = np.asarray(parse_values(name, text), dtype=float)
    if not np.all(values > 0):
        raise InputError(name, "positive values for the map's logarithmic axis", text)
    if len(values) < minimum:
        raise InputError(name, f"at least {minimum} values (a list or a range) for the map's axis", text)
    # a descending range is the same map: the sweep (and so the file) is that of the ascending one
    return tuple(float(v) for v in np.sort(values))


def classify(mean_flow_velocity, center_flow_velocity, plug_fraction):
    """Regime code (0 rounded, 1 blunt, 2 plug) by the criterion of the module docstring."""
    b = np.asarray(mean_flow_velocity) / np.asarray(center_flow_velocity)
    out = np.where(b >= BLUNT, 1, 0)
    return np.where(np.asarray(plug_fraction) > 0, 2, out)


def regime_map(out, *, gamma="1e-4:1:81:log", delta="1e-4:0.3:81:log", free_space=0.1, wall_restitution=0.66,
               t=1.0, q=1.0, r=1.0, a=1.0, progress=True, workers=None, scheduler=None):
    """Shear-band thickness, plug fraction and bluntness over (γ, δ), with the regime boundaries.

    Parameters
    ----------
    out : path
        Output folder: ``regime_map.nc`` (the sweep), ``regime_map.png`` and ``.pdf``.
    gamma, delta : str or sequence
        The map's axes (values, a list or a range ``start:stop:num[:log]``): at least two
        positive values each, in any order (they are sorted).
    free_space, wall_restitution, t, q, r, a : float
        The fixed parameters.
    progress, workers, scheduler
        As for :func:`grainflow.sweep.run_sweep`.

    Returns
    -------
    list of Path
        The NetCDF file and the two figures.

    Raises
    ------
    InputError
        A map axis with a value that is not positive or with fewer than two values, or a
        fixed parameter given as a range.
    """
    out = Path(out)
    gamma, delta = _log_axis("gamma", gamma), _log_axis("delta", delta)
    spec = SweepSpec.from_inputs(gamma=gamma, delta=delta, free_space=free_space, wall_restitution=wall_restitution,
                                 t=t, q=q, r=r, a=a, chunk_size=2000)
    if spec.dims[:2] != ("gamma", "delta") or len(spec.dims) != 2:
        raise InputError("gamma/delta", "ranges (the other parameters single values)", spec.dims)
    free_space, wall_restitution = spec.values["free_space"][0], spec.values["wall_restitution"][0]
    out.mkdir(parents=True, exist_ok=True)
    res = run_sweep(spec, out / "regime_map.nc", progress=progress, workers=workers, scheduler=scheduler)
    with open_sweep(res.path) as ds:
        ds = ds.load()
    g, d = ds["gamma"].values, ds["delta"].values
    solved = (ds["status"].values == 0).T  # (delta, gamma)
    band = np.where(solved, ds["shear_band_thickness"].values.T, np.nan)
    plug = np.where(solved, ds["plug_fraction"].values.T, np.nan)
    centre_u = ds["center_flow_velocity"].values.T
    bluntness = np.full_like(band, np.nan)
    np.divide(ds["mean_flow_velocity"].values.T, centre_u, out=bluntness, where=solved & (centre_u > 0))
    regime = classify(np.nan_to_num(ds["mean_flow_velocity"].values.T), np.where(solved, centre_u, 1.0),
                      np.nan_to_num(plug)).astype(float)
    regime[~solved] = np.nan
    vmax_v = ds["max_thermal_velocity"].values.T
    vratio = np.full_like(band, np.nan)
    np.divide(ds["center_thermal_velocity"].values.T, vmax_v, out=vratio, where=solved & (vmax_v > 0))
    gg, dd = np.meshgrid(g, d)
    grains = band / dd  # the band in grain diameters

    with figure_style():
        fig, axes = new_figure(1, 3, width=PAGE, height=3.35, sharex=True, sharey=True)
        # (a) the band in grain diameters (colour: it varies over the whole plane, where in units of h it
        # sits at the half-width all over the rounded region) and in units of h (contours)
        ax = axes[0]
        ok = np.isfinite(grains) & (grains > 0)
        lo, hi = (float(np.min(grains[ok])), float(np.max(grains[ok]))) if ok.any() else (1.0, 10.0)
        from matplotlib.colors import LogNorm

        m = ax.pcolormesh(gg, dd, grains, norm=LogNorm(vmin=lo, vmax=max(hi, lo * 1.01)), cmap="viridis",
                          shading="nearest", rasterized=True)
        fig.colorbar(m, ax=ax, location="top", label=LABELS["band_d"], pad=0.02)
        okh = np.isfinite(band) & (band > 0)
        if okh.any():
            levels = [v for v in (0.03, 0.1, 0.2) if np.min(band[okh]) < v < np.max(band[okh])]
            if levels:
                # white lines outlined in black and labels on a white box: visible on every colour
                cs = ax.contour(gg, dd, band, levels=levels, colors="white", linewidths=0.9)
                cs.set_path_effects(halo("black", 1.8))
                # (no 0.3 h: it runs along the plug boundary.) Each label half-way along its line in the
                # log-log plane, which keeps it off the regime boundaries and the paper's points, and far
                # enough from the panel's edges to be whole (a line too short for that keeps no label);
                # not inline: on log axes matplotlib cuts out far too much of the line
                lo = np.log10([g[0], d[0]])
                span = np.log10([g[-1], d[-1]]) - lo
                spots = []
                for segs in cs.allsegs:
                    segs = [np.log10(p) for p in segs if len(p) > 1]
                    if not segs:
                        continue
                    pts = max(segs, key=len)  # the longest piece of the line
                    arc = np.r_[0.0, np.cumsum(np.hypot(*np.diff(pts, axis=0).T))]
                    frac = (pts - lo) / span  # axes fractions
                    inside = np.all((frac > [0.17, 0.07]) & (frac < [0.83, 0.93]), axis=1)
                    if inside.any():
                        k = np.flatnonzero(inside)[np.argmin(np.abs(arc[inside] - 0.5 * arc[-1]))]
                        spots.append(tuple(10.0 ** pts[k]))
                labels = ax.clabel(cs, inline=False, manual=spots, fmt=lambda v: f"$w = {v:g}\\,h$",
                                   fontsize=6.5) if spots else []
                for txt in labels:
                    txt.set_color("black")
                    txt.set_bbox(dict(boxstyle="round,pad=0.15", fc="white", ec="none", alpha=0.85))
        ax.set_title("(a) band: colour in $d$, lines in $h$")
        # (b) the plug fraction
        ax = axes[1]
        m = ax.pcolormesh(gg, dd, plug, vmin=0, vmax=1, cmap="magma", shading="nearest", rasterized=True)
        fig.colorbar(m, ax=ax, location="top", label=LABELS["plug_fraction"], pad=0.02)
        ax.set_title("(b) plug: where $V < 0.01\\,V_\\mathrm{max}$")
        # (c) the bluntness, with the regimes named
        ax = axes[2]
        okb = np.isfinite(bluntness)
        blo = min(float(np.min(bluntness[okb])), 2 / 3) if okb.any() else 0.6
        m = ax.pcolormesh(gg, dd, bluntness, vmin=blo, vmax=1.0, cmap="cividis", shading="nearest", rasterized=True)
        cb = fig.colorbar(m, ax=ax, location="top", label=LABELS["bluntness"] + " (parabola: 2/3)", pad=0.02)
        cb.ax.axvline(BLUNT, color="k", lw=1.0, ls="--")
        ax.set_title("(c) bluntness and regimes")
        for k, name in REGIMES.items():
            sel = regime == k
            if sel.any():
                x, y = np.exp(np.mean(np.log(gg[sel]))), np.exp(np.mean(np.log(dd[sel])))
                ax.text(x, y, name, ha="center", va="center", fontsize=8, weight="bold", color="white",
                        bbox=dict(boxstyle="round,pad=0.25", fc="black", alpha=0.45, lw=0))
        # boundaries as contours of the continuous fields behind the criterion (smooth, unlike the regime codes)
        plug_line = blunt_line = None
        for ax in axes:
            if np.isfinite(vratio).any() and np.nanmin(vratio) < spec.plug_threshold < np.nanmax(vratio):
                ax.contour(gg, dd, vratio, levels=[spec.plug_threshold], colors="black", linewidths=1.2)
                plug_line = True
            bl = np.where(vratio > spec.plug_threshold, bluntness, np.nan)
            if np.isfinite(bl).any() and np.nanmin(bl) < BLUNT < np.nanmax(bl):
                ax.contour(gg, dd, bl, levels=[BLUNT], colors="black", linewidths=1.2, linestyles="--")
                blunt_line = True
            ax.set_xscale("log")
            ax.set_yscale("log")
            ax.set_xlabel(LABELS["gamma"])
            pts = [(x, y) for x, y in PAPER_POINTS if g[0] <= x <= g[-1] and d[0] <= y <= d[-1]]
            if pts:
                ax.plot(*zip(*pts), ls="none", marker="*", ms=8, mfc="white", mec="black", mew=0.7)
        axes[0].set_ylabel(LABELS["delta"])
        from matplotlib.lines import Line2D

        handles = [Line2D([], [], color="black", lw=1.2, label=f"plug boundary: $V < {spec.plug_threshold:g}\\,"
                                                                  "V_\\mathrm{max}$ on the centreline"),
                   Line2D([], [], color="black", lw=1.2, ls="--", label=f"blunt boundary: $B = {BLUNT:g}$"),
                   Line2D([], [], ls="none", marker="*", ms=8, mfc="white", mec="black", mew=0.7,
                          label="the paper's Figs 2-6")]
        handles = [h for h, shown in zip(handles, (plug_line, blunt_line, True)) if shown]
        fig.legend(handles=handles, loc="outside lower center", ncols=len(handles))
        fig.suptitle(f"Regimes of the flow profile: plug, blunt ($B \\geq {BLUNT:g}$) and rounded; "
                     f"$\\Delta H = {free_space:g}$, $e_w = {wall_restitution:g}$")
        return [res.path] + _save(fig, out, "regime_map")


def band_scaling(out, *, gamma="1e-4:1:41:log", deltas="1e-5,1e-4,1e-3,1e-2", free_space=0.1,
                 wall_restitution=0.66, t=1.0, q=1.0, r=1.0, a=1.0, progress=True, workers=None, scheduler=None):
    """Shear-band thickness / δ against γ as δ → 0, against the damping length and the Airy length.

    Parameters
    ----------
    out : path
        Output folder: ``band_scaling.nc`` (the sweep), ``band_scaling.png`` and ``.pdf``.
    gamma : str or sequence
        The figure's γ axis: at least two positive values, in any order.
    deltas : str or sequence
        The grain sizes, one curve each: positive values, in any order.
    free_space, wall_restitution, t, q, r, a : float
        The fixed parameters.
    progress, workers, scheduler
        As for :func:`grainflow.sweep.run_sweep`.

    Returns
    -------
    list of Path
        The NetCDF file and the two figures.
    """
    out = Path(out)
    gamma = _log_axis("gamma", gamma)
    try:
        deltas = _log_axis("delta", deltas, minimum=1)
    except InputError as exc:  # the grain sizes of the curves, not the map's δ axis
        raise exc.renamed("scaling_delta") from None
    spec = SweepSpec.from_inputs(gamma=gamma, delta=deltas, free_space=free_space, wall_restitution=wall_restitution,
                                 t=t, q=q, r=r, a=a, chunk_size=500)
    if spec.dims not in (("gamma", "delta"), ("gamma",)):
        raise InputError("gamma/delta", "ranges (the other parameters single values)", spec.dims)
    free_space, wall_restitution = spec.values["free_space"][0], spec.values["wall_restitution"][0]
    t, q, r, a = (spec.values[k][0] for k in ("t", "q", "r", "a"))
    out.mkdir(parents=True, exist_ok=True)
    res = run_sweep(spec, out / "band_scaling.nc", progress=progress, workers=workers, scheduler=scheduler)
    with open_sweep(res.path) as ds:
        ds = ds.load()
    if "delta" not in ds.dims:  # one grain size: a sweep over γ alone
        ds = ds.expand_dims("delta")
    g = ds["gamma"].values
    with figure_style():
        fig, (a1, a2) = new_figure(1, 2, width=PAGE, height=3.0)
        for k, d in enumerate(ds["delta"].values):
            band = ds["shear_band_thickness"].sel(delta=d).values
            ok = ds["status"].sel(delta=d).values == 0
            lab = "$\\delta = $" + power_of_ten(d)
            a1.loglog(g[ok], band[ok] / d, "o-", ms=2.5, color=f"C{k}", label=lab)
            airy = (r * d**2 / (4 * g)) ** (1 / 3)
            a2.semilogx(g[ok], band[ok] / airy[ok], "o-", ms=2.5, color=f"C{k}", label=lab)
        a1.loglog(g, np.sqrt(r / g), "k--", lw=1.2,
                  label="damping length $\\Lambda/d = \\sqrt{r/\\gamma}$ (Haff 1983, eq. 18)")
        a1.set_xlabel(LABELS["gamma"])
        a1.set_ylabel(LABELS["band_d"])
        a1.set_title("(a) in grain diameters: no collapse as $\\delta \\to 0$")
        a2.set_xlabel(LABELS["gamma"])
        a2.set_ylabel("shear-band thickness $w/\\ell_A$")
        a2.text(0.97, 0.05, "Airy length $\\ell_A/h = (r\\delta^2/4\\gamma)^{1/3}$", transform=a2.transAxes,
                ha="right", va="bottom")
        a2.set_title("(b) in Airy lengths $\\ell_A$: collapse for thin bands")
        a2.axhline(1, color="0.6", lw=0.8)
        a2.set_ylim(bottom=0)
        # one legend for both panels, under them: inside, it would cover a curve or the damping line
        fig.legend(*a1.get_legend_handles_labels(), loc="outside lower center", ncols=len(ds["delta"]) + 1)
        consts = "$t = q = r = a = 1$" if (t, q, r, a) == (1, 1, 1, 1) else \
            f"$t = {t:g}$, $q = {q:g}$, $r = {r:g}$, $a = {a:g}$"
        fig.suptitle(f"Shear-band thickness $w$ (where $U$ reaches 99 % of its centreline value): "
                     f"$\\Delta H = {free_space:g}$, $e_w = {wall_restitution:g}$, {consts}")
        return [res.path] + _save(fig, out, "band_scaling")
