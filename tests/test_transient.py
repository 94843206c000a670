"""Transient solver (docs/model.md, Transient flow): manufactured solutions, steady limits, budget, stability, collapse."""

import math

import numpy as np
import pytest

from grainflow import ChannelProblem, solve
from grainflow.errors import InputError, SolverError
from grainflow.plots import PAPER_CASES
from grainflow.transient import (chebyshev_grid, discrete_steady_state, linear_stability, solve_transient,
                                 _development_time)

from mms import Manufactured

PAPER = [(name, c) for name, cs in PAPER_CASES.items() for c in cs]
# unequal walls and non-default constants: the manufactured solutions use every term
MMS_PROBLEM = ChannelProblem(gamma=0.1, delta=0.05, free_space=0.2, wall_restitution=0.8, wall_restitution_right=0.6,
                             t=1.2, q=0.8, r=1.1, a=0.9)


def test_chebyshev_grid_is_exact_for_polynomials():
    n = 12
    g = chebyshev_grid(n)
    c = np.random.default_rng(1).normal(size=n + 1)
    p = np.polynomial.Polynomial(c, domain=[0, 1], window=[0, 1])
    assert np.max(np.abs(g.d1 @ p(g.y) - p.deriv()(g.y))) < 1e-10
    assert np.max(np.abs(g.d2 @ p(g.y) - p.deriv(2)(g.y))) < 1e-8
    assert abs(g.weights @ p(g.y) - (p.integ()(1) - p.integ()(0))) < 1e-14
    assert g.y[0] == 0 and g.y[-1] == 1 and abs(g.y[n // 2] - 0.5) < 1e-15


def test_spatial_convergence_is_geometric_on_a_manufactured_solution():
    ms = Manufactured(MMS_PROBLEM, steady=True)
    errors = []
    ns = (8, 12, 16, 20, 24)
    for n in ns:
        g = chebyshev_grid(n)
        u, v = ms.exact(g.y, 0.0)
        y = discrete_steady_state(MMS_PROBLEM, n, guess=(u * 1.01 + 0.01, v * 1.02), source=ms.source(g.y, 0.0))
        errors.append(max(np.max(np.abs(y[: n + 1] - u)), np.max(np.abs(y[n + 1:] - np.log(v)))))
    errors = np.array(errors)
    # spectral: each 4 more points gain at least a factor 30 (measured 50-200), down to 1e-9
    assert np.all(errors[1:] < errors[:-1] / 30), errors
    assert errors[-1] < 1e-9
    rate = -np.polyfit(ns, np.log(errors), 1)[0]
    assert rate > 0.9  # error ~ exp(-rate n)


def test_temporal_order_two_on_a_manufactured_solution():
    ms = Manufactured(MMS_PROBLEM)
    n = 24  # spatial error ~1e-10, far below the temporal one
    g = chebyshev_grid(n)
    errs = []
    for dt in (0.05, 0.025, 0.0125):
        r = solve_transient(MMS_PROBLEM, 1.0, points=n, initial=lambda y: ms.exact(y, 0.0), fixed_dt=dt,
                            steady=False, source=lambda tau: ms.source(g.y, tau), stop_at_steady=False,
                            output_times=[0.0, 1.0])
        ue, ve = ms.exact(g.y, 1.0)
        errs.append([np.max(np.abs(r.final_flow_velocity - ue)), np.max(np.abs(np.log(r.final_thermal_velocity / ve)))])
    errs = np.array(errs)
    orders = np.log2(errs[:-1] / errs[1:])
    assert np.all((orders > 1.85) & (orders < 2.15)), orders


@pytest.mark.parametrize("name,case", PAPER, ids=[f"{n}-ew{c['wall_restitution']}" for n, c in PAPER])
def test_from_rest_reaches_the_steady_solver_state(name, case):
    p = ChannelProblem(**case)
    r = solve_transient(p, 1e3)
    assert r.outcome == "steady"
    for key in ("pressure", "center_flow_velocity", "mean_flow_velocity"):
        assert abs(r.comparison[key]) <= 1e-6, (key, r.comparison)
    # the grain content is exactly ΔH at every snapshot, and V stayed positive
    w = chebyshev_grid(len(r.y) - 1).weights
    pressure = np.interp(r.times, r.series["time"], r.series["pressure"])
    content = 3 * p.t * (r.thermal_velocity ** 2 @ w) / pressure
    assert np.max(np.abs(content / p.free_space - 1)) < 1e-13
    assert np.all(r.thermal_velocity > 0) and np.all(r.series["min_thermal_velocity"] > 0)
    assert 0 < r.development_time < r.outcome_time


def test_unequal_walls_with_slip_reach_the_two_wall_steady_state():
    p = ChannelProblem(gamma=0.1, delta=0.05, free_space=0.1, wall_restitution=0.8, wall_restitution_right=0.4,
                       slip_length=2.0, slip_length_right=0.5)
    r = solve_transient(p, 1e3)
    assert r.outcome == "steady"
    assert max(abs(v) for v in r.comparison.values()) <= 1e-6, r.comparison
    ev = r.steady.evaluate(r.y)
    assert np.max(np.abs(r.final_flow_velocity - ev["flow_velocity"])) < 1e-6 * np.max(ev["flow_velocity"])
    assert np.max(np.abs(r.final_thermal_velocity / ev["thermal_velocity"] - 1)) < 1e-6
    # slip: U(0) = c U'(0) held at every snapshot
    g = chebyshev_grid(len(r.y) - 1)
    c0 = p.slip_coefficient
    assert np.max(np.abs(r.flow_velocity[:, 0] - c0 * (r.flow_velocity @ g.d1[0]))) < 1e-10


def test_energy_budget_closes_at_second_order():
    p = ChannelProblem(gamma=0.1, delta=0.05, free_space=0.1, wall_restitution=0.62, slip_length=1.0)
    steady = solve(**p.to_dict())

    def start(y):  # smooth and consistent with the wall conditions (no initial layer)
        ev = steady.evaluate(y)
        return 1.2 * ev["flow_velocity"], ev["thermal_velocity"] * (1 + 0.2 * np.cos(2 * np.pi * y))

    res = []
    for dt in (0.02, 0.01, 0.005):
        r = solve_transient(p, 1.0, points=48, initial=start, fixed_dt=dt, stop_at_steady=False, steady=False,
                            output_times=[0.0, 1.0])
        s = r.series
        res.append(abs(s["budget_residual"][-1]))
        scale = abs(s["gravity_work"][-1]) + abs(s["dissipation"][-1]) + abs(s["wall_loss"][-1])
    res = np.array(res)
    orders = np.log2(res[:-1] / res[1:])
    assert np.all((orders > 1.85) & (orders < 2.15)), (res, orders)
    assert res[-1] < 1e-5 * scale
    assert s["slip_work"][-1] > 0 and s["wall_loss"][-1] > 0 and s["dissipation"][-1] > 0


def test_linear_spectrum_is_converged_and_stable_for_the_paper_cases():
    for _, case in PAPER[:2]:
        p = ChannelProblem(**case)
        a = linear_stability(p)
        b = linear_stability(p, a.points + 32)
        assert a.stable and a.growth_rate == 0
        assert abs(a.eigenvalues[0] - b.eigenvalues[0]) < 1e-6 * abs(b.eigenvalues[0])
        assert np.all(a.eigenvalues.real < 0)


def _distance(r, ys):
    m = len(r.y)
    return (np.max(np.abs(r.flow_velocity - ys[:m]), axis=1)
            + np.max(np.abs(np.log(r.thermal_velocity) - ys[m:]), axis=1))


def test_decay_along_the_least_stable_mode_is_its_eigenvalue():
    p = ChannelProblem(**PAPER_CASES["fig2"][0])  # least stable mode antisymmetric, λ ≈ −1.44
    st = linear_stability(p)
    assert st.parity[0] == -1 and abs(st.eigenvalues[0].imag) < 1e-12
    ys = discrete_steady_state(p, st.points)
    m = len(st.y)
    du = st.mode_flow_velocity.real
    dlnv = st.mode_thermal_velocity.real / np.exp(ys[m:])
    eps = 1e-3
    # a fixed step: the decay factor per step of SDIRK2 matches e^(λΔτ) to ~(λΔτ)³
    r = solve_transient(p, 8.0, points=st.points, initial=lambda y: (ys[:m] + eps * du, np.exp(ys[m:] + eps * dlnv)),
                        fixed_dt=0.01, stop_at_steady=False, output_times=np.linspace(0, 8, 17))
    d = _distance(r, ys)
    sel = (r.times >= 2) & (r.times <= 8)
    rate = -np.polyfit(r.times[sel], np.log(d[sel]), 1)[0]
    assert abs(rate / st.slowest_decay_rate - 1) < 0.01, (rate, st.slowest_decay_rate)


def test_late_decay_from_rest_is_the_slowest_symmetric_mode():
    # slowest symmetric mode real (λ ≈ −1.83), the next symmetric one at −3.46
    p = ChannelProblem(gamma=0.1, delta=0.02, free_space=0.1, wall_restitution=0.9)
    st = linear_stability(p)
    ys = discrete_steady_state(p, st.points)
    r = solve_transient(p, 14.0, points=st.points, fixed_dt=0.01, stop_at_steady=False,
                        output_times=np.linspace(0, 14, 57))
    d = _distance(r, ys)
    sel = (r.times >= 5) & (r.times <= 12)
    rate = -np.polyfit(r.times[sel], np.log(d[sel]), 1)[0]
    assert abs(rate / st.slowest_symmetric_decay_rate - 1) < 0.01, (rate, st.slowest_symmetric_decay_rate)


def test_frictionless_walls_fall_freely_and_collapse():
    p = ChannelProblem(gamma=0.1, delta=0.05, free_space=0.1, wall_restitution=0.69, slip_length=math.inf)
    with pytest.raises(SolverError, match="frictionless"):
        solve(**p.to_dict())
    r = solve_transient(p, 1e9, initial_thermal_velocity=0.3)
    assert r.outcome == "collapse" and r.steady is None
    assert 1e3 < r.outcome_time < 1e9
    s = r.series
    assert np.all(np.isfinite(s["mean_flow_velocity"])) and np.all(np.isfinite(r.thermal_velocity))
    # free fall: the mean velocity is exactly τ (nothing holds the grains)
    assert np.max(np.abs(s["mean_flow_velocity"] - s["time"])) < 1e-9 * s["time"][-1]
    assert s["max_thermal_velocity"][-1] < 1e-6 * 0.3 <= s["max_thermal_velocity"][-2]


def test_a_cold_start_heats_up_instead_of_collapsing():
    # shear heating ∝ V but dissipation and wall loss ∝ V³: a cold sheared channel warms up
    p = ChannelProblem(**PAPER_CASES["fig6"][0])
    r = solve_transient(p, 1e3, initial_thermal_velocity=1e-5)
    assert r.outcome == "steady" and max(abs(v) for v in r.comparison.values()) < 1e-6


def test_development_time_scales_exactly_as_sqrt_free_space():
    # U, V ∝ √ΔH and τ ∝ √ΔH leave the equations unchanged (docs/model.md); with steps
    # in the same ratio the discrete runs are similar too, to round-off
    base = dict(gamma=0.1, delta=0.05, wall_restitution=0.62)
    runs = [solve_transient(ChannelProblem(free_space=dh, **base), 4.0 * k, fixed_dt=0.01 * k, stop_at_steady=False,
                            output_times=[0.0])
            for dh, k in ((0.1, 1.0), (0.4, 2.0))]
    t1, t4 = (r.development_time for r in runs)
    assert 0.5 < t1 < 4.0
    assert abs(t4 / t1 - 2.0) < 1e-9, (t1, t4)
    q1, q4 = (r.series["mean_flow_velocity"] for r in runs)
    assert np.max(np.abs(q4 - 2.0 * q1)) < 1e-10


def test_development_time_of_a_known_record():
    t = np.linspace(0, 10, 11)
    q = 1 - np.exp(-t)  # within 1 % after ln 100 = 4.605
    dev = _development_time(t, q, 1.0)
    assert 4.0 < dev < 5.0  # linear interpolation of the crossing between 4 and 5
    assert math.isnan(_development_time(t, 0.5 * q, 1.0))


@pytest.mark.parametrize("kwargs,name", [
    (dict(points=7), "points"), (dict(points=600), "points"), (dict(t_end=-1.0), "t_end"),
    (dict(t_end=math.nan), "t_end"), (dict(rtol=0.0), "rtol"), (dict(fixed_dt=0.0), "fixed_dt"),
    (dict(output_times=[0.0, 2e3]), "output_times"), (dict(initial="hot"), "initial"),
    (dict(initial_thermal_velocity=-1.0), "initial_thermal_velocity"),
])
def test_bad_arguments_are_named(kwargs, name):
    p = ChannelProblem(**PAPER_CASES["fig6"][0])
    args = dict(t_end=1e3)
    args.update(kwargs)
    with pytest.raises(InputError) as exc:
        solve_transient(p, args.pop("t_end"), **args)
    assert exc.value.parameter == name


def test_startup_study_writes_the_figure_and_the_sqrt_free_space_law(tmp_path):
    import xarray as xr

    from grainflow.transient_output import startup_study

    paths = startup_study(tmp_path, base=dict(gamma=0.1, delta=0.05, free_space=0.1, wall_restitution=0.62),
                          values={"delta": (0.05, 0.1), "free_space": (0.1, 0.4)}, workers=2, progress=False)
    assert {p.name for p in paths} == {"startup.png", "startup.pdf", "startup.nc"}
    ds = xr.open_dataset(tmp_path / "startup.nc", engine="scipy")
    t = ds.development_time_vs_free_space.values
    assert abs(np.log(t[1] / t[0]) / np.log(4.0) - 0.5) < 0.01
    assert np.all(ds.max_relative_difference_vs_delta.values < 1e-6)


@pytest.mark.parametrize("wall_restitution", [0.25, 0.84, 0.95])
def test_every_mode_of_equal_walls_gets_a_parity_with_one_blas_thread(wall_restitution):
    """With equal walls every mode is symmetric or antisymmetric; one BLAS thread changes only the round-off.

    Fig. 3's channel at e_w = 0.84: the slowest symmetric mode decays at 0.98545 (an independent
    finite-volume solver of the transient equations and the late decay from rest agree), which a
    parity threshold of 1e-6 missed with one thread (its antisymmetric round-off is 1.2e-6).
    """
    from threadpoolctl import threadpool_limits

    p = ChannelProblem(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=wall_restitution)
    with threadpool_limits(limits=1):
        one = linear_stability(p)
    many = linear_stability(p)
    assert set(np.unique(one.parity)) <= {-1, 1}
    # the labels do not depend on the summation order; the eigenvalues agree to its round-off, which
    # the non-normal operator amplifies to about 1e-6 near adiabatic walls
    assert np.allclose(one.eigenvalues[:20], many.eigenvalues[:20], rtol=1e-5)
    assert np.array_equal(one.parity[:20], many.parity[:20])
    # the slowest mode is symmetric where it is the slowest symmetric one, and its U part is symmetric
    du = one.mode_flow_velocity
    sym_part = np.linalg.norm(du + du[::-1]) / np.linalg.norm(du)
    assert (one.parity[0] == 1) == (sym_part > 1.0)
    if wall_restitution == 0.84:
        assert one.slowest_symmetric_decay_rate == pytest.approx(0.98545, abs=2e-5)


def test_unequal_walls_have_no_parity():
    p = ChannelProblem(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.84, wall_restitution_right=0.5)
    st = linear_stability(p)
    assert np.all(st.parity == 0) and math.isnan(st.slowest_symmetric_decay_rate)
