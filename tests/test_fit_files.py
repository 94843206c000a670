"""`grainflow fit` reads every profile file grainflow writes, as it is, and recovers the constants it was made with.

Round trips: a file written by `grainflow solve` (dimensionless, SI, unequal walls with slip), `grainflow transient`
and the DEM's profiles.csv is fitted from constants perturbed by 20-50 %; the fit must return the constants of the
file to 1e-6 (relative). Without noise the only errors left are the solver's and the optimiser's, both far smaller.
"""

import csv
import math
import re

import numpy as np
import pandas as pd
import pytest

import grainflow
from grainflow import ChannelProblem
from grainflow.cli import main
from grainflow.fitting import ChannelScale, ProfileData, fit_constants, read_profiles
from grainflow.units import PhysicalChannel

DIMLESS = ["--gamma", "0.1", "--delta", "0.02", "--free-space", "0.1", "--wall-restitution", "0.7", "--q", "0.8",
           "--r", "1.1"]
SI = ["--si", "--grain-diameter", "1 mm", "--channel-width", "5 cm", "--grain-density", "2500 kg/m^3",
      "--restitution", "0.9", "--wall-restitution", "0.7", "--solid-fraction", "0.47", "--q", "0.8", "--r", "1.1"]
UNEQUAL = DIMLESS + ["--wall-restitution-right", "0.4", "--slip-length", "0.5"]
#: start values 20-50 % away from the true ones (q 0.8, r 1.1, e_w 0.7, e_w right 0.4, slip 0.5)
PERTURBED = ["--q", "1.1", "--r", "0.7", "--wall-restitution", "0.5"]


def cli(capsys, *args):
    rc = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return rc, out, err


def fitted(out):
    """name -> (value, standard error) from the summary table."""
    vals = {}
    for line in out.splitlines():
        m = re.fullmatch(r"\s+(\w+)\s+([-+0-9.eE]+)\s+([0-9.eE+-]+)", line)
        if m and m[1] not in ("fitted",):
            vals[m[1]] = (float(m[2]), float(m[3]))
    return vals


@pytest.mark.parametrize("label, solve_args, fit_args, true", [
    ("dimensionless", DIMLESS, ["--fit", "q,r,wall_restitution", *PERTURBED],
     {"q": 0.8, "r": 1.1, "wall_restitution": 0.7}),
    ("SI", SI, ["--fit", "q,r,wall_restitution", *PERTURBED], {"q": 0.8, "r": 1.1, "wall_restitution": 0.7}),
    ("unequal walls, slip", UNEQUAL,
     ["--fit", "q,r,wall_restitution,wall_restitution_right,slip_length", *PERTURBED, "--wall-restitution-right",
      "0.55", "--slip-length", "0.7"],
     {"q": 0.8, "r": 1.1, "wall_restitution": 0.7, "wall_restitution_right": 0.4, "slip_length": 0.5}),
])
def test_fit_of_the_solve_csv_recovers_its_constants(tmp_path, capsys, label, solve_args, fit_args, true):
    path = tmp_path / "solve.csv"
    assert cli(capsys, "solve", *solve_args, "--csv", path)[0] == 0
    # the file alone gives every other input (gamma, delta, Delta H or the SI channel): no other flag
    rc, out, err = cli(capsys, "fit", path, *fit_args)
    assert rc == 0, err
    vals = fitted(out)
    assert set(vals) == set(true)
    for n, v in true.items():
        assert vals[n][0] == pytest.approx(v, rel=1e-6), (label, n)
        assert vals[n][1] < 1e-6 * v  # no noise: the scatter gives tiny (but finite) errors
    assert "recorded inputs" in out
    if label == "SI":
        # SI columns converted with the recorded channel; one column per measurement, the others named as ignored
        assert "h = 0.05 m, g = 9.81 m/s^2" in out
        assert "fitted y [m], flow_velocity [m / s], granular_temperature [m ** 2 / s ** 2], solid_fraction [1]" in out
        assert "ignored thermal_velocity [m / s] (the same measurement as granular_temperature)" in out
    else:
        assert "fitted y, flow_velocity, thermal_velocity, gap_over_diameter" in out
        assert "ignored gap (the same measurement as gap_over_diameter)" in out


