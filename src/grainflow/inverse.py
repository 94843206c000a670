r"""Inverse problems: the wall restitution for a wall thermal velocity, the free space or φ̄ for a discharge.

* **e_w from V0.** Haff's own procedure fixes V0 = V(wall) and reads off the rest;
  here the model is asked which wall restitution gives a wanted V0, all else fixed.
  V0 rises strictly with e_w (a less dissipative wall keeps the grains next to it
  hotter), so the root is bracketed by e_w = 0 and e_w = 1 (1 − 1e-12 for elastic
  grains, which need a dissipative wall) and found by Brent's method on the fast
  solver. A V0 outside the reachable range is an error stating the range.
* **ΔH from the discharge.** The eigenproblem does not involve ΔH: P0 and the shape
  of V and U are independent of it, and [16] scales the amplitude as
  :math:`V, U \propto \sqrt{\Delta H}`. So the mean flow velocity (the dimensionless
  discharge per unit width) is :math:`\bar U(\Delta H) = \bar U(\Delta H_1)\sqrt{\Delta H/\Delta H_1}`
  and the wanted ΔH is explicit: :math:`\Delta H = \Delta H_1(\bar U_*/\bar U(\Delta H_1))^2`,
  reachable for :math:`\Delta H < 1`.
* **φ̄ from the discharge, any closure.** For the general kinetic-theory channel
  (:class:`~grainflow.steady.kinetic.KineticProblem`) no scaling law gives the discharge:
  :func:`mean_solid_fraction_for` scans φ̄ with warm-started solves, then finds the root by
  Brent's method. The discharge peaks at some φ̄ (little flows in a dilute channel, little in a
  nearly packed one), so a target may be reached twice: the scan says so, with both roots.
"""

from __future__ import annotations

import dataclasses
import itertools
import math

from scipy.optimize import brentq

from .errors import InputError
from .problem import ChannelProblem
from .solution import ChannelSolution, solve_steady


def _with(problem: ChannelProblem, **changes) -> ChannelProblem:
    return dataclasses.replace(problem, **changes)


def wall_restitution_for(problem: ChannelProblem, wall_thermal_velocity: float, *, xtol=1e-13, **numerics):
    """The e_w (both walls) whose solution has V(wall) = ``wall_thermal_velocity``; returns (e_w, solution).

    ``problem`` supplies everything else (its own e_w is ignored).

    Raises
    ------
    InputError
        If the target is not a positive number within the reachable range (the message gives the range).
    """
    if not problem.symmetric:
        raise InputError("wall_restitution_right", "absent (the inverse problem sets both walls)", "given")
    target = float(wall_thermal_velocity)
    if not (math.isfinite(target) and target > 0):
        raise InputError("wall_thermal_velocity", "a positive number", wall_thermal_velocity)
    e_hi = 1.0 if problem.gamma > 0 else 1.0 - 1e-12

    def v0(e):
        return solve_steady(_with(problem, wall_restitution=e), n_points=3,
                            **numerics).wall_thermal_velocity

    lo, hi = v0(0.0), v0(e_hi)
    if not lo <= target <= hi:
        raise InputError("wall_thermal_velocity", f"in the reachable range [{lo:.6g}, {hi:.6g}] (e_w from 0 to "
                         f"{'1' if e_hi == 1 else '1 - 1e-12'}) for these parameters", target)
    if target == lo:
        e = 0.0
    elif target == hi:
        e = e_hi
    else:
        e = brentq(lambda x: v0(x) - target, 0.0, e_hi, xtol=xtol, rtol=1e-15)
    return e, solve_steady(_with(problem, wall_restitution=e), **numerics)


def free_space_for(problem: ChannelProblem, mean_flow_velocity: float, **numerics):
    r"""The ΔH whose solution has the wanted mean flow velocity (dimensionless discharge); returns (ΔH, solution).

    Uses :math:`\bar U \propto \sqrt{\Delta H}` (the eigenproblem is independent of ΔH),
    checked on the returned solution.
    """
    target = float(mean_flow_velocity)
    if not (math.isfinite(target) and target > 0):
        raise InputError("mean_flow_velocity", "a positive number", mean_flow_velocity)
    ref: ChannelSolution = solve_steady(problem, n_points=3, **numerics)
    dh = problem.free_space * (target / ref.mean_flow_velocity) ** 2
    top = ref.mean_flow_velocity * math.sqrt(1.0 / problem.free_space)
    if not 0 < dh < 1:
        raise InputError("mean_flow_velocity", f"below {top:.6g} (the value at Delta H -> 1) for these parameters",
                         target)
    return dh, solve_steady(_with(problem, free_space=dh), **numerics)


