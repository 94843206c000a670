"""Slip heating at the walls and the slip length from a diffuse fraction (docs/model.md, "Slip heating",
"The slip length from a diffuse fraction").

The work of a wall's shear stress against the slip velocity heats the grains there: the wall
condition [14] becomes V' = (kappa_w - C Sigma0^2 mu) V at Y = 0 (C = c/h, mu the eigenvalue),
and every solver path (fast, magnus, shooting, unequal walls, sweeps, transient) must agree on it.
"""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import quad, solve_bvp

import grainflow
from grainflow import ChannelProblem, InputError, SolverError, solve_steady
from grainflow.model import slip_length_from_diffuse_fraction
from grainflow.steady import closed_form, fast, magnus, shooting
from grainflow.steady.mode import eigenvalue_lower_bound
from grainflow.transient import Discretisation, chebyshev_grid, discrete_steady_state, solve_transient

EQUAL = {
    # the wall's collisional loss exceeds the slip heating (net sink)
    "loss_wins": dict(gamma=0.01, delta=0.01, free_space=0.1, wall_restitution=0.66, slip_length=1.0),
    # the slip heating exceeds the loss: the walls are net heat sources
    "heat_wins": dict(gamma=0.1, delta=0.05, free_space=0.1, wall_restitution=0.62, slip_length=2.0),
    "adiabatic": dict(gamma=0.3, delta=0.05, free_space=0.1, wall_restitution=1.0, slip_length=1.0),
    "elastic": dict(gamma=0.0, delta=0.01, free_space=0.1, wall_restitution=0.9, slip_length=3.0, t=1.2, q=0.8,
                    r=1.1, a=0.9),
    # strong slip heating: mu < 4 beta, no turning point, a wall-heated layer of the damping length
    "wall_layer": dict(gamma=1.0, delta=1e-3, free_space=0.5, wall_restitution=0.5, slip_length=10.0),
}
UNEQUAL = {
    "slip_both": dict(gamma=0.05, delta=0.03, free_space=0.2, wall_restitution=0.6, wall_restitution_right=0.8,
                      slip_length=2.0, slip_length_right=0.5),
    "heated_adiabatic": dict(gamma=0.3, delta=0.05, free_space=0.1, wall_restitution=1.0, wall_restitution_right=0.5,
                             slip_length=1.0, slip_length_right=0.0),
    # a hot wall layer at Y = 0 against a cold band at Y = 1 (matched where V is smallest)
    "hot_and_cold": dict(gamma=0.5, delta=0.005, free_space=0.1, wall_restitution=0.7, wall_restitution_right=0.9,
                         slip_length=10.0, slip_length_right=0.0),
}


def wall_log_slopes(sol):
    """V'/V at Y = 0 and Y = 1 from the solver's mode (dV/dY = -A dphi/dxi; equal walls: the half channel)."""
    m = sol.mode
    k0 = -m.dphi[-1] / m.phi[-1]
    return (k0, -k0) if sol.problem.symmetric else (k0, -m.dphi[0] / m.phi[0])


def expected_log_slopes(sol):
    """[14'] : V'/V = kappa_0 - C0 Sigma0^2 mu at Y = 0, -(kappa_1 - C1 (1 - Sigma0)^2 mu) at Y = 1."""
    p, mu, s0 = sol.problem, sol.eigenvalue, sol.zero_stress_position
    return (p.wall_robin - p.slip_coefficient * s0**2 * mu,
            -(p.wall_robin_right - p.slip_coefficient_right * (1 - s0) ** 2 * mu))


