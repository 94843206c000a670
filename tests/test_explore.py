"""grainflow explore without a browser: the state and its URL, the page's solve, messages, export, map, data, --plot.

The page's numbers are checked against the solvers called directly (``grainflow.solve``,
``grainflow.units.solve_si``) and against ``grainflow run`` of the exported case file in a
child process; the regime map against single solves classified by ``grainflow.maps.classify``.
"""

import json
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import grainflow
from grainflow.errors import InputError
from grainflow.explore.compute import MAP_DELTA, MAP_GAMMA, regime_map, solve_state, state_at_map_point
from grainflow.explore.state import CONTROLS, ExploreState
from grainflow.solution_plot import _band_from_right, profile_view, solution_figure

GRAINFLOW = [sys.executable, "-c", "import sys; from grainflow.cli import main; sys.exit(main(sys.argv[1:]))"]


def _run(args, **kw):
    return subprocess.run(GRAINFLOW + list(args), capture_output=True, text=True, timeout=300, **kw)


# ---- the state and its URL -------------------------------------------------------------------------
STATES = [
    ExploreState(),
    ExploreState(gamma=0.0123, delta=0.0456, free_space=0.2, wall_restitution=0.3, t=1.2, q=0.8, r=2.0, a=0.5),
    ExploreState(wall_restitution_right=0.84, slip_length=2.0, slip_length_right=0.5),
    ExploreState(units="si", grain_diameter=2.0, channel_width=50.0, restitution=0.9, solid_fraction=0.4),
    ExploreState(model="lun", specularity=0.3, solid_fraction=0.25),
    ExploreState(model="haff", wall_law="hui", slip_length=1.0, solid_fraction=0.3),
]


@pytest.mark.parametrize("state", STATES, ids=range(len(STATES)))
def test_the_url_query_gives_the_state_back(state):
    query = state.to_query()
    assert ExploreState.from_query(query) == state
    assert ExploreState.from_query("?" + query) == state
    # only what differs from the defaults is in the link
    differ = sum(getattr(state, k) != getattr(ExploreState(), k) for k in state.__dataclass_fields__)
    assert len([q for q in query.split("&") if q]) == differ


def test_a_bad_query_names_the_key_and_its_range():
    with pytest.raises(InputError, match="URL key 'gamm'"):
        ExploreState.from_query("gamm=0.1")
    with pytest.raises(InputError, match=r"wall_restitution must be a number in \[0, 1\]; got '1.5'"):
        ExploreState.from_query("wall_restitution=1.5")
    with pytest.raises(InputError, match="model must be one of haff-model, lun"):
        ExploreState.from_query("model=nonsense")
    for name, c in CONTROLS.items():  # every control refuses a value beyond what it may be
        hi = (c.allowed or (c.lo, c.hi))[1]
        with pytest.raises(InputError, match=name):
            ExploreState.from_query(f"{name}={hi * 2 + 1}")


def test_the_state_of_a_case_file_is_the_state():
    for state in STATES:
        back = ExploreState.from_case(state.case())
        assert back.case().values == state.case().values


