"""Profile fitting: synthetic data from the model with noise; the fit recovers the constants within their errors."""

import numpy as np
import pytest

import grainflow
from grainflow import ChannelProblem, InputError
from grainflow.fitting import OBSERVABLE_LABELS, OBSERVABLES, ProfileData, fit_constants, plot_fit

TRUE = ChannelProblem(gamma=0.1, delta=0.02, free_space=0.1, wall_restitution=0.7, t=1.2, q=0.8, r=1.1)
START = ChannelProblem(gamma=0.1, delta=0.02, free_space=0.1, wall_restitution=0.5, t=1.0, q=1.0, r=1.0)


def _synthetic(seed, noise=0.01, n=40):
    rng = np.random.default_rng(seed)
    y = np.linspace(0.02, 0.98, n)
    e = grainflow.solve_steady(TRUE, n_points=3).evaluate(y)
    u, temp = e["flow_velocity"], e["thermal_velocity"] ** 2 / 3
    su, st = noise * u.max() * np.ones(n), noise * temp.max() * np.ones(n)
    return ProfileData(y=y, values={"flow_velocity": u + su * rng.standard_normal(n),
                                    "granular_temperature": temp + st * rng.standard_normal(n)},
                       errors={"flow_velocity": su, "granular_temperature": st})


def test_fit_recovers_the_constants_within_their_errors():
    pulls = []
    for seed in range(4):
        fit = fit_constants(START, _synthetic(seed), ["q", "r", "wall_restitution"])
        assert fit.success and fit.unidentifiable == []
        assert 0.5 < fit.reduced_chi2 < 1.6  # the residual is the noise
        for n, true in (("q", 0.8), ("r", 1.1), ("wall_restitution", 0.7)):
            pulls.append((fit.values[n] - true) / fit.standard_errors[n])
    pulls = np.array(pulls)
    assert np.all(np.abs(pulls) < 3.5) and np.std(pulls) < 2.0  # errors are honest, not tiny


def dataclass_replace(p, **kw):
    import dataclasses

    return dataclasses.replace(p, **kw)


def test_inseparable_combinations_are_refused_before_any_solving():
    data = _synthetic(0)
    # t cancels from U, T and nu (only the pressure measures it): refused, naming --fit's parameter
    with pytest.raises(InputError, match=r"^fit must .*t is not determined: t does not enter"):
        fit_constants(START, data, ["t", "q", "r", "wall_restitution"])
    # a and e_w enter only through a (1 - e_w^2): the message gives the combination
    with pytest.raises(InputError, match=r"a\*s, \(1 - e_w\^2\)\*s\^-1 .*a \(1 - e_w\^2\)"):
        fit_constants(dataclass_replace(START, q=0.8, r=1.1), data, ["a", "wall_restitution"])


def test_the_refused_combinations_really_leave_the_profiles_unchanged():
    """The exponents behind the refusals, checked on the solver: the profiles are unchanged along them."""
    from grainflow.density import DensityLaw
    from grainflow.fitting import _observables

    y = np.linspace(0, 1, 41)
    base = _observables(TRUE, y, DensityLaw())
    moved = {  # t alone; a (1 - e_w^2) fixed; r, b, a scaled together (density profiles only)
        "t": (dataclass_replace(TRUE, t=2.7), OBSERVABLES),
        "a, e_w": (dataclass_replace(TRUE, a=2.0, wall_restitution=np.sqrt(1 - (1 - 0.7**2) / 2)), OBSERVABLES),
        "r, b, a": (dataclass_replace(TRUE, r=2.2, gamma=0.2, a=2.0), ("gap_over_diameter", "solid_fraction")),
        "q": (dataclass_replace(TRUE, q=3.0), ("gap", "gap_over_diameter", "solid_fraction")),
    }
    for label, (p, keys) in moved.items():
        other = _observables(p, y, DensityLaw())
        for k in keys:
            np.testing.assert_allclose(other[k], base[k], rtol=1e-9, atol=1e-12 * np.abs(base[k]).max(),
                                       err_msg=f"{label}: {k}")
    # q enters the shapes not at all, the amplitudes as V ~ q^(-1/4) and U ~ q^(-3/4): the exponents of the refusals
    other = _observables(dataclass_replace(TRUE, q=TRUE.q * 2), y, DensityLaw())
    np.testing.assert_allclose(other["thermal_velocity"], base["thermal_velocity"] * 2**-0.25, rtol=1e-9)
    np.testing.assert_allclose(other["flow_velocity"], base["flow_velocity"] * 2**-0.75, rtol=1e-9, atol=1e-14)
    # and the directions that are not refused do change them
    assert np.abs(_observables(dataclass_replace(TRUE, q=1.6), y, DensityLaw())["flow_velocity"]
                  - base["flow_velocity"]).max() > 1e-3


