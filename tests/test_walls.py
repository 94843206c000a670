"""Unequal walls: Sigma0 from no slip (or the slip) at both walls, checked against the two-sided exact solution."""

import numpy as np
import pytest
from scipy.integrate import quad

import grainflow
from grainflow import ChannelProblem, InputError, solve_steady
from grainflow.steady import fast
from grainflow.steady.asymmetric import solve_two_walls
from grainflow.steady.closed_form import two_wall_solution

Y = np.linspace(0.0, 1.0, 21)
UNEQUAL = {
    "dimple": dict(gamma=0.01, delta=0.01, free_space=0.1, wall_restitution=0.66, wall_restitution_right=0.9),
    "plug": dict(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.25, wall_restitution_right=0.84),
    "elastic_dead_wall": dict(gamma=0.0, delta=0.05, free_space=0.2, wall_restitution=0.0,
                              wall_restitution_right=0.9, a_right=2.0),
    "one_adiabatic": dict(gamma=0.5, delta=0.05, free_space=0.1, wall_restitution=1.0, wall_restitution_right=0.5,
                          t=1.2, q=0.8, r=1.3, a=0.7),
    "slip_both": dict(gamma=0.05, delta=0.03, free_space=0.2, wall_restitution=0.6, wall_restitution_right=0.8,
                      slip_length=2.0, slip_length_right=0.5),
    "slip_one_equal_restitution": dict(gamma=0.0, delta=0.05, free_space=0.1, wall_restitution=0.7, slip_length=3.0,
                                       slip_length_right=0.0),
}


@pytest.mark.parametrize("name", list(UNEQUAL))
def test_against_two_sided_exact_solution(name):
    p = ChannelProblem(**UNEQUAL[name])
    sol = solve_steady(p, n_points=Y.size)
    start = (sol.eigenvalue, sol.zero_stress_position, sol.mode.info["slope"])
    p0, sigma0, v, u = two_wall_solution(p, Y, start, dps=60)
    assert abs(sol.pressure / p0 - 1) < 1e-10
    assert abs(sol.zero_stress_position - sigma0) < 1e-10
    assert np.max(np.abs(sol.thermal_velocity - v)) < 1e-9 * v.max()
    assert np.max(np.abs(sol.flow_velocity - u)) < 1e-9 * u.max()
    assert sol.mode.success and np.all(sol.mode.phi > 0)  # principal: no zero
    assert sol.eigenvalue_error >= abs(sol.eigenvalue / float(p.eigenvalue_from_pressure(p0)) - 1)


def test_equal_walls_through_the_two_wall_solver():
    # from a start far from symmetry, the two-wall iteration returns the symmetric solution
    for kw in (dict(gamma=0.01, delta=0.01, free_space=0.1, wall_restitution=0.66),
               dict(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.25)):
        p = ChannelProblem(**kw)
        mu = fast.principal_eigenvalue(p.beta, p.wall_robin)
        res = solve_two_walls(p.beta, p.wall_robin, p.wall_robin, start=(1.05 * mu, 0.45, 0.2))
        assert abs(res["eigenvalue"] / mu - 1) < 1e-12
        assert abs(res["sigma0"] - 0.5) < 1e-12 and abs(res["slope"]) < 1e-9
        # and the derived solution equals the symmetric one
        from grainflow.solution import _build_two_walls, _output_grid

        two = _build_two_walls(p, _output_grid(41), 0.01, fast.STEPS_PER_PHASE)
        sym = solve_steady(p, n_points=41)
        np.testing.assert_allclose(two.thermal_velocity, sym.thermal_velocity, rtol=0, atol=1e-12 * sym.max_thermal_velocity)
        np.testing.assert_allclose(two.flow_velocity, sym.flow_velocity, rtol=0, atol=1e-12 * sym.max_flow_velocity)
        for k in ("pressure", "mean_flow_velocity", "shear_band_thickness", "wall_loss", "plug_fraction"):
            assert two.scalars[k] == pytest.approx(sym.scalars[k], rel=1e-11, abs=1e-12), k


