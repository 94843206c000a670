"""Property-based tests: random and adversarial values at every entry point.

The API (``grainflow.solve``), command-line flags (``grainflow solve``, ``sweep``, ``transient``),
case files (``grainflow run``) and sweep values (``SweepSpec``) all go through one validation
path. Whatever is thrown at them, the answer is a finite, validated result, or an
InputError/SolverError with a one-line message (CLI: exit status 2 or 1 and one line on
stderr): never a traceback, never a non-finite number, never exit 0 with a warning.
"""

import contextlib
import io
import json
import math
import os
import tempfile
import warnings

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import grainflow
from grainflow import InputError, SolverError
from grainflow.cli import main
from grainflow.problem import PARAMETERS, RIGHT_WALL

SETTINGS = dict(deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
                database=None)

# ---- values ----------------------------------------------------------------------------------------------
ODD_STRINGS = ["0.1", "1e-3", "\uff10.\uff11", "nan", "inf", "-inf", "0x10", "1_0", " 0.5 ", "", "1e309", "true",
               "1,2", "0:1:3", "1e-400", "-0", "٣", "0.1.2", "None", "[1]"]
ADVERSARIAL = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(min_value=-10.0, max_value=10.0),
    st.integers(min_value=-10**30, max_value=10**30),
    st.booleans(),
    st.sampled_from([np.bool_(True), np.float32(0.5), np.int64(3), np.float64(np.nan), 1 + 2j, None, [0.1], {"a": 1}]),
    st.sampled_from(ODD_STRINGS),
    st.text(max_size=8),
)


def in_range(name):
    """Values across the stated range of a parameter, log-uniform where it spans decades, ends included."""
    iv = PARAMETERS[RIGHT_WALL.get(name, name)].interval
    lo, hi = iv.lo, min(iv.hi, 1e6)
    ends = [v for v, open_ in ((iv.lo, iv.lo_open), (iv.hi, iv.hi_open)) if not open_ and math.isfinite(v)]
    if lo > 0:
        inner = st.floats(min_value=math.log10(lo), max_value=math.log10(hi)).map(lambda e: 10.0**e)
    else:
        inner = st.one_of(st.floats(min_value=lo, max_value=hi), st.floats(min_value=-12, max_value=math.log10(hi))
                          .map(lambda e: 10.0**e))
    inner = inner.filter(lambda v: v in iv)
    return st.one_of(inner, st.sampled_from(ends)) if ends else inner


def parameter(name):
    return st.one_of(in_range(name), in_range(name), in_range(name), ADVERSARIAL)


def assert_finite_solution(sol):
    for k, v in sol.scalars.items():
        if k == "damping_length" and sol.problem.gamma == 0:
            assert v == math.inf
        else:
            assert math.isfinite(v), (k, v)
    for k in ("y", "thermal_velocity", "flow_velocity", "gap", "gap_over_diameter"):
        assert np.all(np.isfinite(getattr(sol, k))), k
    json.loads(sol.to_json(), parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))


def assert_one_line(exc):
    text = str(exc)
    assert text and "\n" not in text and len(text) < 600, text


# ---- the API ---------------------------------------------------------------------------------------------
@settings(max_examples=300, **SETTINGS)
@given(data=st.data())
def test_api_solve(data):
    kw = {name: data.draw(parameter(name), label=name) for name in ("gamma", "delta", "free_space", "wall_restitution")}
    for name in ("t", "q", "r", "a", "slip_length", *RIGHT_WALL):
        if data.draw(st.booleans(), label=f"give {name}"):
            kw[name] = data.draw(parameter(name), label=name)
    numerics = data.draw(st.dictionaries(
        st.sampled_from(["n_points", "steps_per_phase", "plug_threshold", "method", "rtol", "stepsperphase"]),
        st.one_of(st.integers(min_value=-5, max_value=50), st.floats(min_value=0.001, max_value=0.99),
                  st.sampled_from(["fast", "magnus", "shooting", ["fast"]]), ADVERSARIAL), max_size=2), label="numerics")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            sol = grainflow.solve(**kw, **numerics)
        except (InputError, SolverError) as exc:
            assert_one_line(exc)
            if isinstance(exc, InputError):
                assert exc.parameter in {*kw, *numerics, "method"}, exc
            return
    assert_finite_solution(sol)
    e = sol.evaluate(np.linspace(0, 1, 7))
    assert all(np.all(np.isfinite(v)) for v in e.values())


