"""Sweeps of the general kinetic-theory channel (grainflow.kinetic_sweep).

A small sweep against point-by-point solve_kinetic; an interrupted sweep resumed to the same
bytes (and a parallel one); bad axes refused by name with the allowed range; failing points
with their status and reason. Narrow channels (h = 20 d) and 32 Chebyshev intervals keep it fast.
"""

import json

import numpy as np
import pytest

from grainflow import InputError
from grainflow import kinetic_sweep as ks
from grainflow.closures import JohnsonJacksonFriction, JohnsonJacksonWall, Material, closure
from grainflow.errors import SolverError
from grainflow.steady.kinetic import KINETIC_SCALARS, KineticProblem, solve_kinetic

GRAINS = Material(density=2500.0, diameter=1e-3, restitution=0.9)
BASE = KineticProblem(closure("lun"), GRAINS, 0.02, 0.3, JohnsonJacksonWall(0.5, 0.9))
#: numerics of the solve, not physics: they depend on the start
NUMERICS = ("residual", "iterations")
#: differences of nearly equal terms (round-off of the energy budget): compared on the budget's scale
ROUND_OFF = ("budget_error", "frictional_work")


def _read(path):
    with ks.open_sweep(path) as ds:
        return ds.load()


def _point(phi, e, spec):
    """The problem of a point of the sweep below, built by hand."""
    return KineticProblem(closure("lun", alpha=1.0), Material(2500.0, 1e-3, e), 0.02, phi,
                          JohnsonJacksonWall(spec, 0.9))


def test_small_sweep_equals_point_by_point_solves(tmp_path):
    axes = {"closure.viscosity_model.alpha": [1.0], "walls.specularity": [0.2, 0.5],
            "mean_solid_fraction": [0.15, 0.3], "material.restitution": [0.8, 0.85, 0.9]}
    res = ks.run_kinetic_sweep(BASE, axes, tmp_path / "k.nc", n_points=32, workers=1, progress=False)
    assert res.n_points == 12 and res.n_failed == 0 and res.status_counts == {0: 12}
    ds = _read(tmp_path / "k.nc")
    assert ds["pressure"].dims == tuple(axes)
    assert json.loads(ds.attrs["problem"]) == BASE.to_dict()
    for name, (desc, units) in KINETIC_SCALARS.items():
        assert ds[name].attrs["units"] == units and ds[name].attrs["long_name"] == desc
    assert ds["material.restitution"].attrs["units"] == "1" and ds["mean_solid_fraction"].attrs["long_name"]
    assert (ds["status"].values == 0).all() and (ds["reason"].values == "solved").all()
    assert ds["warm_start"].values.sum() == 11  # all but the first from a neighbour
    # point by point, each from the neighbour the sweep starts it from: the previous point along the
    # last axis, the first of a row from the first of the row before (one BLAS thread, as the sweep)
    from threadpoolctl import threadpool_limits

    sols = {}
    with threadpool_limits(limits=1, user_api="blas"):
        for i, spec in enumerate(axes["walls.specularity"]):
            for j, phi in enumerate(axes["mean_solid_fraction"]):
                for k, e in enumerate(axes["material.restitution"]):
                    start = sols.get((i, j, k - 1)) or sols.get((i, j - 1, k)) or sols.get((i - 1, j, k))
                    sols[i, j, k] = solve_kinetic(_point(phi, e, spec), n_points=32, start=start)
                    got = ds.isel({"closure.viscosity_model.alpha": 0, "walls.specularity": i,
                                   "mean_solid_fraction": j, "material.restitution": k})
                    for name, want in sols[i, j, k].scalars.items():
                        assert float(got[name]) == pytest.approx(want, rel=1e-12, abs=1e-300), name
    # and each from the solver's own start on the same points (a warm start keeps the points its
    # refined neighbour needed): the same to Newton's tolerance (tol = 1e-10 on the scaled
    # residuals: the two solves stop at different points inside it)
    for (i, j, k), sol in sols.items():
        ref = solve_kinetic(sol.problem, n_points=sol.y.size - 1).scalars
        scale = ref["shear_heating"] + abs(ref["wall_slip_work"])
        for name, want in ref.items():
            v = sol.scalars[name]
            if name in ROUND_OFF:
                assert abs(v - want) <= 1e-10 * scale, name
            elif name not in NUMERICS:
                assert v == pytest.approx(want, rel=1e-9, abs=1e-300), name


