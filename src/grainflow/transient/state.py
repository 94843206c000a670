"""The state of a run of :func:`~.stepping.solve_transient`: what it records, and its checkpoint.

:class:`_RunState` holds the current state vector, time and step, the counters, the
cumulative energy terms, the per-step series (:data:`~.result.SERIES`) and the snapshots.
It is written to a checkpoint file (``.npz``, replaced atomically) from which a run of the
same problem with the same numerics resumes; the resumed run is identical to an
uninterrupted one.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError
from .discretisation import Discretisation
from .result import SERIES

#: the counters of a run, in the order a checkpoint stores them
_COUNTERS = ("steps", "rejected", "newton_iterations", "next_out")


def _load_checkpoint(ck: Path | None, meta: str):
    """The arrays of an existing checkpoint ``ck`` of the run described by ``meta`` (None: start afresh).

    Raises
    ------
    InputError
        The file is a checkpoint of another run.
    """
    if ck is None or not ck.exists():
        return None
    try:
        with np.load(ck, allow_pickle=False) as z:
            saved = {k: z[k] for k in z.files}
    except Exception:  # noqa: BLE001 (a torn or foreign file: start again)
        return None
    if str(saved["meta"]) != meta:
        raise InputError("checkpoint", "a checkpoint of this same run (delete it to start again)", str(ck))
    return saved


@dataclass
class _RunState:
    """The mutable state of one run (see the module docstring)."""

    disc: Discretisation
    ck: Path | None  # checkpoint file, or None
    meta: str  # JSON of the problem, the numerics and the output times: what a checkpoint must match
    tau: float
    dt: float
    y: np.ndarray
    counters: dict
    cum: np.ndarray  # ∫ of the _RATE_KEYS energy rates since τ = 0
    series: dict
    snap_t: list
    snap_u: list
    snap_v: list
    e0: float  # initial kinetic + fluctuation energy
    vmax0: float  # initial max V
    resumed: bool
    last_save: float = 0.0  # time.monotonic() of the last checkpoint

    @classmethod
    def resume(cls, disc: Discretisation, ck: Path, meta: str, saved: dict) -> _RunState:
        """The state saved in a checkpoint (the arrays from :func:`_load_checkpoint`)."""
        return cls(disc=disc, ck=ck, meta=meta, tau=float(saved["tau"]), dt=float(saved["dt"]), y=saved["y"].copy(),
                   counters={k: int(v) for k, v in zip(_COUNTERS, saved["counters"])},
                   cum=saved["cum"].copy(), series={k: list(saved["series"][i]) for i, k in enumerate(SERIES)},
                   snap_t=list(saved["snap_t"]), snap_u=list(saved["snap_u"]), snap_v=list(saved["snap_v"]),
                   e0=float(saved["e0"]), vmax0=float(saved["vmax0"]), resumed=True)

    @classmethod
    def start(cls, disc: Discretisation, ck: Path | None, meta: str, u0, v0, dt: float, out_times) -> _RunState:
        """A fresh run from nodal (U, V) = (``u0``, ``v0``) at τ = 0, its initial state recorded."""
        y = np.r_[u0, np.log(v0)]  # frame velocity 0 at τ = 0
        er = disc.energy_rates(y, tau=0.0)
        run = cls(disc=disc, ck=ck, meta=meta, tau=0.0, dt=dt, y=y,
                  counters=dict(steps=0, rejected=0, newton_iterations=0, next_out=0), cum=np.zeros(4),
                  series={k: [] for k in SERIES}, snap_t=[], snap_u=[], snap_v=[],
                  e0=er["kinetic_energy"] + er["fluctuation_energy"], vmax0=float(np.max(v0)), resumed=False)
        run.record(y, 0.0, 0.0, math.inf)
        if len(out_times) and out_times[0] == 0.0:
            run.snapshot(y, 0.0)
            run.counters["next_out"] = 1
        return run

    def record(self, y_now, tau_now, dt_now, rate):
        """Append the state ``y_now`` at ``tau_now`` (after a step ``dt_now``) to the series."""
        disc = self.disc
        cum = self.cum
        er = disc.energy_rates(y_now, tau=tau_now)
        u_now, w_now = disc.split(y_now)
        u_now = u_now + disc.frame_velocity(tau_now)
        v_now = np.exp(w_now)
        row = dict(time=tau_now, step_size=dt_now, mean_flow_velocity=er["gravity_work_rate"],
                   center_flow_velocity=float(u_now[disc.m // 2]), pressure=disc.pressure(w_now),
                   max_thermal_velocity=float(v_now.max()), min_thermal_velocity=float(v_now.min()),
                   kinetic_energy=er["kinetic_energy"], fluctuation_energy=er["fluctuation_energy"],
                   gravity_work=cum[0], dissipation=cum[1], wall_loss=cum[2], slip_work=cum[3],
                   # the slip work moves energy from U to V (slip heating): no term of the total
                   budget_residual=er["kinetic_energy"] + er["fluctuation_energy"] - self.e0
                   - (cum[0] - cum[1] - cum[2]),
                   rate_of_change=rate)
        for k in SERIES:
            self.series[k].append(float(row[k]))

    def snapshot(self, y_now, tau_now):
        """Append the profiles U (in the lab frame) and V of ``y_now`` at ``tau_now`` to the snapshots."""
        u_now, w_now = self.disc.split(y_now)
        self.snap_t.append(tau_now)
        self.snap_u.append(u_now + self.disc.frame_velocity(tau_now))
        self.snap_v.append(np.exp(w_now))

    def save(self):
        """Write the checkpoint (if any): to a temporary file, synced, then renamed over the old one."""
        ck, m = self.ck, self.disc.m
        if ck is None:
            return
        tmp = ck.with_name(ck.name + ".tmp.npz")
        np.savez(tmp, meta=np.array(self.meta), tau=self.tau, dt=self.dt, y=self.y,
                 counters=np.array([self.counters[k] for k in _COUNTERS]),
                 cum=self.cum, series=np.array([self.series[k] for k in SERIES], dtype=float),
                 snap_t=np.array(self.snap_t, dtype=float), snap_u=np.array(self.snap_u, dtype=float).reshape(-1, m),
                 snap_v=np.array(self.snap_v, dtype=float).reshape(-1, m), e0=self.e0, vmax0=self.vmax0)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, ck)