# ---- the page's solve --------------------------------------------------------------------------------
def test_the_solve_is_grainflow_solve():
    state = STATES[2]
    out = solve_state(state)
    assert out.ok, out.message
    sol = grainflow.solve(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.69, wall_restitution_right=0.84,
                          slip_length=2.0, slip_length_right=0.5)
    view = out.view
    e = sol.evaluate(view.y)
    np.testing.assert_allclose(view.panels["U"], e["flow_velocity"], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(view.panels["V"], e["thermal_velocity"], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(view.panels["s/d"], e["gap"] / 0.01, rtol=1e-12, atol=1e-14)
    assert view.scalars["pressure"][0] == pytest.approx(sol.pressure, rel=1e-13)
    assert view.scalars["discharge"][0] == pytest.approx(sol.mean_flow_velocity, rel=1e-13)
    assert view.bands == ((0.0, sol.shear_band_thickness), (1.0 - sol.shear_band_thickness_right, 1.0))


def test_the_si_solve_is_solve_si():
    from grainflow.units import solve_si

    out = solve_state(STATES[3])
    assert out.ok, out.message
    ref = solve_si(grain_diameter="2 mm", channel_width="5 cm", grain_density="2500 kg/m^3", restitution=0.9,
                   wall_restitution=0.69, solid_fraction=0.4)
    assert out.view.scalars["pressure"][0] == pytest.approx(ref.solution.pressure, rel=1e-13)
    assert out.view.scalars["wall_pressure_si"][0] == pytest.approx(ref.wall_pressure.to("Pa").magnitude, rel=1e-13)


def test_a_plug_shows_as_the_solution_says():
    out = solve_state(ExploreState(gamma=0.1, delta=0.01, wall_restitution=0.69))
    sol = grainflow.solve(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.69)
    assert sol.plug_fraction > 0.3
    assert out.view.plug == pytest.approx(sol.plug_interval, abs=1e-15)
    assert any("binary-collision" in w for w in out.view.warnings)


def test_the_band_from_samples_is_the_solvers_band():
    # the kinetic view measures the band at Y = 1 from samples: on Haff's unequal walls it must agree with the
    # solver's own band to the sampling's accuracy (the grid spacing 1/200)
    sol = grainflow.solve(gamma=0.02, delta=0.02, free_space=0.05, wall_restitution=0.3, wall_restitution_right=0.84)
    y = np.linspace(0, 1, 2001)
    band = _band_from_right(y, sol.evaluate(y)["flow_velocity"])
    assert band == pytest.approx(sol.shear_band_thickness_right, abs=2e-4)


@pytest.mark.parametrize("state, text", [
    (ExploreState(gamma=0.0, wall_restitution=1.0), "elastic grains between adiabatic walls"),
    (ExploreState(gamma=0.0, wall_restitution=1 - 1e-15, delta=0.3), "double precision"),
    (ExploreState(model="lun", solid_fraction=0.62, channel_width=500.0), "no solution"),
], ids=["no-energy-sink", "beyond-double-precision", "kinetic-solver"])
def test_a_bad_channel_is_a_one_line_message(state, text):
    out = solve_state(state)
    assert not out.ok and out.view is None
    assert text in out.message and "\n" not in out.message and "Traceback" not in out.message
    assert out.message.startswith(("input: ", "no solution: "))


def test_the_latest_only_worker_drops_stale_requests():
    pytest.importorskip("panel")
    from grainflow.explore.app import LatestOnly

    gate, seen, done = threading.Event(), [], []
    finished = threading.Event()

    def work(x):
        seen.append(x)
        if x == 0:
            gate.wait(10)
        return x * x

    def on_done(x, result):
        done.append((x, result))
        if x == 9:
            finished.set()

    worker = LatestOnly(work, on_done, lambda cb: cb())
    for x in range(10):  # 0 runs and blocks; 1..8 are replaced by 9 before they start
        worker.submit(x)
    gate.set()
    assert finished.wait(10)
    assert seen == [0, 9] and done == [(0, 0), (9, 81)]
    assert worker.dropped == 8
    worker.shutdown()


@pytest.mark.parametrize("stale_every, delivered", [(None, ["a", "b", "c"]), (30.0, ["a", "c"]), (0.0, ["a", "b", "c"])])
def test_the_latest_only_worker_delivers_a_stale_result_only_after_a_pause(stale_every, delivered):
    pytest.importorskip("panel")
    from grainflow.explore.app import LatestOnly

    gate, done, events = threading.Event(), [], {k: threading.Event() for k in "abc"}

    def work(x):
        if x == "b":
            gate.wait(10)
        return x

    def on_done(x, result):
        done.append(result)
        events[x].set()

    worker = LatestOnly(work, on_done, lambda cb: cb(), stale_every=stale_every)
    worker.submit("a")
    assert events["a"].wait(10)  # delivered: nothing newer
    worker.submit("b")  # runs, blocked
    worker.submit("c")  # waits; "b" is stale when it ends, and "a" was delivered just now
    gate.set()
    assert events["c"].wait(10)
    assert done == delivered
    assert worker.stale_dropped == 3 - len(delivered)
    worker.shutdown()


def test_the_latest_only_worker_hands_a_quick_result_to_a_waiting_submitter_once():
    pytest.importorskip("panel")
    from grainflow.explore.app import LatestOnly

    gate, done, scheduled = threading.Event(), [], []

    def work(x):
        if x == "slow":
            gate.wait(10)
        return x.upper()

    worker = LatestOnly(work, lambda x, r: done.append((x, r, threading.current_thread().name)),
                        lambda cb: scheduled.append(cb))
    assert worker.submit("quick", wait=5.0) is True  # ended in time: delivered here, on this thread
    assert done == [("quick", "QUICK", threading.current_thread().name)] and scheduled == []
    t0 = time.perf_counter()
    assert worker.submit("slow", wait=0.05) is False  # not in time: the caller is back after the wait
    assert time.perf_counter() - t0 < 2.0
    gate.set()
    for _ in range(200):
        if scheduled:
            break
        time.sleep(0.01)
    assert len(scheduled) == 1  # delivered as usual, once
    scheduled[0]()
    assert [d[:2] for d in done] == [("quick", "QUICK"), ("slow", "SLOW")]
    worker.shutdown()


def test_a_warm_started_kinetic_solve_is_the_cold_one():
    """The page starts a kinetic solve from its last solution: the same numbers as a cold solve (to Newton's
    tolerance), and a start refined beyond the case's points is not used (its mesh would change the numbers)."""
    base = ExploreState.from_query("model=lun&solid_fraction=0.3")
    start = solve_state(base)
    assert start.ok, start.message
    for phi in (0.31, 0.35):
        state = base.replace(solid_fraction=phi)
        cold, warm = solve_state(state), solve_state(state, start=start.solution)
        assert cold.ok and warm.ok
        assert warm.solution.pressure == pytest.approx(cold.solution.pressure, rel=1e-9)
        np.testing.assert_allclose(warm.solution.flow_velocity, cold.solution.flow_velocity, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(warm.solution.solid_fraction, cold.solution.solid_fraction, rtol=1e-9)
    from grainflow.explore.compute import _warm_start_applies

    case = base.replace(solid_fraction=0.31).case()
    assert _warm_start_applies(case, start.solution)
    from grainflow.steady.kinetic import solve_kinetic

    finer = solve_kinetic(base.case().kinetic_problem(), n_points=2 * case.kinetic_intervals)
    assert not _warm_start_applies(case, finer)
    assert not _warm_start_applies(ExploreState().case(), start.solution)  # Haff's model: no kinetic start


# ---- export: the case file re-runs to the same numbers ------------------------------------------------------
@pytest.mark.parametrize("state", [STATES[2], STATES[3], STATES[4]], ids=["unequal-walls", "si", "kinetic"])
def test_the_exported_case_file_reruns_to_the_same_numbers(tmp_path, state):
    out = solve_state(state)
    assert out.ok, out.message
    path = tmp_path / "case.toml"
    path.write_text(state.case_text())
    p = _run(["run", str(path), "output.format=json"])
    assert p.returncode == 0, p.stderr
    ran = json.loads(p.stdout)
    key = "wall_pressure" if state.si and not state.is_kinetic else "pressure"
    page = out.view.scalars["wall_pressure_si" if key == "wall_pressure" else "pressure"][0]
    assert ran[key] == pytest.approx(page, rel=1e-12)


# ---- the regime map ----------------------------------------------------------------------------------------
def test_the_map_is_the_classification_of_single_solves():
    from grainflow.maps import classify

    state = ExploreState(free_space=0.15, wall_restitution=0.5)
    m = regime_map(state, n=8)
    for i in (0, 3, 7):
        for j in (0, 4, 7):
            sol = grainflow.solve(gamma=m.gamma[j], delta=m.delta[i], free_space=0.15, wall_restitution=0.5)
            want = classify(sol.mean_flow_velocity, sol.center_flow_velocity, sol.plug_fraction)
            assert m.codes[i, j] == want, (m.gamma[j], m.delta[i])
    assert {0, 2} <= set(np.unique(m.codes))  # the map spans rounded and plug flows


def test_a_map_point_sets_the_channel():
    s = state_at_map_point(ExploreState(), 0.0314, 0.00271)
    assert (s.gamma, s.delta) == (0.0314, 0.00271)
    si = state_at_map_point(ExploreState(units="si", grain_diameter=2.0), 0.19, 0.04)
    p = si.case().problem()
    assert p.gamma == pytest.approx(0.19, rel=1e-5) and p.delta == pytest.approx(0.04, rel=1e-4)
    far = state_at_map_point(ExploreState(), 1e9, 1e-9)  # clicks beyond the axes stay on them
    assert (far.gamma, far.delta) == (MAP_GAMMA[1], MAP_DELTA[0])


# ---- data ------------------------------------------------------------------------------------------------
def test_a_profile_file_is_read_as_grainflow_fit_reads_it(tmp_path):
    from grainflow.explore.data import fit_data, load_data

    sol = grainflow.solve(gamma=0.02, delta=0.02, free_space=0.12, wall_restitution=0.5, q=1.3, r=0.8)
    path = tmp_path / "run" / "profiles.csv"
    path.parent.mkdir()
    sol.to_csv(path)
    loaded = load_data(path.parent, ExploreState())  # a run folder: its profiles.csv
    assert loaded.recorded and loaded.start.gamma == 0.02 and loaded.start.q == 1.3
    np.testing.assert_allclose(loaded.data.values["flow_velocity"], sol.flow_velocity, rtol=1e-15)
    start = loaded.start
    # a fit from a moved start finds the constants the file was made with
    from dataclasses import replace

    loaded = replace(loaded, start=replace(start, q=1.0, r=1.0))
    fit = fit_data(loaded, "q,r")
    assert fit.values["q"] == pytest.approx(1.3, rel=1e-6) and fit.values["r"] == pytest.approx(0.8, rel=1e-6)


def test_a_file_without_a_channel_is_compared_with_the_pages(tmp_path):
    from grainflow.explore.data import load_data

    path = tmp_path / "exp.csv"
    path.write_text("y,flow_velocity\n0.1,0.5\n0.5,1.0\n0.9,0.5\n")
    state = ExploreState(gamma=0.05)
    loaded = load_data(path, state)
    assert not loaded.recorded and loaded.start.gamma == 0.05
    with pytest.raises(InputError, match="no profiles.csv"):
        load_data(tmp_path, state)


# ---- the figure: grainflow solve --plot ---------------------------------------------------------------------
def test_the_figure_draws_the_solution():
    from grainflow.style import figure_style

    sol = grainflow.solve(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.69)
    with figure_style():
        fig = solution_figure(sol)
    axes = fig.axes
    assert len(axes) == 3
    e = sol.evaluate(np.linspace(0, 1, 201))
    for ax, name in zip(axes, ("flow_velocity", "thermal_velocity", "gap")):
        line = ax.get_lines()[0]
        want = e[name] / (0.01 if name == "gap" else 1.0)
        np.testing.assert_allclose(line.get_ydata(), want, rtol=1e-12, atol=1e-15)
        assert ax.get_xlabel() and ax.get_ylabel()  # every axis labelled


def test_solve_plot_writes_a_figure_for_haff_and_a_kinetic_closure(tmp_path):
    p = _run(["solve", "--gamma", "0.1", "--delta", "0.01", "--free-space", "0.1", "--wall-restitution", "0.69",
              "--plot", str(tmp_path / "haff.png")])
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "haff.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    p = _run(["solve", "--si", "--grain-diameter", "1 mm", "--channel-width", "5 cm", "--grain-density",
              "2500 kg/m^3", "--restitution", "0.9", "--wall-restitution", "0.69", "--solid-fraction", "0.3",
              "--closure", "lun", "--plot", str(tmp_path / "lun.pdf")])
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "lun.pdf").read_bytes()[:5] == b"%PDF-"
    p = _run(["solve", "--gamma", "0.1", "--delta", "0.01", "--free-space", "0.1", "--wall-restitution", "0.69",
              "--plot", str(tmp_path / "x.txt")])
    assert p.returncode == 2 and p.stderr.strip().count("\n") == 0
    assert "--plot must be a .png, .pdf or .svg file" in p.stderr and not (tmp_path / "x.txt").exists()


