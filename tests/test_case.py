"""Case files: init, run, overrides, unknown keys, and the same answers as the other entry points."""

import json
import subprocess
import sys

import pytest

import grainflow
from grainflow import InputError
from grainflow.case import SCHEMA, Case, init_text


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "grainflow.cli", *args], capture_output=True, text=True,
                          timeout=300, cwd=cwd)


def test_init_file_is_the_schema_and_runs(tmp_path):
    path = tmp_path / "case.toml"
    assert _cli("init", str(path)).returncode == 0
    case = Case.load(path)
    for sec, keys in SCHEMA.items():
        for key, (default, _) in keys.items():
            assert case.values[sec][key] == default
    p = _cli("run", str(path), "output.format=json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    ref = grainflow.solve(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.69)
    # the same solve; another process may sum in another order (threads), so equal to round-off
    assert d["pressure"] == pytest.approx(ref.pressure, rel=1e-13, abs=0)
    assert d["plug_fraction"] == pytest.approx(ref.plug_fraction, rel=1e-13, abs=0)
    assert _cli("init", str(path)).returncode == 2  # no silent overwrite


def test_overrides_beat_the_file_and_keep_types(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text('[channel]\ngamma = 0.05\n[wall]\nrestitution = 0.5\n[numerics]\npoints = 11\n')
    case = Case.load(path, ["channel.gamma=0.2", "wall_right.restitution=0.9", "wall.slip_length=1.5",
                            "output.format=json", "si.enabled=false"])
    v = case.values
    assert v["channel"]["gamma"] == 0.2 and v["wall"]["restitution"] == 0.5 and v["numerics"]["points"] == 11
    assert v["output"]["format"] == "json" and v["si"]["enabled"] is False
    sol = case.run()
    ref = grainflow.solve(gamma=0.2, delta=0.01, free_space=0.1, wall_restitution=0.5, wall_restitution_right=0.9,
                          slip_length=1.5, n_points=11)
    assert sol.pressure == ref.pressure and sol.zero_stress_position == ref.zero_stress_position
    # a case written out reads back to the same values
    again = tmp_path / "again.toml"
    again.write_text(case.to_toml())
    assert Case.load(again).values == case.values


@pytest.mark.parametrize("text, overrides, key", [
    ("[chanel]\ngamma = 0.1\n", [], "chanel"),
    ("[channel]\ngama = 0.1\n", [], "channel.gama"),
    ("", ["wall.e=0.3"], "wall.e"),
    ("", ["wall.restitution=1.5"], "wall.restitution"),
    ("", ["channel.delta=2"], "channel.delta"),
    ("", ["numerics.points=2.5"], "numerics.points"),
    ("", ["si.enabled=true", "si.grain_diameter=1"], "si.grain_diameter"),
    ("", ["output.format=xml"], "output.format"),
    ("[channel]\ngamma = \n", [], "case"),
    ("", ["gamma=0.1"], "override"),
])
def test_bad_cases_name_the_key(tmp_path, text, overrides, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(InputError, match=key.replace(".", r"\.")):
        Case.load(path, overrides).run()
    p = _cli("run", str(path), *overrides)
    assert p.returncode == 2 and key in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_si_case_equals_the_si_api(tmp_path):
    from grainflow.units import solve_si

    path = tmp_path / "si.toml"
    path.write_text(init_text())
    res = Case.load(path, ["si.enabled=true", "wall.restitution=0.7"]).run()
    ref = solve_si(grain_diameter="1 mm", channel_width="5 cm", grain_density="2500 kg/m^3", restitution=0.9,
                   wall_restitution=0.7, solid_fraction=0.47)
    assert res.wall_pressure == ref.wall_pressure and res.discharge_per_depth == ref.discharge_per_depth


def test_sweep_case_writes_the_same_file_as_grainflow_sweep(tmp_path):
    path = tmp_path / "sw.toml"
    path.write_text('[channel]\ngamma = "1e-3:1:6:log"\ndelta = [0.005, 0.02]\n[wall]\nrestitution = 0.5\n'
                    f'[output]\npath = "{tmp_path / "a.nc"}"\n')
    assert _cli("run", str(path), "--no-progress").returncode == 0
    p = _cli("sweep", "--gamma", "1e-3:1:6:log", "--delta", "0.005,0.02", "--free-space", "0.1",
             "--wall-restitution", "0.5", "--out", str(tmp_path / "b.nc"), "--no-progress")
    assert p.returncode == 0, p.stderr
    assert (tmp_path / "a.nc").read_bytes() == (tmp_path / "b.nc").read_bytes()


def test_solve_and_sweep_commands_take_the_same_case(tmp_path):
    # the flags are overrides of a case: --case FILE plus flags equals the file with those keys changed,
    # and flags left out do not clobber the file's values
    path = tmp_path / "c.toml"
    path.write_text('[channel]\ngamma = 0.05\nt = 1.3\n[wall]\nrestitution = 0.4\n[numerics]\npoints = 11\n')
    p = _cli("solve", "--case", str(path), "--wall-restitution", "0.6", "--json")
    assert p.returncode == 0, p.stderr
    d = json.loads(p.stdout)
    ref = Case.load(path, ["wall.restitution=0.6"]).run()
    assert d["pressure"] == ref.pressure and len(d["y"]) == 11 and d["parameters"]["t"] == 1.3
    p = _cli("sweep", "--case", str(path), "--gamma", "0.01,0.1", "--out", str(tmp_path / "s.nc"), "--no-progress")
    assert p.returncode == 0, p.stderr
    from grainflow.sweep import open_sweep

    with open_sweep(tmp_path / "s.nc") as ds:
        assert list(ds["gamma"].values) == [0.01, 0.1] and float(ds["t"]) == 1.3
        assert float(ds["wall_restitution"]) == 0.4
    # errors still name the flag that was typed
    p = _cli("solve", "--case", str(path), "--delta", "3")
    assert p.returncode == 2 and "--delta" in p.stderr and "channel.delta" not in p.stderr
