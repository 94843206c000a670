"""`grainflow fit --closure NAME` and `grainflow dem` with `[dem] closures`: the kinetic-theory closures on the command line.

The fit: profiles of a kinetic solution with known constants, written in the fit's CSV format, are fitted from
other start values and give the constants back to 1e-6 (without noise only the solver's and the optimiser's errors
are left); the channel comes from the flags, or from what a grainflow dem file records. The DEM: a made-up steady
run (no LAMMPS) is analysed as `grainflow dem` does it, with the kinetic rows written beside Haff's comparison.
Every channel here is 12-20 grains wide: each solve takes well under a second.
"""

import math

import numpy as np
import pytest

import grainflow.kinetic_fit
from grainflow.case import Case
from grainflow.cli import main
from grainflow.closures import JohnsonJacksonWall, Material, closure
from grainflow.dem.cases import dem_setup
from grainflow.dem.kinetic import grain_density, kinetic_rows
from grainflow.dem.run import DemResult
from grainflow.steady.kinetic import KineticProblem, solve_kinetic

SI = ["--si", "--grain-diameter", "1 mm", "--channel-width", "2 cm", "--grain-density", "2500 kg/m^3",
      "--restitution", "0.9", "--wall-restitution", "0.9", "--solid-fraction", "0.25"]
#: the constants of the data; the fit starts from specularity 0.6 and restitution 0.9
TRUE = {"walls.specularity": 0.4, "material.restitution": 0.85}


def _run(capsys, *argv):
    code = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return code, out, err


def _write_profiles(path, sol, *, si=None, header=""):
    """The fit's CSV: y, U and T = Theta/(g h) of ``sol`` at 25 points (SI columns with ``si`` = (h, g))."""
    y = np.linspace(0.02, 0.98, 25)
    u = sol.evaluate(y, "flow_velocity")
    t = np.exp(sol.evaluate(y, "log_granular_temperature"))
    cols = "y,flow_velocity,granular_temperature"
    if si is not None:
        h, g = si
        y, u, t = y * h * 1e3, u * math.sqrt(g * h), t * g * h
        cols = "y [mm],flow_velocity [m/s],granular_temperature [m^2/s^2]"
    with open(path, "w") as fh:
        fh.write(header + cols + "\n")
        fh.writelines(",".join(repr(float(v)) for v in row) + "\n" for row in zip(y, u, t))
    return path


@pytest.fixture(scope="module")
def lun_solution():
    """The lun closure's channel of SI with the constants TRUE (48 intervals, as the fits below)."""
    p = KineticProblem(closure("lun"), Material(2500.0, 1e-3, 0.85), 0.02, 0.25, JohnsonJacksonWall(0.4, 0.9))
    return solve_kinetic(p, n_points=48)


@pytest.fixture
def fits(monkeypatch):
    """Every KineticFitResult the command line makes, in order."""
    made = []
    real = grainflow.kinetic_fit.fit_kinetic

    def keep(*args, **kw):
        made.append(real(*args, **kw))
        return made[-1]

    monkeypatch.setattr(grainflow.kinetic_fit, "fit_kinetic", keep)
    return made


