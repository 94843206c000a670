"""Every input gets an answer: one test per reproducer found at the edges, and the solver over its whole box.

Each case is either a correct result or an InputError/SolverError whose message is one
line naming the parameter (the CLI: exit status 2 or 1, that line, no traceback).
The property-based tests over random and adversarial inputs are in test_properties.py.
"""

import itertools
import math
import subprocess
import sys

import numpy as np
import pytest

import grainflow
from grainflow import ChannelProblem, InputError, SolverError, solve, solve_steady
from grainflow.cli import main
from grainflow.steady import fast, magnus

BASE = dict(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.69)
FLAGS = ["--gamma", "0.1", "--delta", "0.01", "--free-space", "0.1", "--wall-restitution", "0.69"]


def cli(argv, capsys):
    """Exit status, stdout and the stderr lines of ``grainflow argv`` run in this process."""
    code = main(argv)
    out, err = capsys.readouterr()
    return code, out, err.strip().splitlines()


def one_line_error(code, lines, want_code, *words):
    assert code == want_code, lines
    assert len(lines) == 1, lines
    assert "Traceback" not in lines[0] and "internal error" not in lines[0]
    for w in words:
        assert w in lines[0], (w, lines[0])


def all_finite(sol):
    """Every scalar and profile finite (the damping length is infinite exactly for elastic grains)."""
    for k, v in sol.scalars.items():
        if k == "damping_length" and sol.problem.gamma == 0:
            assert v == math.inf
        else:
            assert math.isfinite(v), (k, v)
    for k in ("thermal_velocity", "flow_velocity", "gap", "gap_over_diameter"):
        assert np.all(np.isfinite(getattr(sol, k))), k


# ---- the reproducers: problem parameters -------------------------------------------------------------
@pytest.mark.parametrize("change, name", [
    (dict(gamma=1e16), "gamma"), (dict(gamma=1e100), "gamma"), (dict(gamma=1e308), "gamma"), (dict(gamma=1e14), "gamma"),
    (dict(r=1e-308), "r"), (dict(delta=1e-300), "delta"), (dict(t=1e308, q=1e-308), "t"),
    (dict(gamma=True), "gamma"), (dict(wall_restitution=False), "wall_restitution"),
    (dict(gamma=np.bool_(True)), "gamma"), (dict(gamma="０.１"), "gamma"), (dict(delta="0x10"), "delta"),
    (dict(free_space=float("nan")), "free_space"), (dict(slip_length=2e6), "slip_length"),
])
def test_out_of_range_and_non_numbers_are_named(change, name):
    with pytest.raises(InputError, match=f"^{name} must be") as exc:
        ChannelProblem(**{**BASE, **change})
    assert "\n" not in str(exc.value)


def test_the_stated_ranges_are_the_enforced_ones(capsys):
    # the help states each range; a value just inside solves, just outside is refused
    for name, par in grainflow.problem.PARAMETERS.items():
        iv = par.interval
        inside = iv.hi if not iv.hi_open and math.isfinite(iv.hi) else (iv.lo if not iv.lo_open else None)
        if name == "wall_restitution":
            inside = 1.0
        if inside is not None:
            all_finite(solve_steady(ChannelProblem(**{**BASE, name: inside}), n_points=5))
        outside = iv.hi * 10 if math.isfinite(iv.hi) else None
        if outside is not None:
            with pytest.raises(InputError, match=name):
                ChannelProblem(**{**BASE, name: outside})
    with pytest.raises(SystemExit):
        main(["solve", "--help"])
    help_text = " ".join(capsys.readouterr().out.split())
    for name in ("gamma", "delta", "free_space", "t"):
        assert grainflow.problem.PARAMETERS[name].allowed in help_text, name


def test_thin_bands_where_the_plug_would_need_a_billion_nodes():
    # beta = gamma / (r delta^2) up to 1e19: the solve starts inside the deep plug
    for kw in (dict(gamma=1e3, delta=1e-6, r=1e-4), dict(gamma=1.0, delta=1e-6), dict(gamma=1e3, delta=0.01)):
        sol = solve(**{**BASE, **kw}, n_points=11)
        all_finite(sol)
        assert sol.mode.n_nodes < 5000 and sol.center_thermal_velocity == 0.0  # below 1e-326 of the maximum


