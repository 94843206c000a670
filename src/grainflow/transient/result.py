"""What a transient run returns: its outcomes, the per-step series, :class:`TransientSolution`, the development time."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..errors import InputError
from ..problem import ChannelProblem
from .chebyshev import chebyshev_grid

#: outcomes of a transient run
OUTCOMES = {
    "steady": "reached the steady state (rate of change below steady_tol)",
    "end_time": "reached t_end before the steady state",
    "collapse": "V fell below collapse_fraction of its initial maximum everywhere: the grains stop "
                "colliding, P and the viscosity vanish, and the channel falls freely",
    "runaway": "V grew beyond runaway_factor times its initial maximum: heating without an energy sink",
}

#: per-step time series recorded by :func:`solve_transient` (name: (long name, units))
SERIES = {
    "time": ("time τ", "sqrt(h/g)"),
    "step_size": ("accepted step Δτ", "sqrt(h/g)"),
    "mean_flow_velocity": ("discharge per unit width over ρh: ∫U dY", "sqrt(g h)"),
    "center_flow_velocity": ("U at Y = 1/2", "sqrt(g h)"),
    "pressure": ("wall pressure P = (3t/ΔH)∫V² dY", "rho g h"),
    "max_thermal_velocity": ("max V", "sqrt(g h)"),
    "min_thermal_velocity": ("min V", "sqrt(g h)"),
    "kinetic_energy": ("∫U²/2 dY", "rho g h^2"),
    "fluctuation_energy": ("∫V²/2 dY", "rho g h^2"),
    "gravity_work": ("∫ gravity work rate dτ since τ = 0", "rho g h^2"),
    "dissipation": ("∫ collisional dissipation dτ since τ = 0", "rho g h^2"),
    "wall_loss": ("∫ wall energy loss [12] dτ since τ = 0", "rho g h^2"),
    "slip_work": ("∫ work of the wall stresses against the slip dτ since τ = 0 (slip heating: from the kinetic "
                  "to the fluctuation energy)", "rho g h^2"),
    "budget_residual": ("Δ(kinetic + fluctuation) − (gravity − dissipation − wall loss)", "rho g h^2"),
    "rate_of_change": ("max(|ΔU|/max|U|, |Δ ln V|)/Δτ over the step", "sqrt(g/h)"),
}
_RATE_KEYS = ("gravity_work_rate", "dissipation_rate", "wall_loss_rate", "slip_work_rate")
_CUMULATIVE = ("gravity_work", "dissipation", "wall_loss", "slip_work")


@dataclass(frozen=True)
class TransientSolution:
    """Result of :func:`solve_transient`.

    Attributes
    ----------
    problem : ChannelProblem
    y : ndarray (m,)
        The Chebyshev points (profiles are given there; :meth:`evaluate` interpolates).
    times : ndarray (k,)
        Snapshot times τ (units √(h/g)).
    flow_velocity, thermal_velocity : ndarray (k, m)
        U and V at the snapshot times (units √(gh)).
    series : dict of ndarray
        Per accepted step, see :data:`SERIES` (index 0 is the initial state).
    outcome : str
        A key of :data:`OUTCOMES`.
    outcome_time : float
        τ at which the outcome was reached (the final time).
    development_time : float
        First τ after which the discharge stays within 1 % of the steady solver's
        (NaN if it never does or the steady state is unknown).
    steady : ChannelSolution or None
        The steady solver's state for the same problem.
    comparison : dict
        Relative differences of the final state from ``steady``: pressure, centre
        flow velocity, discharge (mean flow velocity).
    numerics : dict
        The numerical arguments of the run.
    stats : dict
        Accepted and rejected steps, Newton iterations, Jacobians.
    """

    problem: ChannelProblem
    y: np.ndarray = field(repr=False)
    times: np.ndarray = field(repr=False)
    flow_velocity: np.ndarray = field(repr=False)
    thermal_velocity: np.ndarray = field(repr=False)
    series: dict = field(repr=False)
    outcome: str
    outcome_time: float
    development_time: float
    steady: object = field(repr=False)
    comparison: dict
    numerics: dict
    stats: dict

    @property
    def final_flow_velocity(self):
        return self.flow_velocity[-1]

    @property
    def final_thermal_velocity(self):
        return self.thermal_velocity[-1]

    @property
    def final_pressure(self) -> float:
        return float(self.series["pressure"][-1])

    def evaluate(self, y, index: int = -1):
        """U and V of snapshot ``index`` at points ``y`` in [0, 1] (spectral interpolation of ln V and U)."""
        y = np.asarray(y, dtype=float)
        if np.any((y < 0) | (y > 1)) or not np.all(np.isfinite(y)):
            raise InputError("y", "in [0, 1]", y)
        grid = chebyshev_grid(len(self.y) - 1)
        u = grid.interpolate(self.flow_velocity[index], y)
        v = np.exp(grid.interpolate(np.log(self.thermal_velocity[index]), y))
        return {"y": y, "flow_velocity": u, "thermal_velocity": v}

    def to_dataset(self):
        """An :class:`xarray.Dataset`: snapshot profiles on (time, y) and the series on (step,)."""
        import xarray as xr

        p = self.problem
        ds = xr.Dataset(
            {
                "flow_velocity": (("time", "y"), self.flow_velocity,
                                  {"long_name": "flow velocity U = u/sqrt(gh)", "units": "sqrt(g h)"}),
                "thermal_velocity": (("time", "y"), self.thermal_velocity,
                                     {"long_name": "thermal velocity V = v/sqrt(gh)", "units": "sqrt(g h)"}),
                "gap": (("time", "y"),
                        p.t * p.delta * self.thermal_velocity ** 2
                        / np.interp(self.times, self.series["time"], self.series["pressure"])[:, None],
                        {"long_name": "gap S = s/h = t δ V²/P", "units": "h"}),
            },
            coords={"time": ("time", self.times, {"long_name": "time τ", "units": "sqrt(h/g)"}),
                    "y": ("y", self.y, {"long_name": "Y = y/h (Chebyshev points)", "units": "h"})},
        )
        for k, (name, unit) in SERIES.items():
            ds[f"series_{k}"] = (("step",), np.asarray(self.series[k]), {"long_name": name, "units": unit})
        if self.steady is not None:
            ev = self.steady.evaluate(self.y)
            ds["steady_flow_velocity"] = (("y",), ev["flow_velocity"], {"long_name": "steady solver's U"})
            ds["steady_thermal_velocity"] = (("y",), ev["thermal_velocity"], {"long_name": "steady solver's V"})
        attrs = {f"parameter_{k}": ("none" if v is None else v) for k, v in p.to_dict().items()}
        attrs.update({f"numerics_{k}": (str(v) if not isinstance(v, (int, float)) else v)
                      for k, v in self.numerics.items()})
        attrs.update(outcome=self.outcome, outcome_description=OUTCOMES[self.outcome],
                     outcome_time=self.outcome_time, development_time=self.development_time,
                     title="grainflow transient channel flow (Haff's kinetic model, docs/model.md: Transient flow)")
        attrs.update({f"relative_difference_{k}": v for k, v in self.comparison.items()})
        # not "resumed": a resumed run writes the same file as an uninterrupted one
        attrs.update({f"stats_{k}": v for k, v in self.stats.items() if k != "resumed"})
        ds.attrs = attrs
        return ds


def _development_time(times, discharge, target, tol=0.01):
    """First time after which |discharge/target − 1| ≤ tol for the rest of the record (NaN if never)."""
    if not math.isfinite(target) or target == 0:
        return math.nan
    dev = np.abs(np.asarray(discharge) / target - 1.0)
    if dev[-1] > tol:
        return math.nan
    out = np.nonzero(dev > tol)[0]
    if len(out) == 0:
        return float(times[0])
    i = out[-1]  # last point outside; crossing between i and i + 1, linear in the deviation
    t0, t1, d0, d1 = times[i], times[i + 1], dev[i], dev[i + 1]
    return float(t0 + (d0 - tol) / (d0 - d1) * (t1 - t0))