@pytest.mark.parametrize("name", ["dimple", "plug", "one_adiabatic", "slip_both"])
def test_no_slip_energy_balance_and_maximum(name):
    sol = grainflow.solve(**UNEQUAL[name], n_points=11)
    p = sol.problem
    ev = lambda y: sol.evaluate(np.atleast_1d(y))  # noqa: E731
    brk = list(np.linspace(0, 1, 401))
    s0 = sol.zero_stress_position
    # the velocity conditions U = c U' at both walls: U(1) - U(0) = cu int (Sigma0 - Y) V dY, by quadrature
    cu = p.t / (p.q * p.delta * sol.pressure)
    rise = cu * quad(lambda y: (s0 - y) * ev(y)["thermal_velocity"][0], 0, 1, points=brk, limit=4000, epsrel=1e-13)[0]
    scale = cu * quad(lambda y: abs(s0 - y) * ev(y)["thermal_velocity"][0], 0, 1, points=brk, limit=4000, epsrel=1e-13)[0]
    u0 = p.slip_coefficient * cu * s0 * sol.wall_thermal_velocity
    u1 = p.slip_coefficient_right * cu * (1 - s0) * sol.wall_thermal_velocity_right
    assert abs(rise - (u1 - u0)) < 1e-11 * scale
    assert sol.flow_velocity[0] == u0 == sol.wall_slip_velocity and sol.flow_velocity[-1] == u1
    # energy: shear heating + slip heating = collisional dissipation + the losses of each wall
    heat = quad(lambda y: cu * (s0 - y) ** 2 * ev(y)["thermal_velocity"][0], 0, 1, points=brk, limit=4000, epsrel=1e-13)[0]
    diss = quad(lambda y: p.gamma * sol.pressure / (p.t * p.delta) * ev(y)["thermal_velocity"][0], 0, 1, points=brk,
                limit=4000, epsrel=1e-13)[0]
    walls = p.r * p.delta * sol.pressure / p.t * (p.wall_robin * sol.wall_thermal_velocity
                                                  + p.wall_robin_right * sol.wall_thermal_velocity_right)
    slip_heat = s0 * u0 + (1 - s0) * u1
    assert abs((diss + walls) / (heat + slip_heat) - 1) < 1e-10
    assert sol.shear_heating == pytest.approx(heat, rel=1e-10)
    assert sol.wall_slip_work == pytest.approx(slip_heat, rel=1e-13, abs=0)
    # gravity's work (the discharge) = shear heating + the wall stresses' work against the slip
    # = collisional dissipation + wall losses (the slip work heats the grains)
    discharge = quad(lambda y: ev(y)["flow_velocity"][0], 0, 1, points=brk, limit=4000, epsrel=1e-13)[0]
    assert sol.mean_flow_velocity == pytest.approx(discharge, rel=1e-10)
    assert discharge == pytest.approx(heat + slip_heat, rel=1e-10)
    assert discharge == pytest.approx(diss + walls, rel=1e-10)
    # the velocity maximum sits at the zero-stress position
    y = np.linspace(max(0, s0 - 0.05), min(1, s0 + 0.05), 2001)
    assert abs(y[np.argmax(ev(y)["flow_velocity"])] - s0) < 1e-4
    assert sol.max_flow_velocity == pytest.approx(float(ev(s0)["flow_velocity"][0]), rel=1e-13)
    # each wall's band: U at its edge has risen 99 % of the way from the wall's value to the maximum
    for edge, uw in ((sol.shear_band_thickness, u0), (1 - sol.shear_band_thickness_right, u1)):
        assert (float(ev(edge)["flow_velocity"][0]) - uw) / (sol.max_flow_velocity - uw) == pytest.approx(0.99, abs=1e-9)


def test_mirror_symmetry():
    kw = UNEQUAL["plug"]
    a = grainflow.solve(**kw, n_points=41)
    b = grainflow.solve(**dict(kw, wall_restitution=kw["wall_restitution_right"],
                               wall_restitution_right=kw["wall_restitution"]), n_points=41)
    assert a.pressure == pytest.approx(b.pressure, rel=1e-12)
    assert a.zero_stress_position == pytest.approx(1 - b.zero_stress_position, abs=1e-12)
    np.testing.assert_allclose(a.thermal_velocity, b.thermal_velocity[::-1], rtol=0, atol=1e-11 * a.max_thermal_velocity)
    assert a.shear_band_thickness == pytest.approx(b.shear_band_thickness_right, rel=1e-10)


def test_the_hotter_wall_pulls_the_velocity_maximum():
    # a less dissipative wall (larger e_w) keeps the grains near it hotter and less viscous:
    # the zero-stress point, and the velocity maximum, move towards it
    base = dict(gamma=0.05, delta=0.01, free_space=0.1, wall_restitution=0.3)
    s0 = [grainflow.solve(**base, wall_restitution_right=e, n_points=3).zero_stress_position for e in (0.3, 0.6, 0.9)]
    assert s0[0] == pytest.approx(0.5, abs=1e-12) and s0[0] < s0[1] < s0[2]


