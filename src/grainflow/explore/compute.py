r"""What the explorer computes for a state: the solution and its view, or a message; the regime map.

:func:`solve_state` is the page's one solve: the state's case (:meth:`ExploreState.case`)
run as ``grainflow run`` runs it (:meth:`grainflow.case.Case.run`), reduced to the figure's
content by :func:`grainflow.solution_plot.profile_view`. It never raises: bad input
(:class:`~grainflow.errors.InputError`), a solver that cannot vouch for its answer
(:class:`~grainflow.errors.SolverError`) and anything unexpected become a one-line
message for the page, and a result that is not finite is refused there too (the page
never draws a NaN).

:func:`regime_map` classifies a grid over (γ, δ) at the state's other parameters with the
sweep's compiled batch kernel (:func:`grainflow.sweep.compute_chunk`) and the criterion of
:func:`grainflow.maps.classify` (rounded, blunt, plug), so the map on the page is the map of
``grainflow map``.
"""

from __future__ import annotations

import functools
import math
import time
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError, SolverError, one_line
from .state import ExploreState

#: the regime map's axes: log-spaced γ and δ (the ranges of the sliders)
MAP_GAMMA = (1e-5, 1.0)
MAP_DELTA = (1e-4, 0.3)
MAP_POINTS = 36


def _warm_start_applies(case, start) -> bool:
    from ..steady.kinetic import KineticSolution

    if not (isinstance(start, KineticSolution) and case.is_kinetic) or case.is_dense or case.is_sweep:
        return False
    return start.intervals * (len(start.breakpoints) - 1) <= case.kinetic_intervals


@dataclass(frozen=True)
class Outcome:
    """One solve of the page: the state, its solution and view, or the message that replaces them.

    ``seconds`` is the time of the solve and its view (what the benchmark sets beside the page's redraw).
    """

    state: ExploreState
    solution: object = None
    view: object = None
    message: str | None = None
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return self.message is None


def message_of(exc: BaseException) -> str:
    """The one line the page shows for an exception: what was wrong, never a traceback."""
    if isinstance(exc, InputError):
        return f"input: {one_line(str(exc))}"
    if isinstance(exc, SolverError):
        return f"no solution: {one_line(str(exc))}"
    if isinstance(exc, FloatingPointError):
        return f"no solution: floating-point failure ({one_line(str(exc))})"
    return f"unexpected error ({type(exc).__name__}): {one_line(str(exc))}"


def solve_state(state: ExploreState, start=None) -> Outcome:
    """Solve the channel of ``state`` as ``grainflow run`` would solve its case file; never raises.

    ``start``: a kinetic solution of a neighbouring state (the page's last one) for Newton to start from,
    for a kinetic closure (not a dense rheology). It is used only where it changes nothing but the time: when
    it was not refined beyond the case's points (a refined start would carry its points over and give
    numbers of a finer mesh than ``grainflow run``'s); the answer is the same solution to Newton's tolerance
    (measured 1e-13 to 2e-11 in the pressure and velocity beside a cold solve, five times faster).
    """
    from ..solution_plot import is_finite_view, profile_view

    t0 = time.perf_counter()
    try:
        case = state.case()
        if start is not None and _warm_start_applies(case, start):
            from ..steady.kinetic import solve_kinetic

            solution = solve_kinetic(case.kinetic_problem(), n_points=case.kinetic_intervals, start=start)
        else:
            solution = case.run(progress=False)
        view = profile_view(solution)
        if not is_finite_view(view):
            raise SolverError("the solution has values that are not finite (beyond double precision)")
    except Exception as exc:  # noqa: BLE001 - the page shows every failure as a message, never a traceback
        return Outcome(state=state, message=message_of(exc), seconds=time.perf_counter() - t0)
    return Outcome(state=state, solution=solution, view=view, seconds=time.perf_counter() - t0)


@dataclass(frozen=True)
class RegimeMap:
    """Regime codes (0 rounded, 1 blunt, 2 plug, -1 no solution) on a (γ, δ) grid: ``codes[i_delta, i_gamma]``."""

    gamma: np.ndarray
    delta: np.ndarray
    codes: np.ndarray
    fixed: dict = field(default_factory=dict)


