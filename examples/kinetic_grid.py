"""Grid independence of every reported quantity of the kinetic-theory solver.

For each case, every scalar of ``KINETIC_SCALARS`` (SI ones included) is computed with
n = 32, 48, 64, 96 and 128 Chebyshev intervals and compared with n = 192: the table gives the
largest relative change over all scalars (and which one it is), so "grid independent to X"
means every number the solver reports. Frictional cases converge algebraically (the
frictional models are not smooth), the others geometrically.

    python examples/kinetic_grid.py
"""

from __future__ import annotations

import math

import grainflow.steady.kinetic as K
from grainflow.closures import JohnsonJacksonFriction, JohnsonJacksonWall, LunSavage, Material, closure
from grainflow.closures.frictional import NoFriction

GLASS = Material(density=2500.0, diameter=1e-3, restitution=0.9)
CASES = {
    "lun, JJ walls, phi = 0.3, h = 40 d": K.KineticProblem(
        closure("lun"), GLASS, 0.04, 0.3, JohnsonJacksonWall(0.5, 0.9)),
    "garzo-dufty d = 2, unequal JJ walls, phi = 0.2, h = 30 d": K.KineticProblem(
        closure("garzo-dufty", dimension=2), Material(2500.0, 1e-3, 0.8), 0.03, 0.2,
        JohnsonJacksonWall(0.3, 0.9), JohnsonJacksonWall(0.7, 0.7)),
    "gidaspow, Lun-Savage g0 0.63, phi = 0.5, h = 40 d (frictionless plug)": K.KineticProblem(
        closure("gidaspow", radial=LunSavage(0.63)), GLASS, 0.04, 0.5, JohnsonJacksonWall(0.5, 0.9)),
    "lun + JJ friction (OpenFOAM form), phi = 0.5, h = 20 d": K.KineticProblem(
        closure("lun", radial=LunSavage(0.63), frictional=JohnsonJacksonFriction()), GLASS, 0.02, 0.5,
        JohnsonJacksonWall(0.5, 0.9)),
}
SKIP = {"residual", "iterations", "budget_error", "frictional_work"}  # numerics, or zero without friction
POINTS = (32, 48, 64, 96, 128)
REFERENCE = 192


def unverified(problem, n, start):
    """The collocated solution at exactly n intervals, without the budget check or refinement
    (a frictional closure: n intervals shared by the pieces between its kinks, as the solver does)."""
    if not isinstance(problem.closure.frictional, NoFriction):
        return K.solve_kinetic(problem, n_points=n, refine=False)
    s = K._newton(problem, n, 1e-9, 100, start, "log")
    return K._newton(problem, n, 1e-10, 100, s, "linear")


def largest_change(sol, ref):
    worst, name = 0.0, ""
    for k, v in ref.scalars.items():
        if k in SKIP or v == 0.0 or not math.isfinite(v):
            continue
        change = abs(sol.scalars[k] / v - 1.0)
        if change > worst:
            worst, name = change, k
    return worst, name


def main():
    print("| case | " + " | ".join(f"n = {n}" for n in POINTS) + " |")
    print("|---|" + "---|" * len(POINTS))
    for label, problem in CASES.items():
        ref = K.solve_kinetic(problem, n_points=REFERENCE)
        cells = []
        for n in POINTS:
            try:
                worst, name = largest_change(unverified(problem, n, ref), ref)
                cells.append(f"{worst:.1e} ({name})")
            except Exception as exc:  # noqa: BLE001 (a row of the table, not a crash)
                cells.append("unresolved" if "not resolved" in str(exc) else f"fails: {type(exc).__name__}")
        print(f"| {label} | " + " | ".join(cells) + " |", flush=True)


if __name__ == "__main__":
    main()