def test_plot_and_bad_input(tmp_path):
    data = _synthetic(1)
    fit = fit_constants(START, data, ["q", "r", "wall_restitution"])
    out = plot_fit(fit, data, tmp_path / "fit.png")
    assert out.stat().st_size > 10000
    assert set(OBSERVABLE_LABELS) == set(OBSERVABLES)  # every observable has its axis label
    with pytest.raises(InputError, match="fit"):
        fit_constants(START, data, ["delta"])
    csv = tmp_path / "d.csv"
    csv.write_text("y,velocity\n0.1,1\n")
    with pytest.raises(InputError, match="velocity"):
        ProfileData.from_csv(csv)


def test_fit_command(tmp_path):
    import subprocess
    import sys

    import pandas as pd

    d = _synthetic(3)
    csv = tmp_path / "profiles.csv"
    pd.DataFrame({"y": d.y, "flow_velocity": d.values["flow_velocity"], "flow_velocity_err": d.errors["flow_velocity"],
                  "granular_temperature": d.values["granular_temperature"],
                  "granular_temperature_err": d.errors["granular_temperature"]}).to_csv(csv, index=False)
    base = [sys.executable, "-m", "grainflow.cli", "fit", str(csv), "--gamma", "0.1", "--delta", "0.02",
            "--free-space", "0.1", "--wall-restitution", "0.5"]
    p = subprocess.run(base + ["--fit", "q,r,wall_restitution", "--plot", str(tmp_path / "f.png")], capture_output=True,
                       text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    q = float(next(line for line in p.stdout.splitlines() if line.strip().startswith("q ")).split()[1])
    assert abs(q - 0.8) < 0.01 and (tmp_path / "f.png").exists()
    p = subprocess.run(base + ["--fit", "q,delta"], capture_output=True, text=True, timeout=300)
    assert p.returncode == 2 and "--fit" in p.stderr and len(p.stderr.strip().splitlines()) == 1


def test_fit_b_from_velocity_and_solid_fraction():
    # gamma = b (1 - eps^2) with eps fixed: data made with b = 1.3, fitted from b = 1
    true = ChannelProblem(gamma=0.13, delta=0.02, free_space=0.1, wall_restitution=0.7)
    y = np.linspace(0.02, 0.98, 40)
    rng = np.random.default_rng(5)
    e = grainflow.solve_steady(true, n_points=3).evaluate(y)
    nu = np.pi / 6 * (1 + e["gap"] / 0.02) ** -3
    su, sn = 0.01 * e["flow_velocity"].max() * np.ones(40), 1e-3 * np.ones(40)
    data = ProfileData(y=y, values={"flow_velocity": e["flow_velocity"] + su * rng.standard_normal(40),
                                    "solid_fraction": nu + sn * rng.standard_normal(40)},
                       errors={"flow_velocity": su, "solid_fraction": sn})
    start = ChannelProblem(gamma=0.1, delta=0.02, free_space=0.1, wall_restitution=0.5)
    fit = fit_constants(start, data, ["b", "wall_restitution"], b=1.0)
    assert abs(fit.values["b"] - 1.3) < 3.5 * fit.standard_errors["b"]
    assert abs(fit.values["wall_restitution"] - 0.7) < 3.5 * fit.standard_errors["wall_restitution"]
    assert fit.problem.gamma == pytest.approx(0.1 * fit.values["b"], rel=1e-12)