def map_parameters(state: ExploreState) -> dict:
    """The parameters of the map other than γ and δ: the state's (an SI state's ΔH from its solid fraction)."""
    if state.is_kinetic:
        raise InputError("model", "Haff's model for the regime map (it is a map of Haff's eigenproblem)",
                         state.model)
    fixed = {"wall_restitution": state.wall_restitution, "t": state.t, "q": state.q, "r": state.r, "a": state.a,
             "slip_length": state.slip_length}
    if state.si:
        fixed["free_space"] = state.case().problem().free_space_parameter
    else:
        fixed["free_space"] = state.free_space
    if state.wall_restitution_right is not None:
        fixed["wall_restitution_right"] = state.wall_restitution_right
    if state.slip_length_right is not None:
        fixed["slip_length_right"] = state.slip_length_right
    return fixed


def regime_map(state: ExploreState, n: int = MAP_POINTS) -> RegimeMap:
    """The regime map over (γ, δ) at the other parameters of ``state`` (Haff's model).

    Raises
    ------
    InputError
        For a kinetic closure's state, or fixed parameters out of range.
    """
    fixed = map_parameters(state)
    gamma, delta, codes = _map_codes(tuple(sorted(fixed.items())), n)
    return RegimeMap(gamma=gamma, delta=delta, codes=codes.copy(), fixed=fixed)


@functools.lru_cache(maxsize=32)
def _map_codes(fixed: tuple, n: int):
    """(γ, δ, codes) of the map at the parameters ``fixed`` (sorted items): cached, so that going back to a
    channel, a new page and the page after the server's warm-up get the map at once."""
    from ..maps import classify
    from ..sweep import SCALARS, SweepSpec, compute_chunk

    gamma = np.logspace(math.log10(MAP_GAMMA[0]), math.log10(MAP_GAMMA[1]), n)
    delta = np.logspace(math.log10(MAP_DELTA[0]), math.log10(MAP_DELTA[1]), n)
    spec = SweepSpec.from_inputs(gamma=tuple(gamma), delta=tuple(delta), chunk_size=n * n, **dict(fixed))
    _, values, status = compute_chunk(spec.to_json(), 0, parallel=False)
    j = {name: i for i, name in enumerate(SCALARS)}
    ok = status == 0
    with np.errstate(invalid="ignore", divide="ignore"):
        codes = classify(values[:, j["mean_flow_velocity"]], values[:, j["center_flow_velocity"]],
                         values[:, j["plug_fraction"]])
    codes = np.where(ok, codes, -1).reshape(n, n).T  # rows: delta (the sweep's order is gamma, delta)
    return gamma, delta, codes


def state_at_map_point(state: ExploreState, gamma: float, delta: float) -> ExploreState:
    """The state with the map's (γ, δ): dimensionless directly; SI through ε = √(1 − γ/b) and h = d/δ."""
    gamma = float(np.clip(gamma, *MAP_GAMMA))
    delta = float(np.clip(delta, *MAP_DELTA))
    if not state.si:
        return state.replace(gamma=float(f"{gamma:.4g}"), delta=float(f"{delta:.4g}"))
    eps = math.sqrt(max(0.0, 1.0 - gamma))  # b = 1 on the page
    return state.replace(restitution=float(f"{eps:.6g}"), channel_width=float(f"{state.grain_diameter / delta:.5g}"))


def map_point(state: ExploreState) -> tuple | None:
    """(γ, δ) of the state on the map, None for a kinetic closure or an SI state that is not valid."""
    if state.is_kinetic:
        return None
    if not state.si:
        return state.gamma, state.delta
    try:
        p = state.case().problem()
    except InputError:
        return None
    return p.gamma, p.delta


__all__ = ["MAP_DELTA", "MAP_GAMMA", "Outcome", "RegimeMap", "map_point", "message_of", "regime_map", "solve_state",
           "state_at_map_point"]