def test_non_finite_outputs_cannot_arise_from_accepted_inputs():
    # t = 1e308, q = 1e-308 was accepted and gave P0 = inf; every corner of the box now solves to finite numbers
    vals = dict(gamma=[0, 1e-300, 1.0, 1e3], delta=[1e-6, 0.5, 0.999999], free_space=[1e-12, 0.999999],
                wall_restitution=[0, 1.0], t=[1e-4, 1e4], q=[1e-4, 1e4], r=[1e-4, 1e4], a=[1e-4, 1e4])
    from grainflow.problem import cross_parameter_status

    n = 0
    for combo in itertools.product(*vals.values()):
        kw = dict(zip(vals, combo))
        try:
            p = ChannelProblem(**kw)
        except InputError:
            # refused only by the two stated rules: no energy sink, or too little of one for double precision
            assert kw["gamma"] <= 1e-300 and cross_parameter_status(kw["gamma"], kw["delta"], kw["wall_restitution"],
                                                                    kw["r"], kw["a"]) in (6, 7), kw
            continue
        all_finite(solve_steady(p, n_points=5))
        n += 1
    assert n >= 590


# ---- the reproducers: numerics and calls -----------------------------------------------------------------
@pytest.mark.parametrize("call, name", [
    (lambda: solve(**BASE, wall_restitution_right=0.8, slip_lenght_right=3), "slip_lenght_right"),
    (lambda: solve(**BASE, stps_per_phase=4), "stps_per_phase"),
    (lambda: solve(**BASE, steps_per_phase=-1), "steps_per_phase"),
    (lambda: solve(**BASE, steps_per_phase=0), "steps_per_phase"),
    (lambda: solve(**BASE, steps_per_phase=float("nan")), "steps_per_phase"),
    (lambda: solve(**BASE, method="magnus", rtol=1e-9), "rtol"),
    (lambda: solve_steady(dict(BASE)), "problem"),
    (lambda: solve(**BASE).evaluate("a"), "y"),
    (lambda: solve(**BASE).evaluate([0.5, True]), "y"),
    (lambda: solve(**BASE, method=["fast"]), "method"),
    (lambda: solve(**BASE, n_points=10**10), "n_points"),
    (lambda: solve(**BASE, n_points=True), "n_points"),
    (lambda: solve(**BASE, plug_threshold=1.0), "plug_threshold"),
])
def test_bad_numerics_are_named(call, name):
    with pytest.raises(InputError, match=f"^{name} must be") as exc:
        call()
    assert "\n" not in str(exc.value)


def test_a_misspelt_option_gets_a_suggestion():
    with pytest.raises(InputError, match="did you mean slip_length_right"):
        solve(**BASE, wall_restitution_right=0.8, slip_lenght_right=3)


def test_numpy_scalars_are_numbers():
    sol = solve(**BASE, plug_threshold=np.float32(0.5), n_points=np.int64(21))
    assert sol.plug_threshold == 0.5 and sol.y.size == 21
    p = ChannelProblem(gamma=np.float32(0.1), delta=np.float64(0.01), free_space="0.1", wall_restitution=np.int8(0))
    assert p.wall_restitution == 0.0 and type(p.gamma) is float


# ---- the reproducers: accuracy at the edges -------------------------------------------------------------
def test_a_converged_unequal_wall_solution_is_kept():
    sol = solve(gamma=0.22747699427379084, delta=0.001445938035417333, free_space=0.450496594581485,
                wall_restitution=0.7373612567848812, t=0.3979113435590354, q=0.26409165083392633,
                r=0.12915113935859063, a=0.18700142538043457, wall_restitution_right=0.8718164205647545,
                a_right=0.7079295406874779, slip_length=0.1774353683423524, slip_length_right=0)
    all_finite(sol)
    assert sol.mode.info["residual"] < 1e-12 and sol.eigenvalue_error < 1e-8