def test_interrupted_sweep_resumes_to_the_same_bytes(tmp_path, monkeypatch):
    axes = {"mean_solid_fraction": [0.2, 0.25, 0.3], "wall.wall_restitution": [0.8, 0.9]}
    kw = dict(n_points=32, progress=False, chunk_size=2)
    ks.run_kinetic_sweep(BASE, axes, tmp_path / "whole.nc", workers=1, **kw)
    whole = (tmp_path / "whole.nc").read_bytes()

    real_write, written = ks._write_chunk, []

    def write_then_die(parts, k, arrays):
        if len(written) == 2:
            raise KeyboardInterrupt  # as if killed after two chunks
        real_write(parts, k, arrays)
        written.append(k)

    monkeypatch.setattr(ks, "_write_chunk", write_then_die)
    out = tmp_path / "cut.nc"
    with pytest.raises(KeyboardInterrupt):
        ks.run_kinetic_sweep(BASE, axes, out, workers=1, **kw)
    monkeypatch.undo()
    parts = out.with_name(out.name + ".parts")
    assert not out.exists() and len(list(parts.glob("chunk_*.npz"))) == 2
    res = ks.run_kinetic_sweep(BASE, axes, out, workers=1, **kw)
    assert (res.reused_chunks, res.computed_chunks) == (2, 1) and not parts.exists()
    assert out.read_bytes() == whole
    again = ks.run_kinetic_sweep(BASE, axes, out, workers=1, **kw)  # finished: nothing to do
    assert again.computed_chunks == 0 and out.read_bytes() == whole
    # the same sweep over two worker processes: the same bytes
    ks.run_kinetic_sweep(BASE, axes, tmp_path / "pool.nc", workers=2, **kw)
    assert (tmp_path / "pool.nc").read_bytes() == whole
    # another sweep into the same file is refused, unless overwrite
    with pytest.raises(InputError, match="^out must be"):
        ks.run_kinetic_sweep(BASE, {"mean_solid_fraction": [0.2]}, out, **kw)


@pytest.mark.parametrize("axes, match", [
    ({"material.restitutio": [0.5]}, r"^axes must be keys among .*did you mean material\.restitution"),
    ({"closure.frictional.friction_angle_degrees": [30]}, r"^axes must be keys among"),  # no friction here
    ({"material.restitution": [0.5, 1.2]}, r"^material\.restitution must be a real number in \[0, 1\]; got 1\.2"),
    ({"mean_solid_fraction": [0.3, 1.0]}, r"^mean_solid_fraction must be a real number in \(0, 1\); got 1\.0"),
    ({"closure.viscosity_model.alpha": [20.0]}, r"^closure\.viscosity_model\.alpha must be a real number in \[0, 10\]"),
    ({"walls.specularity": [-0.1]}, r"^walls\.specularity must be a real number in \[0, 1\]"),
    ({"channel_width": [5e-4]}, r"^channel_width must be a real number in \(0\.001, 1000\]"),
    ({"closure.radial.phi_max": [0.2]}, (r"^closure\.radial\.phi_max must be a value that the rest of the problem "
                                          r"admits \(mean_solid_fraction must be a real number in \(0, 0\.2\)")),
    ({"gravity": ["abc"]}, r"^gravity must be a real number; got 'abc'"),
    ({"gravity": [float("nan")]}, r"^gravity must be a finite real number"),
    ({"gravity": []}, r"^gravity must be a value, or a list of at least one value"),
    ({"gravity": [9.81, 9.81]}, r"^gravity must be a list of distinct values"),
    ({"walls.specularity": [0.1], "wall.specularity": [0.2]}, r"^walls\.specularity must be not swept together with wall"),
    ({}, r"^axes must be a dict of at least one"),
])
def test_bad_axes_are_refused_by_name_before_any_file(tmp_path, axes, match):
    out = tmp_path / "k.nc"
    with pytest.raises(InputError, match=match):
        ks.run_kinetic_sweep(BASE, axes, out, n_points=32, progress=False)
    assert not out.exists() and not out.with_name("k.nc.parts").exists()


def test_bad_arguments(tmp_path):
    for kw, name in ((dict(n_points=4), "n_points"), (dict(chunk_size=0), "chunk_size"), (dict(workers=0), "workers"),
                     (dict(progress="yes"), "progress")):
        with pytest.raises(InputError, match=f"^{name} must be"):
            ks.run_kinetic_sweep(BASE, {"gravity": [9.81]}, tmp_path / "k.nc", **kw)
    with pytest.raises(InputError, match="^out must be a file path in an existing folder"):
        ks.run_kinetic_sweep(BASE, {"gravity": [9.81]}, tmp_path / "no" / "k.nc")
    with pytest.raises(InputError, match="^base must be"):
        ks.run_kinetic_sweep("lun", {"gravity": [9.81]}, tmp_path / "k.nc")


