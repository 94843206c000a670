r"""Fitting a kinetic-theory channel's constants to measured profiles by weighted least squares.

The same data as Haff's fit (:class:`grainflow.fitting.ProfileData`: profiles on Y = y/h in
the model's variables, U = u/√(gh), V = √(DΘ/(gh)), T = Θ/(gh) per degree of freedom, the
solid fraction φ) and any constant of a :class:`~grainflow.steady.kinetic.KineticProblem`
by its parameter path (:func:`grainflow.kinetic_sweep.sweepable_parameters`: e.g.
``"walls.specularity"``, ``"wall.wall_restitution"``, ``"material.restitution"``,
``"closure.viscosity_model.alpha"``). The residuals are (model − data)/σ at every data point
of every observable given, with the data's standard errors σ (or, without them, unit weights
and errors from the scatter, so the reduced χ² is 1 by construction). A constant in (0, 1)
(a restitution, a specularity, a solid fraction) is fitted through a logistic map, any other
positive constant in logarithm, so every trial is a valid problem; each solve starts from
the last solution (a warm start). The standard errors come from the Jacobian at the optimum,
σ² (JᵀJ)⁻¹ in the fitted variables, mapped back to the constants.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import least_squares

from .errors import InputError, SolverError
from .fitting import ProfileData
from .kinetic_sweep import problem_at, sweepable_parameters
from .steady.kinetic import KineticProblem, KineticSolution, solve_kinetic

#: observables a kinetic solution gives (ProfileData names) -> how to read them off the solution
OBSERVABLES = ("flow_velocity", "thermal_velocity", "granular_temperature", "solid_fraction")


def _model_values(sol: KineticSolution, y, name):
    if name == "thermal_velocity":
        return np.sqrt(sol.problem.closure.dimension * np.exp(sol.evaluate(y, "log_granular_temperature")))
    if name == "granular_temperature":
        return np.exp(sol.evaluate(y, "log_granular_temperature"))
    return sol.evaluate(y, name)


@dataclass(frozen=True, eq=False)
class KineticFitResult:
    """Fitted constants of a kinetic-theory channel with standard errors.

    Attributes
    ----------
    names : tuple of str
        The fitted parameter paths, in the order of ``correlation``.
    values, standard_errors : dict
        path -> value and its standard error.
    correlation : ndarray
    chi2, reduced_chi2 : float
        χ² and χ²/dof (dof = n_data − len(names), at least 1).
    problem : KineticProblem
        The problem with the fitted constants; ``solution`` its solution.
    success : bool
        least_squares' convergence flag; ``message`` its reason.
    n_data, dof : int
    observables : tuple of str
    error_bars : bool
        True: the data's error bars; False: errors from the scatter.
    """

    names: tuple
    values: dict
    standard_errors: dict
    correlation: np.ndarray
    chi2: float
    reduced_chi2: float
    problem: KineticProblem
    solution: KineticSolution
    success: bool
    message: str
    n_data: int = 0
    dof: int = 0
    observables: tuple = ()
    error_bars: bool = True
    evaluations: int = 0
    fixed: dict = field(default_factory=dict)

    def summary(self) -> str:
        """Readable multi-line summary: the constants with their errors, χ², what was fitted to what."""
        c = self.problem.closure
        head = (f"kinetic fit ({c.name or 'custom'} closure, d = {c.dimension}) to "
                f"{', '.join(self.observables)}: {self.n_data} points, {len(self.names)} constants, "
                f"{'error bars of the data' if self.error_bars else 'errors from the scatter'}")
        lines = [head]
        width = max(len(n) for n in self.names)
        for n in self.names:
            lines.append(f"  {n:{width}s} = {self.values[n]:.6g} ± {self.standard_errors[n]:.2g}")
        lines.append(f"  chi2 = {self.chi2:.4g}, reduced chi2 = {self.reduced_chi2:.4g} ({self.dof} dof); "
                     f"{self.evaluations} solves; {'converged' if self.success else 'NOT converged'}: {self.message}")
        return "\n".join(lines)


def _unit_interval(path: str, value: float) -> bool:
    leaf = path.rsplit(".", 1)[-1]
    return 0.0 < value < 1.0 and any(k in leaf for k in ("restitution", "specularity", "solid_fraction", "phi"))


def fit_kinetic(problem: KineticProblem, data: ProfileData, names, *, n_points: int = 64,
                observables=None, max_evaluations: int = 200) -> KineticFitResult:
    r"""Fit the constants ``names`` of ``problem`` to the profiles ``data`` (module docstring).

    Parameters
    ----------
    problem : KineticProblem
        The start values and every constant not fitted.
    data : grainflow.fitting.ProfileData
        Profiles on Y in [0, 1]; the observables among :data:`OBSERVABLES` are fitted.
    names : sequence of str
        Parameter paths of ``problem`` (:func:`grainflow.kinetic_sweep.sweepable_parameters`).
    n_points : int
        Chebyshev intervals of each solve.
    observables : sequence of str, optional
        Fit only these observables of the data (default: every one the data has).
    max_evaluations : int
        Solves allowed to least_squares (its ``max_nfev``), in [1, 100000].

    Returns
    -------
    KineticFitResult

    Raises
    ------
    InputError
        An unknown path, a constant without a value, no observable to fit, fewer data than
        constants.
    SolverError
        The start cannot be solved.
    """
    if not isinstance(problem, KineticProblem):
        raise InputError("problem", "a grainflow.steady.kinetic.KineticProblem", problem)
    if not isinstance(data, ProfileData):
        raise InputError("data", "a grainflow.fitting.ProfileData", data)
    known = sweepable_parameters(problem)
    if isinstance(names, str):
        names = tuple(n.strip() for n in names.split(",") if n.strip())
    if not isinstance(names, (tuple, list)) or not all(isinstance(n, str) for n in names):
        raise InputError("names", "parameter paths (strings) of the problem, among " + ", ".join(known), names)
    names = tuple(names)
    if not names:
        raise InputError("names", "at least one parameter path, among " + ", ".join(known), names)
    for n in names:
        if n not in known:
            raise InputError("names", "parameter paths of the problem, among " + ", ".join(known), n)
        if known[n]["value"] is None:
            raise InputError(n, "a value in the start problem (it is an optional constant left out)", None)
    if len(set(names)) != len(names):
        raise InputError("names", "each path once", names)
    if observables is not None and (isinstance(observables, str) or not isinstance(observables, (tuple, list))
                                    or not all(isinstance(k, str) for k in observables)):
        raise InputError("observables", "a list of observables among " + ", ".join(OBSERVABLES), observables)
    wanted = tuple(observables) if observables is not None else tuple(k for k in OBSERVABLES if k in data.values)
    for k in wanted:
        if k not in OBSERVABLES or k not in data.values:
            raise InputError("observables", "observables of the data among " + ", ".join(OBSERVABLES), k)
    if not wanted:
        raise InputError("data", "at least one of " + ", ".join(OBSERVABLES), sorted(data.values))
    y = np.clip(np.asarray(data.y, dtype=float), 0.0, 1.0)
    values = [np.asarray(data.values[k], dtype=float) for k in wanted]
    error_bars = all(k in data.errors for k in wanted)
    sigma = [np.asarray(data.errors[k], dtype=float) if error_bars else np.ones_like(v) for k, v in zip(wanted, values)]
    n_data = sum(v.size for v in values)
    if n_data <= len(names):
        raise InputError("data", f"more data points than fitted constants ({len(names)})", n_data)

    logistic = {n: _unit_interval(n, float(known[n]["value"])) for n in names}

    def constants(x):
        return {n: (1.0 / (1.0 + math.exp(-v)) if logistic[n] else math.exp(v)) for n, v in zip(names, x)}

    x0 = np.array([(math.log(v / (1.0 - v)) if logistic[n] else math.log(v))
                   for n, v in ((n, float(known[n]["value"])) for n in names)])
    state = {"start": solve_kinetic(problem, n_points=n_points), "evaluations": 1}
    bad = 1e3 * math.sqrt(n_data)  # a trial the solver refuses: a large, finite residual

    def residual(x):
        state["evaluations"] += 1
        try:
            sol = solve_kinetic(problem_at(problem, constants(x)), n_points=n_points, start=state["start"])
        except (SolverError, InputError):
            return np.full(n_data, bad / math.sqrt(n_data))
        state["start"] = sol
        return np.concatenate([(_model_values(sol, y, k) - v) / s for k, v, s in zip(wanted, values, sigma)])

    opt = least_squares(residual, x0, method="trf", x_scale="jac", diff_step=1e-6,
                        max_nfev=int(max_evaluations))
    best = problem_at(problem, constants(opt.x))
    sol = solve_kinetic(best, n_points=n_points, start=state["start"])
    res = np.concatenate([(_model_values(sol, y, k) - v) / s for k, v, s in zip(wanted, values, sigma)])
    chi2 = float(res @ res)
    dof = max(1, n_data - len(names))
    scale = 1.0 if error_bars else chi2 / dof  # errors from the scatter: σ² = χ²/dof
    jac = opt.jac
    try:
        cov_x = np.linalg.inv(jac.T @ jac) * scale
    except np.linalg.LinAlgError:
        cov_x = np.full((len(names), len(names)), np.nan)
    fitted = constants(opt.x)
    # d constant / d x: v(1 − v) (logistic) or v (log)
    deriv = np.array([fitted[n] * (1.0 - fitted[n]) if logistic[n] else fitted[n] for n in names])
    cov = cov_x * np.outer(deriv, deriv)
    err = np.sqrt(np.abs(np.diag(cov)))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(err, err)
    return KineticFitResult(names=names, values=fitted, standard_errors=dict(zip(names, map(float, err))),
                            correlation=corr, chi2=chi2, reduced_chi2=chi2 / dof, problem=best, solution=sol,
                            success=bool(opt.success), message=str(opt.message), n_data=n_data, dof=dof,
                            observables=wanted, error_bars=error_bars, evaluations=state["evaluations"],
                            fixed={k: v["value"] for k, v in known.items() if k not in names})


__all__ = ["OBSERVABLES", "KineticFitResult", "fit_kinetic"]
