"""`grainflow solve --closure NAME` and `[closure]` case files: the kinetic-theory channel through the CLI.

The command line and the case file build the same KineticProblem as the API, so every scalar equals
solve_kinetic's; keys and flags the chosen model does not use are refused in one line naming them.
Every solve here is a channel 20 grains wide (under a second each); main() runs in-process.
"""

import dataclasses
import json
import math

import pytest

from grainflow.case import SCHEMA, Case, init_text
from grainflow.cli import main
from grainflow.closures import (
    JohnsonJacksonFriction,
    LunSavage,
    Material,
    available,
    available_wall_laws,
    closure,
    wall_law,
)
from grainflow.closures.frictional import FRICTIONAL_MODELS
from grainflow.closures.radial import RADIAL_MODELS
from grainflow.steady.kinetic import KINETIC_SCALARS, KineticProblem, solve_kinetic

SI = ["--si", "--grain-diameter", "1 mm", "--channel-width", "2 cm", "--grain-density", "2500 kg/m^3",
      "--restitution", "0.9", "--wall-restitution", "0.9"]
GRAINS = Material(density=2500.0, diameter=1e-3, restitution=0.9)

CASES = {  # name -> (flags after `solve`, the same problem through the API)
    "lun-jj": (["--closure", "lun", *SI, "--solid-fraction", "0.35", "--wall-law", "johnson-jackson",
                "--specularity", "0.5"],
               lambda: KineticProblem(closure("lun"), GRAINS, 0.02, 0.35,
                                      wall_law("johnson-jackson", specularity=0.5, wall_restitution=0.9))),
    "garzo-dufty-disks-unequal-walls": (
        ["--closure", "garzo-dufty", "--dimension", "2", *SI, "--grain-density", "2.5 kg/m^2", "--solid-fraction",
         "0.4", "--specularity", "0.3", "--wall-law-right", "jenkins-louge", "--wall-friction-right", "0.3",
         "--wall-restitution-right", "0.8"],
        lambda: KineticProblem(closure("garzo-dufty", dimension=2), Material(2.5, 1e-3, 0.9), 0.02, 0.4,
                               wall_law("johnson-jackson", specularity=0.3, wall_restitution=0.9),
                               wall_law("jenkins-louge", wall_friction=0.3, wall_restitution=0.8))),
    "lun-savage-frictional": (
        ["--closure", "lun", "--radial", "lun-savage", "--max-packing", "0.63", "--frictional", "johnson-jackson",
         *SI, "--solid-fraction", "0.45"],
        lambda: KineticProblem(closure("lun", radial=LunSavage(0.63), frictional=JohnsonJacksonFriction()), GRAINS,
                               0.02, 0.45, wall_law("johnson-jackson", wall_restitution=0.9))),
    "haff-closure-hui-walls": (  # Haff's constants and slip apply to his closure
        ["--closure", "haff", *SI, "--solid-fraction", "0.4", "--t", "1.2", "--slip-length", "2"],
        lambda: KineticProblem(closure("haff", t=1.2), GRAINS, 0.02, 0.4,
                               wall_law("hui", wall_restitution=0.9, slip_length_grains=2.0))),
}


def _run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def _same(a, b):
    if b is None or not math.isfinite(b):
        return a is None or not math.isfinite(a)
    return a == pytest.approx(b, rel=1e-12, abs=0.0)


@pytest.fixture(scope="module")
def api():
    """The API's solution of each case (solved once)."""
    return {name: solve_kinetic(make()) for name, (_, make) in CASES.items()}


@pytest.mark.parametrize("name", list(CASES))
def test_cli_equals_the_api(name, api, capsys):
    flags, make = CASES[name]
    ref = api[name]
    code, out, err = _run(capsys, "solve", *flags, "--json")
    assert code == 0, err
    d = json.loads(out)
    assert d["parameters"] == make().to_dict() == ref.problem.to_dict()
    for key in KINETIC_SCALARS:
        assert _same(d[key], ref.scalars[key]), key
    assert d["warnings"] == list(ref.warnings)
    keep = ref.mesh.distinct()  # (a breakpoint of the mesh once)
    assert d["y"] == pytest.approx(list(ref.y[keep]), rel=1e-12, abs=0)
    assert d["flow_velocity"] == pytest.approx(list(ref.flow_velocity[keep]), rel=1e-12, abs=1e-15)


