"""Fit a kinetic-theory closure's wall constants to finished `grainflow dem` runs.

Usage::

    python examples/dem_kinetic_fit.py runs/set/hot runs/set/plug ... [--closure garzo-dufty]
        [--fit walls.specularity]

The DEM's U and T = V²/D profiles with their block errors (grainflow.dem.compare.profile_data)
against the closure's channel of the same grains (grainflow.dem.kinetic.kinetic_problem),
fitted by grainflow.kinetic_fit.fit_kinetic. Prints each fit's summary and the fitted
model's slip, centre and grain-weighted mean velocity beside the DEM's.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from grainflow.case import Case
from grainflow.dem.cases import dem_setup
from grainflow.dem.compare import profile_data
from grainflow.dem.kinetic import kinetic_problem
from grainflow.dem.run import DemRun
from grainflow.kinetic_fit import fit_kinetic


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+")
    ap.add_argument("--closure", default="garzo-dufty")
    ap.add_argument("--fit", default="walls.specularity", help="comma-separated parameter paths")
    args = ap.parse_args()
    for run in map(Path, args.runs):
        channel, numerics, _ = dem_setup(Case.load(run / "case.toml"))
        result = DemRun(channel, numerics, run / "lammps").result()
        fit = fit_kinetic(kinetic_problem(channel, args.closure), profile_data(result), args.fit)
        s, d = fit.solution.scalars, result.scalars
        print(f"\n**{run.name}**\n\n{fit.summary()}")
        print(f"  slip U(0): DEM {d['slip_velocity']:.3g}, fitted {s['wall_slip_velocity']:.3g}; centre U: DEM "
              f"{d['centre_velocity']:.3g}, fitted {s['center_flow_velocity']:.3g}; grain-weighted mean U: DEM "
              f"{d['mean_velocity_h']:.3g}, fitted {s['mass_flow_velocity']:.3g}; P: DEM {d['wall_pressure']:.3g}, "
              f"fitted {s['pressure']:.3g}", flush=True)


if __name__ == "__main__":
    main()
