r"""Parameter studies of the general kinetic-theory channel: every point of a product of parameter lists.

A kinetic sweep takes a base :class:`~grainflow.steady.kinetic.KineticProblem` and ``axes``, a
mapping from a *parameter path* to the values it takes, solves every point of the product with
:func:`~grainflow.steady.kinetic.solve_kinetic` and writes an xarray Dataset to NetCDF: every
scalar of :data:`~grainflow.steady.kinetic.KINETIC_SCALARS` (with its units and description),
the status of each point and its one-line reason, on coordinates named after the paths, and the
base problem's :meth:`~grainflow.steady.kinetic.KineticProblem.to_dict` as a JSON attribute.

Parameter paths (:func:`sweepable_parameters` lists those of a problem, with their values now):

* a field of the problem: ``mean_solid_fraction``, ``channel_width`` [m], ``gravity`` [m s⁻²];
* of the grains: ``material.restitution``, ``material.diameter`` [m], ``material.density`` [kg m⁻³];
* of a wall: ``wall.<field>`` (the wall at y = 0 only: a problem whose ``wall_right`` is ``None``
  gets a right wall of its own, the base wall), ``wall_right.<field>``, or ``walls.<field>`` for
  both walls (a symmetric base problem stays symmetric);
* any real constant of the closure's sub-models: ``closure.<role>.<field>``, e.g.
  ``closure.viscosity_model.alpha``, ``closure.frictional.friction_angle_degrees``,
  ``closure.radial.phi_max``.

The point's problem is rebuilt with :func:`dataclasses.replace` at every level, so each value is
validated by its own dataclass; a value that no point could take is refused before anything is
computed (:class:`~grainflow.errors.InputError` naming the path and the allowed range), and a
*combination* that the problem refuses (e.g. ``mean_solid_fraction`` above a swept
``closure.radial.phi_max``) is a point with status ``invalid_point`` and its reason.

Work is split into chunks of consecutive points (C order over the axes, the last axis fastest).
Inside a chunk each point is warm-started (``start=``) from the nearest point of the chunk solved
before it (along the last axis: the previous point), which makes a solve several times cheaper
than from the uniform start; a warm start that fails falls back to the solver's own start and
continuation, and only a point that fails both is a failure, with its status and reason — its
scalars are NaN, never silently. Each finished chunk is written at once, atomically, to
``<out>.parts/`` next to a manifest, exactly as :mod:`grainflow.sweep` does: started again with the
same arguments after any interruption, even SIGKILL, the sweep reuses the finished chunks, and the
final file is byte-for-byte that of an uninterrupted run (a chunk's points depend only on the
chunk: warm starts never cross a chunk boundary, and the linear algebra runs on one BLAS thread,
whose sums do not depend on the number of threads).

Chunks run in parallel in ``workers`` local processes (:class:`concurrent.futures.ProcessPoolExecutor`),
or as tasks on a Dask distributed cluster (``scheduler=ADDRESS``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import math
import os
import shutil
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import __version__, validate
from .errors import InputError, SolverError
from .steady.kinetic import KINETIC_SCALARS, KineticProblem, solve_kinetic
from .sweep import (
    SweepResult,
    _completed_digest,
    _connect,
    _prepare_parts,
    _status_counts_from_file,
    _WorkFolderLock,
    _write_netcdf,
    check_output_file,
    open_sweep,
    parse_values,
    status_variable,
)

__all__ = ["KINETIC_STATUS", "KineticSweepSpec", "open_sweep", "problem_at", "run_kinetic_sweep", "sweepable_parameters"]

#: status code -> (flag meaning, what it means) of each point
KINETIC_STATUS = {
    0: ("ok", "solved"),
    1: ("invalid_point", "the combination of the axes' values is outside the problem's range (InputError)"),
    2: ("no_convergence", "solve_kinetic found no converged, resolved solution (SolverError)"),
    3: ("non_finite", "the solution has a non-finite scalar"),
    4: ("numerical_error", "a floating-point or linear-algebra error inside the solve"),
}

#: points per chunk by default: one uniform-start solve per chunk, the rest warm-started
DEFAULT_CHUNK_SIZE = 200

#: the problem's own sweepable fields: name -> (description, units)
_PROBLEM_FIELDS = {
    "mean_solid_fraction": ("mean solid fraction phibar = (1/h) int phi dy", "1"),
    "channel_width": ("channel width h", "m"),
    "gravity": ("gravitational acceleration g", "m s^-2"),
}
#: units and descriptions of the constants of materials, walls and sub-models, by field name
_FIELD_TEXT = {
    "density": ("grain material density rho_p (disks: per area, kg m^-2)", "kg m^-3"),
    "diameter": ("grain diameter d", "m"),
    "restitution": ("grain-grain normal coefficient of restitution e", "1"),
    "specularity": ("Johnson-Jackson specularity coefficient phi'", "1"),
    "wall_restitution": ("particle-wall coefficient of restitution e_w", "1"),
    "wall_friction": ("wall friction coefficient mu_w = tan phi_w", "1"),
    "specularity_at_zero_slip": ("Li-Benyahia specularity at zero slip phi'_0", "1"),
    "packing": ("packing phi_max of the wall law's phi/phi_max factor", "1"),
    "a": ("Haff's wall constant a", "1"),
    "slip_length_grains": ("Hui's slip length in grain diameters", "1"),
    "phi_max": ("solid fraction phi_max of the model's packing limit", "1"),
    "phi_min": ("solid fraction phi_min where the frictional stress starts", "1"),
    "phi_freeze": ("Torquato's freezing solid fraction", "1"),
    "cell_packing": ("Haff's cell packing nu_cell", "1"),
    "alpha": ("MFIX's alpha of the Lun viscosity", "1"),
    "length": ("Hrenya-Sinclair macroscopic length L", "m"),
    "froude": ("Johnson-Jackson frictional pressure constant Fr", "Pa"),
    "n": ("Johnson-Jackson frictional pressure exponent n", "1"),
    "p": ("Johnson-Jackson frictional pressure exponent p", "1"),
    "friction_angle_degrees": ("internal friction angle", "degree"),
    "delta_min": ("OpenFOAM's alphaDeltaMin", "1"),
    "openfoam_time_scale": ("OpenFOAM's dimensional time scale of the frictional viscosity", "s"),
    "coefficient": ("Schaeffer's frictional pressure constant A", "Pa"),
    "exponent": ("Schaeffer's frictional pressure exponent", "1"),
    "t": ("Haff's pressure constant t", "1"),
    "q": ("Haff's viscosity constant q", "1"),
    "r": ("Haff's conductivity constant r", "1"),
    "b": ("Haff's dissipation constant b", "1"),
}
_CLOSURE_ROLES = ("radial", "pressure_model", "viscosity_model", "conductivity_model", "dissipation_model",
                  "frictional", "dufour_model")


# ---------------------------------------------------------------------------------------------
# Parameter paths
# ---------------------------------------------------------------------------------------------
def _real_fields(obj) -> dict:
    """The real-valued (``float`` or ``float | None``) dataclass fields of ``obj``: name -> value."""
    if not dataclasses.is_dataclass(obj) or isinstance(obj, type):
        return {}
    out = {}
    for f in dataclasses.fields(obj):
        kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
        if kind.replace(" ", "") in ("float", "float|None", "Optional[float]"):
            out[f.name] = getattr(obj, f.name)
    return out


def _leaves(obj, prefix: str, out: dict):
    """Every real constant under ``obj`` (nested dataclasses), as path -> (value, owner)."""
    for name, value in _real_fields(obj).items():
        out[f"{prefix}.{name}"] = (value, obj)
    if dataclasses.is_dataclass(obj):
        for f in dataclasses.fields(obj):
            sub = getattr(obj, f.name)
            if dataclasses.is_dataclass(sub) and not isinstance(sub, type):
                _leaves(sub, f"{prefix}.{f.name}", out)


def _paths(base: KineticProblem) -> dict:
    """path -> (value in the base problem, the dataclass that owns the field)."""
    out = {name: (getattr(base, name), base) for name in _PROBLEM_FIELDS}
    _leaves(base.material, "material", out)
    left, right = base.walls
    _leaves(left, "wall", out)
    _leaves(right, "wall_right", out)
    both = {}
    _leaves(left, "walls", both)
    right_fields = {}
    _leaves(right, "walls", right_fields)
    # both walls: the fields the two laws share (the value shown is the left wall's)
    out.update({k: v for k, v in both.items() if k in right_fields})
    for role in _CLOSURE_ROLES:
        _leaves(getattr(base.closure, role), f"closure.{role}", out)
    return out


def sweepable_parameters(base: KineticProblem) -> dict:
    """The parameter paths a sweep of ``base`` can take as axes.

    Parameters
    ----------
    base : KineticProblem

    Returns
    -------
    dict
        path -> {"value": the base problem's value (None for an optional field left out),
        "units": its units, "description": what it is}.
    """
    if not isinstance(base, KineticProblem):
        raise InputError("base", "a grainflow.steady.kinetic.KineticProblem", base)
    out = {}
    for path, (value, owner) in _paths(base).items():
        leaf = path.rsplit(".", 1)[-1]
        desc, units = _PROBLEM_FIELDS.get(path) or _FIELD_TEXT.get(leaf, (f"the constant {leaf}", ""))
        where = "" if path in _PROBLEM_FIELDS else f" ({type(owner).__name__}.{leaf})"
        out[path] = {"value": value, "units": units, "description": desc + where}
    return out


def _rebuild(obj, changes: dict):
    """``obj`` with the nested changes {("a", "b"): value, ...}, one dataclasses.replace per level."""
    direct, nested = {}, {}
    for parts, value in changes.items():
        if len(parts) == 1:
            direct[parts[0]] = value
        else:
            nested.setdefault(parts[0], {})[parts[1:]] = value
    for head, sub in nested.items():
        direct[head] = _rebuild(getattr(obj, head), sub)
    return dataclasses.replace(obj, **direct) if direct else obj


def problem_at(base: KineticProblem, values: dict) -> KineticProblem:
    """The problem ``base`` with every path of ``values`` set (validated by the dataclasses).

    All changes are made together (one :func:`dataclasses.replace` of the problem), so only the
    final combination is validated, not the order in which the paths are given.

    Raises
    ------
    InputError
        From the dataclass that refuses a value or the combination.
    """
    top, material, closure_changes, left, right, both = {}, {}, {}, {}, {}, {}
    for path, value in values.items():
        parts = tuple(path.split("."))
        head, rest = parts[0], parts[1:]
        if not rest:
            top[head] = value
        elif head == "material":
            material[rest] = value
        elif head == "closure":
            closure_changes[rest] = value
        elif head == "wall":
            left[rest] = value
        elif head == "wall_right":
            right[rest] = value
        else:  # "walls"
            both[rest] = value
    if material:
        top["material"] = _rebuild(base.material, material)
    if closure_changes:
        top["closure"] = _rebuild(base.closure, closure_changes)
    if left or right or both:
        # the wall at y = h follows the wall at y = 0 unless one of them is changed alone
        right_base = base.wall_right if base.wall_right is not None or not (left or right) else base.wall
        top["wall"] = _rebuild(base.wall, {**both, **left})
        if right_base is not None:
            top["wall_right"] = _rebuild(right_base, {**both, **right})
    return dataclasses.replace(base, **top) if top else base


# ---------------------------------------------------------------------------------------------
# The sweep's specification
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class KineticSweepSpec:
    """What a kinetic sweep computes: the base problem, the axes and the numerics.

    Parameters
    ----------
    base : KineticProblem
        Every parameter not on an axis.
    axes : tuple
        ((path, (value, ...)), ...): the dimensions of the sweep, in order (the last varies fastest).
    n_points : int
        Chebyshev intervals of :func:`~grainflow.steady.kinetic.solve_kinetic`.
    chunk_size : int
        Points per chunk: the unit of work, of parallel tasks, of resumption and of warm starts.
    """

    base: KineticProblem
    axes: tuple
    n_points: int = 64
    chunk_size: int = DEFAULT_CHUNK_SIZE

    @classmethod
    def from_inputs(cls, base, axes, n_points=64, chunk_size=DEFAULT_CHUNK_SIZE) -> KineticSweepSpec:
        """Check the inputs of :func:`run_kinetic_sweep` and build the spec.

        Raises
        ------
        InputError
            Naming the offending argument or axis: an unknown path (with the paths allowed), a
            value no point could take (with its allowed range), a path given twice.
        """
        if not isinstance(base, KineticProblem):
            raise InputError("base", "a grainflow.steady.kinetic.KineticProblem", base)
        if not isinstance(axes, dict) or not axes:
            raise InputError("axes", "a dict of at least one parameter path -> values", axes)
        n_points = validate.integer("n_points", n_points, 8, 1024)
        chunk_size = validate.integer("chunk_size", chunk_size, 1, 10**7)
        known = _paths(base)
        out = []
        for path, spec in axes.items():
            if not isinstance(path, str) or path not in known:
                raise InputError("axes", "keys among the parameter paths of this problem: " + ", ".join(known), path,
                                 validate.suggest(str(path), known))
            if path.startswith("walls."):
                leaf = path.split(".", 1)[1]
                clash = [side for side in (f"wall.{leaf}", f"wall_right.{leaf}") if side in axes]
                if clash:
                    raise InputError(path, f"not swept together with {clash[0]} (both would set that wall)", spec)
            out.append((path, parse_values(path, spec, lambda name, v: _check_value(base, name, v))))
        return cls(base=base, axes=tuple(out), n_points=n_points, chunk_size=chunk_size)

    @property
    def dims(self) -> tuple:
        return tuple(path for path, _ in self.axes)

    @property
    def shape(self) -> tuple:
        return tuple(len(v) for _, v in self.axes)

    @property
    def size(self) -> int:
        """Number of points."""
        return int(np.prod(self.shape, dtype=np.int64))

    @property
    def n_chunks(self) -> int:
        return -(-self.size // self.chunk_size)

    def to_json(self) -> str:
        """Everything the results depend on, as canonical JSON (the identity of the sweep's files)."""
        text = repr(self.base)
        d = {"kind": "kinetic", "problem": self.base.to_dict(),
             # the exact problem, unless some object in it has no value repr (then to_dict alone)
             "problem_repr": None if " at 0x" in text else text,
             "axes": [[path, list(values)] for path, values in self.axes],
             "n_points": self.n_points, "chunk_size": self.chunk_size, "grainflow": __version__}
        return json.dumps(d, sort_keys=True)

    def digest(self) -> str:
        return hashlib.sha256(self.to_json().encode()).hexdigest()[:16]

    def chunk_indices(self, k: int) -> np.ndarray:
        """Multi-indices (rows of len(dims)) of the points of chunk ``k``."""
        lo = k * self.chunk_size
        hi = min(lo + self.chunk_size, self.size)
        return np.column_stack(np.unravel_index(np.arange(lo, hi, dtype=np.int64), self.shape))

    def point_values(self, index) -> dict:
        """path -> value at the multi-index ``index``."""
        return {path: values[int(i)] for (path, values), i in zip(self.axes, index)}


def _check_value(base: KineticProblem, path: str, value) -> float:
    """One value of an axis: a finite real number that the problem admits with everything else at ``base``."""
    v = validate.to_float(path, value, "a real number")
    if not math.isfinite(v):
        raise InputError(path, "a finite real number", value)
    try:
        problem_at(base, {path: v})
    except InputError as exc:
        leaf = path.rsplit(".", 1)[-1]
        if exc.parameter == leaf:  # the dataclass of this very field: its own range
            raise InputError(path, exc.allowed, value, exc.reason) from None
        raise InputError(path, f"a value that the rest of the problem admits ({exc})", value) from None
    return v


# ---------------------------------------------------------------------------------------------
# One chunk
# ---------------------------------------------------------------------------------------------
def compute_chunk(spec: KineticSweepSpec, k: int, on_point=None):
    """Scalars, status and reasons of the points of chunk ``k`` (a task: picklable arguments only).

    Parameters
    ----------
    spec : KineticSweepSpec
    k : int
        The chunk.
    on_point : callable, optional
        Called with no argument after each point (a progress bar in the calling process).

    Returns
    -------
    tuple
        (k, values (points × len(KINETIC_SCALARS)), status (int8), reasons (str array),
        chebyshev intervals of each solution (int16; 0 where none), warm (int8: 1 where the warm
        start from a neighbour converged)).
    """
    idx = spec.chunk_indices(k)
    n = idx.shape[0]
    values = np.full((n, len(KINETIC_SCALARS)), np.nan)
    status = np.zeros(n, dtype=np.int8)
    reasons = []
    intervals = np.zeros(n, dtype=np.int16)
    warm = np.zeros(n, dtype=np.int8)
    solved_at, solved = [], []  # multi-indices and solutions of the chunk's solved points
    # one BLAS thread: the solver's matrices are small (a thread pool only adds overhead, and on a
    # busy machine much more), and the results do not depend on the number of threads
    with _one_blas_thread():
        for i in range(n):
            start = _nearest(solved_at, solved, idx[i])
            sol, code, reason, warmed = _solve_point(spec, idx[i], start)
            status[i] = code
            reasons.append(reason)
            if sol is not None:
                values[i] = [sol.scalars[name] for name in KINETIC_SCALARS]
                intervals[i] = sol.intervals * (len(sol.breakpoints) - 1)
                warm[i] = warmed
                if code == 0:
                    solved_at.append(idx[i])
                    solved.append(sol)
            if on_point is not None:
                on_point()
    return k, values, status, np.array(reasons, dtype=str), intervals, warm


_BLAS_LOCK = threading.Lock()
_BLAS_USERS = [0, None]  # chunks running in this process, the limiter that restores the BLAS threads


@contextlib.contextmanager
def _one_blas_thread():
    """One BLAS thread while any chunk runs in this process (chunks on threads of one Dask worker share it)."""
    from threadpoolctl import threadpool_limits

    with _BLAS_LOCK:
        if _BLAS_USERS[0] == 0:
            _BLAS_USERS[1] = threadpool_limits(limits=1, user_api="blas")
        _BLAS_USERS[0] += 1
    try:
        yield
    finally:
        with _BLAS_LOCK:
            _BLAS_USERS[0] -= 1
            if _BLAS_USERS[0] == 0:
                _BLAS_USERS[1].restore_original_limits()
                _BLAS_USERS[1] = None


def _nearest(solved_at, solved, index):
    """The solution of the chunk nearest to ``index`` in grid steps (the latest among equals), or None."""
    if not solved:
        return None
    d = np.abs(np.asarray(solved_at) - index).sum(axis=1)
    return solved[int(np.flatnonzero(d == d.min())[-1])]


def _solve_point(spec: KineticSweepSpec, index, start):
    """(solution or None, status, reason, warm) of one point."""
    try:
        problem = problem_at(spec.base, spec.point_values(index))
    except InputError as exc:
        return None, 1, str(exc), 0
    try:
        sol, warmed = None, 0
        if start is not None:
            try:
                sol, warmed = solve_kinetic(problem, n_points=spec.n_points, start=start), 1
            except SolverError:
                sol = None  # far from its neighbour: the solver's own start and continuation
        if sol is None:
            sol = solve_kinetic(problem, n_points=spec.n_points)
        scalars = sol.scalars
    except SolverError as exc:
        return None, 2, str(exc), 0
    except InputError as exc:  # a closure or wall law refusing the state it reached
        return None, 1, str(exc), 0
    except (ArithmeticError, np.linalg.LinAlgError) as exc:
        return None, 4, f"{type(exc).__name__}: {exc}", 0
    bad = [name for name, v in scalars.items() if not math.isfinite(v)]
    if bad:
        return sol, 3, "non-finite " + ", ".join(bad), warmed
    return sol, 0, KINETIC_STATUS[0][1], warmed


# ---------------------------------------------------------------------------------------------
# Chunk files, the dataset
# ---------------------------------------------------------------------------------------------
_CHUNK_KEYS = ("values", "status", "reasons", "intervals", "warm")


def _chunk_path(parts: Path, k: int) -> Path:
    return parts / f"chunk_{k:06d}.npz"


def _write_chunk(parts: Path, k: int, arrays):
    tmp = parts / f".chunk_{k:06d}.tmp"
    with open(tmp, "wb") as fh:
        np.savez(fh, **dict(zip(_CHUNK_KEYS, arrays)))
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, _chunk_path(parts, k))