def test_the_kinetic_view_is_the_kinetic_solution():
    out = solve_state(STATES[4])
    assert out.ok, out.message
    sol = out.solution
    view = profile_view(sol)
    np.testing.assert_allclose(view.panels["phi"], sol.evaluate(view.y, "solid_fraction"), rtol=1e-12)
    assert view.scalars["pressure"][0] == sol.pressure
    assert view.bands[0] == (0.0, sol.shear_band_thickness)


# ---- without Panel -----------------------------------------------------------------------------------------
def test_explore_without_panel_says_how_to_install_it():
    code = ("import sys\nsys.modules['panel'] = None\nfrom grainflow.cli import main\n"
            "sys.exit(main(['explore', '--no-browser']))\n")
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 2
    err = p.stderr.strip()
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert err == 'grainflow explore: error: Panel is not installed; install it with: pip install "grainflow[explore]"'
    assert time.perf_counter() - t0 < 120


def test_import_grainflow_does_not_import_panel():
    code = ("import sys, grainflow, grainflow.explore, grainflow.cli; "
            "print('panel' in sys.modules, 'bokeh' in sys.modules)")
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.stdout.split() == ["False", "False"], p.stderr


def test_explore_refuses_a_bad_port_or_case_before_it_serves(tmp_path):
    pytest.importorskip("panel")
    p = _run(["explore", "--no-browser", "--port", "70000"])
    assert p.returncode == 2 and p.stderr.strip() == ("grainflow explore: error: --port must be an integer in "
                                                      "[0, 65535]; got '70000'")
    bad = tmp_path / "sweep.toml"
    bad.write_text('[channel]\ngamma = "0.01:0.1:3"\n')
    p = _run(["explore", "--no-browser", "--case", str(bad)])
    assert p.returncode == 2 and len(p.stderr.strip().splitlines()) == 1 and "a single channel" in p.stderr
    p = _run(["explore", "--no-browser", "--case", str(tmp_path / "missing.toml")])
    assert p.returncode == 2 and "readable TOML case file" in p.stderr


