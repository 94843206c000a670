"""The density side of finished `grainflow dem` runs: gaps, wall densities and the scale of the constants.

Usage::

    python examples/dem_density.py runs/set1/hot runs/set2/plug runs/set3/dense ...

For each steady run, with the fitted constants (``fit.json``) in the case's problem (``case.toml``):

- the model's gap s/d across the channel (mean and maximum; the model assumes s ≪ d);
- the solid fraction next to the walls (the first bin inside the channel and its mirror),
  the DEM's against the model's law ν = ν_cell (1 + s/d)^−D;
- the free space ΔH of the DEM's mean solid fraction with the model's cell (π/4 disks, π/6
  spheres) and with the densest packing (hexagonal disks 0.907, fcc spheres 0.740) as the
  reference; the constants q, r, b, a, t scale with ΔH (U, V and P do not change when they
  are multiplied together), so the ratio of the two ΔH is the factor between the constants
  fitted with either reference;
- the walls: the fitted slip length c/d, the diffuse fraction it corresponds to,
  f = 2q/(2c/d + q) (c/d = q(2 − f)/(2f), Maxwell's averaging; q and so f depend on the
  reference packing, c/d does not), and the fitted model's slip heating of the grains at the
  walls against their collisional wall loss (the two wall terms of [14']).

Prints two markdown tables.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
from pathlib import Path

import numpy as np
import xarray as xr

from grainflow.case import Case
from grainflow.density import CLOSE_PACKING, DensityLaw
from grainflow.dem.cases import dem_setup
from grainflow.solution import solve_steady


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="output folders of grainflow dem")
    args = ap.parse_args()
    walls = []
    print("| run | ν̄ | ΔH (model cell) | model s/d: mean, max | ν next to the walls: DEM, model | "
          "ΔH (close packing) | constants × (close-packing reference) |")
    print("|---|---|---|---|---|---|---|")
    for run in map(Path, args.runs):
        if not (run / "fit.json").exists():
            continue
        channel, _, problem = dem_setup(Case.load(run / "case.toml"))
        fit = json.loads((run / "fit.json").read_text())
        vals = dict(fit["values"])
        b = vals.pop("b", 1.0)
        fitted = dataclasses.replace(problem, gamma=problem.gamma * b, **vals)
        law = DensityLaw(channel.dimension)
        y = np.linspace(0, 1, 2001)
        sd = solve_steady(fitted, n_points=3).evaluate(y)["gap"] / fitted.delta
        ds = xr.open_dataset(run / "dem.nc")
        Y, nu = ds["Y"].values, ds["solid_fraction"].values
        inside = np.nonzero((Y > 0) & (Y < 1))[0]
        first, last = inside[0], inside[-1]
        nu_dem_wall = 0.5 * (nu[first] + nu[last])
        e = solve_steady(fitted, n_points=3).evaluate(np.array([Y[first], Y[last]]))
        nu_model_wall = float(np.mean(law.solid_fraction(e["gap"] / fitted.delta)))
        nu_bar = channel.solid_fraction
        close = DensityLaw(channel.dimension, CLOSE_PACKING[channel.dimension])
        dh_close = close.free_space(nu_bar)
        print(f"| {run.name} | {nu_bar:.3g} | {problem.free_space:.3g} | {np.trapezoid(sd, y):.3f}, {sd.max():.3f} | "
              f"{nu_dem_wall:.3f}, {nu_model_wall:.3f} ({nu_dem_wall / nu_model_wall - 1:+.0%}) | {dh_close:.3g} | "
              f"{dh_close / problem.free_space:.2f} |")
        sol = solve_steady(fitted, n_points=3)
        c = fitted.slip_length
        f_cell = 2 * fitted.q / (2 * c + fitted.q)
        q_close = fitted.q * dh_close / problem.free_space
        f_close = 2 * q_close / (2 * c + q_close)
        walls.append(f"| {run.name} | {c:.3g} | {fitted.q:.3g}, {f_cell:.2f} | {q_close:.3g}, {f_close:.2f} | "
                     f"{sol.wall_slip_work:.3g} | {sol.wall_loss:.3g} | {sol.wall_slip_work / sol.wall_loss:.2f} |")
    print()
    print("| run | slip length c/d | model cell: q, f | close packing: q, f | slip heating | wall loss | "
          "heating / loss |")
    print("|---|---|---|---|---|---|---|")
    print("\n".join(walls))


if __name__ == "__main__":
    main()