def test_summary_and_csv_are_the_solutions(api, capsys, tmp_path):
    flags, _ = CASES["lun-jj"]
    ref = api["lun-jj"]
    code, out, err = _run(capsys, "solve", *flags)
    assert code == 0, err
    assert out == ref.summary() + "\n"
    path = tmp_path / "k.csv"
    code, out, err = _run(capsys, "solve", *flags, "--csv", str(path))
    assert code == 0 and out == f"wrote {path}\n", err
    mine = tmp_path / "api.csv"
    ref.to_csv(mine)
    assert path.read_text() == mine.read_text()


def test_frictional_case_solves(api):
    s = api["lun-savage-frictional"]
    assert s.problem.closure.frictional.name == "johnson-jackson" and s.problem.closure.phi_max == 0.63
    assert s.budget_error < 1e-6 and s.scalars["weight"] == pytest.approx(1.0, rel=1e-9)


def _kinetic_text(tmp_path):
    """`grainflow init`'s text with the lun + Johnson-Jackson case of CASES filled in."""
    text = init_text()
    for old, new in (('# name = ...', 'name = "lun"'), ("# law = ...", 'law = "johnson-jackson"'),
                     ("# specularity = ...", "specularity = 0.5"), ("restitution = 0.69", "restitution = 0.9"),
                     ("enabled = false  # true: give the channel", "enabled = true  # true: give the channel"),
                     ('channel_width = "5 cm"', 'channel_width = "2 cm"'), ("solid_fraction = 0.47", "solid_fraction = 0.35")):
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / "kinetic.toml"
    path.write_text(text)
    return path


def test_case_file_round_trips_and_runs(api, capsys, tmp_path):
    path = _kinetic_text(tmp_path)
    case = Case.load(path)
    assert case.is_kinetic and case.kinetic_problem() == CASES["lun-jj"][1]()
    # an SI case's own max_packing is the g0's; closure.max_packing (--max-packing) wins over it
    assert Case.load(path, ["si.max_packing=0.6"]).kinetic_problem().closure.phi_max == 0.6
    assert Case.load(path, ["si.max_packing=0.6", "closure.max_packing=0.62"]).kinetic_problem().closure.phi_max == 0.62
    again = tmp_path / "again.toml"
    again.write_text(case.to_toml())
    assert "[closure]" in again.read_text()
    assert Case.load(again).values == case.values
    code, out, err = _run(capsys, "run", str(again), "output.format=json")
    assert code == 0, err
    d = json.loads(out)
    ref = api["lun-jj"]
    assert all(_same(d[k], ref.scalars[k]) for k in KINETIC_SCALARS)
    # the flags override the file as for Haff's model; --max-packing is the g0's with a closure
    code, out, err = _run(capsys, "solve", "--case", str(path), "--specularity", "0.5", "--json")
    assert code == 0 and json.loads(out)["pressure"] == d["pressure"], err


def test_invert_finds_the_mean_solid_fraction_of_the_api(capsys, tmp_path):
    from grainflow.inverse import mean_solid_fraction_for

    path = _kinetic_text(tmp_path)
    code, out, err = _run(capsys, "invert", "--case", str(path), "--target-mean-velocity", "3", "--bracket", "0.01,0.34",
                          "--json")
    assert code == 0, err
    d = json.loads(out)
    value, sol = mean_solid_fraction_for(CASES["lun-jj"][1](), mean_flow_velocity=3.0, bracket=(0.01, 0.34))
    assert d["solved_for"] == f"mean_solid_fraction = {value!r}"
    assert d["mean_flow_velocity"] == pytest.approx(3.0, rel=1e-9) and _same(d["pressure"], sol.pressure)
    err = _error(capsys, "invert", "--case", str(path), "--target-wall-velocity", "1")
    assert "--target-wall-velocity must be left out for a kinetic closure" in err


def test_init_documents_the_registries_and_stays_haff(capsys, tmp_path):
    path = tmp_path / "case.toml"
    assert _run(capsys, "init", str(path))[0] == 0
    text = path.read_text()
    for names in (available(), RADIAL_MODELS, FRICTIONAL_MODELS, available_wall_laws()):
        for name in names:
            assert name in text
    case = Case.load(path)
    assert not case.is_kinetic and all(v is None for v in case.values["closure"].values())
    assert all(case.values[s][k] == d for s, keys in SCHEMA.items() for k, (d, _) in keys.items())
    assert "[closure]" not in case.to_toml()  # Haff's cases are written as before


def _error(capsys, *argv):
    code, out, err = _run(capsys, *argv)
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1, err
    return err