@pytest.mark.parametrize("si", [False, True])
def test_the_fit_recovers_the_constants_of_a_kinetic_solution(tmp_path, capsys, lun_solution, fits, si):
    path = _write_profiles(tmp_path / "kinetic.csv", lun_solution, si=(0.02, 9.81) if si else None)
    plot = tmp_path / "fit.png"
    code, out, err = _run(capsys, "fit", path, "--closure", "lun", *SI, "--specularity", "0.6", "--intervals", "48",
                          "--fit", ",".join(TRUE), *(["--plot", plot] if not si else []))
    assert code == 0, err
    (fit,) = fits
    for k, v in TRUE.items():
        assert fit.values[k] == pytest.approx(v, rel=1e-6), k
    assert fit.success and fit.chi2 < 1e-12 and fit.problem.closure.name == "lun"
    lines = out.splitlines()
    assert lines[0].startswith(f"data: {path} (25 points): fitted y")
    assert any(line.startswith("start and fixed values from the flags") and "walls.specularity = 0.6" in line
               for line in lines)
    assert "kinetic fit (lun closure, d = 3) to flow_velocity, granular_temperature" in out
    assert ("converted to the model's variables with h = 0.02 m" in out) == si
    if not si:
        assert out.rstrip().endswith(f"wrote {plot}") and plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_grainflow_dem_file_gives_the_channel(tmp_path, capsys, fits):
    """The grains of a DEM file in its units (d = m = g = 1), as grainflow.dem.kinetic maps them: no channel flags."""
    p = KineticProblem(closure("garzo-dufty", dimension=2), Material(grain_density(2), 1.0, 0.9), 12.0, 0.3,
                       JohnsonJacksonWall(0.35, 0.9), gravity=1.0)
    header = "".join(f"# parameter {k} = {v}\n" for k, v in (
        ("dem_width", 12.0), ("dem_restitution", 0.9), ("dem_wall_restitution", 0.9), ("dem_solid_fraction", 0.3),
        ("dem_dimension", 2), ("dem_wall_restitution_right", "none"), ("gamma", 0.19), ("delta", 1 / 12)))
    path = _write_profiles(tmp_path / "profiles.csv", solve_kinetic(p, n_points=48), header=header)
    code, out, err = _run(capsys, "fit", path, "--closure", "garzo-dufty", "--intervals", "48", "--fit",
                          "walls.specularity")
    assert code == 0, err
    assert fits[0].values["walls.specularity"] == pytest.approx(0.35, rel=1e-6)
    assert fits[0].problem.closure.dimension == 2 and fits[0].problem.channel_width == 12.0
    assert "the data file's recorded inputs (grain_diameter, channel_width, grain_density" in out
    # a theory of spheres for the file's disks: the recorded dimension is named where the file records it
    code, out, err = _run(capsys, "fit", path, "--closure", "lun", "--fit", "walls.specularity")
    assert code == 2 and err.startswith(f"grainflow fit: error: {path}, line 5, recorded parameter dem_dimension")


@pytest.mark.parametrize("names, words", [
    ("specularity", ["'specularity'", "did you mean"]),
    ("q", ["'q'"]),
    ("wall.packing", ["'wall.packing'", "give it a value"]),
])
def test_a_bad_path_is_one_line_naming_fit_and_the_paths(tmp_path, capsys, lun_solution, names, words):
    path = _write_profiles(tmp_path / "kinetic.csv", lun_solution)
    code, out, err = _run(capsys, "fit", path, "--closure", "lun", *SI, "--fit", names)
    assert code == 2 and out == "" and len(err.splitlines()) == 1, err
    assert err.startswith("grainflow fit: error: --fit must be comma-separated parameter paths of the lun closure's")
    for w in ["walls.specularity", "material.restitution", "closure.viscosity_model.alpha", *words]:
        assert w in err, (w, err)


def test_flags_of_haff_s_model_are_refused_with_a_closure(tmp_path, capsys, lun_solution):
    path = _write_profiles(tmp_path / "kinetic.csv", lun_solution)
    err = _run(capsys, "fit", path, "--closure", "lun", *SI, "--q", "2", "--fit", "walls.specularity")[2]
    assert err.startswith("grainflow fit: error: --q must be left out for the lun closure")
    err = _run(capsys, "fit", path, "--closure", "lun", "--fit", "walls.specularity")[2]
    assert err.startswith("grainflow fit: error: --si must be given with a kinetic closure")


# ---- grainflow dem: the kinetic table beside Haff's comparison -----------------------------------------------------
CASE = """[channel]
gamma = 0.19
delta = 0.08333333333333333
free_space = 0.3
[wall]
restitution = 0.9
[dem]
dimension = 2
fit = "none"
"""


