"""Fitting kinetic-theory constants to profiles: synthetic data from known constants are recovered."""

import numpy as np
import pytest

from grainflow.closures import JohnsonJacksonWall, Material, closure
from grainflow.errors import InputError
from grainflow.fitting import ProfileData
from grainflow.kinetic_fit import fit_kinetic
from grainflow.kinetic_sweep import problem_at
from grainflow.steady.kinetic import KineticProblem, solve_kinetic

TRUE = {"walls.specularity": 0.4, "material.restitution": 0.85}
BASE = KineticProblem(closure("lun"), Material(2500.0, 1e-3, 0.9), 0.02, 0.25, JohnsonJacksonWall(0.6, 0.9))


def synthetic(noise=0.0, seed=0):
    sol = solve_kinetic(problem_at(BASE, TRUE), n_points=48)
    y = np.linspace(0.02, 0.98, 25)
    u = sol.evaluate(y, "flow_velocity")
    t = np.exp(sol.evaluate(y, "log_granular_temperature"))
    rng = np.random.default_rng(seed)
    su, st = noise * np.max(u) + 0 * u, noise * np.max(t) + 0 * t
    return ProfileData(y=y, values={"flow_velocity": u + su * rng.standard_normal(y.size),
                                    "granular_temperature": t + st * rng.standard_normal(y.size)},
                       errors={"flow_velocity": su, "granular_temperature": st} if noise else {})


def test_exact_data_give_back_the_constants():
    fit = fit_kinetic(BASE, synthetic(), tuple(TRUE), n_points=48)
    for k, v in TRUE.items():
        assert fit.values[k] == pytest.approx(v, rel=1e-6), k
    assert fit.success and fit.chi2 < 1e-12 and not fit.error_bars


def test_noisy_data_are_fitted_within_their_errors():
    fit = fit_kinetic(BASE, synthetic(noise=0.01, seed=3), tuple(TRUE), n_points=48)
    assert fit.error_bars and 0.3 < fit.reduced_chi2 < 2.0
    for k, v in TRUE.items():
        assert abs(fit.values[k] - v) < 4.0 * fit.standard_errors[k], (k, fit.values[k], fit.standard_errors[k])
        assert 0 < fit.standard_errors[k] < 0.1 * v
    assert "walls.specularity" in fit.summary()


def test_bad_names_are_refused_with_the_known_paths():
    with pytest.raises(InputError, match="names.*walls.specularity"):
        fit_kinetic(BASE, synthetic(), ("specularity",))
    with pytest.raises(InputError, match="observables"):
        fit_kinetic(BASE, synthetic(), ("walls.specularity",), observables=("solid_fraction",))