@settings(max_examples=150, **SETTINGS)
@given(data=st.data())
def test_api_in_range_problems_always_solve(data):
    # inside the stated box (equal walls) a solution always exists, unless the cross-parameter rules say not
    kw = {name: data.draw(in_range(name), label=name) for name in ("gamma", "delta", "free_space", "wall_restitution",
                                                                      "t", "q", "r", "a", "slip_length")}
    try:
        problem = grainflow.ChannelProblem(**kw)
    except InputError as exc:  # elastic or all but elastic grains between (all but) adiabatic walls
        assert kw["gamma"] < 1e-280 and ("wall_restitution" in str(exc) or "gamma" in str(exc)), exc
        return
    assert_finite_solution(grainflow.solve_steady(problem, n_points=9))


# ---- the command line ------------------------------------------------------------------------------------
def run_cli(argv):
    """(exit status, stdout, stderr) of grainflow in this process, with every warning an error."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err), warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code
    return code, out.getvalue(), err.getvalue()


def assert_cli_answer(code, out, err):
    assert code in (0, 1, 2), (code, err)
    assert "Traceback" not in err and "internal error" not in err, err
    if code == 0:
        assert out.strip(), "exit 0 without output"
        assert "warning" not in err.lower(), err  # a warning is never a substitute for an error
    else:
        lines = err.strip().splitlines()
        assert len(lines) == 1, err
        assert out == "", out


def flag_value():
    return st.one_of(st.floats(allow_nan=True, allow_infinity=True).map(repr), st.sampled_from(ODD_STRINGS),
                     st.floats(min_value=1e-6, max_value=0.999).map(repr),
                     st.text(alphabet="0123456789.e-+:,log", min_size=1, max_size=10))


SOLVE_FLAGS = ["--gamma", "--delta", "--free-space", "--wall-restitution", "--t", "--q", "--r", "--a", "--slip-length",
               "--wall-restitution-right", "--a-right", "--slip-length-right", "--points", "--method",
               "--diffuse-fraction"]
GOOD = {"--gamma": "0.1", "--delta": "0.01", "--free-space": "0.1", "--wall-restitution": "0.69"}


@settings(max_examples=150, **SETTINGS)
@given(changes=st.dictionaries(st.sampled_from(SOLVE_FLAGS), flag_value(), min_size=1, max_size=3),
       fmt=st.sampled_from([[], ["--json"]]), drop=st.sampled_from([None, "--gamma", "--delta"]))
def test_cli_solve(changes, fmt, drop):
    flags = {**GOOD, **changes}
    flags.pop(drop, None)
    argv = ["solve", *[x for kv in flags.items() for x in kv], *fmt]
    code, out, err = run_cli(argv)
    assert_cli_answer(code, out, err)
    if code == 0 and fmt:
        d = json.loads(out, parse_constant=lambda c: (_ for _ in ()).throw(ValueError(c)))
        assert math.isfinite(d["pressure"])


@settings(max_examples=60, **SETTINGS)
@given(changes=st.dictionaries(st.sampled_from(["--gamma", "--delta", "--free-space", "--wall-restitution", "--t",
                                                "--slip-length", "--wall-restitution-right", "--chunk-size",
                                                "--plug-threshold", "--workers"]),
                               st.one_of(flag_value(), st.sampled_from(["0.01,0.1", "0.1:0.5:3", "1e-3:1:4:log",
                                                                        "0:1:3", "0.5,0.5", "1,0", "2"])),
                               min_size=1, max_size=3))
def test_cli_sweep(changes):
    with tempfile.TemporaryDirectory() as tmp:
        flags = {**GOOD, **changes, "--out": os.path.join(tmp, "s.nc")}
        code, out, err = run_cli(["sweep", *[x for kv in flags.items() for x in kv], "--no-progress"])
        assert_cli_answer(code, out, err)
        if code == 0:
            with grainflow.sweep.open_sweep(flags["--out"]) as ds:
                ok = ds["status"].values == 0
                assert np.all(np.isfinite(ds["pressure"].values[ok]))
        assert not os.path.exists(flags["--out"] + ".parts")  # finished, or refused before any work


@settings(max_examples=5, **SETTINGS)
@given(changes=st.dictionaries(st.sampled_from(["--t-end", "--rtol", "--points", "--initial", "--output-times",
                                                "--initial-thermal-velocity", "--animation", "--gamma"]),
                               flag_value(), min_size=1, max_size=2))
def test_cli_transient(changes):
    with tempfile.TemporaryDirectory() as tmp:
        flags = {**GOOD, "--t-end": "0.02", "--animation": "none", **changes, "--out": os.path.join(tmp, "run")}
        code, out, err = run_cli(["transient", *[x for kv in flags.items() for x in kv], "--no-progress"])
        assert_cli_answer(code, out, err)


# ---- case files ------------------------------------------------------------------------------------------
SECTIONS = {
    "channel": ["gamma", "delta", "free_space", "t", "q", "r", "gama"],
    "wall": ["restitution", "a", "slip_length"],
    "wall_right": ["restitution", "a", "slip_length"],
    "si": ["enabled", "grain_diameter", "channel_width", "grain_density", "restitution", "solid_fraction",
           "free_space", "max_packing", "gravity", "b"],
    "numerics": ["method", "points", "plug_threshold", "chunk_size"],
    "output": ["format", "path"],
    "chanel": ["gamma"],
}


def toml_value():
    scalars = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.floats(min_value=1e-4, max_value=0.99),
                        st.integers(min_value=-10**20, max_value=10**20), st.booleans(),
                        st.sampled_from(ODD_STRINGS + ["1 mm", "5 cm", "2500 kg/m^3", "1e308 m", "9.81 m/s^2", "json",
                                                       "csv", "summary", "fast", "magnus", "out.nc", "p.csv"]))
    return st.one_of(scalars, st.lists(st.floats(min_value=1e-3, max_value=0.9), min_size=1, max_size=3))


def toml_text(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, list):
        return "[" + ", ".join(toml_text(x) for x in v) + "]"
    return json.dumps(v)  # a TOML basic string


@st.composite
def case_text(draw):
    if draw(st.integers(0, 9)) == 0:  # now and then: bytes that are not a TOML file at all
        return draw(st.binary(max_size=40))
    lines = []
    for sec in draw(st.lists(st.sampled_from(list(SECTIONS)), unique=True, max_size=4)):
        lines.append(f"[{sec}]")
        for key in draw(st.lists(st.sampled_from(SECTIONS[sec]), unique=True, max_size=4)):
            lines.append(f"{key} = {toml_text(draw(toml_value()))}")
    if draw(st.booleans()):
        lines.append("[output]\npath = \"sweep.nc\"")  # a sweep case needs a NetCDF path
    return "\n".join(lines).encode()


@settings(max_examples=150, **SETTINGS)
@given(content=case_text(), overrides=st.lists(st.sampled_from(
    ["channel.gamma=0.2", "wall.restitution=2", "numerics.points=11", "x=1", "channel.delta=abc", "si.enabled=yes"]),
    max_size=2))
def test_case_files(content, overrides):
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "case.toml")
        with open(path, "wb") as fh:
            fh.write(content)
        cwd = os.getcwd()
        os.chdir(tmp)
        try:
            code, out, err = run_cli(["run", path, *overrides, "--no-progress"])
        finally:
            os.chdir(cwd)
        assert_cli_answer(code, out, err)


# ---- sweep values ----------------------------------------------------------------------------------------
@settings(max_examples=150, **SETTINGS)
@given(name=st.sampled_from(["gamma", "delta", "free_space", "wall_restitution", "t", "slip_length",
                             "wall_restitution_right", "a_right"]),
       spec=st.one_of(ADVERSARIAL, st.sampled_from(["0.01,0.1", "0.1:0.5:3", "1e-3:1:4:log", "0:1:3", "0.5,0.5",
                                                     "1:0.1:3:log", "1:2:0", "1:2:2.5", "1:2:3:cubic", ",", "0.1,,0.2"]),
                      st.lists(ADVERSARIAL, max_size=3)))
def test_sweep_values(name, spec):
    from grainflow.sweep import parse_values

    try:
        values = parse_values(name, spec)
    except InputError as exc:
        assert_one_line(exc)
        assert exc.parameter == name
        return
    iv = PARAMETERS[RIGHT_WALL.get(name, name)].interval
    assert values and all(type(v) is float and (v in iv) for v in values)
    assert len(set(values)) == len(values)