def test_the_p0_only_path_is_the_full_solve():
    # it iterates exactly like the full solve: the same eigenvalue to the last bit, also where it was 3e-10 off
    p = ChannelProblem(gamma=0.345775, delta=0.00113143, free_space=0.720358, wall_restitution=0.998042,
                       t=0.107879, q=0.725056, r=0.142093, a=0.124081)
    full = solve_steady(p, n_points=3)
    assert fast.principal_eigenvalue(p.beta, p.wall_robin) == full.eigenvalue
    assert full.pressure == pytest.approx(0.106608670347, rel=5e-12)  # the full solve and an independent solver
    rng = np.random.default_rng(11)
    for _ in range(200):
        p = ChannelProblem(gamma=float(10 ** rng.uniform(-6, 2)), delta=float(10 ** rng.uniform(-5, -0.5)),
                           free_space=0.1, wall_restitution=float(rng.random()), r=float(10 ** rng.uniform(-1, 1)),
                           a=float(10 ** rng.uniform(-1, 1)))
        assert fast.principal_eigenvalue(p.beta, p.wall_robin) == fast.solve(p.beta, p.wall_robin).eigenvalue


def test_a_shallow_central_maximum_is_placed_off_the_centreline():
    sol = solve(gamma=1e-6, delta=0.1, free_space=0.1, wall_restitution=0.5)
    beta, mu = sol.problem.beta, sol.eigenvalue
    # phi = 1 + beta xi^2/2 - mu xi^4/12 + ...: the maximum sits at xi = sqrt(3 beta/mu) from the centre
    assert sol.max_thermal_velocity_position == pytest.approx(0.5 - math.sqrt(3 * beta / mu), abs=2e-6)
    y = np.linspace(0.49, 0.5, 100001)
    dense = sol.evaluate(y)["thermal_velocity"]
    assert sol.max_thermal_velocity >= dense.max() * (1 - 1e-15)
    assert abs(y[np.argmax(dense)] - sol.max_thermal_velocity_position) < 2e-7


# ---- the deep-plug start against independent solvers ----------------------------------------------------
def band_eigenvalue(beta, kappa):
    """mu of a thin band by shooting in the Airy variable with scipy (independent of grainflow's solver).

    With eta the distance from the wall, s = mu^(1/3) and z = s eta, the equation is
    phi'' = (z - z^2/s - e) phi, e = (mu - 4 beta)/(4 s^2), exact; phi decays into the plug and
    phi' = (kappa/s) phi at the wall. Brent's method on e, a fixed point in s.
    """
    from scipy.integrate import solve_ivp
    from scipy.optimize import brentq

    mu = 4 * beta
    for _ in range(8):
        s = mu ** (1 / 3)

        def wall_mismatch(e):
            z0 = e + 60 ** (2 / 3)  # the WKB phase from the turning point is 40
            sol = solve_ivp(lambda z, y: [y[1], (z - z * z / s - e) * y[0]], (z0, 0.0),
                            [1.0, -math.sqrt(z0 - z0 * z0 / s - e)], method="DOP853", rtol=1e-13, atol=1e-300)
            p, dp = sol.y[0, -1], sol.y[1, -1]
            return (dp - kappa / s * p) / math.hypot(p, dp)

        new = 4 * beta + 4 * s * s * brentq(wall_mismatch, 0.9, 2.45, xtol=1e-15, rtol=1e-15)
        if abs(new - mu) <= 1e-16 * mu:
            break
        mu = new
    return new


@pytest.mark.parametrize("beta, kappa", [(1e10, 0.0), (1e10, 40.0), (1e14, 1e4), (1e19, 0.0), (1e19, 5e5)])
def test_thin_band_eigenvalue_against_an_airy_shooting(beta, kappa):
    mu = fast.principal_eigenvalue(beta, kappa)
    ref = band_eigenvalue(beta, kappa)
    # the band lives on mu - 4 beta: compare that, to a few units in the last place of mu
    assert abs(mu - ref) <= max(2e-10 * (ref - 4 * beta), 4 * np.spacing(mu))


