"""docs/validation.md, "Frictional stress": convergence of solve_kinetic on frictional problems.

Usage::

    python examples/kinetic_friction_convergence.py

Lun's closure, Johnson-Jackson walls (phi' = 0.5, e_w = 0.9), glass beads e = 0.9, with the
frictional stresses of Johnson & Jackson (OpenFOAM's linear viscosity, and the Coulomb yield)
and Schaeffer. Each row is solve_kinetic at exactly n intervals shared by the pieces of its
mesh (``refine=False``), against the independent solve_bvp reference (tol = 1e-8, from the
finest solve_kinetic solution; where solve_bvp fails, that finest solution, as the table says):
relative errors of the wall pressure P, the centre velocity
u(1/2) and the slip velocity, the energy budget, and the number of pieces.
"""

from __future__ import annotations

import numpy as np

from grainflow.closures import JohnsonJacksonFriction, JohnsonJacksonWall, LunSavage, Material, SchaefferFriction, closure
from grainflow.errors import SolverError
from grainflow.steady.kinetic import KineticProblem, solve_kinetic
from grainflow.steady.kinetic_bvp import solve_kinetic_bvp

GLASS = Material(density=2500.0, diameter=1e-3, restitution=0.9)
WALL = JohnsonJacksonWall(specularity=0.5, wall_restitution=0.9)
CASES = {
    "Johnson–Jackson, OpenFOAM's linear viscosity; Lun–Savage g0 (0.63), φ̄ = 0.5, h = 20 d":
        KineticProblem(closure("lun", radial=LunSavage(0.63), frictional=JohnsonJacksonFriction()), GLASS, 0.02,
                       0.5, WALL),
    "Johnson–Jackson, Coulomb yield; Lun–Savage g0 (0.63), φ̄ = 0.5, h = 20 d":
        KineticProblem(closure("lun", radial=LunSavage(0.63),
                               frictional=JohnsonJacksonFriction(viscosity_form="coulomb")), GLASS, 0.02, 0.5, WALL),
    "Schaeffer (Coulomb yield, p_f = 1e24 (φ − 0.5)^10 Pa); Lun–Savage g0 (0.63), φ̄ = 0.5, h = 20 d":
        KineticProblem(closure("lun", radial=LunSavage(0.63), frictional=SchaefferFriction()), GLASS, 0.02, 0.5,
                       WALL),
    "Johnson–Jackson, OpenFOAM's linear viscosity; Carnahan–Starling g0, φ̄ = 0.55, h = 40 d (the benchmark)":
        KineticProblem(closure("lun", frictional=JohnsonJacksonFriction()), GLASS, 0.04, 0.55, WALL),
}
NS = (16, 64, 128, 256, 384)


def centre(s):
    return float(s.evaluate(np.array([0.5]), "flow_velocity")[0])


def main():
    print("| frictional model | n | pieces | wall pressure | centre velocity | slip velocity | budget |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    for name, p in CASES.items():
        sols = {}
        for n in NS:
            try:
                sols[n] = solve_kinetic(p, n_points=n, refine=False)
            except SolverError as exc:
                sols[n] = exc
        finest = next((sols[n] for n in reversed(NS) if not isinstance(sols[n], Exception)), None)
        try:
            ref = solve_kinetic_bvp(p, start=finest, tol=1e-8)
            ref_u, note = float(ref.centre_flow_velocity), ""
        except SolverError as exc:  # Schaeffer's 1e24 Pa stress: solve_bvp runs out of nodes
            ref, ref_u = finest, centre(finest)
            note = f" (reference: n = {NS[-1]}, solve_bvp fails: {str(exc)[:40]}…)"
        name += note
        first = True
        for n in NS:
            s = sols[n]
            label = name if first else ""
            first = False
            if isinstance(s, Exception):
                print(f"| {label} | {n} | | {str(s)[:70]} | | | |")
                continue
            ep = abs(s.pressure / ref.pressure - 1)
            eu = abs(centre(s) / ref_u - 1)
            es = abs(s.wall_slip_velocity / ref.wall_slip_velocity - 1)
            print(f"| {label} | {n} | {len(s.breakpoints) - 1} | {ep:.1e} | {eu:.1e} | {es:.1e} | {s.budget_error:.1e} |")


if __name__ == "__main__":
    main()