# ---- (1) the wall condition and the energy budget ---------------------------------------------------------
@pytest.mark.parametrize("case", [*EQUAL.values(), *UNEQUAL.values()], ids=[*EQUAL, *UNEQUAL])
def test_wall_condition_and_budget_with_slip_heating(case):
    sol = solve_steady(ChannelProblem(**case), n_points=11)
    sc = sol.scalars
    # the mode obeys [14'] at both walls (the root of the solver's wall condition)
    for got, want in zip(wall_log_slopes(sol), expected_log_slopes(sol)):
        scale = sol.problem.wall_robin + sol.problem.wall_robin_right + abs(want)
        assert abs(got - want) <= 1e-9 * scale, (got, want)
    # shear heating + slip heating = collisional dissipation + wall losses, and so the discharge
    # (gravity's work = shear heating + slip work) equals dissipation + wall losses
    heat = sc["shear_heating"] + sc["wall_slip_work"]
    assert abs(heat - sc["collisional_dissipation"] - sc["wall_loss"]) <= 1e-10 * heat
    assert abs(sc["mean_flow_velocity"] - sc["collisional_dissipation"] - sc["wall_loss"]) <= 1e-10 * heat
    assert sc["wall_slip_work"] > 0
    assert np.all(np.isfinite(sol.thermal_velocity)) and np.all(sol.thermal_velocity > 0)


@pytest.mark.parametrize("name", ["heat_wins", "elastic", "heated_adiabatic", "slip_both"])
def test_budget_by_quadrature_of_the_profiles(name):
    """The budget from the profiles alone (scipy quad of sol.evaluate), independently of the solver's integrals."""
    sol = solve_steady(ChannelProblem(**{**EQUAL, **UNEQUAL}[name]), n_points=11)
    p, s0 = sol.problem, sol.zero_stress_position
    ev = lambda y: sol.evaluate(np.atleast_1d(y))  # noqa: E731
    cu = p.t / (p.q * p.delta * sol.pressure)
    kw = dict(points=list(np.linspace(0, 1, 201)), limit=4000, epsrel=1e-13)
    shear = quad(lambda y: cu * (s0 - y) ** 2 * ev(y)["thermal_velocity"][0], 0, 1, **kw)[0]
    diss = quad(lambda y: p.gamma * sol.pressure / (p.t * p.delta) * ev(y)["thermal_velocity"][0], 0, 1, **kw)[0]
    discharge = quad(lambda y: ev(y)["flow_velocity"][0], 0, 1, **kw)[0]
    u0, u1 = sol.flow_velocity[0], sol.flow_velocity[-1]
    slip_heat = s0 * u0 + (1 - s0) * u1
    loss = p.r * p.delta * sol.pressure / p.t * (p.wall_robin * sol.wall_thermal_velocity
                                                 + p.wall_robin_right * sol.wall_thermal_velocity_right)
    assert abs(shear + slip_heat - diss - loss) <= 1e-10 * (shear + slip_heat)
    assert abs(discharge - diss - loss) <= 1e-10 * discharge
    assert sol.wall_slip_work == pytest.approx(slip_heat, rel=1e-13)


# ---- (2) independent checks of the new wall condition -----------------------------------------------------
def bvp_pressure(p, sol):
    """P0 by scipy's solve_bvp on the half channel 0 <= Y <= 1/2, with [14'] and P0 as the unknown parameter."""
    kfac = (p.t / p.r) / p.delta**2

    def mu_of(p0):
        return p.t**2 / (p.q * p.r * p.delta**2 * p0**2)

    def rhs(y, s, par):
        (p0,) = par
        k = kfac * ((p.t / p.q) * ((0.5 - y) / p0) ** 2 - p.gamma / p.t)
        return np.vstack([s[1], -k * s[0], s[0] ** 2])

    def bc(sa, sb, par):
        (p0,) = par
        k_eff = p.wall_robin - p.slip_heating * mu_of(p0)  # the slip heating: kappa_w - (C/4) mu
        return np.array([sa[1] - k_eff * sa[0], sb[1], sa[2], sb[2] - p0 * p.free_space / (6 * p.t)])

    y = np.linspace(0.0, 0.5, 401)
    v = sol.evaluate(y)["thermal_velocity"]
    dv = np.gradient(v, y)
    integ = np.concatenate(([0.0], np.cumsum(0.5 * (v[1:] ** 2 + v[:-1] ** 2) * np.diff(y))))
    res = solve_bvp(rhs, bc, y, np.vstack([v, dv, integ]), p=[1.01 * sol.pressure], tol=1e-10, bc_tol=1e-12,
                    max_nodes=200000)
    assert res.success, res.message
    assert np.all(res.sol(y)[0] > 0)  # the principal mode
    return float(res.p[0])


