"""Dense flow in the kinetic solver: the frictional stress, its yield and the plug.

Checked against what the equations demand point by point, with the frictional model's own
functions (not the solver's scaled copies): the normal stress p + p_f is uniform, the shear
stress carries the weight, the grains shear only where |τ| exceeds the Coulomb yield stress
p_f sin ϕ, the frictional work is the integral of τ_f γ̇, and the energy budget closes.
"""

import math

import numpy as np
import pytest

from grainflow.closures import (
    JohnsonJacksonFriction,
    JohnsonJacksonWall,
    LunSavage,
    Material,
    SchaefferFriction,
    closure,
)
from grainflow.errors import SolverError
from grainflow.steady.kinetic import KineticProblem, solve_kinetic

GLASS = Material(density=2500.0, diameter=1e-3, restitution=0.9)
WALL = JohnsonJacksonWall(specularity=0.5, wall_restitution=0.9)


def dense(frictional, phibar, width=0.02):
    return KineticProblem(closure("lun", radial=LunSavage(0.63), frictional=frictional), GLASS, width, phibar, WALL)


def si_fields(s):
    """Profiles in SI: φ, Θ [m²/s²], τ [Pa], γ̇ [1/s] (from the Chebyshev interpolant of u)."""
    p = s.problem
    g, h = p.gravity, p.channel_width
    dmat = s.mesh.dmat  # (one-sided at the breakpoints of the mesh)
    theta = s.granular_temperature * g * h
    tau = s.shear_stress * p.bulk_density * g * h
    rate = (dmat @ s.flow_velocity) * math.sqrt(g * h) / h
    return s.solid_fraction, theta, tau, rate


# 384 intervals shared by the pieces between the kinks (about 80 each): the budget closes to 1e-11 or better
@pytest.fixture(scope="module")
def linear():
    return solve_kinetic(dense(JohnsonJacksonFriction(), 0.5), n_points=384)


@pytest.fixture(scope="module")
def coulomb():
    return solve_kinetic(dense(JohnsonJacksonFriction(viscosity_form="coulomb"), 0.5), n_points=384)


@pytest.fixture(scope="module")
def schaeffer():
    return solve_kinetic(dense(SchaefferFriction(), 0.5), n_points=384)


@pytest.mark.parametrize("which", ["linear", "coulomb", "schaeffer"])
def test_normal_stress_is_uniform_and_the_walls_carry_the_weight(which, request):
    s = request.getfixturevalue(which)
    p = s.problem
    phi, theta, _, _ = si_fields(s)
    total = p.closure.pressure(phi, theta, GLASS) + p.closure.frictional_pressure(phi)
    scale = p.bulk_density * p.gravity * p.channel_width
    assert np.max(np.abs(total / scale - s.pressure)) < 1e-9 * s.pressure
    assert np.max(p.closure.frictional_pressure(phi)) > 0.05 * s.pressure * scale  # the friction is engaged
    assert abs(s.weight - 1.0) < 1e-12
    assert abs(np.mean(s.problem.mean_solid_fraction) - s.mesh.w @ phi) < 1e-12
    assert s.budget_error < 1e-10


def test_linear_friction_shear_rate_is_stress_over_total_viscosity(linear):
    s = linear
    p = s.problem
    phi, theta, tau, rate = si_fields(s)
    mu = p.closure.viscosity(phi, theta, GLASS)
    fr = p.closure.frictional
    mu_f = fr.openfoam_time_scale * fr.sin_friction * fr.pressure(phi)
    # (γ̇ from the piecewise interpolant of u: the breakpoints on the onsets of p_f keep it spectral)
    assert np.allclose(rate, tau / (mu + mu_f), rtol=1e-8, atol=1e-10 * np.max(np.abs(rate)))
    # the frictional work: ∫ μ_f γ̇² dy in ρ_b (gh)^(3/2)
    w = s.mesh.w
    work = w @ (mu_f * (tau / (mu + mu_f)) ** 2) * p.channel_width
    assert s.frictional_work == pytest.approx(work / (p.bulk_density * (p.gravity * p.channel_width) ** 1.5), rel=1e-10)
    assert s.yielded_fraction == 1.0


def test_coulomb_friction_shears_only_above_the_yield_stress(coulomb):
    s = coulomb
    p = s.problem
    phi, _, tau, rate = si_fields(s)
    yield_stress = p.closure.frictional.sin_friction * p.closure.frictional.pressure(phi)
    assert 0.05 < s.yielded_fraction < 0.95  # sheared bands at the walls, a plug in the middle
    still = np.abs(tau) < 0.98 * yield_stress
    moving = np.abs(tau) > 1.02 * yield_stress
    assert still.any() and moving.any()
    # velocity flat in the plug (the yield surfaces are breakpoints: no ringing of the interpolant)
    u = s.flow_velocity
    plug = u[still]
    assert np.ptp(plug) < 1e-9 * np.ptp(u)
    assert np.all(np.abs(rate[moving]) > 0)
    # the width where |τ| > Y, from a piecewise-linear reading of the points (not the solver's
    # interpolant), agrees with the reported fraction
    fine = np.linspace(0.0, 1.0, 200001)
    excess = np.interp(fine, s.y, np.abs(tau) - yield_stress)
    assert s.yielded_fraction == pytest.approx(np.mean(excess > 0), abs=0.01)
    assert s.plug_fraction() >= 0.0


