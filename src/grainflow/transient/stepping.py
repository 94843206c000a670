"""The driver: :func:`solve_transient` and the time loop around the SDIRK2 step.

The loop takes the step the controller proposes (cut to land on the snapshot times and on
t_end), solves it (:func:`~.sdirk._sdirk2_step`), accepts or rejects it on the filtered
error estimate, and records the accepted state (:class:`~.state._RunState`); it stops at the
first outcome of :data:`~.result.OUTCOMES`.
"""

from __future__ import annotations

import json
import math
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, SolverError
from ..problem import ChannelProblem
from .chebyshev import chebyshev_grid
from .discretisation import Discretisation, default_points
from .result import _RATE_KEYS, TransientSolution, _development_time
from .sdirk import SDIRK_GAMMA, _NewtonFailure, _sdirk2_step
from .state import _load_checkpoint, _RunState


# ---------------------------------------------------------------------------------------------
# Arguments, defaults and the initial state
# ---------------------------------------------------------------------------------------------
def _check_numerics(points, t_end, rtol, atol, dt_initial, dt_max, fixed_dt, steady_tol,
                    collapse_fraction, output_times):
    if isinstance(points, bool) or not isinstance(points, (int, np.integer)) or points < 8 or points > 512 \
            or points % 2:
        raise InputError("points", "an even integer in [8, 512] (Chebyshev intervals)", points)
    for name, val, lo, hi in (("t_end", t_end, 0.0, 1e12), ("rtol", rtol, 1e-13, 1e-1), ("atol", atol, 1e-16, 1.0),
                              ("dt_initial", dt_initial, 1e-14, 1e6), ("dt_max", dt_max, 1e-12, 1e12),
                              ("steady_tol", steady_tol, 0.0, 1.0), ("collapse_fraction", collapse_fraction, 0.0, 0.5)):
        if isinstance(val, bool) or not isinstance(val, (int, float, np.floating)) or not math.isfinite(val) \
                or not (lo < val <= hi if name in ("t_end", "dt_initial", "dt_max", "rtol", "atol") else lo <= val <= hi):
            raise InputError(name, f"a number in {'(' if name in ('t_end', 'dt_initial', 'dt_max', 'rtol', 'atol') else '['}"
                             f"{lo:g}, {hi:g}]", val)
    if fixed_dt is not None and (isinstance(fixed_dt, bool) or not isinstance(fixed_dt, (int, float))
                                 or not math.isfinite(fixed_dt) or fixed_dt <= 0 or fixed_dt > t_end):
        raise InputError("fixed_dt", "a number in (0, t_end]", fixed_dt)
    if output_times is not None:
        ot = np.asarray(output_times, dtype=float)
        if ot.ndim != 1 or not np.all(np.isfinite(ot)) or np.any(ot < 0) or np.any(ot > t_end) \
                or np.any(np.diff(ot) <= 0):
            raise InputError("output_times", "increasing times in [0, t_end]", output_times)


def initial_state(problem: ChannelProblem, points: int, initial="rest", initial_thermal_velocity=None,
                  steady=None):
    """Nodal (U, V) to start from.

    ``"rest"``: U = 0 and a uniform V (``initial_thermal_velocity``, by default the
    uniform V with the steady pressure: V = √(P₀ΔH/3t)); ``"steady"``: the steady
    solver's state; a callable ``f(Y) -> (U, V)``: any profiles (V > 0).
    """
    grid = chebyshev_grid(points)
    if isinstance(initial, str) and initial == "rest":
        if initial_thermal_velocity is None:
            if steady is None:
                raise InputError("initial_thermal_velocity", "a positive number (no steady state to take it from)", None)
            initial_thermal_velocity = math.sqrt(steady.scalars["pressure"] * problem.free_space / (3.0 * problem.t))
        v0 = initial_thermal_velocity
        if isinstance(v0, bool) or not isinstance(v0, (int, float)) or not math.isfinite(v0) or not 0 < v0 <= 1e6:
            raise InputError("initial_thermal_velocity", "a number in (0, 1e6]", v0)
        return np.zeros(grid.n + 1), np.full(grid.n + 1, float(v0))
    if isinstance(initial, str) and initial == "steady":
        if steady is None:
            raise InputError("initial", "'rest' or a callable when the steady state is not solved", initial)
        ev = steady.evaluate(grid.y)
        return ev["flow_velocity"].copy(), ev["thermal_velocity"].copy()
    if callable(initial):
        u, v = (np.asarray(a, dtype=float) * np.ones_like(grid.y) for a in initial(grid.y.copy()))
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(v)) and np.all(v > 0)):
            raise InputError("initial", "profiles with finite U and finite V > 0", "callable")
        return u, v
    raise InputError("initial", "'rest', 'steady' or a callable Y -> (U, V)", initial)


