"""The exact oracle itself, checked against independent closed forms (mpmath pcfw, Bessel)."""

import mpmath as mp
import numpy as np
import pytest

from grainflow import ChannelProblem
from grainflow.steady import closed_form as cf
from grainflow.steady import magnus


def _series_at(p, mu, xs, digits=25):
    out, dps = cf._adaptive(p.beta, mu, xs, digits)
    return out, dps


def test_series_is_weber_even_solution():
    # moderate A (about 4) keeps pcfw fast; the series must be proportional to W(A,x) + W(A,-x)
    p = ChannelProblem(gamma=0.05, delta=0.05, free_space=0.1, wall_restitution=0.7)
    mu = magnus.solve(p.beta, p.wall_robin).eigenvalue
    xs = [mp.mpf(k) / 10 for k in range(0, 6)]
    out, _ = _series_at(p, mu, xs)
    w = [cf.weber_even_solution(p, mu, x, dps=40) for x in xs]
    with mp.workdps(40):
        ratios = [out["v"][i] / w[i] for i in range(len(xs))]
        assert max(abs(r / ratios[0] - 1) for r in ratios) < mp.mpf(10) ** -20


def test_series_eigenvalue_matches_weber_condition():
    p = ChannelProblem(gamma=0.05, delta=0.05, free_space=0.1, wall_restitution=0.7)
    mu, _ = cf.principal_eigenvalue(p, magnus.solve(p.beta, p.wall_robin).eigenvalue, digits=20)
    with mp.workdps(80):
        f = lambda x: cf.weber_even_solution(p, mu, x, dps=80)  # noqa: E731
        h = mp.mpf(10) ** -30  # central difference, error ~ h^2
        half = mp.mpf(1) / 2
        residual = (f(half + h) - f(half - h)) / (2 * h) + p.wall_robin * f(half)
        assert abs(residual / f(mp.mpf(0.5))) < mp.mpf(10) ** -15


def test_series_matches_bessel_for_elastic_grains():
    p = ChannelProblem(gamma=0.0, delta=0.01, free_space=0.1, wall_restitution=0.66)
    guess = magnus.solve(p.beta, p.wall_robin).eigenvalue
    mu_series, _ = cf.principal_eigenvalue(p, guess, digits=20)
    mu_bessel = cf.bessel_principal_eigenvalue(p, guess, digits=20)
    assert abs(mu_series / mu_bessel - 1) < 1e-18


def test_normalisation_identity_against_quadrature():
    # int_0^1/2 phi^2 from the beta-derivative identity equals direct quadrature
    p = ChannelProblem(gamma=0.1, delta=0.05, free_space=0.1, wall_restitution=0.62)
    mu, _ = cf.principal_eigenvalue(p, magnus.solve(p.beta, p.wall_robin).eigenvalue)
    out, dps = _series_at(p, mu, [mp.mpf(0.5)])
    with mp.workdps(30):
        ident = out["v"][0] * out["dvb"][0] - out["vb"][0] * out["dv"][0]
        quad = mp.quad(lambda x: cf._adaptive(p.beta, mu, [x], 25)[0]["v"][0] ** 2, [0, 0.25, 0.5])
        assert abs(ident / quad - 1) < 1e-20


def test_principal_check_rejects_a_higher_mode():
    # Newton started near the second eigenvalue lands on a sign-changing mode: refused
    p = ChannelProblem(gamma=0.0, delta=0.05, free_space=0.1, wall_restitution=0.5)
    mu1 = magnus.solve(p.beta, p.wall_robin).eigenvalue
    with pytest.raises(RuntimeError, match="zero"):
        cf.principal_eigenvalue(p, 12 * mu1)


def test_exact_solution_obeys_no_slip_and_symmetry():
    p = ChannelProblem(gamma=0.1, delta=0.05, free_space=0.1, wall_restitution=0.62)
    ex = cf.exact_solution(p, np.linspace(0, 1, 11), magnus.solve(p.beta, p.wall_robin).eigenvalue)
    _, v, u = ex.as_float()
    assert u[0] == 0 and u[-1] == 0
    np.testing.assert_allclose(v, v[::-1], rtol=1e-15)
