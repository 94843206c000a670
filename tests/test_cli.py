"""The grainflow command: JSON contract, paper figures, and bad input (exit 2, one line)."""

import json
import subprocess
import sys

import numpy as np
import pytest

import grainflow

BASE = ["--gamma", "0.01", "--delta", "0.01", "--free-space", "0.1", "--wall-restitution", "0.66"]


def run(*args):
    return subprocess.run([sys.executable, "-m", "grainflow.cli", *args], capture_output=True, text=True, timeout=300)


def test_solve_json_matches_api():
    r = run("solve", *BASE, "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    api = grainflow.solve(gamma=0.01, delta=0.01, free_space=0.1, wall_restitution=0.66)
    for key in ("pressure", "wall_thermal_velocity", "center_thermal_velocity", "max_thermal_velocity",
                "center_flow_velocity", "mean_flow_velocity", "shear_band_thickness", "wall_gap", "center_gap"):
        assert d[key] == getattr(api, key)
    for key in ("y", "thermal_velocity", "flow_velocity", "gap"):
        np.testing.assert_array_equal(d[key], getattr(api, key))
    assert len(d["y"]) == 201 and d["y"][0] == 0 and d["y"][-1] == 1


def test_solve_summary_csv_and_constants(tmp_path):
    r = run("solve", *BASE, "--t", "1.2", "--q", "0.8", "--r", "1.1", "--a", "0.9")
    assert r.returncode == 0 and "pressure" in r.stdout
    api = grainflow.solve(gamma=0.01, delta=0.01, free_space=0.1, wall_restitution=0.66, t=1.2, q=0.8, r=1.1, a=0.9)
    assert f"{api.pressure:.10g}" in r.stdout
    out = tmp_path / "p.csv"
    r = run("solve", *BASE, "--csv", str(out))
    assert r.returncode == 0
    import csv

    rows = list(csv.DictReader(line for line in open(out) if not line.startswith("#")))
    assert len(rows) == 201 and all(float(r["thermal_velocity"]) > 0 for r in rows)
    assert float(rows[100]["flow_velocity"]) == pytest.approx(
        grainflow.solve(gamma=0.01, delta=0.01, free_space=0.1, wall_restitution=0.66).center_flow_velocity, rel=1e-15)


BAD = [
    (["--wall-restitution", "1.5"], "--wall-restitution"),
    (["--wall-restitution", "-0.1"], "--wall-restitution"),
    (["--delta", "0"], "--delta"),
    (["--delta", "-0.01"], "--delta"),
    (["--free-space", "0"], "--free-space"),
    (["--free-space", "-1"], "--free-space"),
    (["--gamma", "-0.1"], "--gamma"),
    (["--gamma", "abc"], "--gamma"),
    (["--gamma", "nan"], "--gamma"),
    (["--delta", "inf"], "--delta"),
    (["--t", "0"], "--t"),
    (["--q", "-1"], "--q"),
    (["--r", "x"], "--r"),
    (["--a", "0"], "--a"),
    (["--gamma", "0", "--wall-restitution", "1"], "--wall-restitution"),  # no energy sink: no steady state
    (["--points", "2"], "--points"),
    (["--method", "nope"], "--method"),
]


@pytest.mark.parametrize("override, flag", BAD)
def test_bad_input(override, flag):
    args = dict(zip(BASE[::2], BASE[1::2]))
    args.update(dict(zip(override[::2], override[1::2])))
    r = run("solve", *[x for kv in args.items() for x in kv], "--json")
    assert r.returncode == 2
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and flag in lines[0] and "must be" in lines[0]
    assert "Traceback" not in r.stderr and "nan" not in lines[0].split("got")[0]


def test_missing_argument_is_one_line():
    r = run("solve", "--gamma", "0.1")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "required" in r.stderr


def test_paper_figures(tmp_path):
    r = run("paper", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    for stem in ("fig2_dimple", "fig3_thermal_velocity", "fig4_flow_velocity", "fig5_density", "fig6_large_grains"):
        for ext in ("png", "pdf", "csv"):
            assert (tmp_path / f"{stem}.{ext}").stat().st_size > 0
    # the tables carry what the text describes
    import csv

    rows = {s: list(csv.DictReader(open(tmp_path / f"{s}.csv"))) for s in ("fig2_dimple", "fig3_thermal_velocity", "fig6_large_grains")}
    f2 = rows["fig2_dimple"][0]
    assert float(f2["center_thermal_velocity"]) < 0.5 * float(f2["max_thermal_velocity"])  # central dimple
    assert float(f2["plug_fraction"]) == 0
    assert all(float(r["plug_fraction"]) > 0.3 for r in rows["fig3_thermal_velocity"])  # plug at gamma = 0.1
    assert float(rows["fig6_large_grains"][0]["plug_fraction"]) == 0  # large grains: no plug


@pytest.mark.parametrize(("flags", "missing", "hint"), [
    (["--gamma", "0.01", "--delta", "0.01", "--free-space", "0.1"], "--wall-restitution", "required unless --si or --case"),
    (["--si", "--grain-diameter", "2 mm"], "--channel-width", "required with --si unless --case"),
])
def test_a_missing_parameter_names_the_right_alternative(flags, missing, hint):
    r = run("solve", *flags)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    line = r.stderr.strip().splitlines()[-1]
    assert missing in line and hint in line