def test_the_first_state_is_the_links_else_the_case_files():
    pytest.importorskip("panel")
    from grainflow.explore.app import start_state

    assert start_state({"gamma": [b"0.02"]}) == (ExploreState(gamma=0.02), None)
    state, message = start_state({"gamma": [b"-1"]})
    assert state == ExploreState() and message.startswith("input: gamma must be a number in [0, 1000]")


# ---- the page's logic without a browser (no document: callbacks run at once) ----------------------------------
@pytest.fixture
def explorer():
    pytest.importorskip("panel")
    from grainflow.explore.app import Explorer

    ex = Explorer()
    yield ex
    ex.shutdown()


def test_a_typed_value_is_solved_and_exported(explorer, tmp_path):
    from grainflow.fitting import read_profiles

    explorer.controls["gamma"].field.value = "0.03"  # as typed in the field
    assert explorer.state.gamma == 0.03 and explorer.outcome.ok
    sol = grainflow.solve(gamma=0.03, delta=0.01, free_space=0.1, wall_restitution=0.69)
    assert explorer.scalars.data["value"][0] == pytest.approx(sol.pressure, rel=1e-13)
    assert explorer.controls["gamma"].slider.value == pytest.approx(np.log10(0.03))  # the slider follows
    csv = tmp_path / "p.csv"
    csv.write_bytes(explorer.downloads[1].callback().getvalue())
    table = read_profiles(csv)
    np.testing.assert_allclose(table.data().values["flow_velocity"], sol.flow_velocity, rtol=1e-15)
    assert explorer.downloads[2].callback().getvalue()[:8] == b"\x89PNG\r\n\x1a\n"
    assert explorer.downloads[3].callback().getvalue()[:5] == b"%PDF-"
    case = tmp_path / "case.toml"
    case.write_bytes(explorer.downloads[0].callback().getvalue())
    assert ExploreState.from_case(__import__("grainflow.case", fromlist=["Case"]).Case.load(case)) == explorer.state


