"""DEM throughput: particle-steps per second of one LAMMPS segment, 1 MPI rank against 2, at two sizes.

Run: python benchmarks/bench_dem.py   (needs LAMMPS; about a minute on 2 cores)

Prints, per size, the throughput of each rank count and the ratio 2 ranks / 1 rank. The runs
are the same channel from the same start (the first segment of `grainflow dem`), so only the
parallel decomposition differs.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from grainflow.dem.channel import DemChannel, DemNumerics
from grainflow.dem.lammps_io import find_lammps
from grainflow.dem.run import DemRun

SIZES = {"1.6e3 disks (h = 40, L = 40)": dict(width=40, length=40),
         "6.5e3 disks (h = 80, L = 80)": dict(width=80, length=80)}


def throughput(channel, ranks, folder, lammps):
    num = DemNumerics(segment=2.0, block_time=1.0, average_time=2.0, mpi_ranks=ranks)
    run = DemRun(channel, num, folder, lammps=lammps)
    t0 = time.perf_counter()
    run._run_segment(averaging=False)
    wall = time.perf_counter() - t0
    steps = run.schedule.segment_steps
    return steps * (channel.n_grains + channel.n_wall_grains) / wall


def main():
    lammps = find_lammps()
    print(f"LAMMPS {lammps.version}; one segment of 2 sqrt(d/g) per run (wall time includes start-up)")
    with tempfile.TemporaryDirectory() as tmp:
        for label, geom in SIZES.items():
            ch = DemChannel(restitution=0.9, wall_restitution=0.9, solid_fraction=0.7, **geom)
            rates = {r: throughput(ch, r, Path(tmp) / f"{label[:3]}-{r}", lammps) for r in (1, 2)}
            print(f"{label:32s} 1 rank {rates[1]:.3g}/s   2 ranks {rates[2]:.3g}/s   ratio 2/1 = "
                  f"{rates[2] / rates[1]:.2f}")


if __name__ == "__main__":
    main()
