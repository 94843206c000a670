"""solve_kinetic (Chebyshev collocation, Newton) against solve_kinetic_bvp (scipy's solve_bvp).

The two solve the same balances by different methods — one global polynomial per profile with φ
and ln Θ collocated, against a first-order ODE system on an adaptive 4th-order mesh with φ from
the pressure balance at every point — and share only the closures, the wall laws and the
problem. They must agree in wall pressure, centre velocity and slip velocities to 1e-8
relative: each is converged far below that (solve_kinetic at n = 128 to about 1e-11 on these
channels, solve_bvp at tol = 1e-6 to about 1e-9), and 1e-8 is five orders of magnitude below the
smallest physical effect these cases contain (Garzó–Dufty's Dufour flux moves P by ~5e-3,
:func:`test_the_comparison_resolves_the_dufour_flux`).

Glass beads, ρ_p = 2500 kg m⁻³, d = 1 mm, e = 0.9; Johnson–Jackson walls φ′ = 0.5, e_w = 0.9; a
channel of 30 grains.
"""

import dataclasses

import numpy as np
import pytest

from grainflow.closures import Closure, JohnsonJacksonFriction, JohnsonJacksonWall, Material, closure
from grainflow.errors import SolverError
from grainflow.steady.kinetic import KineticProblem, haff_problem, solve_kinetic
from grainflow.steady.kinetic_bvp import _Channel, solve_kinetic_bvp

GLASS = Material(density=2500.0, diameter=1e-3, restitution=0.9)
WIDTH = 0.03  # 30 grains
WALL = JohnsonJacksonWall(specularity=0.5, wall_restitution=0.9)
#: a rougher, more dissipative right wall: an unsymmetric channel
OTHER_WALL = JohnsonJacksonWall(specularity=0.1, wall_restitution=0.7)

#: the agreement required, relative
AGREEMENT = 1e-8
#: solve_kinetic's points and solve_bvp's tolerance (calibrated: errors ~1e-11 and ~1e-9 here)
N_POINTS = 128
BVP_TOL = 1e-6

CLOSURES = {
    "lun": dict(name="lun"),
    "gidaspow": dict(name="gidaspow"),
    "garzo-dufty-2d": dict(name="garzo-dufty", dimension=2),
    "garzo-dufty-3d": dict(name="garzo-dufty", dimension=3),
}


def _closure(spec):
    spec = dict(spec)
    return closure(spec.pop("name"), **spec)


def centre_velocity(sol):
    return float(sol.evaluate(np.array([0.5]), "flow_velocity")[0])


def assert_agree(kin, bvp, unequal=False):
    """Relative agreement of the scalars the brief names (and the weight's split for unequal walls)."""
    pairs = {"pressure": (kin.pressure, bvp.pressure),
             "centre velocity": (centre_velocity(kin), bvp.centre_flow_velocity),
             "slip velocity": (kin.wall_slip_velocity, bvp.wall_slip_velocity),
             "mean velocity": (kin.mean_flow_velocity, bvp.mean_flow_velocity)}
    if unequal:
        pairs["slip velocity right"] = (kin.wall_slip_velocity_right, bvp.wall_slip_velocity_right)
        pairs["wall stress"] = (kin.wall_stress, bvp.wall_stress)
    for name, (a, b) in pairs.items():
        assert abs(b / a - 1) < AGREEMENT, f"{name}: solve_kinetic {a!r}, solve_kinetic_bvp {b!r}"


@pytest.mark.parametrize("phibar", [0.1, 0.3])
@pytest.mark.parametrize("name", list(CLOSURES))
def test_the_two_solvers_agree(name, phibar):
    p = KineticProblem(_closure(CLOSURES[name]), GLASS, WIDTH, phibar, WALL)
    kin = solve_kinetic(p, n_points=N_POINTS)
    bvp = solve_kinetic_bvp(p, tol=BVP_TOL)  # from the uniform start: nothing of kin's in it
    assert bvp.status == 0 and bvp.continuation_steps == 0
    assert_agree(kin, bvp)
    # equal walls: the weight is shared equally, and the slips are equal
    assert abs(bvp.wall_stress - 0.5) < 1e-9 and abs(bvp.wall_stress_right - 0.5) < 1e-9
    assert abs(bvp.wall_slip_velocity_right / bvp.wall_slip_velocity - 1) < 1e-8