def _read_chunk(parts: Path, k: int):
    with np.load(_chunk_path(parts, k)) as z:
        return tuple(z[key] for key in _CHUNK_KEYS)


def assemble(spec: KineticSweepSpec, parts: Path):
    """The Dataset of a sweep whose chunks are all in ``parts``."""
    import xarray as xr

    values = np.empty((spec.size, len(KINETIC_SCALARS)))
    status = np.empty(spec.size, dtype=np.int8)
    reasons = np.empty(spec.size, dtype=object)
    intervals = np.empty(spec.size, dtype=np.int16)
    warm = np.empty(spec.size, dtype=np.int8)
    for k in range(spec.n_chunks):
        v, s, r, n, w = _read_chunk(parts, k)
        lo = k * spec.chunk_size
        values[lo:lo + s.size], status[lo:lo + s.size], intervals[lo:lo + s.size], warm[lo:lo + s.size] = v, s, n, w
        reasons[lo:lo + s.size] = [str(x) for x in r]
    shape, dims = spec.shape, spec.dims
    data = {}
    for j, (name, (desc, units)) in enumerate(KINETIC_SCALARS.items()):
        data[name] = (dims, values[:, j].reshape(shape), {"long_name": desc, "units": units})
    data["status"] = status_variable(dims, status.reshape(shape), KINETIC_STATUS, "outcome of the point: 0 solved, "
                                     "else why it failed (see reasons and the variable reason)")
    data["reason"] = (dims, reasons.reshape(shape), {"long_name": "one-line reason of the point's status"})
    data["chebyshev_intervals"] = (dims, intervals.reshape(shape), {
        "long_name": "Chebyshev intervals of the solution (n_points, or more after refinement; 0 if unsolved)",
        "units": "1"})
    data["warm_start"] = (dims, warm.reshape(shape), {
        "long_name": "1 where the solve warm-started from a neighbouring point converged, 0 otherwise", "units": "1"})
    info = sweepable_parameters(spec.base)
    coords = {path: (path, np.asarray(vals, dtype=float),
                     {"long_name": info[path]["description"], "units": info[path]["units"]})
              for path, vals in spec.axes}
    attrs = {
        "title": "grainflow kinetic-theory channel sweep",
        "source": f"grainflow {__version__}, grainflow.steady.kinetic.solve_kinetic (Chebyshev collocation)",
        "conventions": "dimensionless scalars: lengths in h, velocities in sqrt(g h), stresses in rho_b g h; "
                       "names ending in _si are SI",
        "problem": json.dumps(spec.base.to_dict(), sort_keys=True),
        "n_points": spec.n_points,
        "sweep_digest": spec.digest(),
        "sweep_spec": spec.to_json(),
    }
    return xr.Dataset(data, coords=coords, attrs=attrs)


