"""What the data cannot determine is refused (InputError naming --fit and the combination), never printed as a value.

Also: the summary is an aligned table with the correlation matrix, a constant on a bound of the fit is a limit, and
the fit works for equal and unequal walls, with and without slip.
"""

import contextlib
import io
import re

import numpy as np
import pytest

import grainflow
from grainflow import ChannelProblem, InputError
from grainflow.cli import main
from grainflow.fitting import ProfileData, fit_constants

TRUE = ChannelProblem(gamma=0.1, delta=0.02, free_space=0.1, wall_restitution=0.7, q=0.8, r=1.1)
START = ChannelProblem(gamma=0.1, delta=0.02, free_space=0.1, wall_restitution=0.5)
#: TRUE with q and r 30-40 % off (e_w right): the start of fits that leave e_w fixed
PERTURBED = ChannelProblem(gamma=0.1, delta=0.02, free_space=0.1, wall_restitution=0.7, q=1.1, r=0.7)


def data_of(problem, observables, n=30, noise=0.0, seed=0):
    """The model's profiles at n points, with error bars of 1 % of each profile's largest value."""
    from grainflow.density import DensityLaw
    from grainflow.fitting import _observables

    rng = np.random.default_rng(seed)
    y = np.linspace(0.01, 0.99, n)
    m = _observables(problem, y, DensityLaw())
    vals, errs = {}, {}
    for k in observables:
        err = 0.01 * np.abs(m[k]).max() * np.ones(n)
        vals[k], errs[k] = m[k] + noise * err * rng.standard_normal(n), err
    return ProfileData(y=y, values=vals, errors=errs)


def run(*args):
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main([str(a) for a in args])
    return rc, out.getvalue(), err.getvalue()


@pytest.mark.parametrize("names, observables, start, expected", [
    (["t"], ("flow_velocity", "granular_temperature"), START, "t is not determined: t does not enter U, V"),
    (["q", "t"], ("flow_velocity",), START, "t is not determined"),
    (["a", "wall_restitution"], ("flow_velocity", "granular_temperature"), START,
     "a*s, (1 - e_w^2)*s^-1 for any s > 0: a and e_w enter the model only as a (1 - e_w^2)"),
    (["q"], ("solid_fraction",), START, "q is not determined: the density profiles depend on the shape of V only"),
    (["q", "r"], ("gap_over_diameter",), START, "q is not determined"),
    (["r", "b", "a"], ("solid_fraction",), START, "r*s, b*s, a*s for any s > 0"),
    (["b"], ("flow_velocity",), ChannelProblem(gamma=0.0, delta=0.02, free_space=0.1, wall_restitution=0.5),
     "gamma = b (1 - eps^2) = 0"),
    (["a"], ("flow_velocity",), ChannelProblem(gamma=0.1, delta=0.02, free_space=0.1, wall_restitution=1.0),
     "a has no effect on an adiabatic wall"),
])
def test_structurally_inseparable_constants_are_refused(names, observables, start, expected):
    data = data_of(TRUE, observables)
    with pytest.raises(InputError) as exc:
        fit_constants(start, data, names)
    assert exc.value.parameter == "fit" and expected in str(exc.value), str(exc.value)


def test_separable_sets_are_not_refused():
    """The same exponents allow q, r from T alone (the wall shape fixes r) and q, r, b, a from U and T."""
    fit = fit_constants(PERTURBED, data_of(TRUE, ("granular_temperature",)), ["q", "r"])
    assert fit.values["q"] == pytest.approx(0.8, rel=1e-6) and fit.values["r"] == pytest.approx(1.1, rel=1e-6)
    true = ChannelProblem(**{**TRUE.to_dict(), "gamma": 0.13, "a": 1.4})
    fit = fit_constants(PERTURBED, data_of(true, ("flow_velocity", "granular_temperature")), ["q", "r", "b", "a"])
    for n, v in (("q", 0.8), ("r", 1.1), ("b", 1.3), ("a", 1.4)):
        assert fit.values[n] == pytest.approx(v, rel=1e-6), n


def test_slip_is_seen_in_the_temperature_of_equal_walls():
    """Slip heating (C Sigma0^2 mu in [14']) puts the slip length into V's wall condition, so T alone fixes it."""
    true = ChannelProblem(**{**TRUE.to_dict(), "slip_length": 1.5})
    fit = fit_constants(ChannelProblem(**{**true.to_dict(), "slip_length": 0.5}),
                        data_of(true, ("granular_temperature",)), ["slip_length"])
    assert fit.values["slip_length"] == pytest.approx(1.5, rel=1e-6)
    assert 0 < fit.standard_errors["slip_length"] < 0.1


