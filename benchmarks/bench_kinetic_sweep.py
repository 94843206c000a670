"""A measured sweep of 10⁴ kinetic-theory points on the cores of this machine (not an extrapolation).

Run:  python benchmarks/bench_kinetic_sweep.py [--workers 2] [--points 100]

Lun's closure, Johnson–Jackson walls (φ′ = 0.5, e_w = 0.9), glass beads (2500 kg m⁻³, 1 mm),
h = 40 d; the product of ``points`` restitutions in [0.7, 0.99] and ``points`` mean solid
fractions in [0.05, 0.5] (10⁴ by default) through ``grainflow.kinetic_sweep.run_kinetic_sweep``,
each point warm-started from its neighbour in the chunk, written to a temporary NetCDF file.
Prints the wall time, the points per second and the status counts.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from grainflow.closures import JohnsonJacksonWall, Material, closure
from grainflow.kinetic_sweep import run_kinetic_sweep
from grainflow.steady.kinetic import KineticProblem


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--points", type=int, default=100, help="values per axis (the sweep has points² points)")
    args = ap.parse_args()
    base = KineticProblem(closure("lun"), Material(2500.0, 1e-3, 0.9), 0.04, 0.3, JohnsonJacksonWall(0.5, 0.9))
    axes = {"material.restitution": list(np.linspace(0.7, 0.99, args.points)),
            "mean_solid_fraction": list(np.linspace(0.05, 0.5, args.points))}
    with tempfile.TemporaryDirectory() as folder:
        t = time.perf_counter()
        res = run_kinetic_sweep(base, axes, Path(folder) / "sweep.nc", workers=args.workers, progress=False)
        seconds = time.perf_counter() - t
    print(f"{res.n_points} points on {args.workers} workers: {seconds:.1f} s ({res.n_points / seconds:.0f} points/s), "
          f"{res.n_failed} failed, status counts {res.status_counts}")


if __name__ == "__main__":
    main()