def test_friction_changes_the_answer_where_it_should():
    """Below φ_min the frictional pressure is zero everywhere: the solution is the frictionless one."""
    loose_fr = dense(JohnsonJacksonFriction(phi_min=0.62, phi_max=0.63, delta_min=0.005), 0.1, width=0.01)
    loose = KineticProblem(closure("lun", radial=LunSavage(0.63)), GLASS, 0.01, 0.1, WALL)
    a, b = solve_kinetic(loose_fr), solve_kinetic(loose)
    assert np.max(a.solid_fraction) < 0.62
    assert a.pressure == pytest.approx(b.pressure, rel=1e-12)
    assert a.frictional_work == 0.0


def test_a_jammed_channel_is_a_plug_sliding_on_the_walls():
    s = solve_kinetic(dense(SchaefferFriction(), 0.55))
    assert s.yielded_fraction == 0.0
    assert any("slides on the walls" in w for w in s.warnings)
    assert np.ptp(s.flow_velocity) < 1e-9 * s.wall_slip_velocity  # rigid
    p = s.problem
    # the wall's slip law carries half the weight at the slip velocity
    g, h = p.gravity, p.channel_width
    tw = WALL.shear_stress(s.solid_fraction[0], s.granular_temperature[0] * g * h,
                           s.wall_slip_velocity * math.sqrt(g * h), GLASS, p.closure)
    assert tw / (p.bulk_density * g * h) == pytest.approx(0.5, rel=1e-9)


def test_without_friction_a_diverging_g0_makes_a_plug_below_packing():
    s = solve_kinetic(KineticProblem(closure("lun", radial=LunSavage(0.63)), GLASS, 0.04, 0.6, WALL))
    assert s.plug_fraction() > 0.1
    assert np.max(s.solid_fraction) < 0.63
    assert any("within 0.1 %" in w for w in s.warnings)


def test_carnahan_starling_beyond_random_close_packing_is_flagged():
    s = solve_kinetic(KineticProblem(closure("lun"), GLASS, 0.04, 0.5, WALL))
    assert np.max(s.solid_fraction) > 0.64
    assert any("random close packing" in w for w in s.warnings)


def test_an_unresolved_solution_is_refused_without_refinement():
    # Lun at φ̄ = 0.3 (h = 20 d): 24 intervals do not close the budget to 1e-6, 48 do
    p = KineticProblem(closure("lun"), GLASS, 0.02, 0.3, WALL)
    with pytest.raises(SolverError, match="not resolved with n_points = 24"):
        solve_kinetic(p, n_points=24, refine=False)
    s = solve_kinetic(p, n_points=24)
    assert s.y.size - 1 > 24 and s.budget_error < 1e-6


def test_breakpoints_sit_on_the_kinks():
    # the onset φ = φ_min of the frictional pressure (and, with a Coulomb yield, |τ| = p_f sin ϕ)
    # is a breakpoint of the mesh: there the profiles have a kink that one domain resolves only
    # algebraically
    for frictional in (JohnsonJacksonFriction(), JohnsonJacksonFriction(viscosity_form="coulomb")):
        s = solve_kinetic(dense(frictional, 0.5))
        b = np.asarray(s.breakpoints)
        onset = s.evaluate(b, "solid_fraction") - frictional.phi_min
        # both onsets: the moves stop once a kink moves less than 1e-4 h (the next move is ~1 % of
        # the last, and a kink misplaced by δ changes the solution by ~0.03 δ²), so to ~1e-8 in φ
        assert np.sum(np.abs(onset) < 1e-7) == 2
        if frictional.viscosity_form == "coulomb":
            p = s.problem
            unit = p.bulk_density * p.gravity * p.channel_width
            excess = (np.abs(s.evaluate(b, "shear_stress"))
                      - frictional.sin_friction * p.closure.frictional_pressure(s.evaluate(b, "solid_fraction")) / unit)
            assert np.sum(np.abs(excess) < 1e-7) == 2  # both yield surfaces


def test_the_eliminated_newton_step_is_the_full_one(linear):
    # the Schur complement of the pressure rows (diagonal in ln ε) gives the step of the full system
    from grainflow.steady import kinetic as K

    m = linear.y.size
    rng = np.random.default_rng(3)
    size = 2 * m + 4
    jac = rng.normal(size=(size, size))
    jac[:m, :m] = np.diag(rng.uniform(1.0, 2.0, m))
    jac[:m, m:2 * m] = np.diag(rng.normal(size=m))
    jac[:m, 2 * m + 1:] = 0.0  # the pressure rows: ln ε and ln Θ at their point, and P
    rhs = rng.normal(size=size)
    assert np.allclose(K._eliminate_and_solve(jac, rhs, m), np.linalg.solve(jac, rhs), rtol=1e-9, atol=1e-9)