def _default_output_times(t_end):
    return np.unique(np.r_[0.0, np.geomspace(min(1e-2, t_end), t_end, 60)])


# ---------------------------------------------------------------------------------------------
# Driver
# ---------------------------------------------------------------------------------------------
def solve_transient(problem: ChannelProblem, t_end: float = 1e3, *, initial="rest",
                    initial_thermal_velocity: float | None = None, points: int | None = None,
                    rtol: float = 1e-4, atol: float = 1e-9, dt_initial: float = 1e-4, dt_max: float | None = None,
                    fixed_dt: float | None = None, output_times=None, stop_at_steady: bool = True,
                    steady_tol: float = 1e-10, collapse_fraction: float = 1e-6, runaway_factor: float = 1e6,
                    source=None, steady=True, newton_tol: float = 1e-10, max_newton: int = 25,
                    checkpoint=None, checkpoint_every: float = 30.0, progress: bool = False) -> TransientSolution:
    r"""Integrate the transient channel equations (package docstring; derived in docs/model.md, Transient flow) in time.

    Parameters
    ----------
    problem : ChannelProblem
        The physics (any walls, slip included).
    t_end : float
        Last time τ (units √(h/g)).
    initial : {"rest", "steady"} or callable
        Start from rest with uniform V, from the steady solver's state, or from
        ``initial(Y) -> (U, V)`` (see :func:`initial_state`).
    initial_thermal_velocity : float, optional
        The uniform V of ``"rest"`` (units √(gh)); default the V whose pressure is
        the steady one, √(P₀ΔH/3t).
    points : int, optional
        Chebyshev intervals (even: Y = 1/2 is a point). Default
        :func:`default_points`: about 8 points per Airy length of the band, which puts
        the steady state within 1e-7 of the steady solver on the paper's cases.
    rtol, atol : float
        Local error tolerances, relative and absolute (units √(gh)), of U and V; the
        relative part uses at least 10⁻³ of each field's maximum.
    dt_initial, dt_max : float
        First and largest step (``dt_max`` default t_end/10).
    fixed_dt : float, optional
        Constant step instead of the controller (for convergence studies).
    output_times : array_like, optional
        Snapshot times (default 0 and 60 log-spaced times up to t_end); the final
        state is always a snapshot.
    stop_at_steady : bool
        Stop when max(|ΔU|/max|U|, |Δ ln V|)/Δτ < ``steady_tol``.
    collapse_fraction, runaway_factor : float
        Stop with outcome "collapse" when max V < collapse_fraction · initial max V,
        or "runaway" when max V > runaway_factor · initial max V.
    source : callable, optional
        ``source(τ) -> (S_U, S_z)`` nodal forcing added to ∂τU and ∂τz
        (manufactured solutions).
    steady : bool or ChannelSolution
        Solve (True), give, or skip (False) the steady state used for the default
        initial V, the development time and the final comparison.
    newton_tol, max_newton : float, int
        Newton tolerance (on U relative and ln V) and iteration limit per stage.
    checkpoint : path, optional
        File (``.npz``) to which the run state is written every ``checkpoint_every``
        seconds of wall time, at snapshots and on interruption; an existing
        checkpoint of the same run is resumed (the result is identical to an
        uninterrupted run).
    progress : bool
        A tqdm bar on simulated time.

    Returns
    -------
    TransientSolution

    Raises
    ------
    InputError
        Bad arguments (named, with their range).
    SolverError
        The step size underflowed (the message gives τ and the Newton failure).
    """
    ctl, numerics, steady_sol = _prepare(problem, t_end, steady, initial, initial_thermal_velocity, points, rtol, atol,
                                         dt_initial, dt_max, fixed_dt, output_times, stop_at_steady, steady_tol,
                                         collapse_fraction, runaway_factor, source, newton_tol, max_newton,
                                         checkpoint_every)
    disc = Discretisation(problem, ctl.points)
    meta = json.dumps({"problem": problem.to_dict(), "numerics": numerics,
                       "output_times": [float(x) for x in ctl.out_times], "source": source is not None}, sort_keys=True)
    run = _begin(disc, checkpoint, meta, ctl, initial, initial_thermal_velocity, steady_sol)
    outcome = _integrate(run, ctl, progress)
    return _result(run, outcome, steady_sol, numerics)


