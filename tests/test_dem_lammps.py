"""DEM runs in LAMMPS: two-grain collisions, the whole pipeline on a small channel, restarts, MPI.

Skipped with the reason when no LAMMPS with the GRANULAR package is found
(``pip install "lammps[mpi]"``, which the project's dependencies install on Linux).
"""

import dataclasses
import json
import math
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from grainflow.cli import main
from grainflow.dem.channel import DemChannel, DemNumerics
from grainflow.dem.lammps_io import _pair_coeff, contact_time, find_lammps, restitution_damping
from grainflow.dem.run import DemRun
from grainflow.errors import SolverError

CI_CASE = Path(__file__).resolve().parents[1] / "examples" / "dem" / "ci.toml"

try:
    LAMMPS = find_lammps()
    REASON = ""
except SolverError as exc:  # pragma: no cover - depends on the machine
    LAMMPS, REASON = None, str(exc)

pytestmark = pytest.mark.skipif(LAMMPS is None, reason=f"needs LAMMPS: {REASON}")


def _collision(tmp_path, dimension, against_wall, steps_per_contact, phase=0.0):
    """Restitution LAMMPS produces with the writer's own pair coefficients, head-on at unit approach speed.

    ``phase`` (in [0, 1)) moves the first grain back by that fraction of a step: where in a step the contact
    begins and ends.
    """
    ch = DemChannel(width=10, restitution=0.8, wall_restitution=0.6, solid_fraction=0.3, dimension=dimension)
    m_r = 1.0 if against_wall else 0.5
    e = ch.wall_restitution if against_wall else ch.restitution
    eta = restitution_damping(e, ch.stiffness, m_r)
    dt = contact_time(ch.stiffness, m_r, eta) / steps_per_contact
    z = "-0.5 0.5" if dimension == 2 else "-5 5"
    second = 2 if against_wall else 1
    lines = ["units lj", f"dimension {dimension}", "atom_style sphere", "atom_modify map array", "boundary p p p",
             "newton off",
             "comm_modify vel yes", f"region box block -10 10 -10 10 {z}", "create_box 3 box",
             f"create_atoms 1 single {float(-0.6 - phase * dt)!r} 0 0", f"create_atoms {second} single 0.6 0 0", "set type * diameter 1.0",
             "set type * mass 1.0", "group a id 1", "group b id 2", "group flow type 1", "pair_style granular",
             _pair_coeff(1, 1, ch, ch.restitution, 0.5), _pair_coeff(1, 2, ch, ch.wall_restitution, 1.0),
             _pair_coeff(1, 3, ch, ch.wall_restitution, 1.0)]
    lines += [f"pair_coeff {i} {j} hooke 1000.0 0.0 tangential linear_nohistory 0.0 0.0" for i, j in
              ((2, 2), (2, 3), (3, 3))]
    lines += ["velocity a set 1.0 0 0"] + ([] if against_wall else ["velocity b set -1.0 0 0"])
    lines += ["fix move flow nve/sphere" + (" disc" if dimension == 2 else "")]
    lines += (["fix plane all enforce2d"] if dimension == 2 else [])
    lines += [f"timestep {dt!r}", f"run {round(0.6 / dt)}", "variable v1 equal vx[1]", "variable v2 equal vx[2]",
              'print "${v1} ${v2}" file result.txt']
    folder = tmp_path / f"c{dimension}{int(against_wall)}{steps_per_contact}-{phase:.3f}"
    folder.mkdir(exist_ok=True)
    (folder / "in.collide").write_text("\n".join(lines) + "\n")
    LAMMPS.run("in.collide", folder, log="log.collide")
    v1, v2 = map(float, (folder / "result.txt").read_text().split())
    approach = 1.0 if against_wall else 2.0
    return (v2 - v1) / approach, e