@pytest.mark.parametrize("name", ["loss_wins", "heat_wins", "adiabatic", "elastic"])
def test_pressure_against_solve_bvp_and_the_exact_series(name):
    p = ChannelProblem(**EQUAL[name])
    sol = solve_steady(p, n_points=21)
    assert abs(bvp_pressure(p, sol) / sol.pressure - 1) < 1e-8
    # the power series of the exact even solution (mpmath) with the eigenvalue in the wall condition
    mu_exact, _ = closed_form.principal_eigenvalue(p, sol.eigenvalue, digits=20)
    assert abs(sol.eigenvalue / float(mu_exact) - 1) < 1e-12
    p0, v, u = closed_form.exact_solution(p, sol.y, sol.eigenvalue, digits=16).as_float()
    assert abs(sol.pressure / p0 - 1) < 1e-12
    np.testing.assert_allclose(sol.thermal_velocity, v, rtol=1e-10)
    np.testing.assert_allclose(sol.flow_velocity, u, rtol=1e-10)


@pytest.mark.parametrize("name", list(EQUAL))
def test_every_method_agrees(name):
    p = ChannelProblem(**EQUAL[name])
    ref = solve_steady(p, n_points=21)
    for method in ("magnus", "shooting"):
        try:
            other = solve_steady(p, method=method, n_points=21)
        except SolverError as exc:  # shooting from the wall: only where the plug is shallow
            assert method == "shooting" and "plug too wide" in str(exc)
            continue
        assert abs(other.eigenvalue / ref.eigenvalue - 1) < 1e-11, method
        assert other.mean_flow_velocity == pytest.approx(ref.mean_flow_velocity, rel=1e-9)
    # the slip heating's strict lower bound 4 nu (docs/model.md): below the root, and tight in a wall layer
    lo = eigenvalue_lower_bound(p.beta, p.wall_robin, p.slip_heating)
    assert lo < ref.eigenvalue
    if name == "wall_layer":
        assert ref.eigenvalue < 4 * p.beta and ref.eigenvalue / lo < 1.05


@pytest.mark.parametrize("name", ["slip_both", "heated_adiabatic"])
def test_unequal_walls_against_the_two_sided_exact_solution(name):
    p = ChannelProblem(**UNEQUAL[name])
    y = np.linspace(0.0, 1.0, 21)
    sol = solve_steady(p, n_points=y.size)
    start = (sol.eigenvalue, sol.zero_stress_position, sol.mode.info["slope"])
    assert sol.mode.info["match"] == 0.0  # matched at the zero-stress point, as the series
    p0, sigma0, v, u = closed_form.two_wall_solution(p, y, start, dps=60)
    assert abs(sol.pressure / p0 - 1) < 1e-10
    assert abs(sol.zero_stress_position - sigma0) < 1e-10
    assert np.max(np.abs(sol.thermal_velocity - v)) < 1e-9 * v.max()
    assert np.max(np.abs(sol.flow_velocity - u)) < 1e-9 * u.max()


