"""Verification cases spanning the required parameter ranges, with their exact solutions."""

from functools import lru_cache

import numpy as np

from grainflow import ChannelProblem
from grainflow.steady import magnus
from grainflow.steady.closed_form import exact_solution

CASES = {
    "elastic": dict(gamma=0.0, delta=0.01, free_space=0.1, wall_restitution=0.66),
    "fig2_dimple": dict(gamma=0.01, delta=0.01, free_space=0.1, wall_restitution=0.66),
    "fig3_plug": dict(gamma=0.1, delta=0.01, free_space=0.1, wall_restitution=0.25),
    "fig6_large": dict(gamma=0.1, delta=0.05, free_space=0.1, wall_restitution=0.62),
    "thin_band": dict(gamma=1.0, delta=1e-3, free_space=0.5, wall_restitution=0.5),
    "adiabatic_big": dict(gamma=0.5, delta=0.3, free_space=0.01, wall_restitution=1.0),
    "elastic_small_dead_wall": dict(gamma=0.0, delta=1e-3, free_space=0.01, wall_restitution=0.0),
    "constants": dict(gamma=0.2, delta=0.02, free_space=0.3, wall_restitution=0.9, t=1.3, q=0.7, r=1.6, a=0.8),
    "constants_thin_adiabatic": dict(gamma=1.0, delta=3e-3, free_space=0.05, wall_restitution=1.0,
                                     t=0.8, q=1.2, r=0.5, a=2.0),
    "big_dead_wall": dict(gamma=0.05, delta=0.3, free_space=0.5, wall_restitution=0.0),
}
# output grid for comparisons with the oracle (the oracle costs ~ points x terms)
Y_CHECK = np.linspace(0.0, 1.0, 41)


@lru_cache(maxsize=None)
def exact(name):
    p = ChannelProblem(**CASES[name])
    guess = magnus.solve(p.beta, p.wall_robin, estimate_error=False).eigenvalue
    return exact_solution(p, Y_CHECK, guess, digits=16)