@pytest.mark.parametrize("dimension", [2, 3])
@pytest.mark.parametrize("against_wall", [False, True])
def test_two_grain_collision_has_the_set_restitution(tmp_path, dimension, against_wall):
    """e from LAMMPS converges to the set e at first order in the step (the contact ends within a step).

    Measured: at most 0.7/steps_per_contact for one collision, with a sign that depends on where in a step
    the contact ends; averaged over that phase, within 0.3 % at the default 50 steps per contact.
    """
    for spc in (50, 500, 5000):
        got, e = _collision(tmp_path, dimension, against_wall, spc)
        assert abs(got - e) / e <= 1.0 / spc, spc
    errs = [(lambda r: (r[0] - r[1]) / r[1])(_collision(tmp_path, dimension, against_wall, 50, phase))
            for phase in np.linspace(0, 1, 8, endpoint=False)]
    assert max(abs(x) for x in errs) <= 1.0 / 50
    assert abs(np.mean(errs)) < 5e-3


@pytest.fixture(scope="module")
def ci_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("dem") / "ci"
    code = main(["dem", str(CI_CASE), "--out", str(out), "--no-progress"])
    return code, out


def test_pipeline_runs_and_writes_everything(ci_run):
    code, out = ci_run
    assert code == 0
    for name in ("dem.nc", "series.png", "compare.png", "table.csv", "table.md", "profiles.csv", "case.toml",
                 "summary.txt", "fit.json"):
        assert (out / name).exists(), name
    table = pd.read_csv(out / "table.csv")
    assert list(table["source"]) == ["DEM", "model (case constants)", "model (fitted)"]
    assert np.isfinite(table.drop(columns="source").to_numpy()).all()


def test_a_finished_run_is_analysed_again_without_lammps(ci_run, monkeypatch, capsys):
    # the same command on the finished folder: no particle engine is looked for, the outputs are rewritten
    _, out = ci_run
    import grainflow.dem.lammps_io as lammps_io

    def no_lammps():
        raise SolverError("LAMMPS not found (the test hid it)")

    monkeypatch.setattr(lammps_io, "find_lammps", no_lammps)
    before = (out / "table.csv").read_text()
    (out / "table.csv").unlink()
    assert main(["dem", str(CI_CASE), "--out", str(out), "--no-progress"]) == 0
    assert (out / "table.csv").read_text() == before
    # a folder that is not finished still needs LAMMPS, and says so in one line
    other = out.parent / "unfinished"
    assert main(["dem", str(CI_CASE), "--out", str(other), "--no-progress"]) == 1
    assert "LAMMPS not found" in capsys.readouterr().err


def test_steady_run_balances_weight_and_momentum(ci_run):
    _, out = ci_run
    ds = xr.open_dataset(out / "dem.nc")
    assert ds.attrs["outcome"] == "steady"
    assert abs(ds.attrs["load"] - 1) < 0.05
    # the integrated momentum balance over the averaging: N(u2 - u1) = N g T - (impulse of the walls)
    t = ds["time"].to_numpy()
    sel = t > ds.attrs["steady_time"]
    u, load = ds["mean_velocity"].to_numpy()[sel], ds["load"].to_numpy()[sel]
    span = t[sel][-1] - t[sel][0] + (t[1] - t[0])
    assert np.mean(load) == pytest.approx(1 - (u[-1] - u[0]) / span, abs=0.01)


def test_profiles_add_up_to_the_global_means(ci_run):
    _, out = ci_run
    ds = xr.open_dataset(out / "dem.nc")
    n = ds["count"].to_numpy()
    ch = json.loads((out / "lammps" / "state.json").read_text())["config"]["channel"]
    grains = DemChannel(**ch).n_grains
    assert n.sum() == pytest.approx(grains, rel=1e-6)  # every grain is in a bin at every sample
    # the count-weighted bin velocities are the global mean velocity of the same samples
    u = ds["velocity_x"].to_numpy()
    assert np.nansum(n * u) / grains == pytest.approx(ds.attrs["mean_velocity"], rel=1e-4)
    # the two walls are statistically alike: the profiles are symmetric within their errors
    U, e = ds["flow_velocity"].to_numpy(), ds["flow_velocity_err"].to_numpy()
    assert np.all(np.abs(U - U[::-1]) <= 5 * np.hypot(e, e[::-1]) + 0.03 * np.nanmax(U))