def test_round_trip_accuracy_of_the_api(tmp_path):
    """The same round trip without the 10 printed digits: the fit is limited by the solver, not the optimiser."""
    true = ChannelProblem(gamma=0.1, delta=0.02, free_space=0.1, wall_restitution=0.7, q=0.8, r=1.1)
    grainflow.solve_steady(true).to_csv(tmp_path / "s.csv")
    pf = read_profiles(tmp_path / "s.csv")
    start = pf.recorded_problem()
    assert start == true  # every input recorded, exactly
    start = ChannelProblem(**{**true.to_dict(), "q": 1.1, "r": 0.7, "wall_restitution": 0.5})
    fit = fit_constants(start, pf.data(), ["q", "r", "wall_restitution"])
    for n in ("q", "r", "wall_restitution"):
        assert fit.values[n] == pytest.approx(getattr(true, n), rel=1e-9)
    assert fit.dof == 3 * 201 - 3 and fit.observables == ("flow_velocity", "thermal_velocity", "gap_over_diameter")


def test_flags_override_the_recorded_inputs(tmp_path, capsys):
    path = tmp_path / "s.csv"
    cli(capsys, "solve", *DIMLESS, "--csv", path)
    rc, out, err = cli(capsys, "fit", path, "--fit", "q", "--free-space", "0.12")
    assert rc == 0, err
    assert "free_space = 0.12" in out and "the flags --free-space" in out
    assert fitted(out)["q"][0] != pytest.approx(0.8, rel=1e-3)  # the data were made with Delta H = 0.1
    # a --case file replaces the recorded inputs
    case = tmp_path / "c.toml"
    case.write_text("[channel]\ngamma = 0.1\ndelta = 0.02\nfree_space = 0.1\nr = 1.1\n[wall]\nrestitution = 0.7\n")
    rc, out, err = cli(capsys, "fit", path, "--fit", "q", "--case", case)
    assert rc == 0, err
    assert fitted(out)["q"][0] == pytest.approx(0.8, rel=1e-6) and "recorded" not in out


def test_every_csv_grainflow_writes_stays_readable_by_pandas_and_csv(tmp_path, capsys):
    for args in (DIMLESS, SI):
        path = tmp_path / "p.csv"
        assert cli(capsys, "solve", *args, "--points", "11", "--csv", path)[0] == 0
        df = pd.read_csv(path, comment="#")
        rows = list(csv.DictReader(line for line in open(path) if not line.startswith("#")))
        assert len(df) == len(rows) == 11
        lines = path.read_text().splitlines()
        params = [ln for ln in lines if ln.startswith("# parameter ")]
        first_scalar = next(i for i, ln in enumerate(lines) if re.match(r"# [a-z_]+ = ", ln))
        assert params and all(lines.index(p) < first_scalar for p in params)  # inputs before the scalars
        text = path.read_text()
        if "--si" in args:
            for name in ("grain_diameter = 1.0 mm", "channel_width = 5.0 cm", "gravity = 9.81 m / s ** 2",
                         "method = fast"):
                assert f"# parameter {name}" in text
            assert "# model wall_restitution_right = 0.7" in text and "# wall_pressure = " in text
        else:
            for name in ("gamma", "delta", "free_space", "wall_restitution", "t", "q", "r", "a", "slip_length",
                         "wall_restitution_right", "a_right", "slip_length_right", "method"):
                assert f"# parameter {name} = " in text


def test_transient_snapshots(tmp_path, capsys):
    out_dir = tmp_path / "tr"
    rc, out, err = cli(capsys, "transient", "--gamma", "0.1", "--delta", "0.05", "--free-space", "0.1",
                       "--wall-restitution", "0.62", "--q", "0.8", "--r", "1.1", "--animation", "none",
                       "--out", out_dir, "--no-progress")
    assert rc == 0 and "outcome: steady" in out, err
    nc = out_dir / "transient.nc"
    rc, out, err = cli(capsys, "fit", nc, "--fit", "q,r,wall_restitution", *PERTURBED)
    assert rc == 0, err
    assert re.search(r"snapshot (\d+) of \1, time [0-9.]+ sqrt\(h/g\): the steady state", out)
    assert "fitted y, flow_velocity, thermal_velocity, gap" in out
    vals = fitted(out)
    # the last snapshot is the steady state to the run's steady tolerance (relative differences ~1e-10)
    for n, v in (("q", 0.8), ("r", 1.1), ("wall_restitution", 0.62)):
        assert vals[n][0] == pytest.approx(v, rel=1e-6), n
    # --time picks an earlier snapshot (the nearest), and says it is not the steady state
    rc, out, err = cli(capsys, "fit", nc, "--fit", "q", "--time", "0.3")
    assert rc == 0, err
    m = re.search(r"time ([0-9.]+) sqrt\(h/g\) \(the nearest to 0.3\): not the steady state", out)
    assert m and abs(float(m[1]) - 0.3) < 0.1
    assert fitted(out)["q"][0] != pytest.approx(0.8, rel=1e-2)  # a developing flow is not the steady model's
    rc, out, err = cli(capsys, "fit", nc, "--fit", "q", "--time", "1e6")
    assert rc == 2 and err.count("\n") == 1 and "--time" in err and "within the snapshots" in err


