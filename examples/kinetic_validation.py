"""Tables of docs/validation.md, "Kinetic theory: the general solver".

Usage::

    python examples/kinetic_validation.py

1. Haff's closure at leading order (``haff_problem``) against the exact eigen-solver over the
   accuracy cases: relative error of P0, max-norm errors of V and U relative to their maxima,
   the momentum identity and the energy budget, at n = 96.
2. Kinetic closures with Johnson-Jackson walls (phi' = 0.5, e_w = 0.9; unequal: phi' = 0.1,
   e_w = 0.7 at y = h) at phi_bar = 0.1, 0.3, 0.5, h = 20 d, e = 0.9: P at n = 24, 48, 96 and the
   change of P per doubling (grid independence), the weight and the budget at n = 96.
"""

from __future__ import annotations

import numpy as np

import grainflow
from grainflow.closures import JohnsonJacksonWall, Material, closure
from grainflow.errors import SolverError
from grainflow.steady.kinetic import KineticProblem, haff_problem, solve_kinetic

CASES = {
    "elastic": dict(gamma=0.0, delta=0.01, free_space=0.1, wall_restitution=0.66),
    "fig2_dimple": dict(gamma=0.01, delta=0.01, free_space=0.1, wall_restitution=0.66),
    "fig3_plug": dict(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.25),
    "fig6_large": dict(gamma=0.1, delta=0.05, free_space=0.1, wall_restitution=0.62),
    "thin_band": dict(gamma=1.0, delta=0.001, free_space=0.5, wall_restitution=0.5),
    "adiabatic_big": dict(gamma=0.5, delta=0.3, free_space=0.01, wall_restitution=1.0),
    "elastic_small_dead_wall": dict(gamma=0.0, delta=0.001, free_space=0.01, wall_restitution=0.0),
    "constants": dict(gamma=0.2, delta=0.02, free_space=0.3, wall_restitution=0.9, t=1.3, q=0.7, r=1.6, a=0.8),
    "big_dead_wall": dict(gamma=0.05, delta=0.3, free_space=0.5, wall_restitution=0.0),
}


def budget(s):
    return (s.shear_heating + s.wall_slip_work - s.collisional_dissipation - s.wall_loss) / s.shear_heating


def main():
    print("| case | rel. err P0 | rel. err V | rel. err U | walls carry the weight − 1 | budget |")
    print("|---|---|---|---|---|---|")
    for name, case in CASES.items():
        ref = grainflow.solve(**case)
        try:
            s = solve_kinetic(haff_problem(**case), n_points=96)
        except SolverError as exc:
            print(f"| {name} | refused: {str(exc)[:90]}… | | | | |")
            continue
        e = ref.evaluate(s.y)
        ev = np.max(np.abs(s.thermal_velocity - e["thermal_velocity"])) / np.max(e["thermal_velocity"])
        eu = np.max(np.abs(s.flow_velocity - e["flow_velocity"])) / np.max(np.abs(e["flow_velocity"]))
        print(f"| {name} | {abs(s.pressure / ref.pressure - 1):.1e} | {ev:.1e} | {eu:.1e} | {s.weight - 1:.1e} | "
              f"{budget(s):.1e} |")
    print()
    grains = Material(density=2500.0, diameter=1e-3, restitution=0.9)
    print("| closure | walls | φ̄ | P (n = 24) | P (n = 48) | P (n = 96) | change 24→48 | change 48→96 | "
          "slip U(0) | mean U | weight − 1 | budget |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    closures = {"lun": closure("lun"), "gidaspow": closure("gidaspow"), "syamlal": closure("syamlal"),
                "garzo-dufty": closure("garzo-dufty"),
                "garzo-dufty (log-derivative Dufour)": closure("garzo-dufty", dufour_form="log-derivative")}
    for name, model in closures.items():
        for unequal in (False, True):
            for phibar in (0.1, 0.3, 0.5):
                right = JohnsonJacksonWall(specularity=0.1, wall_restitution=0.7) if unequal else None
                p = KineticProblem(model, grains, 0.02, phibar, JohnsonJacksonWall(0.5, 0.9), right)
                # exactly n points each (refine=False): the columns measure the grid convergence
                sols = []
                for n in (24, 48, 96):
                    try:
                        sols.append(solve_kinetic(p, n_points=n, refine=False))
                    except SolverError as exc:
                        sols.append(exc)
                cells = [f"{x.pressure:.10f}" if not isinstance(x, Exception) else
                         ("unresolved" if "not resolved" in str(x) else "no solution") for x in sols]
                ps = [x.pressure if not isinstance(x, Exception) else np.nan for x in sols]
                s = sols[-1]
                tail = ("| " + " | ".join(["–"] * 4) + " |") if isinstance(s, Exception) else (
                    f"| {s.wall_slip_velocity:.4f} | {s.mean_flow_velocity:.4f} | {s.weight - 1:.1e} | {budget(s):.1e} |")
                print(f"| {name} | {'unequal' if unequal else 'equal'} | {phibar} | {' | '.join(cells)} | "
                      f"{abs(ps[1] / ps[0] - 1):.1e} | {abs(ps[2] / ps[1] - 1):.1e} {tail}".replace("nan", "–"),
                      flush=True)

if __name__ == "__main__":
    main()
