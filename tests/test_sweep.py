"""Parameter sweeps: values, labels, failures, resumption after SIGKILL, Dask cluster, CLI."""

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import grainflow
from grainflow import SCALARS, InputError
from grainflow.sweep import STATUS, SweepSpec, open_sweep, parse_values, run_sweep

SMALL = dict(gamma="0,0.01,0.1", delta="0.005:0.05:3:log", free_space="0.1,0.3", wall_restitution="0.5,1")


def test_parse_values():
    assert parse_values("gamma", "0.1") == (0.1,)
    assert parse_values("gamma", "0,0.5,1") == (0.0, 0.5, 1.0)
    np.testing.assert_allclose(parse_values("delta", "0.001:0.1:3:log"), [0.001, 0.01, 0.1], rtol=1e-14)
    np.testing.assert_allclose(parse_values("wall_restitution", "0:1:5"), [0, 0.25, 0.5, 0.75, 1.0])
    assert parse_values("t", [1, 2]) == (1.0, 2.0)
    for name, bad in [("delta", "0:0.1:3:log"), ("delta", "0.1:0.2"), ("delta", "0.1:0.2:1"), ("delta", "1.5"),
                      ("wall_restitution", "0,1.2"), ("gamma", "a,b"), ("gamma", "1,,2"), ("gamma", "1,1"),
                      ("delta", "0.1:0.2:3:cubic"), ("gamma", "nan")]:
        with pytest.raises(InputError, match=name):
            parse_values(name, bad)


def test_sweep_values_labels_and_failures(tmp_path):
    spec = SweepSpec.from_inputs(chunk_size=7, **SMALL)
    assert spec.dims == ("gamma", "delta", "free_space", "wall_restitution") and spec.n_points == 36
    res = run_sweep(spec, tmp_path / "s.nc", csv=tmp_path / "s.csv", progress=False)
    assert res.n_points == 36 and res.computed_chunks == 6 and res.reused_chunks == 0
    with open_sweep(res.path) as ds:
        # every scalar output, labelled, with units and descriptions
        for name, (desc, units) in SCALARS.items():
            assert ds[name].dims == spec.dims
            assert ds[name].attrs["long_name"] == desc and ds[name].attrs["units"] == units
        for name in spec.dims:
            assert "long_name" in ds[name].attrs and "units" in ds[name].attrs
        assert float(ds["t"]) == 1.0 and "t" not in ds.dims
        # gamma = 0 with an adiabatic wall: recorded as failed with its reason, the rest solved
        st = ds["status"]
        assert np.all(st.sel(gamma=0.0, wall_restitution=1.0) == 6)
        assert int((st == 0).sum()) == 36 - 6 and res.n_failed == 6
        assert "no_energy_sink" in st.attrs["flag_meanings"] and STATUS[6][1] in st.attrs["reasons"]
        assert np.all(np.isnan(ds["pressure"].sel(gamma=0.0, wall_restitution=1.0)))
        # each point equals the single solve
        for g in (0.01, 0.1):
            for d in spec.values["delta"]:
                pt = ds.sel(gamma=g, delta=d, free_space=0.3, wall_restitution=0.5)
                sol = grainflow.solve(gamma=g, delta=d, free_space=0.3, wall_restitution=0.5)
                for k in ("pressure", "mean_flow_velocity", "shear_band_thickness", "plug_fraction", "wall_loss"):
                    assert float(pt[k]) == pytest.approx(sol.scalars[k], rel=1e-9, abs=1e-12), k
                assert int(pt["warn_plug"]) == int(sol.plug_fraction > 0)
                assert int(pt["warn_dilute"]) == int(sol.max_gap_over_diameter > 0.1)
    import pandas as pd

    df = pd.read_csv(tmp_path / "s.csv")
    assert len(df) == 36 and {"gamma", "delta", "pressure", "status"} <= set(df.columns)
    assert not (tmp_path / "s.nc.parts").exists()  # cleaned up once the file is in place


def test_resume_states_give_identical_files(tmp_path):
    spec = SweepSpec.from_inputs(chunk_size=5, **SMALL)
    ref = run_sweep(spec, tmp_path / "ref.nc", progress=False).path.read_bytes()
    out = tmp_path / "s.nc"
    parts = tmp_path / "s.nc.parts"
    # killed mid-sweep: some chunks done, one half-written temporary file
    run_sweep(spec, out, progress=False)
    out.unlink()
    from grainflow.sweep import _prepare_parts, _write_chunk, compute_chunk

    _prepare_parts(spec, out)
    for k in (0, 3, 4):
        _write_chunk(parts, k, *compute_chunk(spec.to_json(), k)[1:])
    (parts / ".chunk_000001.tmp").write_bytes(b"half")
    res = run_sweep(spec, out, progress=False)
    assert res.reused_chunks == 3 and res.computed_chunks == spec.n_chunks - 3
    assert out.read_bytes() == ref
    # killed after the file was written but before the clean-up: nothing recomputed, same file
    parts.mkdir()
    res = run_sweep(spec, out, progress=False)
    assert res.computed_chunks == 0 and out.read_bytes() == ref and not parts.exists()
    # a work folder of another sweep is refused, naming the option
    other = SweepSpec.from_inputs(chunk_size=5, **dict(SMALL, free_space="0.2"))
    _prepare_parts(other, tmp_path / "x.nc")
    with pytest.raises(InputError, match="out"):
        run_sweep(spec, tmp_path / "x.nc", progress=False)


def _cli(args, **kw):
    return subprocess.Popen([sys.executable, "-m", "grainflow.cli", *args], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, **kw)