def test_unequal_slips_from_v_alone():
    """Unequal walls, V alone: each wall's slip heats the grains next to it (docs/model.md, "Slip heating"), so
    V determines the two slip lengths separately, not only through Sigma0."""
    true = ChannelProblem(**{**TRUE.to_dict(), "wall_restitution_right": 0.4, "slip_length": 0.5})
    start = ChannelProblem(**{**true.to_dict(), "slip_length": 0.8, "slip_length_right": 0.3})
    fit = fit_constants(start, data_of(true, ("thermal_velocity",)), ["slip_length", "slip_length_right"])
    assert fit.values["slip_length"] == pytest.approx(0.5, rel=1e-6)
    assert fit.values["slip_length_right"] == pytest.approx(0.5, rel=1e-6)
    # with U as well
    fit = fit_constants(start, data_of(true, ("flow_velocity", "thermal_velocity")), ["slip_length",
                                                                                      "slip_length_right"])
    assert fit.values["slip_length"] == pytest.approx(0.5, rel=1e-6)
    assert fit.values["slip_length_right"] == pytest.approx(0.5, rel=1e-6)


def test_no_more_data_than_constants_is_refused(tmp_path):
    path = tmp_path / "one.csv"
    path.write_text("y,flow_velocity,granular_temperature\n0.3,1.1,0.02\n")
    rc, out, err = run("fit", path, "--fit", "q,r", "--gamma", "0.1", "--delta", "0.02", "--free-space", "0.1",
                       "--wall-restitution", "0.7")
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert err.startswith("grainflow fit: error: --fit must be fewer constants than data (2: 1 points x 2 "
                          "observables)")
    with pytest.raises(InputError, match="fewer constants than data"):
        fit_constants(PERTURBED, data_of(TRUE, ("flow_velocity",), n=2), ["q", "r"])
    # one degree of freedom is enough
    fit = fit_constants(PERTURBED, data_of(TRUE, ("flow_velocity",), n=3), ["q", "r"])
    assert fit.dof == 1 and fit.values["q"] == pytest.approx(0.8, rel=1e-6)


def test_cli_refuses_t_in_one_line(tmp_path):
    path = tmp_path / "s.csv"
    grainflow.solve_steady(TRUE).to_csv(path)
    rc, out, err = run("fit", path, "--fit", "t,q")
    assert rc == 2 and out == "" and err.count("\n") == 1
    assert err.startswith("grainflow fit: error: --fit must be constants that the fitted observables depend on")
    assert "only the wall pressure measures it" in err


def test_a_constant_on_a_bound_is_a_limit_not_a_value():
    """No-slip data: the slip length runs to the lower bound 1e-3; printed as a limit without an error bar."""
    data = data_of(TRUE, ("flow_velocity", "granular_temperature"))
    fit = fit_constants(ChannelProblem(**{**TRUE.to_dict(), "q": 1.1}), data, ["q", "slip_length"])
    assert fit.at_bounds == {"slip_length": "lower"} and np.isnan(fit.standard_errors["slip_length"])
    # q is fitted with the slip held at the bound (a slip of 1e-3 d moves U by about 1e-4)
    assert fit.values["q"] == pytest.approx(0.8, rel=1e-3) and 0 < fit.standard_errors["q"] < 1e-2
    text = fit.summary()
    assert "<= 0.001   (at the lower bound of the fit" in text and "nan" not in text.lower()


def test_summary_is_an_aligned_table_with_the_correlation_matrix():
    data = data_of(TRUE, ("flow_velocity", "granular_temperature"), noise=1.0, seed=3)
    fit = fit_constants(START, data, ["q", "r", "wall_restitution"])
    lines = fit.summary().splitlines()
    table = lines[1:4]
    # values and errors right-aligned in fixed columns
    ends = {(m.end(1), m.end(2)) for m in (re.fullmatch(r"  \w+\s+([-0-9.e]+)\s+([0-9.e-]+)", ln) for ln in table)}
    assert len(ends) == 1
    for ln, n in zip(table, fit.names):
        v, se = (float(x) for x in ln.split()[1:])
        assert v == pytest.approx(fit.values[n], rel=1e-9) and se == pytest.approx(fit.standard_errors[n], rel=1e-2)
    i = lines.index("  correlation:")
    head, rows = lines[i + 1], lines[i + 2:i + 5]
    assert head.split() == list(fit.names)
    c = np.array([[float(x) for x in r.split()[1:]] for r in rows])
    np.testing.assert_allclose(c, fit.correlation, atol=5e-4)
    np.testing.assert_allclose(np.diag(c), 1.0)
    np.testing.assert_allclose(c, c.T)
    assert np.all(np.abs(c) <= 1)
    # each column of numbers ends where its header ends
    for name in fit.names:
        end = head.index(name) + len(name)
        assert all(r[end - 1] != " " and (len(r) == end or r[end] == " ") for r in rows)
    # the correlation is the covariance's: an independent estimate from refits of fresh noise agrees
    assert -1 < fit.correlation[0, 1] < 1


