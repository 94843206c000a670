"""Every kinetic-theory closure beside finished `grainflow dem` runs: the same grains, no fitting.

Usage::

    python examples/dem_kinetic.py runs/set/hot runs/set/plug ... [--specularity 0.5]

Each run folder is one `grainflow dem` output (its case.toml and lammps/ folder). For each
steady run, prints one Markdown table: the DEM's row and one row per closure
(grainflow.dem.kinetic: Johnson–Jackson walls with the DEM's wall restitutions and the given
specularity; a closure that does not apply, e.g. a theory of spheres for a 2-D run, says so).
Velocities in sqrt(g h), the pressure in rho_b g h, the band in grain diameters.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from grainflow.case import Case
from grainflow.dem.cases import dem_setup
from grainflow.dem.kinetic import ROW_COLUMNS, kinetic_rows
from grainflow.dem.run import DemRun

HEAD = {"shear_band_thickness_grains": "band / d", "plug_fraction": "plug", "slip_velocity": "U(0)",
        "centre_velocity": "U(1/2)", "mass_mean_velocity": "grain-weighted mean U",
        "width_mean_velocity": "width mean U", "wall_pressure": "P", "wall_thermal_velocity": "V(0)",
        "centre_solid_fraction": "φ(1/2)"}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("runs", nargs="+", help="output folders of grainflow dem")
    ap.add_argument("--specularity", type=float, default=0.5, help="Johnson-Jackson specularity of both walls")
    args = ap.parse_args()
    for run in map(Path, args.runs):
        channel, numerics, _ = dem_setup(Case.load(run / "case.toml"))
        result = DemRun(channel, numerics, run / "lammps").result()
        print(f"\n**{run.name}** ({channel.describe()}), specularity {args.specularity:g}\n")
        print("| source | " + " | ".join(HEAD[c] for c in ROW_COLUMNS) + " |")
        print("|---|" + "---|" * len(ROW_COLUMNS))
        for name, row in kinetic_rows(result, specularity=args.specularity).items():
            if isinstance(row, str):
                print(f"| {name} | {row} |" + " |" * (len(ROW_COLUMNS) - 1))
                continue
            cells = ["–" if not math.isfinite(row[c]) else f"{row[c]:.3g}" for c in ROW_COLUMNS]
            print(f"| {name} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