def _fake_result(channel, numerics):
    """A steady DemResult with smooth made-up profiles, series and every scalar the outputs read."""
    y = np.linspace(0.0, 1.0, 13)
    u = 0.5 + 2.5 * np.sin(np.pi * y)
    v = 1.2 - 0.8 * np.sin(np.pi * y)
    err = 0.02 + 0 * y
    profiles = {"y": y * channel.width + 0.5, "Y": y, "flow_velocity": u, "flow_velocity_err": err,
                "thermal_velocity": v, "thermal_velocity_err": err, "solid_fraction": 0.2 + 0.2 * np.sin(np.pi * y),
                "solid_fraction_err": err, "anisotropy": 1.0 + 0 * y, "anisotropy_err": err}
    t = np.linspace(0.0, 200.0, 401)
    series = {"time": t, "mean_velocity": 7.0 * (1 - np.exp(-t / 10)), "load": 1.0 + 0 * t,
              "wall_pressure": 1.0 + 0 * t, "fluctuation_energy": 1.0 + 0 * t}
    scalars = {"load": 1.0, "load_err": 0.01, "mean_velocity": 7.0, "mean_velocity_h": 7.0 / math.sqrt(channel.width),
               "wall_pressure": 1.3, "wall_pressure_err": 0.01, "shear_band_thickness_grains": 5.0,
               "plug_fraction": 0.0, "slip_velocity": 0.5, "centre_velocity": 3.0}
    return DemResult(channel=channel, numerics=numerics, outcome="steady", steady_time=100.0, series=series,
                     profiles=profiles, scalars=scalars)


@pytest.fixture
def fake_dem(monkeypatch):
    """grainflow dem without LAMMPS: every run returns the made-up steady result of its channel."""
    import grainflow.dem.lammps_io
    import grainflow.dem.run

    def run_dem(channel, numerics=None, path="dem", **kw):
        return _fake_result(channel, numerics)

    monkeypatch.setattr(grainflow.dem.run, "run_dem", run_dem)
    monkeypatch.setattr(grainflow.dem.lammps_io, "find_lammps", lambda *a, **k: None)


def test_dem_writes_the_kinetic_rows_beside_the_comparison(tmp_path, capsys, fake_dem):
    case = tmp_path / "c.toml"
    case.write_text(CASE)
    out = tmp_path / "out"
    code, text, err = _run(capsys, "dem", case, 'dem.closures="garzo-dufty,lun"', "dem.specularity=0.4", "--out", out,
                           "--no-progress")
    assert code == 0, err
    table = (out / "kinetic.md").read_text()
    lines = table.splitlines()
    assert "specularity 0.4" in lines[0] and lines[1] == ""
    assert lines[2].startswith("| source | band / d | plug | U(0) |") and lines[4].startswith("| DEM | 5 | 0 | 0.5 | 3 |")
    assert lines[5].startswith("| garzo-dufty | ") and "–" not in lines[5]
    assert lines[6].startswith("| lun | does not apply: a theory of spheres")
    assert len(lines) == 7
    assert (out / "summary.txt").read_text().rstrip().endswith(table.rstrip())
    assert table.rstrip() in text and text.rstrip().endswith("kinetic.md)")
    assert (out / "compare.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the rows are kinetic_rows' of the same result
    c = Case.load(out / "case.toml")
    channel, numerics, _ = dem_setup(c)
    rows = kinetic_rows(_fake_result(channel, numerics), ("garzo-dufty",), specularity=0.4)
    assert f"| {rows['garzo-dufty']['centre_velocity']:.3g} |" in lines[5]
    assert c.values["dem"]["closures"] == "garzo-dufty,lun" and c.values["dem"]["specularity"] == 0.4


def test_dem_without_closures_writes_no_kinetic_table(tmp_path, capsys, fake_dem):
    case = tmp_path / "c.toml"
    case.write_text(CASE)
    out = tmp_path / "out"
    code, _, err = _run(capsys, "dem", case, "--out", out, "--no-progress")
    assert code == 0, err
    assert not (out / "kinetic.md").exists() and "kinetic" not in (out / "summary.txt").read_text()
    keys = [line.split(" = ")[0] for line in (out / "case.toml").read_text().splitlines()]
    assert "closures" not in keys and "specularity" not in keys and "fit" in keys  # the case is written as before


@pytest.mark.parametrize("override, words", [
    ("dem.closures=lunn", ["dem.closures must be comma-separated names among", "did you mean lun?"]),
    ("dem.specularity=1.5", ["dem.specularity must be a real number in [0, 1]"]),
])
def test_a_bad_dem_key_is_refused_before_any_run(tmp_path, capsys, fake_dem, override, words):
    case = tmp_path / "c.toml"
    case.write_text(CASE)
    code, _, err = _run(capsys, "dem", case, override, "--out", tmp_path / "out", "--no-progress")
    assert code == 2 and len(err.splitlines()) == 1
    for w in words:
        assert w in err, (w, err)
    assert not (tmp_path / "out").exists()