def test_a_hot_and_a_cold_band_are_matched_where_v_is_smallest():
    p = ChannelProblem(**UNEQUAL["hot_and_cold"])
    sol = solve_steady(p, n_points=401)
    assert sol.mode.info["match"] != 0.0
    # the hot layer at the slipping wall is where V is largest; the cold band at Y = 1 still shears the grains
    assert sol.wall_thermal_velocity > sol.wall_thermal_velocity_right
    k0, _ = expected_log_slopes(sol)
    assert k0 < 0  # a net heat source
    # the same state from the solver's own start, matched at the zero-stress point instead (where the
    # iteration starts): one Newton solve from the converged state
    from grainflow.steady.asymmetric import solve_two_walls

    res = solve_two_walls(p.beta, p.wall_robin, p.wall_robin_right, slip0=p.slip_coefficient,
                          slip1=p.slip_coefficient_right, start=(sol.eigenvalue, sol.zero_stress_position,
                                                                 sol.mode.info["slope"]), match=sol.mode.info["match"])
    assert res["eigenvalue"] == pytest.approx(sol.eigenvalue, rel=1e-12)
    # V continuous across the zero-stress point (the half through it was split there), U largest there
    s0 = sol.zero_stress_position
    ev = sol.evaluate(np.array([s0 - 1e-9, s0 + 1e-9]))
    assert ev["thermal_velocity"][0] == pytest.approx(ev["thermal_velocity"][1], rel=1e-6)
    u = sol.flow_velocity  # (a cold plug between the bands moves as a block: U is flat there)
    assert np.all(np.diff(u[sol.y <= s0]) >= 0) and np.all(np.diff(u[sol.y >= s0]) <= 0)
    assert u[-1] == 0.0 and u[0] > 0 and sol.max_flow_velocity == pytest.approx(u.max(), rel=1e-6)


# ---- (3) the transient solver ---------------------------------------------------------------------------
@pytest.mark.parametrize("name", ["heat_wins", "heated_adiabatic"])
def test_transient_reaches_the_slip_heated_steady_state(name):
    p = ChannelProblem(**{**EQUAL, **UNEQUAL}[name])
    r = solve_transient(p, 1e3)
    assert r.outcome == "steady"
    assert max(abs(v) for v in r.comparison.values()) <= 1e-6, r.comparison
    ev = r.steady.evaluate(r.y)
    assert np.max(np.abs(r.final_flow_velocity - ev["flow_velocity"])) < 1e-6 * np.max(ev["flow_velocity"])
    assert np.max(np.abs(r.final_thermal_velocity / ev["thermal_velocity"] - 1)) < 1e-6
    # the discrete steady state obeys the transient wall rows, w' = kappa - (c q/r)(U'/V)^2, which are
    # [14'] with U' = cu Sigma0 V
    disc = Discretisation(p, len(r.y) - 1)
    ys = discrete_steady_state(p, disc.n)
    assert np.max(np.abs(disc.boundary_residual(ys))) < 1e-10
    g = chebyshev_grid(disc.n)
    w = ys[disc.m:]
    k0_eff, k1_eff = expected_log_slopes(r.steady)
    assert float(g.d1[0] @ w) == pytest.approx(k0_eff, rel=1e-6, abs=1e-6 * p.wall_robin)
    assert float(g.d1[-1] @ w) == pytest.approx(k1_eff, rel=1e-6, abs=1e-6 * p.wall_robin_right)


def test_transient_boundary_jacobian_is_the_derivative_of_its_rows():
    p = ChannelProblem(**UNEQUAL["slip_both"])
    disc = Discretisation(p, 24)
    rng = np.random.default_rng(3)
    y = np.r_[rng.normal(size=25), -1.0 + 0.3 * rng.normal(size=25)]
    _, jac = disc.boundary_jacobian(y)
    num = np.empty_like(jac)
    for i in range(y.size):
        e = np.zeros(y.size)
        e[i] = 1e-6
        num[:, i] = (disc.boundary_residual(y + e) - disc.boundary_residual(y - e)) / 2e-6
    assert np.max(np.abs(jac - num)) < 1e-7 * np.max(np.abs(jac))