def test_fit_improves_on_the_case_constants(ci_run):
    """chi2 of the fitted constants, recomputed here from profiles.csv, is far below the case constants' chi2."""
    from grainflow.case import Case
    from grainflow.density import DensityLaw
    from grainflow.fitting import _observables

    _, out = ci_run
    fit = json.loads((out / "fit.json").read_text())
    prof = pd.read_csv(out / "profiles.csv", comment="#")
    assert prof["y"].between(0, 1).all() and len(prof) >= 10
    case_problem = Case.load(out / "case.toml").problem()
    fitted = dataclasses.replace(case_problem, **{k: v for k, v in fit["values"].items() if k != "b"},
                                 gamma=case_problem.gamma * fit["values"]["b"])

    def chi2(problem):
        m = _observables(problem, prof["y"].to_numpy(), DensityLaw(2))
        total = 0.0
        for k in ("flow_velocity", "granular_temperature"):
            err = np.maximum(prof[k + "_err"].to_numpy(), 0.01 * np.abs(prof[k]).max())
            total += np.sum(((m[k] - prof[k].to_numpy()) / err) ** 2)
        return total

    assert chi2(fitted) < chi2(case_problem) / 10
    assert fit["reduced_chi2"] < 20


def test_fitted_model_predicts_the_start_up(ci_run):
    """The fit saw only steady profiles; from the DEM's start the model rises like the DEM (units converted)."""
    _, out = ci_run
    fit = json.loads((out / "fit.json").read_text())
    dem, model = fit["rise_time_dem"], fit["rise_time_model"]
    assert math.isfinite(dem) and math.isfinite(model)
    assert model == pytest.approx(dem, rel=0.25)


def _state(out):
    try:
        return json.loads((out / "lammps" / "state.json").read_text())
    except (OSError, ValueError):
        return None


def test_killed_run_resumes_from_its_restart_file(tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "grainflow.cli", "dem", str(CI_CASE), "--out", str(out), "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline:
        st = _state(out)
        if st and len(st["segments"]) >= 2:
            break
        time.sleep(0.2)
    import os

    os.killpg(proc.pid, signal.SIGKILL)  # LAMMPS and the driver, mid-segment
    proc.wait()
    done = len(_state(out)["segments"])
    assert done >= 2
    first = (out / "lammps" / "series.0.txt").read_bytes()
    assert main(["dem", str(CI_CASE), "--out", str(out), "--no-progress"]) == 0
    st = _state(out)
    assert st["outcome"] == "steady" and len(st["segments"]) > done
    assert (out / "lammps" / "series.0.txt").read_bytes() == first  # finished segments are not redone
    ds = xr.open_dataset(out / "dem.nc")
    steps = np.rint(ds["time"].to_numpy() / ds.attrs["time_step"]).astype(int)
    assert np.all(np.diff(steps) == steps[1] - steps[0])  # one continuous series across the restart
    assert list((out / "lammps").glob("restart.*")) == [out / "lammps" / f"restart.{len(st['segments']) - 1}"]


def test_mpi_ranks_give_the_same_start(tmp_path):
    if LAMMPS.mpirun is None:
        pytest.skip("no mpirun beside LAMMPS")
    ch = DemChannel(width=12, restitution=0.9, wall_restitution=0.9, solid_fraction=0.5, length=12, stiffness=2e4)
    series = []
    for ranks in (1, 2):
        num = DemNumerics(segment=2.0, block_time=1.0, average_time=2.0, steps_per_contact=25, mpi_ranks=ranks)
        run = DemRun(ch, num, tmp_path / f"np{ranks}", lammps=LAMMPS)
        run._run_segment(averaging=False)
        series.append(run._series())
    a, b = series
    assert np.array_equal(a["time"], b["time"])
    # the same trajectory until round-off (sums in another order) has grown: the first intervals agree
    assert b["mean_velocity"][:2] == pytest.approx(a["mean_velocity"][:2], rel=1e-6)
    assert b["load"][:2] == pytest.approx(a["load"][:2], rel=1e-4, abs=1e-6)