@pytest.mark.parametrize("argv, words", [
    (["solve", "--closure", "garzo-duffy", *SI, "--solid-fraction", "0.3"],
     ["--closure must be one of lun, gidaspow", "did you mean garzo-dufty?"]),
    (["solve", "--closure", "lun", "--grain-diameter", "1 mm"], ["--si must be given", "--solid-fraction"]),
    (["solve", "--closure", "lun", *SI, "--solid-fraction", "0.3", "--t", "1.2"],
     ["--t must be left out for the lun closure", "only haff takes it"]),
    (["solve", "--closure", "lun", *SI, "--solid-fraction", "0.3", "--a", "2"], ["--a must be left out", "johnson-jackson"]),
    (["solve", "--closure", "lun", *SI, "--solid-fraction", "0.3", "--points", "11"], ["--points", "--intervals"]),
    (["solve", "--closure", "lun", *SI, "--free-space", "0.1"], ["--free-space must be left out", "solid_fraction"]),
    (["solve", "--closure", "lun", *SI, "--solid-fraction", "0.3", "--specularity", "2"],
     ["--specularity must be a real number in [0, 1]"]),
    (["solve", "--closure", "lun", *SI, "--solid-fraction", "0.3", "--intervals", "4"],
     ["--intervals must be an integer in [8, 1024]"]),
    (["solve", "--closure", "lun", *SI, "--solid-fraction", "0.3", "--wall-law", "hui"],
     ["--wall-law must be one of johnson-jackson, li-benyahia, jenkins-louge for the lun closure"]),
    (["solve", "--closure", "lun", *SI, "--solid-fraction", "0.3", "--friction-angle", "30"],
     ["--friction-angle must be left out", "--frictional"]),
    (["solve", "--closure", "gidaspow", *SI, "--solid-fraction", "0.3", "--alpha", "1"],
     ["--alpha must be left out for the gidaspow closure", "lun, extended"]),
    (["solve", "--gamma", "0.1", "--delta", "0.01", "--free-space", "0.1", "--wall-restitution", "0.7",
      "--specularity", "0.5"], ["--specularity must be left out for Haff's model", "--closure"]),
    (["transient", "--closure", "lun"], ["--closure must be left out", "the transient solver is Haff's model only"]),
    (["invert", "--closure", "lun", "--target-mean-velocity", "0.1"], ["--case must be given with --closure"]),
])
def test_bad_flags_are_one_line_naming_the_flag(capsys, argv, words):
    err = _error(capsys, *argv)
    assert err.startswith(f"grainflow {argv[0]}: error: ")
    for w in words:
        assert w in err, (w, err)


def test_bad_case_keys_name_the_key(capsys, tmp_path):
    path = _kinetic_text(tmp_path)
    err = _error(capsys, "run", str(path), "closure.radail=lun-savage")
    assert "closure.radail must be a key of [closure]" in err and "did you mean radial?" in err
    err = _error(capsys, "run", str(path), "wall.friction=0.3")
    assert "wall.friction must be left out for the lun closure" in err
    err = _error(capsys, "run", str(path), "si.enabled=false")
    assert "si.enabled must be true for the lun closure" in err
    err = _error(capsys, "run", str(path), "transient.enabled=true")
    assert "the transient solver is Haff's model only" in err
    for command in (["map", "--case"], ["transient", "--case"], ["dem"]):
        err = _error(capsys, *command, str(path))
        assert "closure.name = 'lun'" in err


def test_a_kinetic_sweep_runs_or_is_refused(capsys, tmp_path):
    path = _kinetic_text(tmp_path)
    out = tmp_path / "s.nc"
    argv = ["run", str(path), "si.solid_fraction=[0.3, 0.35]", f"output.path={out}", "--no-progress"]
    try:
        import grainflow.kinetic_sweep  # noqa: F401
    except ImportError:
        err = _error(capsys, *argv)
        assert "si.solid_fraction must be a single value (sweeps of kinetic closures: not yet)" in err
        return
    code, text, err = _run(capsys, *argv)
    assert code == 0 and text.startswith(f"wrote {out}: 2 points, 0 failed"), err
    base, axes, keys = Case.load(path, ["si.solid_fraction=[0.3, 0.35]"]).kinetic_sweep_inputs()
    assert dataclasses.replace(base, mean_solid_fraction=0.35) == CASES["lun-jj"][1]()
    assert axes == {"mean_solid_fraction": (0.3, 0.35)} and keys == {"mean_solid_fraction": "si.solid_fraction"}
