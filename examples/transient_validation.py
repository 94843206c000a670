"""Tables of docs/validation.md, section "Transient solver": run `python examples/transient_validation.py`.

1. From rest to the steady state for the paper's figure cases: relative differences
   from the steady solver, development time, slowest decay rates of the linearised
   operator (all modes, symmetric modes) and the late-time decay measured from the run.
2. The manufactured solution: spatial (geometric) and temporal (order 2) convergence.
"""

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from mms import Manufactured  # noqa: E402

from grainflow import ChannelProblem  # noqa: E402
from grainflow.plots import PAPER_CASES  # noqa: E402
from grainflow.transient import (chebyshev_grid, discrete_steady_state, linear_stability,  # noqa: E402
                                 solve_transient)


def paper_table():
    print("| case | e_w | points | steps | run time [s] | ΔP/P | ΔU_c/U_c | ΔQ/Q | development time | "
          "−Re λ₁ (parity) | −Re λ₁ symmetric | late decay from rest |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for name, cases in PAPER_CASES.items():
        for c in cases:
            p = ChannelProblem(**c)
            t0 = time.perf_counter()
            r = solve_transient(p, 1e3)
            dt = time.perf_counter() - t0
            st = linear_stability(p)
            ys = discrete_steady_state(p, st.points)
            m = len(st.y)
            # late decay: a second run with dense snapshots, distance to the discrete steady state
            r2 = solve_transient(p, 30.0, rtol=1e-8, atol=1e-14, stop_at_steady=False, output_times=np.linspace(0, 30, 121))
            d = (np.max(np.abs(r2.flow_velocity - ys[:m]), axis=1)
                 + np.max(np.abs(np.log(r2.thermal_velocity) - ys[m:]), axis=1))
            sel = (d < 1e-4 * d[0]) & (d > 1e-10)
            rate = -np.polyfit(r2.times[sel], np.log(d[sel]), 1)[0] if sel.sum() > 3 else float("nan")
            lam = st.eigenvalues[0]
            cmp_ = r.comparison
            print(f"| {name} | {c['wall_restitution']} | {len(r.y) - 1} | {r.stats['steps']} | {dt:.1f} | "
                  f"{cmp_['pressure']:.1e} | {cmp_['center_flow_velocity']:.1e} | {cmp_['mean_flow_velocity']:.1e} | "
                  f"{r.development_time:.3f} | {-lam.real:.4f}{'±%.3fi' % abs(lam.imag) if abs(lam.imag) > 1e-9 else ''}"
                  f" ({'+' if st.parity[0] == 1 else '−' if st.parity[0] == -1 else '?'}) | "
                  f"{st.slowest_symmetric_decay_rate:.4f} | {rate:.4f} |")


def mms_tables():
    p = ChannelProblem(gamma=0.1, delta=0.05, free_space=0.2, wall_restitution=0.8, wall_restitution_right=0.6,
                       t=1.2, q=0.8, r=1.1, a=0.9)
    ms = Manufactured(p, steady=True)
    print("\n| Chebyshev intervals | max error U | max error ln V |")
    print("|---|---|---|")
    for n in (8, 12, 16, 20, 24, 28):
        g = chebyshev_grid(n)
        u, v = ms.exact(g.y, 0.0)
        y = discrete_steady_state(p, n, guess=(u * 1.01 + 0.01, v * 1.02), source=ms.source(g.y, 0.0))
        print(f"| {n} | {np.max(np.abs(y[:n + 1] - u)):.2e} | {np.max(np.abs(y[n + 1:] - np.log(v))):.2e} |")
    mt = Manufactured(p)
    n = 24
    g = chebyshev_grid(n)
    print("\n| Δτ | error U at τ = 1 | order | error ln V | order |")
    print("|---|---|---|---|---|")
    prev = None
    for dt in (0.1, 0.05, 0.025, 0.0125, 0.00625):
        r = solve_transient(p, 1.0, points=n, initial=lambda y: mt.exact(y, 0.0), fixed_dt=dt, steady=False,
                            source=lambda tau: mt.source(g.y, tau), stop_at_steady=False, output_times=[0.0, 1.0])
        ue, ve = mt.exact(g.y, 1.0)
        e = (np.max(np.abs(r.final_flow_velocity - ue)), np.max(np.abs(np.log(r.final_thermal_velocity / ve))))
        o = ("", "") if prev is None else tuple(f"{np.log2(a / b):.2f}" for a, b in zip(prev, e))
        print(f"| {dt} | {e[0]:.2e} | {o[0]} | {e[1]:.2e} | {o[1]} |")
        prev = e


if __name__ == "__main__":
    paper_table()
    mms_tables()