def test_sigkill_and_rerun_same_command(tmp_path):
    # thin bands (slow points) in many small chunks, one thread: long enough to kill in the middle
    args = ["sweep", "--gamma", "0.3:1:8", "--delta", "1e-4:3e-4:8:log", "--free-space", "0.1",
            "--wall-restitution", "0:0.9:10", "--chunk-size", "16", "--workers", "1", "--no-progress"]
    ref = _cli(args + ["--out", str(tmp_path / "ref.nc")])
    assert ref.wait(timeout=600) == 0, ref.stderr.read()
    out, parts = tmp_path / "s.nc", tmp_path / "s.nc.parts"
    proc = _cli(args + ["--out", str(out)])
    t0 = time.time()
    while len(list(parts.glob("chunk_*.npz"))) < 3 and time.time() - t0 < 300:
        time.sleep(0.002)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    n_done = len(list(parts.glob("chunk_*.npz")))
    assert 3 <= n_done < 40 and not out.exists()
    again = _cli(args + ["--out", str(out)])
    assert again.wait(timeout=600) == 0
    text = again.stdout.read()
    reused = int(text.split(" reused")[0].split()[-1])
    assert reused >= n_done
    assert out.read_bytes() == (tmp_path / "ref.nc").read_bytes()


def test_dask_local_cluster_gives_the_same_file(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    spec = SweepSpec.from_inputs(chunk_size=6, **SMALL)
    local = run_sweep(spec, tmp_path / "local.nc", progress=False).path.read_bytes()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        res = run_sweep(spec, tmp_path / "dask.nc", scheduler=cl.scheduler_address, progress=False)
    assert res.computed_chunks == spec.n_chunks
    assert res.path.read_bytes() == local


@pytest.mark.parametrize("args, flag", [
    (["--delta", "0:0.1:3:log"], "--delta"),
    (["--gamma", "-1"], "--gamma"),
    (["--wall-restitution", "0.2:0.5"], "--wall-restitution"),
    (["--chunk-size", "0"], "--chunk-size"),
    (["--workers", "x"], "--workers"),
    (["--plug-threshold", "2"], "--plug-threshold"),
    (["--scheduler", "tcp://127.0.0.1:9"], "--scheduler"),
])
def test_cli_bad_input(tmp_path, args, flag):
    base = {"--gamma": "0.1", "--delta": "0.01", "--free-space": "0.1", "--wall-restitution": "0.5"}
    for a, v in zip(args[::2], args[1::2]):
        base[a] = v
    argv = ["sweep", "--out", str(tmp_path / "x.nc"), "--no-progress"] + [x for kv in base.items() for x in kv]
    p = _cli(argv)
    assert p.wait(timeout=120) == 2
    err = p.stderr.read().strip()
    assert len(err.splitlines()) == 1 and flag in err and "Traceback" not in err
    assert not (tmp_path / "x.nc").exists() and not (tmp_path / "x.nc.parts").exists()


def test_sweeps_take_every_parameter(tmp_path):
    # each wall's restitution and constant and the slip lengths: every point equals the single solve
    spec = SweepSpec.from_inputs(gamma="0.02,0.1", delta="0.01", free_space="0.1", wall_restitution="0.5",
                                 wall_restitution_right="0.5,0.9", a_right="1,2", slip_length="0,1.5",
                                 slip_length_right="0.5")
    assert set(spec.dims) == {"gamma", "wall_restitution_right", "a_right", "slip_length"}
    res = run_sweep(spec, tmp_path / "w.nc", csv=tmp_path / "w.csv", progress=False)
    assert res.n_failed == 0
    with open_sweep(res.path) as ds:
        assert ds["slip_length_right"].attrs["long_name"].endswith("(the wall at Y = 1)")
        for g in (0.02, 0.1):
            for er in (0.5, 0.9):
                for ar in (1.0, 2.0):
                    for sl in (0.0, 1.5):
                        pt = ds.sel(gamma=g, wall_restitution_right=er, a_right=ar, slip_length=sl)
                        sol = grainflow.solve(gamma=g, delta=0.01, free_space=0.1, wall_restitution=0.5,
                                              wall_restitution_right=er, a_right=ar, slip_length=sl,
                                              slip_length_right=0.5, n_points=3)
                        for k in ("pressure", "zero_stress_position", "mean_flow_velocity", "wall_slip_velocity",
                                  "wall_slip_velocity_right", "shear_band_thickness_right"):
                            assert float(pt[k]) == pytest.approx(sol.scalars[k], rel=1e-9, abs=1e-12), k
    import pandas as pd

    df = pd.read_csv(tmp_path / "w.csv")  # every input recorded on every row
    assert {"slip_length_right", "a_right", "t", "delta"} <= set(df.columns) and len(df) == 16


def test_equal_walls_with_slip_take_the_batch_kernel(tmp_path):
    spec = SweepSpec.from_inputs(gamma="0.01,0.1", delta="0.01", free_space="0.1", wall_restitution="0.5,0.9",
                                 slip_length="0,2")
    with open_sweep(run_sweep(spec, tmp_path / "s.nc", progress=False).path) as ds:
        for g in (0.01, 0.1):
            for e in (0.5, 0.9):
                pt = ds.sel(gamma=g, wall_restitution=e, slip_length=2.0)
                sol = grainflow.solve(gamma=g, delta=0.01, free_space=0.1, wall_restitution=e, slip_length=2.0)
                for k in ("center_flow_velocity", "mean_flow_velocity", "max_flow_velocity", "wall_slip_velocity",
                          "wall_slip_work", "pressure"):
                    assert float(pt[k]) == pytest.approx(sol.scalars[k], rel=1e-9), k
