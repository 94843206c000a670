"""Collect finished `grainflow dem` runs into the tables and figures of docs/validation.md.

Usage::

    grainflow dem examples/dem/hot.toml examples/dem/freefall.toml --out runs/set1
    grainflow dem examples/dem/plug.toml examples/dem/friction.toml --out runs/set2
    grainflow dem examples/dem/slab3d.toml --out runs/slab3d
    python examples/dem_validation.py runs/set1/hot runs/set2/plug runs/set2/friction runs/slab3d \\
        runs/set1/freefall --figures docs/figures/dem

Prints markdown tables of the DEM against the model for every steady run, the fitted constants,
the start-up rise times and the same in units of each side's steady mean velocity over g, and
one line for each run that did not become steady; copies each run's compare.png (or series.png)
to the figures folder as <run name>.png, and the series figure of a steady run as
<run name>-series.png.
"""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

import pandas as pd
import xarray as xr


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="output folders of grainflow dem")
    ap.add_argument("--figures", help="copy each run's figure here as <name>.png")
    args = ap.parse_args()
    rows, fits, others, rises, kinematic = [], [], [], [], []
    for run in map(Path, args.runs):
        ds = xr.open_dataset(run / "dem.nc")
        name = run.name
        a = ds.attrs
        right = a["channel_wall_restitution_right"]
        ew = f"{a['channel_wall_restitution']:.3g}" + (f"/{right:.3g}" if right not in (-1, None) else "")
        desc = (f"{'2D' if a['channel_dimension'] == 2 else '3D'}, h = {a['channel_width']:g} d, e = "
                f"{a['channel_restitution']:.3g}, e_w = {ew}, gap "
                f"{a['channel_wall_gap']:g} d, μ = {a['channel_friction']:g}, ν̄ = {a['channel_solid_fraction']:.3g}")
        if args.figures:
            Path(args.figures).mkdir(parents=True, exist_ok=True)
            src = run / ("compare.png" if a["outcome"] == "steady" else "series.png")
            shutil.copy(src, Path(args.figures) / f"{name}.png")
        if a["outcome"] != "steady":
            others.append(f"- **{name}** ({desc}): {a['outcome'].replace('_', ' ')} — {a['warnings']}")
            continue
        tab = pd.read_csv(run / "table.csv")
        for _, r in tab.iterrows():
            rows.append(f"| {name} | {r['source']} | {r['shear_band_thickness_grains']:.3g} | {r['plug_fraction']:.3g} | "
                        f"{r['slip_velocity']:.3g} | {r['centre_velocity']:.3g} | {r['mean_velocity']:.3g} | "
                        f"{r['wall_pressure']:.3g} |")
        fit = json.loads((run / "fit.json").read_text())
        vals = ", ".join(f"{k} = {v:.3g}" + ("*" if k in fit.get("at_bounds", []) else "")
                         for k, v in fit["values"].items())
        fits.append(f"| {name} | {desc} | {a['steady_time']:.0f} | {a['load']:.4f} ± {a['load_err']:.2g} | {vals} | "
                    f"{fit['reduced_chi2']:.3g} |")
        if fit.get("rise_time_dem") is not None:
            rises.append(f"| {name} | {fit['rise_time_dem']:.3g} | {fit['rise_time_model']:.3g} | "
                         f"{fit['rise_time_model'] / fit['rise_time_dem'] - 1:+.1%} |")
            # the kinematic scale of a rise from rest: the steady mean velocity over g, in sqrt(d/g)
            # (U in sqrt(g h) times sqrt(h/d)); its own for each side
            mean_u = {r["source"]: r["mean_velocity"] for _, r in tab.iterrows()}
            scale = a["channel_width"] ** 0.5
            u_dem = mean_u["DEM"] * scale
            u_fit = next(v for k, v in mean_u.items() if "fitted" in k) * scale
            kinematic.append(f"| {name} | {u_dem:.3g} | {fit['rise_time_dem'] / u_dem:.2f} | "
                             f"{fit['rise_time_model'] / u_fit:.2f} |")
            if args.figures:
                shutil.copy(run / "series.png", Path(args.figures) / f"{name}-series.png")
    print("| run | source | band (d) | plug fraction | slip U(0) | centre U(1/2) | mean U | wall P |")
    print("|---|---|---|---|---|---|---|---|")
    print("\n".join(rows))
    print()
    print("| run | channel | steady from (√(d/g)) | load | fitted constants (* at a bound) | reduced χ² |")
    print("|---|---|---|---|---|---|")
    print("\n".join(fits))
    print()
    print("| run | DEM rise time (√(d/g)) | fitted model, same start | difference |")
    print("|---|---|---|---|")
    print("\n".join(rises))
    print()
    print("| run | DEM Ū_ss/g (√(d/g)) | DEM rise time / (Ū_ss/g) | fitted model rise time / (its Ū_ss/g) |")
    print("|---|---|---|---|")
    print("\n".join(kinematic))
    print()
    print("\n".join(others))


if __name__ == "__main__":
    main()