def test_transient_budget_counts_the_slip_work_as_heat():
    """As the existing budget test, with the walls net heat sources: second order in the step, and the slip
    work (which moves energy from U to V) is no term of the total budget."""
    p = ChannelProblem(**EQUAL["heat_wins"])
    steady = solve_steady(p)

    def start(y):
        ev = steady.evaluate(y)
        return 1.2 * ev["flow_velocity"], ev["thermal_velocity"] * (1 + 0.2 * np.cos(2 * np.pi * y))

    res = []
    for dt in (0.02, 0.01, 0.005):
        r = solve_transient(p, 1.0, points=48, initial=start, fixed_dt=dt, stop_at_steady=False, steady=False,
                            output_times=[0.0, 1.0])
        s = r.series
        res.append(abs(s["budget_residual"][-1]))
    res = np.array(res)
    scale = abs(s["gravity_work"][-1]) + abs(s["dissipation"][-1]) + abs(s["wall_loss"][-1])
    orders = np.log2(res[:-1] / res[1:])
    assert np.all((orders > 1.85) & (orders < 2.15)), (res, orders)
    assert res[-1] < 1e-5 * scale
    # counted as a loss, the slip work would leave a residual of its own size
    assert s["slip_work"][-1] > 1e3 * res[-1]


# ---- (4) no slip is the limit c -> 0 ----------------------------------------------------------------------
def test_zero_slip_is_the_no_slip_path_and_small_slip_converges_to_it():
    base = dict(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.5)
    p = ChannelProblem(**base)
    a, b = fast.solve(p.beta, p.wall_robin), fast.solve(p.beta, p.wall_robin, slip_heating=0.0)
    assert a.eigenvalue == b.eigenvalue and np.array_equal(a.phi, b.phi) and np.array_equal(a.xi, b.xi)
    assert magnus.solve(p.beta, p.wall_robin).eigenvalue == magnus.solve(p.beta, p.wall_robin,
                                                                         slip_heating=0.0).eigenvalue
    ref = solve_steady(p, n_points=201)
    assert solve_steady(ChannelProblem(**base, slip_length=0.0), n_points=201).scalars == ref.scalars
    # first-order perturbation theory (the point mass lam at the wall in the Rayleigh quotient):
    # d mu/d lam = -mu phi_w^2 / int xi^2 phi^2 at lam = 0
    ev = lambda y: ref.evaluate(np.atleast_1d(y))["thermal_velocity"][0]  # noqa: E731
    weight = quad(lambda y: (0.5 - y) ** 2 * ev(y) ** 2, 0, 0.5, points=list(np.linspace(0, 0.5, 101)), limit=2000,
                  epsrel=1e-12)[0]
    slope = -ref.eigenvalue * ref.wall_thermal_velocity**2 / weight
    rel = []
    for c in (1e-2, 1e-3, 1e-4):
        s = solve_steady(ChannelProblem(**base, slip_length=c), n_points=201)
        lam = s.problem.slip_heating
        rel.append((s.eigenvalue - ref.eigenvalue) / (lam * slope) - 1)
        assert s.pressure > ref.pressure
        assert np.max(np.abs(s.thermal_velocity - ref.thermal_velocity)) < 10 * c * ref.max_thermal_velocity
    rel = np.abs(rel)
    assert rel[-1] < 1e-3 and rel[0] / rel[1] == pytest.approx(10, rel=0.1)
    # the transient's wall rows: no slip keeps the linear rows
    disc = Discretisation(p, 16)
    y = np.r_[np.zeros(17), np.zeros(17)]
    assert disc.boundary_jacobian(y)[1] is disc.boundary_rows()[1]


def test_frictionless_walls_still_have_no_steady_state():
    base = dict(gamma=0.1, delta=0.05, free_space=0.1, wall_restitution=0.69)
    for kw in (dict(slip_length=math.inf), dict(slip_length=1.0, slip_length_right=math.inf)):
        with pytest.raises(SolverError, match="frictionless"):
            solve_steady(ChannelProblem(**base, **kw))