# ---------------------------------------------------------------------------------------------
# The general kinetic-theory channel: the mean solid fraction for a discharge
# ---------------------------------------------------------------------------------------------
#: the targets of :func:`mean_solid_fraction_for`: name -> (the solution's attribute, units in messages)
_KINETIC_TARGETS = {
    "discharge_si": ("discharge_si", "kg s^-1 m^-1"),
    "mean_flow_velocity": ("mean_flow_velocity", "(units of sqrt(g h))"),
}


def mean_solid_fraction_for(problem, discharge_si=None, *, mean_flow_velocity=None, bracket=None, scan_points=33,
                            xtol=1e-13, n_points=64, **numerics):
    r"""The mean solid fraction φ̄ whose kinetic solution carries a wanted discharge; returns (φ̄, solution).

    Give exactly one target: the discharge ρ_p ∫φu dy per unit channel depth
    (:attr:`~grainflow.steady.kinetic.KineticSolution.discharge_si`) or the dimensionless mean
    flow velocity (1/h)∫u dy/√(gh). ``problem`` supplies everything else (its own φ̄ is ignored).

    The discharge need not be monotone in φ̄ (dilute channels carry little, and so do nearly packed
    ones: it has a peak in between). So φ̄ is first *scanned* over ``bracket`` with warm-started
    solves (each from the previous one), a peak or trough between scan points is located, and the
    root is found by Brent's method (:func:`scipy.optimize.brentq`) in the one scan interval where
    the target is crossed, every solve warm-started from the nearest one done. A target crossed
    twice or more in ``bracket`` is refused with the approximate roots: narrow ``bracket`` to the
    branch you want. Roots closer together than the scan spacing are not resolved (raise
    ``scan_points``).

    The linear algebra runs on one BLAS thread (the matrices are small: a thread pool only slows
    them down).

    Parameters
    ----------
    problem : grainflow.steady.kinetic.KineticProblem
    discharge_si : float, optional
        Wanted discharge [kg s⁻¹ m⁻¹] (disks: kg s⁻¹), > 0.
    mean_flow_velocity : float, optional
        Wanted width mean of u in units of √(g h), > 0 (instead of ``discharge_si``).
    bracket : (float, float), optional
        The φ̄ interval searched, 0 < lo < hi < φ_max (default: 1 % to 97 % of the closure's φ_max).
    scan_points : int
        φ̄ values of the scan, evenly spaced over ``bracket``, in [3, 1000].
    xtol : float
        Absolute tolerance on φ̄ of Brent's method, in [1e-15, 1e-3].
    n_points : int
        Chebyshev intervals of every solve (:func:`~grainflow.steady.kinetic.solve_kinetic`).
    **numerics
        Other keywords of :func:`~grainflow.steady.kinetic.solve_kinetic` (``tol``,
        ``max_iterations``, ``refine``), for every solve.

    Returns
    -------
    (float, KineticSolution)
        φ̄ and the solution of ``problem`` at it.

    Raises
    ------
    InputError
        Naming the target, for a target that is not a positive number or is outside the reachable
        range (the message gives the range over ``bracket`` and where it peaks); naming
        ``bracket`` for a bad bracket or a target reached more than once in it (with the roots).
    SolverError
        When no scan point could be solved, or a solve in the root's interval fails.
    """
    import numpy as np
    from scipy.optimize import minimize_scalar
    from threadpoolctl import threadpool_limits

    from .errors import SolverError
    from .steady.kinetic import KineticProblem, solve_kinetic
    from .validate import Interval, integer, real

    if not isinstance(problem, KineticProblem):
        raise InputError("problem", "a grainflow.steady.kinetic.KineticProblem", problem)
    given = {k: v for k, v in (("discharge_si", discharge_si), ("mean_flow_velocity", mean_flow_velocity))
             if v is not None}
    if len(given) != 1:
        raise InputError("discharge_si", "given, or left out when mean_flow_velocity is given (exactly one target)",
                         "both" if given else None)
    (name, raw), = given.items()
    attr, units = _KINETIC_TARGETS[name]
    target = real(name, raw, Interval(0.0, math.inf, lo_open=True, hi_open=True))
    phi_max = problem.closure.phi_max
    if bracket is None:
        lo, hi = 0.01 * phi_max, 0.97 * phi_max
    else:
        if not isinstance(bracket, (tuple, list)) or len(bracket) != 2:
            raise InputError("bracket", f"two mean solid fractions (lo, hi) with 0 < lo < hi < {phi_max:g}", bracket)
        lo = real("bracket", bracket[0], Interval(0.0, phi_max, lo_open=True, hi_open=True))
        hi = real("bracket", bracket[1], Interval(lo, phi_max, lo_open=True, hi_open=True))
    scan_points = integer("scan_points", scan_points, 3, 1000)
    xtol = real("xtol", xtol, Interval(1e-15, 1e-3))
    done = {}  # φ̄ -> solution

    def solve(phi):
        phi = float(phi)
        if phi in done:
            return done[phi]
        p = _with(problem, mean_solid_fraction=phi)
        near = min(done, key=lambda x: (abs(x - phi), x)) if done else None
        sol = None
        if near is not None:
            try:
                sol = solve_kinetic(p, n_points=n_points, start=done[near], **numerics)
            except SolverError:
                sol = None  # too far from its neighbour: the solver's own start
        if sol is None:
            sol = solve_kinetic(p, n_points=n_points, **numerics)
        done[phi] = sol
        return sol

    def value(phi):
        return float(getattr(solve(phi), attr))

    def at(phi):  # the value at phi, or None where the solver fails
        try:
            return value(phi)
        except SolverError:
            return None

    with threadpool_limits(limits=1, user_api="blas"):
        grid = np.linspace(lo, hi, scan_points)
        scan = [(float(x), at(x)) for x in grid]
        failed = [x for x, f in scan if f is None]
        pts = [(x, f) for x, f in scan if f is not None]
        if not pts:
            raise SolverError(f"no solution at any of the {scan_points} mean solid fractions from {lo:g} to {hi:g}")
        # outside the scan's values: locate an interior peak and trough between scan points (the
        # target may still be reached near one; if not, they bound the reachable range)
        fs = [f for _, f in pts]
        if target > max(fs) or target < min(fs):
            for sign in (-1.0, 1.0):  # minimize -f for the peak, f for the trough
                k = int(np.argmin([sign * f for f in fs]))
                if not 0 < k < len(pts) - 1:
                    continue

                def objective(x, sign=sign):
                    f = at(x)
                    return math.inf if f is None else sign * f

                res = minimize_scalar(objective, bounds=(pts[k - 1][0], pts[k + 1][0]), method="bounded",
                                      options={"xatol": 1e-6 * (hi - lo)})
                if at(res.x) is not None:
                    pts = sorted([*pts, (float(res.x), at(res.x))])
            fs = [f for _, f in pts]
        roots, intervals = [], []
        for (x0, f0), (x1, f1) in itertools.pairwise(pts):
            if f0 == target:
                roots.append(x0)
            elif (f0 - target) * (f1 - target) < 0:
                intervals.append((x0, x1))
                roots.append(x0 + (target - f0) * (x1 - x0) / (f1 - f0))  # approximate, for messages
        if fs[-1] == target:
            roots.append(pts[-1][0])
        if not roots:
            k = int(np.argmax(fs))
            top = f" (largest at mean_solid_fraction = {pts[k][0]:.6g})" if 0 < k < len(pts) - 1 else ""
            miss = f"; the solver failed at {len(failed)} of them" if failed else ""
            raise InputError(name, f"in the reachable range [{min(fs):.6g}, {max(fs):.6g}] {units}{top} for this "
                             f"problem (mean_solid_fraction from {lo:.6g} to {hi:.6g}, {scan_points} scan points{miss})",
                             target, "pass bracket=(lo, hi) to search other mean solid fractions")
        if len(roots) > 1:
            k = int(np.argmax(fs))
            raise InputError("bracket", "an interval of mean_solid_fraction where the target is reached once",
                             (lo, hi), f"{name} = {target:.6g} {units} is reached {len(roots)} times, near "
                             "mean_solid_fraction ≈ " + ", ".join(f"{r:.6g}" for r in roots)
                             + f": it is not monotone in mean_solid_fraction (largest, {fs[k]:.6g} {units}, at "
                             f"mean_solid_fraction = {pts[k][0]:.6g}); pass bracket=(lo, hi) around the root you want")
        if intervals:
            a, b = intervals[0]
            phi = brentq(lambda x: value(x) - target, a, b, xtol=xtol, rtol=1e-15)
        else:
            phi = roots[0]
        return phi, solve(phi)