def _fake_dem_result(problem, h=40, noise=0.0, seed=0):
    """A steady DemResult whose profiles are the model's (bins of one diameter), for the writer and the fit."""
    from grainflow.dem.channel import DemChannel, DemNumerics
    from grainflow.dem.run import DemResult

    rng = np.random.default_rng(seed)
    coord = np.arange(0.5, h + 1.0, 1.0)  # bin centres in d, wall-grain centres at 0 and h + 1
    Y = (coord - 0.5) / h
    e = grainflow.solve_steady(problem, n_points=3).evaluate(np.clip(Y, 0, 1))
    u, v = e["flow_velocity"], e["thermal_velocity"]
    ue, ve = 0.002 * np.ones_like(u), 0.002 * np.ones_like(v)
    u, v = u + noise * ue * rng.standard_normal(u.size), v + noise * ve * rng.standard_normal(v.size)
    u[-1] = v[-1] = ue[-1] = ve[-1] = np.nan  # an empty bin: no grains, no values
    prof = {"y": coord, "Y": Y, "flow_velocity": u, "flow_velocity_err": ue, "thermal_velocity": v,
            "thermal_velocity_err": ve}
    ch = DemChannel(width=h, restitution=math.sqrt(1 - problem.gamma), wall_restitution=problem.wall_restitution,
                    solid_fraction=0.6)
    return DemResult(channel=ch, numerics=DemNumerics(), outcome="steady", steady_time=100.0, series={},
                     profiles=prof, scalars={})


def test_dem_profiles_csv_round_trip(tmp_path, capsys):
    from grainflow.dem.cases import _write_profiles_csv

    true = ChannelProblem(gamma=0.19, delta=1 / 40, free_space=1.5 * (1 - 0.6 / (math.pi / 4)), wall_restitution=0.7, q=0.8,
                          r=1.1)
    path = tmp_path / "profiles.csv"
    _write_profiles_csv(_fake_dem_result(true), path)
    df = pd.read_csv(path, comment="#")
    assert list(df.columns) == ["y", "flow_velocity", "flow_velocity_err", "granular_temperature",
                                "granular_temperature_err"]
    assert len(df) == 40 and df["y"].between(0, 1).all()  # the empty bin is left out
    text = path.read_text()
    assert "# parameter dem_width = 40.0" in text and "# parameter method = dem" in text
    # the recorded model equivalents (gamma = 1 - eps^2, delta = d/h, disks: Delta H = (3/2)(1 - nu/nu_cell)) are the start
    rc, out, err = cli(capsys, "fit", path, "--fit", "q,r,wall_restitution", *PERTURBED)
    assert rc == 0, err
    vals = fitted(out)
    for n in ("q", "r", "wall_restitution"):
        assert vals[n][0] == pytest.approx(getattr(true, n), rel=1e-6), n
    assert "error bars flow_velocity_err, granular_temperature_err" in out