# ---------------------------------------------------------------------------------------------
# Running
# ---------------------------------------------------------------------------------------------
def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def run_kinetic_sweep(base: KineticProblem, axes: dict, out, *, n_points=64, workers=None, scheduler=None,
                      progress=None, overwrite=False, chunk_size=DEFAULT_CHUNK_SIZE) -> SweepResult:
    r"""Run (or resume) a sweep of a kinetic-theory channel and write its NetCDF file.

    Parameters
    ----------
    base : KineticProblem
        Every parameter not on an axis (SI units: h [m], g [m s⁻²], ρ_p [kg m⁻³], d [m]).
    axes : dict
        Parameter path -> values: a number, a list, or a range string ``"start:stop:num"``
        (``":log"`` appended: geometric), distinct values in the units of the field (see
        :func:`sweepable_parameters`), e.g. ``{"mean_solid_fraction": np.linspace(0.1, 0.5, 100),
        "material.restitution": "0.7:0.99:100"}``. The dimensions of the file, in this order; the
        last varies fastest and carries the warm starts.
    out : path
        NetCDF file to write; its chunks go to ``<out>.parts/`` until it is complete.
    n_points : int
        Chebyshev intervals of each solve (refined where the profiles need more), in [8, 1024].
    workers : int, optional
        Local processes, up to 4 per core (default: the cores this process may use). Ignored with
        ``scheduler``.
    scheduler : str, optional
        Address of a Dask distributed scheduler: chunks run as tasks on its workers.
    progress : bool or None
        Show a progress bar (points, rate, time left) on stderr; None: when stderr is a terminal.
    overwrite : bool
        Replace an existing output file that holds another sweep.
    chunk_size : int
        Points per chunk (each chunk starts one point from the uniform start, the others from a
        neighbour); part of the sweep's identity, so a resumed sweep must give the same.

    Returns
    -------
    grainflow.sweep.SweepResult
        The file, the number of points and of failures, the chunks computed and reused, the
        wall-clock seconds and the count of each status.

    Raises
    ------
    InputError
        Before any file is touched: an unknown axis path (the message lists those allowed), a
        value outside its allowed range, a bad output path or scheduler, an output that holds
        another sweep (without ``overwrite``).
    """
    t0 = time.perf_counter()
    spec = KineticSweepSpec.from_inputs(base, axes, n_points=n_points, chunk_size=chunk_size)
    out = check_output_file("out", out)
    if workers is not None and scheduler is None:
        workers = validate.integer("workers", workers, 1, 4 * _cores(), "a number of processes (up to 4 per core)")
    if progress is None:
        progress = bool(getattr(sys.stderr, "isatty", lambda: False)())
    elif not isinstance(progress, (bool, np.bool_)):
        raise InputError("progress", "true, false or None (a terminal decides)", progress)
    parts = out.with_name(out.name + ".parts")
    if out.exists():
        if _completed_digest(out) == spec.digest():  # finished before: nothing to compute
            if parts.exists():
                lock = _WorkFolderLock(out, parts)
                try:
                    lock.acquire()
                    shutil.rmtree(parts)
                except InputError:
                    pass  # another run of the same sweep is finishing: its folder is its own
                finally:
                    lock.release()
            counts = _status_counts_from_file(out)
            return SweepResult(out, None, spec.size, sum(v for c, v in counts.items() if c != 0), 0, spec.n_chunks,
                               time.perf_counter() - t0, counts)
        if not overwrite:
            raise InputError("out", "a new file (or pass overwrite)", str(out), "the file exists and holds another sweep")
    client = _connect(scheduler) if scheduler else None  # fail before touching any file
    lock = _WorkFolderLock(out, parts).acquire()
    try:
        parts = _prepare_parts(spec, out)
        todo = [k for k in range(spec.n_chunks) if not _chunk_path(parts, k).exists()]
        reused = spec.n_chunks - len(todo)
        if progress and reused:
            print(f"grainflow kinetic sweep: resuming, {reused} of {spec.n_chunks} chunks already done", file=sys.stderr)
        done = spec.size - sum(spec.chunk_indices(k).shape[0] for k in todo)
        if client is not None:
            _run_dask(spec, todo, parts, client, progress, done)
        else:
            _run_local(spec, todo, parts, workers or _cores(), progress, done)
        ds = assemble(spec, parts)
        _write_netcdf(ds, out)
        counts = {int(c): int(v) for c, v in zip(*np.unique(ds["status"].values, return_counts=True))}
        shutil.rmtree(parts)
    finally:
        lock.release()
    return SweepResult(out, None, spec.size, sum(v for c, v in counts.items() if c != 0), len(todo), reused,
                       time.perf_counter() - t0, counts)