@pytest.mark.parametrize("gamma, delta", [(1e3, 0.01), (1.0, 1e-4), (1.0, 3e-5)])
def test_deep_plug_against_the_numpy_path_from_the_centre(gamma, delta):
    # beta 1e7 .. 1e9: the numpy path integrates the whole plug from the centre, the fast one starts inside it
    p = ChannelProblem(**{**BASE, "gamma": gamma, "delta": delta})
    a, b = solve_steady(p, n_points=21), solve_steady(p, method="magnus", n_points=21)
    assert a.mode.xi[1] > 0.1  # the fast path did start inside the plug
    assert a.pressure == pytest.approx(b.pressure, rel=1e-12)
    for k in ("mean_flow_velocity", "max_thermal_velocity", "wall_thermal_velocity", "shear_band_thickness",
              "plug_fraction", "shear_heating"):
        assert a.scalars[k] == pytest.approx(b.scalars[k], rel=1e-9), k


def test_deep_plug_unequal_walls_against_the_untruncated_formulation(monkeypatch):
    from grainflow.steady import asymmetric

    # slip 0.3: the slip heating exceeds the loss at the wall Y = 1 (a wall-heated band there). At 0.5
    # it exceeds it at both walls, and the untruncated reference (an amplitude ratio of e^(1e4) in its
    # third unknown) no longer converges; the truncated formulation does
    kw = dict(BASE, gamma=1.0, delta=1e-4, wall_restitution=0.3, wall_restitution_right=0.9, slip_length=0.3)
    a = solve(**kw, n_points=3)
    assert a.mode.info["truncated"]
    monkeypatch.setattr(asymmetric, "PLUG_MARGIN", 1e300)  # shoot from the zero-stress point through the plug
    b = solve(**kw, n_points=3)
    assert not b.mode.info["truncated"]
    for k in ("pressure", "zero_stress_position", "mean_flow_velocity", "wall_thermal_velocity",
              "wall_thermal_velocity_right", "wall_slip_velocity"):
        assert a.scalars[k] == pytest.approx(b.scalars[k], rel=1e-10), k


def test_magnus_states_its_limit_instead_of_running_for_minutes():
    with pytest.raises(InputError, match="method must be fast for this problem"):
        solve(**{**BASE, "gamma": 1.0, "delta": 1e-6}, method="magnus")
    assert magnus.MAX_NODES <= 1e5


# ---- the reproducers: case files ------------------------------------------------------------------------
@pytest.mark.parametrize("content, key", [
    (b"\xff\xfe\x00garbage\x00", "case"),
    ("[channel]\ngamma = 0.1 # caf\u00e9\n".encode("latin-1"), "case"),
    (b"", "case"),
    (b"# only a comment\n", "case"),
    (b"channel = 5\n", "channel"),
    (b"[numerics]\npoints = 100000000000\n", "numerics.points"),
    (b'[si]\nenabled = true\nchannel_width = "1e308 m"\n', "si.channel_width"),
    (b"[channel]\ngamma = 1e308\n", "channel.gamma"),
    (b"[channel]\ngamma = true\n", "channel.gamma"),
    (b'[channel]\ngamma = "\xef\xbc\x90.\xef\xbc\x91"\n', "channel.gamma"),
    (b"[wall]\nrestitution = [0.5, 0.6]\n[si]\nenabled = true\n", "wall.restitution"),
])
def test_case_files_at_the_edges(tmp_path, capsys, content, key):
    path = tmp_path / "case.toml"
    path.write_bytes(content)
    code, out, lines = cli(["run", str(path)], capsys)
    one_line_error(code, lines, 2, key)
    assert out == ""


def test_an_empty_case_is_refused_but_overrides_are_a_case(tmp_path, capsys):
    path = tmp_path / "empty.toml"
    path.write_text("")
    code, _, lines = cli(["run", str(path)], capsys)
    one_line_error(code, lines, 2, "empty", "grainflow init")
    code, out, _ = cli(["run", str(path), "channel.gamma=0.02"], capsys)
    assert code == 0 and "pressure" in out


# ---- the reproducers: the command line ------------------------------------------------------------------
def test_no_command_prints_the_commands_and_version(capsys):
    assert main([]) == 2
    err = capsys.readouterr().err
    for command in ("solve", "sweep", "map", "fit", "run", "init", "transient", "startup", "dem", "paper", "invert"):
        assert command in err
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"grainflow {grainflow.__version__}"