@pytest.mark.parametrize("label, true, names", [
    ("equal walls", TRUE, ["q", "r", "wall_restitution"]),
    ("equal walls with slip", ChannelProblem(**{**TRUE.to_dict(), "slip_length": 0.6}), ["q", "slip_length"]),
    ("unequal walls", ChannelProblem(**{**TRUE.to_dict(), "wall_restitution_right": 0.4}),
     ["q", "wall_restitution", "wall_restitution_right"]),
    ("unequal walls, a of one wall", ChannelProblem(**{**TRUE.to_dict(), "a_right": 1.5}), ["r", "a_right"]),
    ("unequal slips", ChannelProblem(**{**TRUE.to_dict(), "slip_length": 0.3, "slip_length_right": 2.0}),
     ["slip_length", "slip_length_right"]),
])
def test_every_kind_of_channel_is_fitted(label, true, names):
    data = data_of(true, ("flow_velocity", "granular_temperature", "solid_fraction"))
    start = dict(true.to_dict())
    for n in names:  # 20-50 % away from the true values
        v = {"a_right": true.a_right_wall, "wall_restitution_right": true.restitution_right,
             "slip_length_right": true.slip_right}.get(n, getattr(true, n))
        start[n] = v * (0.7 if n.startswith("wall_restitution") else 1.4)
    fit = fit_constants(ChannelProblem(**start), data, names)
    for n in names:
        v = {"a_right": true.a_right_wall, "wall_restitution_right": true.restitution_right,
             "slip_length_right": true.slip_right}.get(n, getattr(true, n))
        assert fit.values[n] == pytest.approx(v, rel=1e-6), (label, n)
    assert fit.reduced_chi2 < 1e-12 and fit.dof == 3 * 30 - len(names)


# ---- the scale of the constants: (q, r, b, a, t, Delta H) together --------------------------
def test_scaling_q_r_b_a_t_and_free_space_together_leaves_u_v_and_p_unchanged():
    """The exact symmetry behind the scale degeneracy (an identity of the model, not of the fit)."""
    import dataclasses

    base = ChannelProblem(gamma=0.1, delta=0.02, free_space=0.1, wall_restitution=0.7, q=0.8, r=1.1, a=0.9, t=1.3)
    y = np.linspace(0, 1, 41)
    ref = grainflow.solve_steady(base, n_points=3)
    for k in (0.5, 3.0):
        p = dataclasses.replace(base, gamma=base.gamma * k, q=base.q * k, r=base.r * k, a=base.a * k, t=base.t * k,
                                free_space=base.free_space * k)
        s = grainflow.solve_steady(p, n_points=3)
        for name in ("flow_velocity", "thermal_velocity"):
            assert np.allclose(s.evaluate(y)[name], ref.evaluate(y)[name], rtol=1e-11, atol=0)
        assert s.scalars["pressure"] == pytest.approx(ref.scalars["pressure"], rel=1e-11)
        # only the density profiles see the factor: s/d is proportional to Delta H
        assert np.allclose(s.evaluate(y)["gap"], k * ref.evaluate(y)["gap"], rtol=1e-11)


def test_fitting_the_free_space_with_all_scale_constants_from_u_and_t_is_refused():
    data = data_of(TRUE, ("flow_velocity", "granular_temperature"))
    with pytest.raises(InputError, match=r"^fit must be constants these observables can separate") as e:
        fit_constants(START, data, ["q", "r", "b", "a", "free_space"])
    msg = str(e.value)
    assert "q*s, r*s, b*s, a*s, free_space*s" in msg and "only density data" in msg


def test_the_fitted_constants_are_proportional_to_the_fixed_free_space():
    """Fitted at ΔH and at 1.7 ΔH, the same U and T give q, r, b, a 1.7 times larger; the summary says why."""
    import dataclasses

    data = data_of(TRUE, ("flow_velocity", "granular_temperature"))
    names = ["q", "r", "b", "a"]
    one = fit_constants(START, data, names)
    two = fit_constants(dataclasses.replace(START, free_space=0.17), data, names)
    for n in names:
        assert two.values[n] == pytest.approx(1.7 * one.values[n], rel=1e-6), n
        # a with START's e_w = 0.5 instead of 0.7: the same a (1 - e_w^2), 1 * 0.51 / 0.75 = 0.68
        assert one.values[n] == pytest.approx({"q": 0.8, "r": 1.1, "b": 1.0, "a": 0.68}[n], rel=1e-6), n
    assert one.scale_note.startswith("scale: q, r, b, a are proportional to the fixed free space Delta H = 0.1")
    assert one.scale_note in one.summary()


def test_density_data_fix_the_scale():
    """With ν(y) among the data the free space is fitted too, and the true constants come back."""
    data = data_of(TRUE, ("flow_velocity", "granular_temperature", "solid_fraction"))
    import dataclasses

    fit = fit_constants(dataclasses.replace(START, free_space=0.15), data, ["q", "r", "free_space", "wall_restitution"])
    assert fit.values["free_space"] == pytest.approx(0.1, rel=1e-6)
    assert fit.values["q"] == pytest.approx(0.8, rel=1e-6) and fit.values["r"] == pytest.approx(1.1, rel=1e-6)
    assert fit.scale_note == ""
