"""Time to an answer at the edges: every reproducer of bad or extreme input, and deep plugs.

Each reproducer must answer (a result, or one line naming the parameter) within 2 seconds.
The second table sets the fast solver, which starts inside a deep plug, beside the numpy
path, which integrates the whole plug from the centre (node counts grow as sqrt(beta)).

Run: python benchmarks/bench_edges.py   (about two minutes; compiled kernels cached beforehand)

The third table: the unequal-wall solver over 1000 random problems in the whole parameter box.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
import tempfile
import time

import numpy as np

import grainflow
from grainflow import ChannelProblem, solve, solve_steady
from grainflow.cli import main

BASE = dict(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.69)
FLAGS = ["--gamma", "0.1", "--delta", "0.01", "--free-space", "0.1", "--wall-restitution", "0.69"]


def api(**kw):
    return lambda: solve(**{**BASE, **kw})


def cli(*argv):
    def run():
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            return main(list(argv))
    return run


def case(text: bytes):
    def run():
        with tempfile.TemporaryDirectory() as tmp:
            path = os.path.join(tmp, "c.toml")
            with open(path, "wb") as fh:
                fh.write(text)
            return cli("run", path)()
    return run


REPRODUCERS = {
    "solve --gamma 1e16": cli("solve", *FLAGS, "--gamma", "1e16"),
    "solve --gamma 1e14": cli("solve", *FLAGS, "--gamma", "1e14"),
    "solve --gamma 1e308": cli("solve", *FLAGS, "--gamma", "1e308"),
    "r = 1e-308": api(r=1e-308),
    "delta = 1e-300": api(delta=1e-300),
    "t = 1e308, q = 1e-308 --json": cli("solve", *FLAGS, "--t", "1e308", "--q", "1e-308", "--json"),
    "gamma = True": api(gamma=True),
    "full-width 0.1": api(gamma="\uff10.\uff11"),
    "misspelt option, unequal walls": api(wall_restitution_right=0.8, slip_lenght_right=3),
    "steps_per_phase = nan": api(steps_per_phase=float("nan")),
    "n_points = 10**10": api(n_points=10**10),
    "case: binary file": case(b"\xff\xfe\x00\x01"),
    "case: points = 1e11": case(b"[numerics]\npoints = 100000000000\n"),
    "case: channel_width 1e308 m": case(b'[si]\nenabled = true\nchannel_width = "1e308 m"\n'),
    "sweep --gamma 1e16,0.1": cli("sweep", "--gamma", "1e16,0.1", *FLAGS[2:], "--out", os.devnull + ".nc"),
    "dem without a case": cli("dem"),
    "no command": cli(),
    "thin band beta = 1e19 (solved)": api(gamma=1e3, delta=1e-6, r=1e-4),
    "unequal walls beta = 1e15 (solved)": api(gamma=1e3, delta=1e-6, wall_restitution_right=0.9),
}


def main_():
    solve(**BASE)  # compile or load the kernels first
    print(f"{'reproducer':40s} {'seconds':>9s}  answer")
    worst = 0.0
    for label, fn in REPRODUCERS.items():
        t0 = time.perf_counter()
        try:
            res = fn()
            answer = f"exit {res}" if isinstance(res, int) else "result"
        except (grainflow.InputError, grainflow.SolverError) as exc:
            answer = f"{type(exc).__name__}: {str(exc)[:60]}"
        except SystemExit as exc:
            answer = f"exit {exc.code}"
        dt = time.perf_counter() - t0
        worst = max(worst, dt)
        print(f"{label:40s} {dt:9.4f}  {answer}")
    print(f"\nslowest answer {worst:.3f} s ({'within' if worst <= 2 else 'BEYOND'} the 2 s budget)\n")

    print(f"{'deep plug':24s} {'nodes fast':>10s} {'nodes numpy':>12s} {'fast ms':>9s} {'numpy ms':>9s} {'ratio':>7s}")
    for gamma, delta in ((1e3, 0.01), (1.0, 1e-4), (1.0, 3e-5)):
        p = ChannelProblem(**{**BASE, "gamma": gamma, "delta": delta})
        t0 = time.perf_counter()
        for _ in range(20):
            a = solve_steady(p, n_points=3)
        ta = (time.perf_counter() - t0) / 20
        t0 = time.perf_counter()
        b = solve_steady(p, n_points=3, method="magnus")
        tb = time.perf_counter() - t0
        print(f"beta = {p.beta:9.2e}       {a.mode.n_nodes:10d} {b.mode.n_nodes:12d} {ta * 1e3:9.2f} {tb * 1e3:9.1f} "
              f"{tb / ta:7.0f}")

    # unequal walls over the whole box: how often the unequal-wall solver converges, and how fast
    rng = np.random.default_rng(2)

    def logu(lo, hi):
        return float(10 ** rng.uniform(np.log10(lo), np.log10(hi)))

    n = ok = 0
    times, failed = [], []
    while n < 1000:
        kw = dict(gamma=logu(1e-12, 1e3), delta=logu(1e-6, 0.999), free_space=logu(1e-12, 0.999),
                  wall_restitution=float(rng.choice([0.0, 1.0, rng.random()])), t=logu(1e-4, 1e4), q=logu(1e-4, 1e4),
                  r=logu(1e-4, 1e4), a=logu(1e-4, 1e4), wall_restitution_right=float(rng.choice([0.0, 1.0, rng.random()])))
        if rng.random() < 0.5:
            kw["a_right"] = logu(1e-4, 1e4)
        if rng.random() < 0.3:
            kw["slip_length"] = logu(1e-6, 1e6)
        try:
            p = ChannelProblem(**kw)
        except grainflow.InputError:
            continue
        if p.symmetric:
            continue
        n += 1
        t0 = time.perf_counter()
        try:
            solve_steady(p, n_points=3)
            ok += 1
        except grainflow.SolverError as exc:
            failed.append((p, str(exc)))
        times.append(time.perf_counter() - t0)
    t = np.array(times)
    print(f"\nunequal walls, {n} random problems over the box: {ok / n:.1%} solved; time median {np.median(t) * 1e3:.1f} ms, "
          f"99th percentile {np.percentile(t, 99):.2f} s, max {t.max():.2f} s")
    for p, why in failed:
        print(f"  not solved: delta = {p.delta:.3g}, slip lengths {p.slip_length:.3g} / {p.slip_right:.3g} d "
              f"({p.slip_length * p.delta:.3g} / {p.slip_right * p.delta:.3g} h), e_w = {p.wall_restitution:.3g} / "
              f"{p.restitution_right:.3g}: {why}")
    return 0


if __name__ == "__main__":
    sys.exit(main_())