def test_dem_without_a_case_starts_nothing(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, lines = cli(["dem"], capsys)
    assert code == 2 and lines[0].startswith("usage: grainflow dem") and "give a case file" in lines[-1]
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("argv", [
    ["map", "--out", "{f}"], ["paper", "--out", "{f}"], ["startup", "--out", "{f}"],
    ["transient", *FLAGS, "--out", "{f}"], ["dem", "examples/dem/ci.toml", "--out", "{f}"],
    ["sweep", *FLAGS, "--out", "{d}"], ["sweep", *FLAGS, "--out", "{d}", "--overwrite"],
    ["sweep", *FLAGS, "--out", "{d}/x/y.nc"], ["solve", *FLAGS, "--csv", "{d}"],
])
def test_every_command_refuses_an_output_of_the_wrong_kind_alike(tmp_path, capsys, argv):
    (tmp_path / "afile").write_text("")
    (tmp_path / "adir").mkdir()
    argv = [a.format(f=tmp_path / "afile", d=tmp_path / "adir") for a in argv]
    code, out, lines = cli(argv, capsys)
    one_line_error(code, lines, 2, "must be")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir", "afile"]  # nothing left behind
    assert list((tmp_path / "adir").iterdir()) == []


def test_a_bad_worker_count_leaves_no_work_folder(tmp_path, capsys):
    out = tmp_path / "w.nc"
    code, _, lines = cli(["sweep", "--gamma", "0.1,0.2", *FLAGS[2:], "--out", str(out), "--workers", "0"], capsys)
    one_line_error(code, lines, 2, "--workers", "[1,")
    assert list(tmp_path.iterdir()) == []


def test_a_sweep_value_out_of_range_is_named_before_any_work(tmp_path, capsys):
    out = tmp_path / "s.nc"
    code, _, lines = cli(["sweep", "--gamma", "1e16,0.1", *FLAGS[2:], "--out", str(out), "--no-progress"], capsys)
    one_line_error(code, lines, 2, "--gamma", "[0, 1000]")
    assert list(tmp_path.iterdir()) == []


def test_two_sweeps_on_one_output_do_not_collide(tmp_path):
    # a slow sweep holds the work folder; a second one on the same output is refused at once, naming --out
    out = tmp_path / "s.nc"
    args = [sys.executable, "-m", "grainflow.cli", "sweep", "--gamma", "0.3:1:8", "--delta", "1e-3:3e-3:8:log",
            "--free-space", "0.1", "--wall-restitution", "0:0.9:8", "--wall-restitution-right", "0.5",
            "--chunk-size", "8", "--workers", "1", "--no-progress", "--out", str(out)]
    first = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    parts = tmp_path / "s.nc.parts"
    import time

    t0 = time.time()
    while not list(parts.glob("chunk_*.npz")) and time.time() - t0 < 120:
        time.sleep(0.01)
    second = subprocess.run(args, capture_output=True, text=True, timeout=120)
    assert first.poll() is None, "the first sweep finished too early to test the lock"
    lines = second.stderr.strip().splitlines()
    assert second.returncode == 2 and len(lines) == 1 and "--out" in lines[0] and "holds its work folder" in lines[0]
    assert first.wait(timeout=600) == 0, first.stderr.read()
    assert out.exists() and not parts.exists()


def test_a_descending_map_range_is_the_ascending_map(tmp_path, capsys):
    code, _, lines = cli(["map", "--gamma", "1:0:5", "--out", str(tmp_path / "m"), "--no-progress"], capsys)
    one_line_error(code, lines, 2, "--gamma", "positive")


def test_the_checkpoint_message_names_the_out_flag(tmp_path, capsys):
    out = tmp_path / "run"
    base = ["transient", *FLAGS, "--t-end", "0.05", "--animation", "none", "--no-progress", "--out", str(out)]
    assert cli(base, capsys)[0] == 0
    code, _, lines = cli([*base[:-2], "--gamma", "0.2", "--out", str(out)], capsys)
    one_line_error(code, lines, 2, "--out", "--overwrite")
    assert "transient_out" not in lines[0] and "transient.out" not in lines[0]
