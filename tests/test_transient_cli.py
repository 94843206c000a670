"""`grainflow transient`: outputs, resumption after a kill, case files, bad input."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

from grainflow.transient import chebyshev_grid

FIG6 = ["--gamma", "0.1", "--delta", "0.05", "--free-space", "0.1", "--wall-restitution", "0.62"]
FIG2 = ["--gamma", "0.01", "--delta", "0.01", "--free-space", "0.1", "--wall-restitution", "0.66"]


def run(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "grainflow.cli", *args], capture_output=True, text=True, timeout=600,
                          cwd=cwd)


def test_transient_writes_netcdf_figure_and_animation(tmp_path):
    out = tmp_path / "run"
    r = run("transient", *FIG6, "--output-times", "0:4:9", "--out", str(out), "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "outcome: steady" in r.stdout
    for name in ("transient.nc", "transient.png", "transient.gif", "checkpoint.npz", "case.toml"):
        assert (out / name).stat().st_size > 0
    ds = xr.open_dataset(out / "transient.nc", engine="scipy")
    # the nine requested times plus the final (steady) state
    assert np.allclose(ds.time.values[:9], np.linspace(0, 4, 9)) and ds.sizes["time"] == 10
    assert ds.attrs["outcome"] == "steady" and abs(ds.attrs["relative_difference_pressure"]) < 1e-6
    for k in ("series_mean_flow_velocity", "series_pressure", "series_kinetic_energy", "series_fluctuation_energy",
              "series_budget_residual"):
        assert np.all(np.isfinite(ds[k].values))
    # the profiles are the solver's: U = 0 at the walls, and the grain content is ΔH
    w = chebyshev_grid(ds.sizes["y"] - 1).weights
    assert np.max(np.abs(ds.flow_velocity.values[:, [0, -1]])) < 1e-12
    pressure = np.interp(ds.time.values, ds.series_time.values, ds.series_pressure.values)
    assert np.allclose(3 * (ds.thermal_velocity.values ** 2 @ w) / pressure, 0.1, rtol=1e-12, atol=0)
    from PIL import Image

    assert Image.open(out / "transient.gif").n_frames == ds.sizes["time"]


def test_a_killed_run_resumes_to_the_same_file(tmp_path):
    ref, cut = tmp_path / "ref", tmp_path / "cut"
    assert run("transient", *FIG2, "--animation", "none", "--out", str(ref), "--no-progress").returncode == 0
    cmd = [sys.executable, "-m", "grainflow.cli", "transient", *FIG2, "--animation", "none", "--out", str(cut),
           "--no-progress"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    ck = cut / "checkpoint.npz"
    deadline = time.time() + 120
    while not ck.exists() and time.time() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)  # a few more checkpoints (one per snapshot)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert ck.exists() and not (cut / "transient.nc").exists(), "the run finished before it was killed"
    r = run("transient", *FIG2, "--animation", "none", "--out", str(cut), "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "resumed from a checkpoint" in r.stdout
    assert (cut / "transient.nc").read_bytes() == (ref / "transient.nc").read_bytes()


def test_a_checkpoint_of_another_run_is_refused(tmp_path):
    out = tmp_path / "run"
    assert run("transient", *FIG6, "--t-end", "0.5", "--animation", "none", "--out", str(out),
               "--no-progress").returncode == 0
    r = run("transient", *FIG6, "--t-end", "0.6", "--animation", "none", "--out", str(out), "--no-progress")
    assert r.returncode == 2 and "--out" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = run("transient", *FIG6, "--t-end", "0.6", "--animation", "none", "--out", str(out), "--no-progress",
            "--overwrite")
    assert r.returncode == 0, r.stderr


def test_a_case_file_runs_the_transient(tmp_path):
    case = tmp_path / "case.toml"
    case.write_text('[channel]\ngamma = 0.1\ndelta = 0.05\nfree_space = 0.1\n[wall]\nrestitution = 0.62\n'
                    f'[transient]\nenabled = true\nt_end = 2.0\nanimation = "none"\nout = "{tmp_path / "c"}"\n')
    r = run("run", str(case), "--no-progress")
    assert r.returncode == 0, r.stderr
    assert "outcome: end_time" in r.stdout
    ds = xr.open_dataset(tmp_path / "c" / "transient.nc", engine="scipy")
    assert ds.time.values[-1] == 2.0
    # the same case through `grainflow transient --case`, with a flag overriding it
    r = run("transient", "--case", str(case), "--t-end", "1.0", "--out", str(tmp_path / "d"), "--no-progress")
    assert r.returncode == 0, r.stderr
    assert xr.open_dataset(tmp_path / "d" / "transient.nc", engine="scipy").time.values[-1] == 1.0


def test_an_si_case_runs_the_transient_with_its_scales(tmp_path):
    """A channel in SI units: the dimensionless run, with the scales √(h/g) and √(gh) in the file and summary."""
    from grainflow.case import Case
    from grainflow.transient_output import run_transient_case
    from grainflow.units import PhysicalChannel, solve_si

    case = Case.from_mapping({"si": {"enabled": True, "grain_diameter": "2 mm", "channel_width": "8 cm",
                                     "grain_density": "2500 kg/m^3", "restitution": 0.9, "solid_fraction": 0.45,
                                     "gravity": "9.81 m/s^2"},
                              "wall": {"restitution": 0.7},
                              "transient": {"enabled": True, "t_end": 0.5, "initial": "steady", "animation": "none",
                                            "out": str(tmp_path / "si")}})
    channel = case.problem()
    assert isinstance(channel, PhysicalChannel)
    done = run_transient_case(case, progress=False)
    ds = xr.open_dataset(tmp_path / "si" / "transient.nc", engine="scipy")
    h, g = 0.08, 9.81
    assert ds.attrs["si_time_scale_s"] == pytest.approx(np.sqrt(h / g), rel=1e-14)
    assert ds.attrs["si_velocity_scale_m_per_s"] == pytest.approx(np.sqrt(g * h), rel=1e-14)
    # started from the steady state, the run stays on it: in SI it is the steady solver's answer in m/s
    steady = solve_si(channel)
    u_si = float(ds["series_mean_flow_velocity"].values[-1]) * np.sqrt(g * h)
    assert u_si == pytest.approx(steady.mean_flow_velocity.to("m/s").magnitude, rel=1e-5)
    summary = done.summary()
    assert "in SI units" in summary and f"{u_si:.6g} m/s" in summary


@pytest.mark.parametrize("extra,flag", [
    (["--t-end", "-1"], "--t-end"), (["--t-end", "nan"], "--t-end"), (["--points", "7"], "--points"),
    (["--initial", "hot"], "--initial"), (["--animation", "avi"], "--animation"),
    (["--output-times", "a:b"], "--output-times"), (["--rtol", "0"], "--rtol"),
    (["--initial-thermal-velocity", "-2"], "--initial-thermal-velocity"), (["--slip-length", "-1"], "--slip-length"),
])
def test_bad_input_is_one_line(tmp_path, extra, flag):
    r = run("transient", *FIG6, *extra, "--out", str(tmp_path / "x"), "--no-progress")
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and flag in lines[0] and "Traceback" not in r.stderr, r.stderr