def _bar(spec, progress, done):
    if not progress:
        return None
    from tqdm import tqdm

    return tqdm(total=spec.size, initial=done, unit="pt", desc="kinetic sweep", file=sys.stderr, smoothing=0.1)


def _run_local(spec, todo, parts, workers, progress, done):
    if not todo:
        return
    if workers == 1 or len(todo) == 1:  # in this process, the bar point by point
        bar = _bar(spec, progress, done)
        try:
            for k in todo:
                result = compute_chunk(spec, k, on_point=None if bar is None else (lambda: bar.update(1)))
                _write_chunk(parts, k, result[1:])
        finally:
            if bar is not None:
                bar.close()
        return
    import multiprocessing
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    methods = multiprocessing.get_all_start_methods()
    ctx = multiprocessing.get_context("fork" if "fork" in methods else "spawn")
    bar = None
    with ProcessPoolExecutor(max_workers=min(workers, len(todo)), mp_context=ctx) as pool:
        try:
            pending = {pool.submit(compute_chunk, spec, k) for k in todo}
            bar = _bar(spec, progress, done)  # after the workers exist (no thread of it is forked)
            while pending:
                finished, pending = wait(pending, return_when=FIRST_COMPLETED)
                for fut in finished:
                    result = fut.result()
                    _write_chunk(parts, result[0], result[1:])
                    if bar is not None:
                        bar.update(result[2].size)
        except BaseException:
            pool.shutdown(wait=True, cancel_futures=True)
            raise
        finally:
            if bar is not None:
                bar.close()


def _run_dask(spec, todo, parts, client, progress, done):
    from dask.distributed import as_completed

    bar = _bar(spec, progress, done)
    try:
        with client:
            futures = client.map(compute_chunk, [spec] * len(todo), todo, pure=False)
            for fut in as_completed(futures):
                result = fut.result()
                _write_chunk(parts, result[0], result[1:])
                if bar is not None:
                    bar.update(result[2].size)
                fut.release()
    finally:
        if bar is not None:
            bar.close()