@dataclass(frozen=True)
class _Controls:
    """The numerical arguments of :func:`solve_transient` that the time loop uses (checked, defaults filled in)."""

    points: int
    t_end: float
    out_times: np.ndarray
    rtol: float
    atol: float
    dt_initial: float
    dt_max: float
    fixed_dt: float | None
    stop_at_steady: bool
    steady_tol: float
    collapse_fraction: float
    runaway_factor: float
    source: object  # callable τ -> (S_U, S_z), or None
    newton_tol: float
    max_newton: int
    checkpoint_every: float


def _prepare(problem, t_end, steady, initial, initial_thermal_velocity, points, rtol, atol, dt_initial, dt_max,
             fixed_dt, output_times, stop_at_steady, steady_tol, collapse_fraction, runaway_factor, source,
             newton_tol, max_newton, checkpoint_every):
    """Check the arguments of :func:`solve_transient` and fill in the defaults.

    Returns
    -------
    ctl : _Controls
    numerics : dict
        The numerical arguments as recorded in the result (and in the checkpoint's identity).
    steady_sol : ChannelSolution or None
        The steady state (solved, given, or None when skipped or when the steady solver fails).
    """
    if not isinstance(problem, ChannelProblem):
        raise InputError("problem", "a ChannelProblem", type(problem).__name__)
    if points is None:
        points = default_points(problem)
    if dt_max is None:
        dt_max = t_end / 10.0 if (isinstance(t_end, (int, float)) and math.isfinite(t_end) and t_end > 0) else 1.0
    _check_numerics(points, t_end, rtol, atol, dt_initial, dt_max, fixed_dt, steady_tol, collapse_fraction,
                    output_times)
    steady_sol = _steady_state(problem, steady)
    out_times = _default_output_times(t_end) if output_times is None else np.asarray(output_times, dtype=float)
    numerics = dict(t_end=float(t_end), points=int(points), rtol=rtol, atol=atol, dt_initial=dt_initial,
                    dt_max=float(dt_max), fixed_dt=fixed_dt if fixed_dt is None else float(fixed_dt),
                    stop_at_steady=bool(stop_at_steady), steady_tol=steady_tol, collapse_fraction=collapse_fraction,
                    runaway_factor=runaway_factor, newton_tol=newton_tol, max_newton=max_newton,
                    initial=initial if isinstance(initial, str) else "callable",
                    initial_thermal_velocity=initial_thermal_velocity)
    ctl = _Controls(points=points, t_end=t_end, out_times=out_times, rtol=rtol, atol=atol, dt_initial=dt_initial,
                    dt_max=dt_max, fixed_dt=fixed_dt, stop_at_steady=stop_at_steady, steady_tol=steady_tol,
                    collapse_fraction=collapse_fraction, runaway_factor=runaway_factor, source=source,
                    newton_tol=newton_tol, max_newton=max_newton, checkpoint_every=checkpoint_every)
    return ctl, numerics, steady_sol