@pytest.mark.parametrize("gamma", [0.0, 1e-6, 1e3])
@pytest.mark.parametrize("delta", [1e-6, 0.9])
@pytest.mark.parametrize("wall_restitution", [0.0, 1.0])
@pytest.mark.parametrize("slip_length", [1e-6, 1e6])
def test_the_principal_eigenvalue_exists_at_the_corners(gamma, delta, wall_restitution, slip_length):
    """Slip heating that outweighs the loss (or an adiabatic wall) keeps a principal eigenvalue; never NaN."""
    if gamma == 0 and wall_restitution == 1:
        pytest.skip("no energy sink (refused by the problem)")
    p = ChannelProblem(gamma=gamma, delta=delta, free_space=0.1, wall_restitution=wall_restitution,
                       slip_length=slip_length)
    sol = solve_steady(p, n_points=11)
    vals = {k: v for k, v in sol.scalars.items() if k not in ("damping_length", "eigenvalue_error")}
    assert all(math.isfinite(v) for v in vals.values()), vals
    heat = sol.shear_heating + sol.wall_slip_work
    assert abs(heat - sol.collisional_dissipation - sol.wall_loss) <= 1e-8 * heat
    k0, _ = expected_log_slopes(sol)
    got, _ = wall_log_slopes(sol)
    # in the Prüfer angle of the solver's scale k (the Airy wavenumber of a thin band), where it is read:
    # a wall coefficient far above k (nearly Dirichlet) is fixed only to its angle's round-off
    kp = fast.prufer_scale(p.beta, p.wall_robin)
    assert abs(math.atan(got / kp) - math.atan(k0 / kp)) < 1e-9
    # the sweep kernel gives the same state
    row = np.array([[gamma, delta, 0.1, wall_restitution, 1.0, 1.0, 1.0, 1.0, slip_length]])
    v, status = fast.solve_batch(row, parallel=False)
    assert status[0] == 0 and v[0, 0] == sol.pressure


# ---- the slip length from a diffuse fraction --------------------------------------------------------------
def test_slip_length_from_diffuse_fraction_is_maxwells():
    for f in (1.0, 0.9, 0.5, 0.1, 1e-3):
        for q in (1.0, 0.7):
            assert slip_length_from_diffuse_fraction(f, q) == pytest.approx(q * (2 - f) / (2 * f), rel=1e-15)
    assert slip_length_from_diffuse_fraction(1.0) == 0.5  # a fully rough wall: q/2
    # f -> 0 diverges like q/f
    for f in (1e-6, 1e-9, 1e-12):
        assert f * slip_length_from_diffuse_fraction(f, 1.3) == pytest.approx(1.3, rel=1e-5)
    for bad in (0.0, -0.1, 1.5, math.nan, math.inf):
        with pytest.raises(InputError) as exc:
            slip_length_from_diffuse_fraction(bad)
        assert exc.value.parameter == "diffuse_fraction"


def test_the_diffuse_fraction_flag_and_its_help():
    run = lambda *a: subprocess.run([sys.executable, "-m", "grainflow.cli", *a],  # noqa: E731
                                    capture_output=True, text=True, timeout=120)
    common = ["solve", "--gamma", "0.1", "--delta", "0.01", "--free-space", "0.1", "--wall-restitution", "0.5",
              "--json", "--q", "0.8"]
    a, b = run(*common, "--diffuse-fraction", "0.5"), run(*common, "--slip-length", repr(0.8 * 1.5 / 1.0))
    assert a.returncode == 0 and b.returncode == 0, a.stderr
    assert json.loads(a.stdout)["pressure"] == json.loads(b.stdout)["pressure"]
    bad = run(*common, "--diffuse-fraction", "0")
    assert bad.returncode != 0 and "--diffuse-fraction" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1
    text = " ".join(run("solve", "--help").stdout.split())
    assert "c/d = q (2 - f)/(2 f)" in text and "q/f" not in text
    from grainflow.case import SCHEMA

    assert "q (2 - f)/(2 f)" in SCHEMA["wall"]["slip_length"][1]
