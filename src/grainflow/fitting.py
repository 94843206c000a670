r"""Fitting model constants to measured profiles by weighted least squares.

Data: positions y/h with any of the flow velocity U, the granular temperature
:math:`T = V^2/3` and the solid fraction :math:`\nu = \nu_{max}(1 + s/d)^{-3}`
(dimensionless as in the model), each with optional standard errors. The chosen
constants among t, q, r, a, b, e_w and the slip length c/d of both walls are fitted
(positive constants in log space, e_w in [0, 1)) with scipy's trust-region ``least_squares``; the rest stay at the
values of the given problem (γ = b(1 − ε²) with ε fixed through γ₀/b₀).

Reported: the fitted values, standard errors from the Jacobian at the optimum
(:math:`C = (J^TJ)^{-1}` scaled by the reduced χ² when no error bars are given),
the correlation matrix, χ² and the reduced χ², and the combinations of constants the
data cannot separate: the right singular vectors of the weighted Jacobian whose
singular values are below ``1e-6`` of the largest. For instance a and e_w enter the
model only through :math:`a(1 - e_w^2)`, and t not at all in U, T and ν (it cancels
between P0 ∝ t and [16]: only the wall pressure measures it); constants caught in
such a combination get no standard error (NaN).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import least_squares

from .errors import InputError, SolverError
from .problem import ChannelProblem
from .solution import solve_steady

FITTABLE = ("t", "q", "r", "a", "b", "wall_restitution", "slip_length")
OBSERVABLES = ("flow_velocity", "granular_temperature", "solid_fraction")


@dataclass(frozen=True)
class ProfileData:
    """Measured profiles at positions ``y`` (0..1); each observable an array or None, errors optional."""

    y: np.ndarray
    values: dict
    errors: dict

    @classmethod
    def from_csv(cls, path):
        """CSV with a column ``y`` and any of flow_velocity, granular_temperature, solid_fraction (and ``<name>_err``)."""
        import pandas as pd

        df = pd.read_csv(path)
        if "y" not in df:
            raise InputError("y", "a column of the CSV", list(df.columns))
        unknown = [c for c in df.columns if c != "y" and c not in OBSERVABLES and c.removesuffix("_err") not in OBSERVABLES]
        if unknown:
            raise InputError(unknown[0], "one of y, " + ", ".join(OBSERVABLES) + " (and <name>_err)", "(unknown column)")
        vals = {k: df[k].to_numpy(float) for k in OBSERVABLES if k in df}
        errs = {k: df[k + "_err"].to_numpy(float) for k in OBSERVABLES if k + "_err" in df}
        if not vals:
            raise InputError("columns", "at least one of " + ", ".join(OBSERVABLES), list(df.columns))
        return cls(y=df["y"].to_numpy(float), values=vals, errors=errs)


def _model(problem: ChannelProblem, b0: float, names, theta, y, max_packing):
    kw = {}
    for n, v in zip(names, theta):
        if n == "wall_restitution":
            kw[n] = 1.0 / (1.0 + math.exp(-v))  # logistic: (0, 1)
        elif n == "b":
            kw["gamma"] = problem.gamma * math.exp(v) / b0  # gamma = b (1 - eps^2), eps fixed
        else:
            kw[n] = math.exp(v)
    p = dataclasses.replace(problem, **kw)
    return _observables(p, y, max_packing), p


def _observables(problem, y, max_packing):
    """U, T = V^2/3 and nu = nu_max (1 + s/d)^-3 of the model at the points y."""
    e = solve_steady(problem, n_points=3).evaluate(y)
    return {"flow_velocity": e["flow_velocity"], "granular_temperature": e["thermal_velocity"] ** 2 / 3,
            "solid_fraction": max_packing * (1 + e["gap"] / problem.delta) ** -3}


@dataclass(frozen=True)
class FitResult:
    """Fitted constants with standard errors, correlations, residual and unidentifiable combinations."""

    names: tuple
    values: dict
    standard_errors: dict
    correlation: np.ndarray
    chi2: float
    reduced_chi2: float
    unidentifiable: list
    problem: ChannelProblem
    success: bool
    message: str

    def summary(self) -> str:
        lines = ["fitted constants (value +- standard error):"]
        for n in self.names:
            lines.append(f"  {n:18s} {self.values[n]:.6g} +- {self.standard_errors[n]:.2g}")
        lines.append(f"  chi2 = {self.chi2:.4g}, reduced chi2 = {self.reduced_chi2:.4g}")
        for combo in self.unidentifiable:
            lines.append("  not separable by these data: " + combo)
        return "\n".join(lines)


def fit_constants(problem: ChannelProblem, data: ProfileData, names, *, b=1.0, max_packing=math.pi / 6,
                  rank_tol=1e-6) -> FitResult:
    """Fit ``names`` (a subset of FITTABLE) to ``data``, starting from ``problem``; see the module docstring."""
    names = tuple(names)
    for n in names:
        if n not in FITTABLE:
            raise InputError("fit", "names among " + ", ".join(FITTABLE), n)
    obs = [k for k in OBSERVABLES if k in data.values]
    y = np.asarray(data.y, float)
    if np.any((y < 0) | (y > 1)):
        raise InputError("y", "in [0, 1]", y)
    sig = {k: (data.errors[k] if k in data.errors else np.ones_like(data.values[k])) for k in obs}
    have_errors = all(k in data.errors for k in obs)
    start = []
    for n in names:
        if n == "wall_restitution":
            e = min(max(problem.wall_restitution, 1e-6), 1 - 1e-6)
            start.append(math.log(e / (1 - e)))
        elif n == "b":
            start.append(math.log(b))
        elif n == "slip_length":  # both walls; no slip (0) or a frictionless wall (inf) start from one diameter
            c = problem.slip_length
            start.append(math.log(c if 0 < c < math.inf else 1.0))
        else:
            start.append(math.log(getattr(problem, n)))

    def resid(theta):
        try:
            pred, _ = _model(problem, b, names, theta, y, max_packing)
        except (InputError, SolverError, OverflowError):
            return np.full(sum(data.values[k].size for k in obs), 1e6)
        return np.concatenate([(pred[k] - data.values[k]) / sig[k] for k in obs])

    # bounds keep the iteration among physical values: constants within 1e-3..1e3, e_w within (1e-13, 1 - 1e-13)
    lo = [-30.0 if n == "wall_restitution" else math.log(1e-3) for n in names]
    hi = [30.0 if n == "wall_restitution" else math.log(1e3) for n in names]
    res = least_squares(resid, np.clip(start, lo, hi), bounds=(lo, hi), method="trf", x_scale="jac",
                        xtol=1e-12, ftol=1e-12, gtol=1e-12)
    chi2 = float(np.sum(res.fun**2))
    dof = max(1, res.fun.size - len(names))
    j = res.jac
    # covariance in the fit variables, then in the constants (delta method through the transforms)
    u, s, vt = np.linalg.svd(j, full_matrices=False)
    keep = s > rank_tol * s[0]
    cov_theta = (vt[keep].T / s[keep] ** 2) @ vt[keep]
    if not have_errors:
        cov_theta = cov_theta * chi2 / dof  # error bars from the scatter
    vals, deriv = {}, []
    for n, th in zip(names, res.x):
        if n == "wall_restitution":
            v = 1.0 / (1.0 + math.exp(-th))
            deriv.append(v * (1 - v))
        else:
            v = math.exp(th)
            deriv.append(v)
        vals[n] = v
    dmat = np.diag(deriv)
    cov = dmat @ cov_theta @ dmat
    # a constant with a share in an unidentifiable direction has no meaningful standard error
    loose = np.any(np.abs(vt[~keep]) > 1e-3, axis=0) if (~keep).any() else np.zeros(len(names), bool)
    se = {n: math.nan if loose[i] else float(math.sqrt(max(cov[i, i], 0.0))) for i, n in enumerate(names)}
    with np.errstate(invalid="ignore", divide="ignore"):
        sd = np.sqrt(np.diag(cov))
        corr = cov / np.outer(sd, sd)
    corr[loose, :] = np.nan
    corr[:, loose] = np.nan
    combos = []
    for k in np.where(~keep)[0]:
        vec = vt[k]
        terms = [f"{c:+.3f} " + ("logit e_w" if n == "wall_restitution" else f"log {n}") for c, n in zip(vec, names)
                 if abs(c) > 1e-3]
        combos.append(" ".join(terms) + " (this combination leaves the profiles unchanged)")
    _, p_fit = _model(problem, b, names, res.x, y, max_packing)
    return FitResult(names=names, values=vals, standard_errors=se, correlation=corr, chi2=chi2,
                     reduced_chi2=chi2 / dof, unidentifiable=combos, problem=p_fit, success=bool(res.success),
                     message=str(res.message))


def plot_fit(fit: FitResult, data: ProfileData, path, max_packing=math.pi / 6):
    """Data (with error bars) against the fitted model, one panel per observable; PNG/PDF by suffix."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    obs = [k for k in OBSERVABLES if k in data.values]
    yy = np.linspace(0, 1, 401)
    model = _observables(fit.problem, yy, max_packing)
    fig, axes = plt.subplots(1, len(obs), figsize=(4.6 * len(obs), 4), constrained_layout=True, squeeze=False)
    for ax, k in zip(axes[0], obs):
        ax.errorbar(data.y, data.values[k], yerr=data.errors.get(k), fmt="o", ms=3, label="data")
        ax.plot(yy, model[k], "k-", label="fitted model")
        ax.set_xlabel("Y = y/h")
        ax.set_ylabel(k.replace("_", " "))
        ax.legend(fontsize=8)
    fig.suptitle("fit: " + ", ".join(f"{n} = {fit.values[n]:.4g} ± {fit.standard_errors[n]:.2g}" for n in fit.names),
                 fontsize=9)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path
