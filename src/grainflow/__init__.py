"""grainflow: Haff's kinetic grain-flow model for rapid flow in a vertical channel.

Public API::

    import grainflow
    sol = grainflow.solve(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.69)
    sol.pressure, sol.shear_band_thickness, sol.to_dict()
"""

from .errors import InputError, SolverError
from .problem import ChannelProblem
from .solution import PROFILES, SCALARS, ChannelSolution, solve, solve_steady
from .steady import DEFAULT_METHOD, METHODS, PrincipalMode

__version__ = "0.3.0"

__all__ = [
    "ChannelProblem",
    "ChannelSolution",
    "PrincipalMode",
    "InputError",
    "SolverError",
    "METHODS",
    "DEFAULT_METHOD",
    "SCALARS",
    "PROFILES",
    "solve",
    "solve_steady",
]