def test_right_wall_validation():
    base = dict(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.5)
    with pytest.raises(InputError, match="wall_restitution_right"):
        ChannelProblem(**base, wall_restitution_right=1.2)
    with pytest.raises(InputError, match="a_right"):
        ChannelProblem(**base, a_right=0)
    with pytest.raises(InputError, match="no energy sink"):
        ChannelProblem(**dict(base, gamma=0.0, wall_restitution=1.0), wall_restitution_right=1.0)
    ChannelProblem(**dict(base, gamma=0.0, wall_restitution=1.0), wall_restitution_right=0.5)  # one sink is enough
    with pytest.raises(InputError, match="method"):
        solve_steady(ChannelProblem(**base, wall_restitution_right=0.7), method="magnus")
    assert ChannelProblem(**base, wall_restitution_right=0.5).symmetric


def test_no_slip_is_the_limit_of_small_slip():
    base = dict(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.5)
    ref = grainflow.solve(**base, n_points=21)
    # equal walls: the profile moves up by the slip velocity U_s = c cu V0 / 2, and the slip heating
    # (linear in c) raises P0; both converge linearly to no slip
    diffs = []
    for c in (1e-2, 1e-3, 1e-4):
        s = grainflow.solve(**base, slip_length=c, n_points=21)
        us = c * base["delta"] * p_cu(s) * 0.5 * s.wall_thermal_velocity
        assert s.wall_slip_velocity == pytest.approx(us, rel=1e-14)
        assert s.pressure > ref.pressure
        diffs.append((s.pressure / ref.pressure - 1,
                      np.max(np.abs(s.flow_velocity - us - ref.flow_velocity)) / ref.max_flow_velocity))
    diffs = np.array(diffs)
    assert np.all(diffs[2] < 1e-4)
    np.testing.assert_allclose(diffs[:-1] / diffs[1:], 10, rtol=0.05)
    # unequal walls: slip at one wall, and its limit c -> 0 (linear convergence to no slip)
    kw = dict(base, wall_restitution_right=0.8)
    r0 = grainflow.solve(**kw, n_points=21)
    diffs = []
    for c in (1e-2, 1e-3, 1e-4):
        s = grainflow.solve(**kw, slip_length=c, slip_length_right=0.0, n_points=21)
        diffs.append(np.max(np.abs(s.flow_velocity - r0.flow_velocity)) / r0.max_flow_velocity)
        assert abs(s.zero_stress_position - r0.zero_stress_position) < 10 * c
    assert diffs[2] < 1e-4 and diffs[0] / diffs[1] == pytest.approx(10, rel=0.05) and diffs[1] / diffs[2] == pytest.approx(10, rel=0.05)


def p_cu(sol):
    p = sol.problem
    return p.t / (p.q * p.delta * sol.pressure)


def test_slip_length_from_diffuse_fraction():
    from grainflow.model import slip_length_from_diffuse_fraction

    assert slip_length_from_diffuse_fraction(1.0) == 0.5  # q (2 - f)/(2 f): Maxwell's averaging
    assert slip_length_from_diffuse_fraction(0.25, q=1.2) == pytest.approx(4.2)
    for bad in (0.0, 1.5, -0.1):
        with pytest.raises(InputError, match="diffuse_fraction"):
            slip_length_from_diffuse_fraction(bad)
    with pytest.raises(InputError, match="slip_length"):
        ChannelProblem(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.5, slip_length=-1)


def test_diffuse_fraction_flag():
    import subprocess
    import sys

    run = lambda *a: subprocess.run([sys.executable, "-m", "grainflow.cli", "solve", "--gamma", "0.1", "--delta", "0.01",  # noqa: E731
                                     "--free-space", "0.1", "--wall-restitution", "0.5", "--json", *a],
                                    capture_output=True, text=True, timeout=120)
    a, b = run("--diffuse-fraction", "0.25", "--q", "1.2"), run("--slip-length", "4.2", "--q", "1.2")
    assert a.returncode == 0 and b.returncode == 0
    import json

    assert json.loads(a.stdout)["wall_slip_velocity"] == json.loads(b.stdout)["wall_slip_velocity"] > 0