def _steady_state(problem, steady):
    """The steady state of ``steady`` = True (solved; None if the steady solver fails), False/None, or a solution."""
    if steady is True:
        from ..solution import solve_steady

        try:
            return solve_steady(problem)
        except SolverError:
            return None
    elif steady is not False and steady is not None:
        return steady
    return None


def _begin(disc, checkpoint, meta, ctl, initial, initial_thermal_velocity, steady_sol) -> _RunState:
    """The run resumed from ``checkpoint`` if it holds this run (``meta``), else started from ``initial``."""
    ck = Path(checkpoint) if checkpoint is not None else None
    saved = _load_checkpoint(ck, meta)
    if saved is not None:
        return _RunState.resume(disc, ck, meta, saved)
    u0, v0 = initial_state(disc.problem, ctl.points, initial, initial_thermal_velocity, steady_sol)
    dt = float(ctl.fixed_dt if ctl.fixed_dt is not None else ctl.dt_initial)
    return _RunState.start(disc, ck, meta, u0, v0, dt, ctl.out_times)


# ---------------------------------------------------------------------------------------------
# The time loop
# ---------------------------------------------------------------------------------------------
def _integrate(run: _RunState, ctl: _Controls, progress: bool) -> str:
    """Step ``run`` until an outcome (returned: a key of OUTCOMES); on an interruption, save the checkpoint."""
    outcome = "end_time"
    bar = _progress_bar(run.tau, ctl.t_end) if progress else None
    run.last_save = _time.monotonic()
    from threadpoolctl import threadpool_limits

    # The dense systems are small (≤ 1026 rows): BLAS threads only fight each other
    # (measured 10x slower with 2 threads on this 2-core machine).
    limiter = threadpool_limits(limits=1, user_api="blas")
    try:
        outcome = _loop(run, ctl, bar)
        if bar is not None:
            _close_progress_bar(bar, run.tau, ctl.t_end, outcome)
    except KeyboardInterrupt:
        run.save()
        raise
    finally:
        limiter.restore_original_limits()
        if bar is not None:
            bar.close()
    return outcome


def _loop(run: _RunState, ctl: _Controls, bar) -> str:
    """Take steps until the last accepted state reaches an outcome (returned)."""
    while True:
        outcome = _outcome(run, ctl)
        if outcome is not None:
            return outcome
        step, hit, k_out = _next_step(run, ctl)
        try:
            y_new, stages, err = _sdirk2_step(run.disc, run.y, run.tau, step, ctl.source, ctl.newton_tol,
                                              ctl.max_newton)
        except _NewtonFailure as exc:
            _newton_failed(run, ctl, step, exc)
            continue
        if ctl.fixed_dt is None and not _control_step(run, ctl, y_new, err, step, hit):
            continue
        _accept(run, ctl, y_new, stages, step, hit, k_out)
        if bar is not None:  # tqdm redraws at most every mininterval
            bar.set_postfix_str(f"Δτ={step:.2g}, Q={run.series['mean_flow_velocity'][-1]:.5g}", refresh=False)
            bar.update(min(run.tau, float(ctl.t_end)) - bar.n)


def _outcome(run: _RunState, ctl: _Controls) -> str | None:
    """The outcome already reached by the last accepted state (also on resume), or None to go on."""
    vmax = run.series["max_thermal_velocity"][-1]
    if vmax < ctl.collapse_fraction * run.vmax0:
        return "collapse"
    if vmax > ctl.runaway_factor * run.vmax0:
        return "runaway"
    if ctl.stop_at_steady and run.series["rate_of_change"][-1] < ctl.steady_tol:
        return "steady"
    if run.tau >= ctl.t_end * (1 - 1e-14):
        return "end_time"
    return None