def test_experimental_si_data_with_units_in_the_header_or_by_flags(tmp_path, capsys):
    """An experimenter's file: y in mm, velocities in mm/s, T in m^2/s^2, no recorded inputs."""
    ch = PhysicalChannel(grain_diameter="1 mm", channel_width="5 cm", grain_density="2500 kg/m^3",
                                         restitution=0.9, wall_restitution=0.7, solid_fraction=0.47, q=0.8, r=1.1)
    y = np.linspace(0.5, 49.5, 34)  # mm
    e = grainflow.solve_steady(ch.problem, n_points=3).evaluate(y / 50)
    gh = 9.81 * 0.05
    u, temp = e["flow_velocity"] * math.sqrt(gh) * 1e3, e["thermal_velocity"] ** 2 / 3 * gh
    flags = ["--grain-diameter", "1 mm", "--channel-width", "5 cm", "--grain-density", "2500 kg/m^3",
             "--restitution", "0.9", "--solid-fraction", "0.47", "--fit", "q,r,wall_restitution", *PERTURBED]
    with_units = tmp_path / "exp.csv"
    pd.DataFrame({"y [mm]": y, "flow_velocity [mm/s]": u, "granular_temperature [m^2/s^2]": temp}).to_csv(
        with_units, index=False)
    # error bars in the unit of their values: 1 mm/s on U is 1e-3/sqrt(gh) in the model's variables
    with_errors = tmp_path / "errors.csv"
    pd.DataFrame({"y [mm]": y, "flow_velocity [mm/s]": u, "flow_velocity_err": np.ones_like(u)}).to_csv(
        with_errors, index=False)
    d = read_profiles(with_errors).data(scale=ChannelScale(0.05, 9.81))
    np.testing.assert_allclose(d.errors["flow_velocity"], 1e-3 / math.sqrt(gh), rtol=1e-14)
    np.testing.assert_allclose(d.values["flow_velocity"], e["flow_velocity"], rtol=1e-14)
    np.testing.assert_allclose(d.y, y / 50, rtol=1e-14)
    bare = tmp_path / "bare.csv"
    pd.DataFrame({"y": y, "flow_velocity": u, "granular_temperature": temp}).to_csv(bare, index=False)
    for path, extra in ((with_units, []), (bare, ["--y-unit", "mm", "--units", "flow_velocity=mm/s,"
                                                                            "granular_temperature=m^2/s^2"])):
        rc, out, err = cli(capsys, "fit", path, "--si", *flags, *extra)
        assert rc == 0, err
        assert "h = 0.05 m, g = 9.81 m/s^2 (the --si flags)" in out
        for n, v in (("q", 0.8), ("r", 1.1), ("wall_restitution", 0.7)):
            assert fitted(out)[n][0] == pytest.approx(v, rel=1e-6), (path.name, n)
    # the channel from a case file with [si] enabled = true (the start from its [channel] and [wall]); a plot
    case = tmp_path / "si.toml"
    case.write_text('[channel]\nq = 1.1\nr = 0.7\n[wall]\nrestitution = 0.5\n[si]\nenabled = true\n'
                    'grain_diameter = "1 mm"\nchannel_width = "5 cm"\nrestitution = 0.9\nsolid_fraction = 0.47\n')
    rc, out, err = cli(capsys, "fit", with_units, "--case", case, "--fit", "q,r,wall_restitution", "--plot",
                       tmp_path / "fit.svg")
    assert rc == 0, err
    assert f"h = 0.05 m, g = 9.81 m/s^2 (--case {case})" in out and f"wrote {tmp_path / 'fit.svg'}" in out
    assert (tmp_path / "fit.svg").read_text().lstrip().startswith("<?xml")
    for n, v in (("q", 0.8), ("r", 1.1), ("wall_restitution", 0.7)):
        assert fitted(out)[n][0] == pytest.approx(v, rel=1e-6), n
    # SI data without a channel to scale them: one line saying what is missing
    rc, out, err = cli(capsys, "fit", with_units, "--gamma", "0.19", "--delta", "0.02", "--free-space", "0.1",
                       "--wall-restitution", "0.7", "--fit", "q")
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert "channel must be given to convert SI data" in err and "'y [mm]'" in err and "channel width h" in err
    # y beyond the channel width
    pd.DataFrame({"y [mm]": [1.0, 20.0, 51.0], "flow_velocity [mm/s]": [1.0, 2.0, 3.0]}).to_csv(with_units, index=False)
    rc, out, err = cli(capsys, "fit", with_units, "--si", *flags)
    assert rc == 2 and "row 3 (line 4), column y [mm] must be inside the channel, [0, 0.05] m" in err


def test_si_fit_of_unequal_walls_or_slip(tmp_path, capsys):
    """Unequal walls and slip with --si: fitted if the SI channel takes them, else one line saying why not."""
    import dataclasses

    path = tmp_path / "si.csv"
    cli(capsys, "solve", *SI, "--csv", path)
    rc, out, err = cli(capsys, "fit", path, "--fit", "q", "--wall-restitution-right", "0.4")
    if "wall_restitution_right" in {f.name for f in dataclasses.fields(PhysicalChannel)}:
        assert rc == 0, err
    else:
        assert rc == 2 and err.count("\n") == 1
        assert "--wall-restitution-right: wall_restitution_right must be used only without --si" in err


def test_profile_data_keeps_its_first_api():
    """ProfileData(y, values, errors) as dem.compare builds it, and from_csv, still work."""
    d = ProfileData(y=np.linspace(0, 1, 5), values={"flow_velocity": np.ones(5)}, errors={})
    assert d.source == "" and d.describe().startswith("data: in memory (5 points): fitted y, flow_velocity")