def test_failing_points_get_a_status_and_a_reason(tmp_path, monkeypatch):
    def solve(problem, **kw):  # one point the solver cannot do
        if problem.mean_solid_fraction == 0.25 and problem.closure.phi_max == 1.0:
            raise SolverError("forced failure of the test")
        return solve_kinetic(problem, **kw)

    monkeypatch.setattr(ks, "solve_kinetic", solve)
    # phi_max = 0.5 admits mean solid fractions below 0.5 only: the point (0.5, 0.55) is no problem at all
    axes = {"closure.radial.phi_max": [0.5, 1.0], "mean_solid_fraction": [0.2, 0.25, 0.55]}
    res = ks.run_kinetic_sweep(BASE, axes, tmp_path / "k.nc", n_points=32, workers=1, progress=False)
    assert res.n_failed == 2 and res.status_counts == {0: 4, 1: 1, 2: 1}
    ds = _read(tmp_path / "k.nc")
    status, reason = ds["status"].values, ds["reason"].values
    assert status.tolist() == [[0, 0, 1], [0, 2, 0]]
    assert reason[0, 2] == "mean_solid_fraction must be a real number in (0, 0.5); got 0.55"
    assert reason[1, 1] == "forced failure of the test"
    bad = status != 0
    for name in KINETIC_SCALARS:
        assert np.isnan(ds[name].values[bad]).all() and np.isfinite(ds[name].values[~bad]).all(), name
    assert ds["status"].attrs["flag_meanings"].split()[:3] == ["ok", "invalid_point", "no_convergence"]


def test_parameter_paths_and_walls():
    paths = ks.sweepable_parameters(BASE)
    for p in ("mean_solid_fraction", "channel_width", "gravity", "material.density", "wall.specularity",
              "wall_right.wall_restitution", "walls.specularity", "closure.radial.phi_max",
              "closure.viscosity_model.alpha"):
        assert p in paths and isinstance(paths[p]["units"], str) and paths[p]["description"]
    assert paths["channel_width"]["units"] == "m" and paths["material.density"]["units"] == "kg m^-3"
    # one wall alone: the right wall becomes the base wall; both: the problem stays symmetric
    one = ks.problem_at(BASE, {"wall.specularity": 0.1})
    assert one.wall.specularity == 0.1 and one.wall_right == BASE.wall and not one.symmetric
    both = ks.problem_at(BASE, {"walls.specularity": 0.1, "wall_right.wall_restitution": 0.7})
    assert both.wall.specularity == both.wall_right.specularity == 0.1 and both.wall_right.wall_restitution == 0.7
    assert ks.problem_at(BASE, {"walls.specularity": 0.1}).wall_right is None
    p = KineticProblem(closure("lun", frictional=JohnsonJacksonFriction()), GRAINS, 0.02, 0.3)
    assert ks.problem_at(p, {"closure.frictional.friction_angle_degrees": 20.0}).closure.frictional \
        .friction_angle_degrees == 20.0


def test_progress_bar_on_request_only(tmp_path, capsys):
    ks.run_kinetic_sweep(BASE, {"gravity": [9.81, 9.0]}, tmp_path / "a.nc", n_points=32, progress=True, workers=1)
    err = capsys.readouterr().err
    assert "kinetic sweep" in err and "2/2" in err
    ks.run_kinetic_sweep(BASE, {"gravity": [9.81, 9.0]}, tmp_path / "b.nc", n_points=32, workers=1)  # not a terminal
    assert capsys.readouterr().err == ""


def test_dask_cluster_gives_the_same_file(tmp_path):
    distributed = pytest.importorskip("dask.distributed")
    axes = {"mean_solid_fraction": [0.2, 0.3], "walls.wall_restitution": [0.8, 0.9]}
    kw = dict(n_points=32, progress=False, chunk_size=2)
    local = ks.run_kinetic_sweep(BASE, axes, tmp_path / "local.nc", workers=1, **kw).path.read_bytes()
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cl:
        res = ks.run_kinetic_sweep(BASE, axes, tmp_path / "dask.nc", scheduler=cl.scheduler_address, **kw)
    assert res.computed_chunks == 2 and res.path.read_bytes() == local