def _next_step(run: _RunState, ctl: _Controls):
    """(step, hit, k_out): the proposed step, cut to end on the next snapshot time (hit) or on t_end."""
    tau, out_times = run.tau, ctl.out_times
    step = run.dt
    hit = False
    k_out = run.counters["next_out"]
    if k_out < len(out_times) and tau + step >= out_times[k_out] - 1e-12 * max(1.0, out_times[k_out]):
        step, hit = out_times[k_out] - tau, True
    if tau + step > ctl.t_end:
        step = ctl.t_end - tau
    return step, hit, k_out


def _newton_failed(run: _RunState, ctl: _Controls, step, exc: _NewtonFailure):
    """A stage's Newton failed: quarter the step, or raise SolverError (fixed step, persistent failure, underflow)."""
    tau, counters = run.tau, run.counters
    if ctl.fixed_dt is not None:
        raise SolverError(f"Newton failed at τ = {tau:.6g} with the fixed step {step:.3g}: {exc}") from None
    counters["rejected"] += 1
    if counters["rejected"] > 200 and counters["rejected"] > counters["steps"] / 4:
        vr = run.series["min_thermal_velocity"][-1] / run.series["max_thermal_velocity"][-1]
        run.save()
        raise SolverError(
            f"the time step keeps failing at τ = {tau:.6g} ({counters['rejected']} rejected steps; "
            f"min V / max V = {vr:.1e}): a plug this cold is beyond double precision in this "
            "formulation (the viscosity ∝ 1/V spans more than 1e10); see docs/user-guide.md") from None
    run.dt = step / 4.0
    if run.dt < 1e-13 * max(1.0, tau):
        raise SolverError(f"step size underflow at τ = {tau:.6g}: {exc}") from None


def _control_step(run: _RunState, ctl: _Controls, y_new, err, step, hit) -> bool:
    """Accept (True) or reject (False) the step on its error estimate ``err``, and set the next step size."""
    rtol, atol = ctl.rtol, ctl.atol
    u_a, w_a = run.disc.split(run.y)
    u_b, w_b = run.disc.split(y_new)
    # errors in U and in V = e^w (δV = V δw), each relative to the field where
    # it matters, with a floor of 1e-3 of its maximum: in a cooling plug ln V
    # races down at a rate ∝ 1/V, which nobody needs resolved to rtol.
    ua = np.maximum(np.abs(u_a), np.abs(u_b))
    va = np.exp(np.maximum(w_a, w_b))
    v_new = np.exp(w_b)
    sc = np.r_[atol + rtol * np.maximum(ua, 1e-3 * ua.max()),
               (atol + rtol * np.maximum(va, 1e-3 * va.max())) / v_new]
    en = float(np.sqrt(np.mean((err / sc) ** 2)))
    fac = 0.9 * en ** -0.5 if en > 0 else 4.0
    if en > 1.0:
        run.counters["rejected"] += 1
        run.dt = step * max(0.2, fac)
        if run.dt < 1e-13 * max(1.0, run.tau):
            raise SolverError(f"step size underflow at τ = {run.tau:.6g} (error estimate {en:.3g})")
        return False
    dt_new = step * min(4.0, max(0.2, fac))
    run.dt = min(max(run.dt, dt_new) if hit else dt_new, ctl.dt_max)
    return True


