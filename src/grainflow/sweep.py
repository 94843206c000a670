r"""Parameter studies: the steady channel over the full product of parameter lists and ranges.

A sweep takes each parameter of :class:`~grainflow.problem.ChannelProblem` as one
value, a list or a range, solves every point of the product with the compiled
batch kernel (:func:`grainflow.steady.fast.solve_batch`) and writes an xarray
Dataset to NetCDF: every scalar output of :data:`grainflow.SCALARS`, the
status of each point with its reason, and the model-validity flags, on
coordinates named after the parameters, with units and descriptions.

Work is split into chunks of consecutive points (C order over the swept
dimensions). Each finished chunk is written at once, atomically (temporary file
and rename), to ``<out>.parts/``, next to a manifest of the sweep. Started again
with the same arguments after any interruption, even SIGKILL, the sweep reuses
the finished chunks and computes only the rest; the final file depends only on
the arguments, so it is byte-for-byte the file of an uninterrupted run. The parts
are removed once the final file is in place.

Points run in parallel over the local cores (numba threads) by default, or as
chunk tasks on a Dask distributed cluster (``scheduler=ADDRESS``).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import shutil
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import __version__
from .errors import InputError
from . import validate
from .problem import CROSS_STATUS, PARAMETERS, RIGHT_WALL, check_parameter, cross_parameter_status
from .solution import SCALARS
from .steady import fast
from .validate import Interval

#: every parameter of a ChannelProblem, in the order of the dimensions of a sweep file
PARAMS = fast.PARAM_ORDER + ("slip_length", "wall_restitution_right", "a_right", "slip_length_right")
DEFAULTS = {"t": 1.0, "q": 1.0, "r": 1.0, "a": 1.0, "slip_length": 0.0}
#: parameters of the wall at Y = 1: when not given, that wall is the wall at Y = 0 (and the file has no coordinate)
FOLLOWS = dict(RIGHT_WALL)

#: status code -> (flag meaning, reason) of each point
STATUS = {
    0: ("ok", "solved"),
    1: ("no_bracket", fast.STATUS[1]),
    2: ("no_convergence", fast.STATUS[2]),
    3: ("not_principal", fast.STATUS[3]),
    4: ("non_finite", fast.STATUS[4]),
    6: CROSS_STATUS[6],  # the cross-parameter rules of ChannelProblem, one statement
    7: CROSS_STATUS[7],
    8: ("no_convergence_two_walls", "unequal walls: Newton's method for (P0, Sigma0) did not converge"),
}
#: model-validity flags: name -> (description, test on the scalars)
FLAGS = {
    "warn_dilute": "1 where max s/d > 0.1 (the model assumes s << d)",
    "warn_plug": "1 where a central plug exists (V < plug_threshold max V): binary collisions fail there",
    "warn_continuum": "1 where the profiles change over less than one grain diameter",
}


def parse_values(name: str, text, check=None) -> tuple:
    """Values of one parameter from ``x``, ``a,b,c``, ``start:stop:num`` or ``start:stop:num:log``.

    Every value is checked by ``check(name, value) -> float`` (default: against the
    problem parameter's range, :func:`grainflow.problem.check_parameter`).

    Raises
    ------
    InputError
        Naming the parameter, for a malformed list or range or a value out of range.
    """
    if isinstance(text, (int, float, np.floating, np.integer)) and not isinstance(text, bool):
        vals = [float(text)]
    elif isinstance(text, (list, tuple, np.ndarray)):
        vals = list(np.asarray(text, dtype=object).ravel()) if isinstance(text, np.ndarray) else list(text)
        if not vals:
            raise InputError(name, "a value, or a list of at least one value", text)
    else:
        s = str(text).strip()
        form = "a value, a list a,b,c or a range start:stop:num[:log] (num >= 2 integer; log needs start, stop > 0)"
        if ":" in s:
            parts = s.split(":")
            if len(parts) not in (3, 4) or (len(parts) == 4 and parts[3] not in ("log", "lin")):
                raise InputError(name, form, s)
            try:
                a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
            except ValueError:
                raise InputError(name, form, s) from None
            if n < 2 or not (math.isfinite(a) and math.isfinite(b)):
                raise InputError(name, form, s)
            if len(parts) == 4 and parts[3] == "log":
                if a <= 0 or b <= 0:
                    raise InputError(name, form, s)
                vals = np.geomspace(a, b, n).tolist()
            else:
                vals = np.linspace(a, b, n).tolist()
        else:
            vals = [v for v in s.split(",")]
            if not s or any(not v.strip() for v in vals):
                raise InputError(name, form, s)
    out = tuple((check or check_parameter)(name, v) for v in vals)
    if len(set(out)) != len(out):
        raise InputError(name, "a list of distinct values", text)
    return out


@dataclass(frozen=True)
class SweepSpec:
    """What a sweep computes: the values of every parameter, and the numerics.

    Parameters
    ----------
    values : dict
        Parameter name -> tuple of values (one value: fixed).
    plug_threshold : float
        Plug where V < plug_threshold · max V.
    chunk_size : int
        Points per chunk (the unit of work, of parallel tasks and of resumption).
    """

    values: dict
    plug_threshold: float = 0.01
    chunk_size: int = 20000
    steps_per_phase: float = fast.STEPS_PER_PHASE

    @classmethod
    def from_inputs(cls, plug_threshold=0.01, chunk_size=20000, **params):
        """Build from parameter specs (values, lists or range strings).

        Missing constants default to 1 and the slip length to 0; a parameter of the wall at
        Y = 1 not given makes that wall the wall at Y = 0.
        """
        for name in params:
            if name not in PARAMS:
                raise InputError(name, "a parameter of the problem: " + ", ".join(PARAMS), params[name],
                                 validate.suggest(name, PARAMS))
        vals = {}
        for name in PARAMS:
            if name not in params or params[name] is None:
                if name in FOLLOWS:
                    continue
                if name not in DEFAULTS:
                    raise InputError(name, f"given (a value, list or range in {PARAMETERS[name].allowed})", None)
                vals[name] = (DEFAULTS[name],)
            else:
                vals[name] = parse_values(name, params[name])
                if name.startswith("slip_length") and math.inf in vals[name]:
                    raise InputError(name, "finite in a steady sweep", params[name],
                                     "inf is a frictionless wall, which has no steady state (grainflow transient)")
        plug_threshold = validate.real("plug_threshold", plug_threshold, Interval(0.0, 1.0, lo_open=True, hi_open=True))
        chunk_size = validate.integer("chunk_size", chunk_size, 1, 10**7)
        return cls(values=vals, plug_threshold=plug_threshold, chunk_size=chunk_size)

    @property
    def dims(self) -> tuple:
        """Swept parameters (more than one value), in the fixed order of :data:`PARAMS`."""
        return tuple(k for k in PARAMS if k in self.values and len(self.values[k]) > 1)

    @property
    def shape(self) -> tuple:
        return tuple(len(self.values[k]) for k in self.dims)

    @property
    def n_points(self) -> int:
        return int(np.prod(self.shape, dtype=np.int64)) if self.dims else 1

    @property
    def n_chunks(self) -> int:
        return -(-self.n_points // self.chunk_size)

    def to_json(self) -> str:
        d = {"values": {k: list(v) for k, v in self.values.items()}, "plug_threshold": self.plug_threshold,
             "chunk_size": self.chunk_size, "steps_per_phase": self.steps_per_phase, "grainflow": __version__}
        return json.dumps(d, sort_keys=True)

    def digest(self) -> str:
        return hashlib.sha256(self.to_json().encode()).hexdigest()[:16]

    def chunk_params(self, k: int) -> np.ndarray:
        """Parameter rows (columns in :data:`PARAMS`) of the points of chunk ``k``.

        A parameter of the wall at Y = 1 that was not given takes the column of its
        counterpart at Y = 0.
        """
        lo = k * self.chunk_size
        hi = min(lo + self.chunk_size, self.n_points)
        flat = np.arange(lo, hi, dtype=np.int64)
        rows = np.empty((hi - lo, len(PARAMS)))
        idx = np.unravel_index(flat, self.shape) if self.dims else ()
        for j, name in enumerate(PARAMS):
            if name not in self.values:
                rows[:, j] = rows[:, PARAMS.index(FOLLOWS[name])]
                continue
            v = np.asarray(self.values[name])
            rows[:, j] = v[idx[self.dims.index(name)]] if name in self.dims else v[0]
        return rows


def compute_chunk(spec_json: str, k: int, parallel: bool = True):
    """Scalars and status of the points of chunk ``k`` (a task; picklable arguments only).

    Points with equal walls go through the compiled batch kernel (with the slip heating of
    their slip length, and the slip velocity added as in :func:`grainflow.solution.solve_steady`:
    it shifts U by c U'(0)); points with unequal walls through
    :func:`grainflow.solution.solve_steady`, one by one.
    """
    spec = _spec_from_json(spec_json)
    rows = spec.chunk_params(k)
    col = {name: rows[:, j] for j, name in enumerate(PARAMS)}
    status = cross_parameter_status(col["gamma"], col["delta"], col["wall_restitution"], col["r"], col["a"],
                                    col["wall_restitution_right"], col["a_right"])
    values = np.full((rows.shape[0], len(SCALARS)), np.nan)
    equal = ((col["wall_restitution_right"] == col["wall_restitution"]) & (col["a_right"] == col["a"])
             & (col["slip_length_right"] == col["slip_length"]))
    batch = (status == 0) & equal
    if batch.any():
        kernel_rows = np.column_stack((rows[batch][:, :len(fast.PARAM_ORDER)], col["slip_length"][batch]))
        v, s = fast.solve_batch(kernel_rows, steps_per_phase=spec.steps_per_phase,
                                plug_threshold=spec.plug_threshold, parallel=parallel)
        _add_slip(v, col["slip_length"][batch], col["t"][batch], col["q"][batch])
        values[batch] = v
        status[batch] = s
    for i in np.nonzero((status == 0) & ~equal)[0]:
        values[i], status[i] = _two_wall_point(rows[i], spec)
    return k, values, status


def _add_slip(values, slip, t, q):
    """Equal walls with slip c/d: U moves up by U(0) = c U'(0) = (slip t / (2 q P0)) V0 (in place)."""
    j = {name: i for i, name in enumerate(SCALARS)}
    us = np.where(slip > 0, slip * t * values[:, j["wall_thermal_velocity"]] / (2.0 * q * values[:, j["pressure"]]), 0.0)
    for name in ("center_flow_velocity", "max_flow_velocity", "mean_flow_velocity"):
        values[:, j[name]] += us
    for name in ("wall_slip_velocity", "wall_slip_velocity_right", "wall_slip_work"):
        values[:, j[name]] = us


def _two_wall_point(row, spec):
    """Scalars and status of one point with unequal walls."""
    from .errors import SolverError
    from .problem import ChannelProblem
    from .solution import solve_steady

    kw = dict(zip(PARAMS, (float(x) for x in row)))
    try:
        sol = solve_steady(ChannelProblem(**kw), n_points=3, plug_threshold=spec.plug_threshold,
                           steps_per_phase=spec.steps_per_phase)
    except SolverError:
        return np.nan, 8
    return np.array([sol.scalars[name] for name in SCALARS]), 0


def _spec_from_json(text: str) -> SweepSpec:
    d = json.loads(text)
    return SweepSpec(values={k: tuple(v) for k, v in d["values"].items()}, plug_threshold=d["plug_threshold"],
                     chunk_size=d["chunk_size"], steps_per_phase=d["steps_per_phase"])


@dataclass(frozen=True)
class SweepResult:
    """What a sweep did: the output file(s), point and failure counts, chunks computed and reused."""

    path: Path
    csv_path: Path | None
    n_points: int
    n_failed: int
    computed_chunks: int
    reused_chunks: int
    seconds: float
    status_counts: dict = field(default_factory=dict)


def _write_chunk(parts: Path, k: int, values, status):
    tmp = parts / f".chunk_{k:06d}.tmp"
    with open(tmp, "wb") as fh:
        np.savez(fh, values=values, status=status)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, parts / f"chunk_{k:06d}.npz")


def _read_chunk(parts: Path, k: int):
    with np.load(parts / f"chunk_{k:06d}.npz") as z:
        return z["values"], z["status"]


def check_output_file(name: str, path: Path) -> Path:
    """An output file path: not a folder, in a folder that exists (InputError naming ``name`` otherwise)."""
    path = Path(path)
    if path.is_dir():
        raise InputError(name, "a file path, not a folder", str(path), "it is a folder")
    if not path.parent.is_dir():
        raise InputError(name, "a file path in an existing folder", str(path), f"there is no folder {path.parent}")
    return path


class _WorkFolderLock:
    """An exclusive lock on a sweep's work folder, held while the sweep runs (released if the process dies).

    Two sweeps writing the same output would otherwise share the chunks folder, and the
    first to finish would delete it under the other.
    """

    def __init__(self, out: Path, parts: Path):
        self.out, self.parts, self.fh = out, parts, None

    def acquire(self):
        self.parts.mkdir(parents=True, exist_ok=True)
        self.fh = open(self.parts / ".lock", "a+")
        try:
            import fcntl
        except ImportError:  # no advisory locks on this platform: run unlocked
            return self
        try:
            fcntl.flock(self.fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            self.fh.seek(0)
            holder = self.fh.read().strip() or "another process"
            self.fh.close()
            self.fh = None
            raise InputError("out", "an output that no other running sweep is writing", str(self.out),
                             f"{holder} holds its work folder {self.parts}: wait for it to finish or choose "
                             "another output") from None
        self.fh.seek(0)
        self.fh.truncate()
        self.fh.write(f"sweep pid {os.getpid()}")
        self.fh.flush()
        return self

    def release(self):
        if self.fh is not None:
            self.fh.close()  # closing releases the lock
            self.fh = None


def _prepare_parts(spec: SweepSpec, out: Path) -> Path:
    parts = out.with_name(out.name + ".parts")
    manifest = parts / "manifest.json"
    chunks = list(parts.glob("chunk_*.npz")) if parts.exists() else []
    if manifest.exists() or chunks:
        try:
            old = json.loads(manifest.read_text())
        except (OSError, ValueError):
            old = None
        if old is None or old.get("spec") != spec.to_json():
            raise InputError("out", "a path whose work folder belongs to this sweep", str(out),
                             f"{parts} holds another sweep's chunks; delete it or choose another output")
    else:
        parts.mkdir(parents=True, exist_ok=True)
        tmp = parts / ".manifest.tmp"
        tmp.write_text(json.dumps({"spec": spec.to_json(), "digest": spec.digest()}))
        os.replace(tmp, manifest)
    return parts


def run_sweep(spec: SweepSpec, out, *, csv=None, workers=None, scheduler=None, progress=True,
              overwrite=False) -> SweepResult:
    """Run (or resume) a sweep and write its NetCDF file (and CSV if asked).

    Parameters
    ----------
    spec : SweepSpec
    out : path
        NetCDF file to write.
    csv : path, optional
        Also write a CSV table (one row per point).
    workers : int, optional
        Local threads (default: all cores). Ignored with ``scheduler``.
    scheduler : str, optional
        Address of a Dask distributed scheduler: chunks run as tasks on its workers.
    progress : bool
        Show a progress bar (points, rate, time left) on stderr.
    overwrite : bool
        Replace an existing output file that belongs to another sweep.
    """
    t0 = time.perf_counter()
    # every argument is checked before any file is touched
    if not isinstance(spec, SweepSpec):
        raise InputError("spec", "a grainflow.sweep.SweepSpec", type(spec).__name__)
    out = check_output_file("out", out)
    csv = check_output_file("csv", csv) if csv is not None else None
    if workers is not None and scheduler is None:
        import numba

        workers = validate.integer("workers", workers, 1, numba.config.NUMBA_NUM_THREADS)
    parts = out.with_name(out.name + ".parts")
    if out.exists():
        done = _completed_digest(out)
        if done == spec.digest():  # finished before (e.g. killed while cleaning up): nothing to compute
            if csv is not None and not csv.exists():
                with open_sweep(out) as ds:
                    _write_csv(ds.load(), csv)
            if parts.exists():
                lock = _WorkFolderLock(out, parts)
                try:
                    lock.acquire()
                    shutil.rmtree(parts)
                except InputError:
                    pass  # another run of the same sweep is finishing: its folder is its own
                finally:
                    lock.release()
            ds_status = _status_counts_from_file(out)
            return SweepResult(out, csv, spec.n_points, sum(v for k, v in ds_status.items() if k != 0), 0,
                               spec.n_chunks, time.perf_counter() - t0, ds_status)
        if not overwrite:
            raise InputError("out", "a new file (or pass overwrite)", str(out), "the file exists and holds another sweep")
    client = _connect(scheduler) if scheduler else None  # fail before touching any file
    lock = _WorkFolderLock(out, parts).acquire()
    try:
        return _run_locked(spec, out, csv, workers, client, progress, parts, t0)
    finally:
        lock.release()


def _run_locked(spec, out, csv, workers, client, progress, parts, t0):
    parts = _prepare_parts(spec, out)
    todo = [k for k in range(spec.n_chunks) if not (parts / f"chunk_{k:06d}.npz").exists()]
    reused = spec.n_chunks - len(todo)
    if progress and reused:
        print(f"grainflow sweep: resuming, {reused} of {spec.n_chunks} chunks already done", file=sys.stderr)
    bar = None
    if progress:
        from tqdm import tqdm

        done_pts = sum(min(spec.chunk_size, spec.n_points - k * spec.chunk_size) for k in range(spec.n_chunks)
                       if k not in set(todo))
        bar = tqdm(total=spec.n_points, initial=done_pts, unit="pt", unit_scale=True, desc="sweep",
                   file=sys.stderr, smoothing=0.1)
    spec_json = spec.to_json()
    try:
        if client is not None:
            _run_dask(spec, spec_json, todo, parts, client, bar)
        else:
            _run_local(spec, spec_json, todo, parts, workers, bar)
    finally:
        if bar is not None:
            bar.close()
    ds = assemble(spec, parts)
    _write_netcdf(ds, out)
    if csv is not None:
        _write_csv(ds, csv)
    counts = {int(k): int(v) for k, v in zip(*np.unique(ds["status"].values, return_counts=True))}
    shutil.rmtree(parts)
    return SweepResult(out, csv, spec.n_points, sum(v for k, v in counts.items() if k != 0), len(todo), reused,
                       time.perf_counter() - t0, counts)


def _run_local(spec, spec_json, todo, parts, workers, bar):
    import numba

    if workers is not None:  # checked by run_sweep
        numba.set_num_threads(int(workers))
    for k in todo:
        _, values, status = compute_chunk(spec_json, k, parallel=True)
        _write_chunk(parts, k, values, status)
        if bar is not None:
            bar.update(status.size)


def _connect(scheduler):
    try:
        from dask.distributed import Client
    except ImportError as exc:  # an optional extra: a one-line message with the command that installs it
        import importlib.util

        if importlib.util.find_spec("dask") is None or importlib.util.find_spec("distributed") is None:
            why = "Dask distributed is not installed"
        else:  # installed but broken (e.g. dask and distributed of different releases)
            why = "Dask distributed does not import: " + (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise InputError("scheduler", f"left out ({why})", scheduler,
                         'to run on a scheduler: pip install "grainflow[cluster]"') from None
    try:
        return Client(scheduler, timeout="10s")
    except (OSError, ValueError, TypeError) as exc:  # unreachable or malformed address
        reason = (str(exc).strip().splitlines() or [type(exc).__name__])[0]
        raise InputError("scheduler", "the address of a running Dask scheduler (e.g. tcp://host:8786)", scheduler,
                         reason) from None


def _run_dask(spec, spec_json, todo, parts, client, bar):
    from dask.distributed import as_completed

    with client:
        futures = client.map(compute_chunk, [spec_json] * len(todo), todo, [False] * len(todo), pure=False)
        for fut in as_completed(futures):
            k, values, status = fut.result()
            _write_chunk(parts, k, values, status)
            if bar is not None:
                bar.update(status.size)
            fut.release()


def status_variable(dims, status, table: dict, long_name: str) -> tuple:
    """The NetCDF variable of the points' status codes, with CF flags: (dims, values, attributes).

    ``table`` maps each code to (flag meaning, reason); the attributes list the codes
    (``flag_values``), their meanings and every reason.
    """
    names = sorted(table)
    return (dims, status, {
        "long_name": long_name,
        "flag_values": np.array(names, dtype=np.int8),
        "flag_meanings": " ".join(table[k][0] for k in names),
        "reasons": "; ".join(f"{k}: {table[k][1]}" for k in names),
    })


def assemble(spec: SweepSpec, parts: Path):
    """The Dataset of a sweep whose chunks are all in ``parts``."""
    import xarray as xr

    values = np.empty((spec.n_points, len(SCALARS)))
    status = np.empty(spec.n_points, dtype=np.int8)
    for k in range(spec.n_chunks):
        v, s = _read_chunk(parts, k)
        lo = k * spec.chunk_size
        values[lo:lo + s.size] = v
        status[lo:lo + s.size] = s
    shape, dims = spec.shape, spec.dims
    data = {}
    for j, (name, (desc, units)) in enumerate(SCALARS.items()):
        data[name] = (dims, values[:, j].reshape(shape), {"long_name": desc, "units": units})
    data["status"] = status_variable(dims, status.reshape(shape), STATUS,
                                     "outcome of the point: 0 solved, else the reason it failed (see reasons)")
    col = {k: j for j, k in enumerate(SCALARS)}
    ok = status == 0
    flags = {
        "warn_dilute": ok & (values[:, col["max_gap_over_diameter"]] > 0.1),
        "warn_plug": ok & (values[:, col["plug_fraction"]] > 0),
        "warn_continuum": ok & (values[:, col["gradient_length_grains"]] < 1),
    }
    for name, f in flags.items():
        data[name] = (dims, f.astype(np.int8).reshape(shape), {"long_name": FLAGS[name], "units": "1"})
    coords = {}
    for name in PARAMS:
        if name not in spec.values:
            continue  # the wall at Y = 1 is the wall at Y = 0
        par = PARAMETERS[FOLLOWS.get(name, name)]
        desc = par.description + (" (the wall at Y = 1)" if name in FOLLOWS else "")
        attrs = {"long_name": desc, "units": par.units, "allowed": par.allowed}
        v = np.asarray(spec.values[name], dtype=float)
        coords[name] = (name, v, attrs) if name in dims else ((), v[0], attrs)
    attrs = {
        "title": "grainflow steady channel sweep (Haff's kinetic grain-flow model)",
        "source": f"grainflow {__version__}, method fast (compiled Prufer-Newton Magnus shooting)",
        "conventions": "dimensionless: lengths in channel widths h, velocities in sqrt(g h), pressure in rho g h",
        "plug_threshold": spec.plug_threshold,
        "steps_per_phase": spec.steps_per_phase,
        "sweep_digest": spec.digest(),
        "sweep_spec": spec.to_json(),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _write_netcdf(ds, out: Path):
    # NetCDF-3 through scipy: no timestamps or library-version headers, so the bytes depend only on the data
    tmp = out.with_name(out.name + ".tmp")
    enc = {name: {"_FillValue": None} for name in ds.variables}
    try:
        ds.to_netcdf(tmp, engine="scipy", format="NETCDF3_64BIT", encoding=enc)
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)


def _write_csv(ds, path: Path):
    tmp = path.with_name(path.name + ".tmp")
    df = ds.to_dataframe().reset_index()
    try:
        df.to_csv(tmp, index=False, float_format="%.17g")
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def _completed_digest(out: Path):
    try:
        import xarray as xr

        with xr.open_dataset(out, engine="scipy") as ds:
            return ds.attrs.get("sweep_digest")
    except Exception:  # not a readable sweep file
        return None


def _status_counts_from_file(out: Path) -> dict:
    import xarray as xr

    with xr.open_dataset(out, engine="scipy") as ds:
        u, c = np.unique(ds["status"].values, return_counts=True)
    return {int(k): int(v) for k, v in zip(u, c)}


def open_sweep(path):
    """Open a sweep file as an xarray Dataset."""
    import xarray as xr

    return xr.open_dataset(path, engine="scipy")