def test_a_bad_value_is_a_message_and_the_exports_that_need_a_solution_wait(explorer):
    explorer.controls["gamma"].field.value = "0"
    explorer.controls["wall_restitution"].field.value = "1"
    assert not explorer.outcome.ok and explorer.error.visible
    assert "elastic grains between adiabatic walls" in explorer.error.object
    assert all(b.disabled for b in explorer.downloads[1:]) and not explorer.downloads[0].disabled
    assert explorer.downloads[1].callback().getvalue() == b""  # a click anyway: an empty file and the message
    assert "a solved channel" in explorer.error.object
    explorer.controls["wall_restitution"].field.value = "0.5"
    assert explorer.outcome.ok and not explorer.error.visible and not explorer.downloads[1].disabled
    explorer.controls["delta"].field.value = "big"
    assert explorer.error.visible and "delta must be a number" in explorer.error.object
    assert explorer.state.delta == 0.01  # the page keeps its channel


def test_the_unequal_walls_switch_and_the_model_choice(explorer):
    explorer.unequal.value = True
    explorer.controls["wall_restitution_right"].field.value = "0.3"
    assert explorer.state.wall_restitution_right == 0.3 and explorer.outcome.ok
    sol = grainflow.solve(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.69, wall_restitution_right=0.3)
    assert explorer.outcome.view.bands[1][0] == pytest.approx(1 - sol.shear_band_thickness_right, rel=1e-13)
    explorer.unequal.value = False
    assert explorer.state.wall_restitution_right is None
    explorer.layout()
    assert explorer.group_dimensionless.visible and not explorer.group_si.visible
    explorer.units.value = "si"
    assert explorer.state.si and explorer.group_si.visible and not explorer.group_dimensionless.visible
    explorer.model.value = "lun"  # a kinetic closure: its wall law; Haff's constants and the map go
    assert explorer.state.is_kinetic and explorer.wall_law.visible and not explorer.group_constants.visible
    assert not explorer.map_figure.visible
