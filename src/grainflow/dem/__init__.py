"""Discrete-element (LAMMPS) simulation of the vertical channel, and its comparison with the model.

``grainflow dem`` runs it from a case file; the pieces:

* :mod:`~grainflow.dem.channel` — :class:`DemChannel` (the grains and walls) and :class:`DemNumerics`;
* :mod:`~grainflow.dem.lammps_io` — the contact law (restitution through the damping), the start, the
  LAMMPS input, the output parsers, finding the executable;
* :mod:`~grainflow.dem.run` — segments, restart files, the steady state, :class:`DemResult`;
* :mod:`~grainflow.dem.analysis` — steady-state detection and block-averaged profiles (no LAMMPS needed);
* :mod:`~grainflow.dem.compare` — the side-by-side with the model, the fit, figures and the table;
* :mod:`~grainflow.dem.cases` — one case file both ways.
"""

from .channel import DemChannel, DemNumerics
from .lammps_io import contact_time, find_lammps, restitution_damping
from .run import DemResult, run_dem

__all__ = ["DemChannel", "DemNumerics", "DemResult", "run_dem", "find_lammps", "restitution_damping",
           "contact_time"]