@pytest.mark.parametrize("phibar", [0.1, 0.3])
def test_the_two_solvers_agree_with_unequal_walls(phibar):
    p = KineticProblem(closure("lun"), GLASS, WIDTH, phibar, WALL, OTHER_WALL)
    kin = solve_kinetic(p, n_points=N_POINTS)
    bvp = solve_kinetic_bvp(p, tol=BVP_TOL)
    assert_agree(kin, bvp, unequal=True)
    assert abs(bvp.wall_stress - 0.5) > 1e-3  # the walls carry unequal shares (the case is not trivial)
    assert abs(bvp.wall_stress + bvp.wall_stress_right - 1.0) < 1e-9  # and the whole weight together


def test_a_start_from_solve_kinetic_gives_the_same_answer():
    p = KineticProblem(closure("garzo-dufty"), GLASS, WIDTH, 0.3, WALL, OTHER_WALL)
    kin = solve_kinetic(p, n_points=N_POINTS)
    neighbour = solve_kinetic(dataclasses.replace(p, mean_solid_fraction=0.306), n_points=N_POINTS)
    warm = solve_kinetic_bvp(p, start=neighbour, tol=BVP_TOL)
    assert_agree(kin, warm, unequal=True)


def test_no_slip_walls_and_haffs_leading_order():
    """Haff's closure at leading order (weight ρ_p ν_cell, no-slip walls): the other branches of the BCs."""
    p = haff_problem(gamma=0.01, delta=0.01, free_space=0.1, wall_restitution=0.66)
    kin = solve_kinetic(p, n_points=96)
    bvp = solve_kinetic_bvp(p, tol=BVP_TOL)
    assert abs(bvp.wall_slip_velocity) < 1e-12 and abs(bvp.wall_slip_velocity_right) < 1e-12  # u = 0 is a BC
    assert abs(bvp.pressure / kin.pressure - 1) < AGREEMENT
    assert abs(bvp.centre_flow_velocity / centre_velocity(kin) - 1) < AGREEMENT


def test_the_comparison_resolves_the_dufour_flux():
    """Without Garzó–Dufty's φ-gradient heat flux P moves by far more than the agreement required."""
    c = closure("garzo-dufty")
    p = KineticProblem(c, GLASS, WIDTH, 0.3, WALL)
    no_dufour = dataclasses.replace(p, closure=Closure(c.radial, c.pressure_model, c.viscosity_model,
                                                       c.conductivity_model, c.dissipation_model, c.frictional,
                                                       c.dimension, "garzo-dufty-without-dufour"))
    with_it = solve_kinetic_bvp(p, tol=BVP_TOL)
    without = solve_kinetic_bvp(no_dufour, tol=BVP_TOL)
    assert abs(without.pressure / with_it.pressure - 1) > 1e5 * AGREEMENT


def test_the_pressure_balance_is_solved_across_the_frictional_kink():
    """φ(P, Θ) by the safeguarded Newton iteration, where Johnson–Jackson's p_f has the kink of its cap."""
    p = KineticProblem(closure("lun", frictional=JohnsonJacksonFriction()), GLASS, 0.04, 0.55, WALL)
    ch = _Channel(p)
    theta = np.logspace(-5, 1, 61)
    for pressure in (0.05, 1.5, 40.0):
        phi, _ = ch.solid_fraction(theta, pressure)
        total, _ = ch._total_pressure(phi, theta)
        np.testing.assert_allclose(total, pressure, rtol=1e-13)
    # the cap at φ_max − δ_min = 0.57 is inside the range these states reach
    phi, _ = ch.solid_fraction(np.full(3, 0.03207), 1.506)
    assert 0.56 < phi[0] < 0.58


def test_failure_is_a_solver_error_with_the_reason():
    p = KineticProblem(closure("lun"), GLASS, WIDTH, 0.3, WALL)
    with pytest.raises(SolverError, match="maximum number of mesh nodes"):
        solve_kinetic_bvp(p, tol=1e-10, max_nodes=40, continuation=False)