def _accept(run: _RunState, ctl: _Controls, y_new, stages, step, hit, k_out):
    """Advance ``run`` to the accepted ``y_new``: energy integrals, series, snapshot, checkpoint."""
    g = SDIRK_GAMMA
    disc, counters, out_times, tau = run.disc, run.counters, ctl.out_times, run.tau
    counters["steps"] += 1
    counters["newton_iterations"] += stages[0].iterations + stages[1].iterations
    r1, r2 = (disc.energy_rates(s.y, tau=tau + c * step) for s, c in zip(stages, (g, 1.0)))
    run.cum += step * np.array([(1 - g) * r1[k] + g * r2[k] for k in _RATE_KEYS])
    u_a, w_a = disc.split(run.y)
    u_b, w_b = disc.split(y_new)
    rate = max(np.max(np.abs(u_b - u_a)) / max(np.max(np.abs(u_b)), 1e-300), np.max(np.abs(w_b - w_a))) / step
    tau += step
    if hit and abs(tau - out_times[k_out]) < 1e-9 * max(1.0, tau):
        tau = float(out_times[k_out])
    run.tau, run.y = tau, y_new
    run.record(run.y, tau, step, rate)
    if hit and counters["next_out"] < len(out_times) and tau >= out_times[counters["next_out"]]:
        run.snapshot(run.y, tau)
        counters["next_out"] += 1
        if run.ck is not None:
            run.save()
            run.last_save = _time.monotonic()
    if run.ck is not None and _time.monotonic() - run.last_save > ctl.checkpoint_every:
        run.save()
        run.last_save = _time.monotonic()


def _progress_bar(tau, t_end):
    """A tqdm bar on simulated time, from ``tau`` to ``t_end``."""
    from tqdm import tqdm

    # tqdm puts its own ", " before a postfix: the format must not add another
    return tqdm(total=float(t_end), initial=tau, unit="τ", desc="transient",
                bar_format="{l_bar}{bar}| τ = {n:.4g}/{total:.4g} [{elapsed}<{remaining}{postfix}]")


def _close_progress_bar(bar, tau, t_end, outcome):
    """Fill the bar to the time actually run and show the outcome."""
    # the run may stop before t_end (steady state, collapse, runaway): the bar then ends at 100 %
    # of the time actually run, with the outcome in place of the step size
    bar.total = max(min(tau, float(t_end)), bar.n)
    bar.set_postfix_str(f"{outcome.replace('_', ' ')}" + (f" before t_end = {float(t_end):.4g}"
                                                         if tau < float(t_end) * (1 - 1e-14) else ""),
                        refresh=False)
    bar.update(bar.total - bar.n)
    bar.refresh()


# ---------------------------------------------------------------------------------------------
# The result
# ---------------------------------------------------------------------------------------------
def _result(run: _RunState, outcome: str, steady_sol, numerics) -> TransientSolution:
    """The final snapshot and checkpoint, the comparison with the steady state, and the result."""
    if not run.snap_t or run.snap_t[-1] != run.tau:
        run.snapshot(run.y, run.tau)
    run.save()

    series, counters = run.series, run.counters
    comparison = {}
    dev = math.nan
    if steady_sol is not None:
        sc_ = steady_sol.scalars
        comparison = {
            "pressure": series["pressure"][-1] / sc_["pressure"] - 1.0,
            "center_flow_velocity": series["center_flow_velocity"][-1] / sc_["center_flow_velocity"] - 1.0,
            "mean_flow_velocity": series["mean_flow_velocity"][-1] / sc_["mean_flow_velocity"] - 1.0,
        }
        dev = _development_time(series["time"], series["mean_flow_velocity"], sc_["mean_flow_velocity"])
    return TransientSolution(
        problem=run.disc.problem, y=run.disc.grid.y.copy(), times=np.array(run.snap_t),
        flow_velocity=np.array(run.snap_u), thermal_velocity=np.array(run.snap_v),
        series={k: np.array(v) for k, v in series.items()}, outcome=outcome, outcome_time=float(run.tau),
        development_time=dev, steady=steady_sol, comparison=comparison, numerics=numerics,
        stats=dict(steps=counters["steps"], rejected=counters["rejected"],
                   newton_iterations=counters["newton_iterations"], resumed=int(run.resumed)),
    )
