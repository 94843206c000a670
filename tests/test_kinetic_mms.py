"""Manufactured-solution verification of the kinetic-theory channel solver (grainflow.steady.kinetic).

The issue: "a manufactured solution with a non-trivial closure and unequal Johnson–Jackson walls:
observed order of convergence (or geometric convergence for a spectral method), asserted".

The manufactured solution, its source terms and the convergence study are in
``examples/kinetic_mms.py`` (run it for the table); here they are checked and the convergence
is asserted, for Lun's closure, Garzó–Dufty's (with its Dufour-like φ-gradient heat flux) and
Garzó–Dufty's for disks, each with unequal Johnson–Jackson walls:

* the ingredients, independently of the solver: the hand-written derivatives against finite
  differences, the quadratures against scipy's quad over the whole interval, the hand-scaled
  closure and wall laws against the solver's own scaling;
* geometric (spectral) convergence of every error to the round-off floor;
* the study can fail: a source with one term left out, or one wall's sign wrong, leaves an error
  that does not converge.
"""

from __future__ import annotations

import functools
import importlib.util
import itertools
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from grainflow.errors import SolverError
from grainflow.steady.kinetic import _Scaled, solve_kinetic


def _load_example():
    """``examples/kinetic_mms.py`` as a module (examples/ is not a package)."""
    path = Path(__file__).resolve().parents[1] / "examples" / "kinetic_mms.py"
    spec = importlib.util.spec_from_file_location("kinetic_mms", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up while the class is built
    spec.loader.exec_module(module)
    return module


mms = _load_example()
CASES = list(mms.CASES)

#: required least-squares rate of the largest error above the floor, decades per point: error ~ C ρ^-n
#: with ρ ≥ 10^0.3 ≈ 2 (observed 0.40 to 0.59)
MIN_RATE = 0.3
#: required error at n = 32 and n = 48 (every quantity; observed ≤ 3e-13)
AT_32 = 1e-10


@functools.cache
def study(name):
    """(manufactured solution, convergence rows) of a case, computed once per session."""
    case = mms.manufactured(name)
    return case, mms.convergence(case)


# ---------------------------------------------------------------------------------------------
# The ingredients, independently of the solver
# ---------------------------------------------------------------------------------------------
def _central(f, y, h=1e-3):
    """Fourth-order central difference of f at y."""
    return (-f(y + 2 * h) + 8 * f(y + h) - 8 * f(y - h) + f(y - 2 * h)) / (12 * h)


@pytest.mark.parametrize("name", CASES)
def test_hand_derivatives_match_differences(name):
    """φ*', φ*'', Θ*', Θ*'' and the chain-rule F*' agree with differences of the values.

    F*' = (κΘ*' + μ_φφ*')' carries the closure's ∂/∂φ and ∂/∂Θ (and the Dufour-like term for
    Garzó–Dufty): the difference of F* needs only the closure's values.
    """
    case = mms.manufactured(name)
    y = np.linspace(0.05, 0.95, 19)
    phi = lambda s: case.solid_fraction(s)[0]
    dphi = lambda s: case.solid_fraction(s)[1]
    theta = lambda s: case.granular_temperature(s)[0]
    dtheta = lambda s: case.granular_temperature(s)[1]
    for exact, f in ((dphi(y), phi), (case.solid_fraction(y)[2], dphi), (dtheta(y), theta),
                     (case.granular_temperature(y)[2], dtheta), (case.flux_derivative(y), case.flux)):
        assert np.max(np.abs(exact - _central(f, y))) < 1e-8 * np.max(np.abs(exact))
    # the derivative of the flux is not dominated by one term: the chain rule's terms all matter
    assert np.ptp(case.flux_derivative(y)) > 0.5


@pytest.mark.parametrize("name", CASES)
def test_quadratures(name):
    """∫φ*, u* (quad over each gap, summed) and u_s1* against scipy's quad over [0, Y]."""
    case = mms.manufactured(name)
    y = np.array([0.1, 0.37, 0.5, 0.81, 1.0])
    for yy, value in zip(y, case.solid_fraction_integral(y)):
        assert abs(value - quad(lambda s: float(case.solid_fraction(s)[0]), 0.0, yy, epsabs=0, epsrel=1e-13)[0]) < 1e-14
    assert abs(case.mean_solid_fraction - case.solid_fraction_integral(1.0)) < 1e-15
    u = case.flow_velocity(y)
    whole = [case.slip + quad(case._rate, 0.0, yy, epsabs=0, epsrel=1e-13, limit=200)[0]
             for yy in y]
    assert np.max(np.abs(u - whole)) < 1e-12 * np.max(np.abs(u))
    assert abs(u[-1] - case.slip_right) < 1e-12 * np.max(np.abs(u))


@pytest.mark.parametrize("name", CASES)
def test_hand_scaling_matches_the_solver(name):
    """The closure and the wall laws scaled here by hand equal the solver's own scaling.

    Both go through the same sub-models; this checks the units of the solver's ``_Scaled`` (and
    that the Dufour-like term is there for Garzó–Dufty) against an independent conversion.
    """
    case = mms.manufactured(name)
    y = np.linspace(0.0, 1.0, 7)
    phi, theta = case.solid_fraction(y)[0], case.granular_temperature(y)[0]
    mine = case.coefficients(phi, theta)
    sc = _Scaled(case.problem)
    theirs = sc.coefficients(phi, theta)
    assert sc.has_dufour == (name != "lun")
    for key in ("pressure", "frictional", "viscosity", "dissipation", "conductivity", "conductivity_phi",
                "conductivity_theta") + (("dufour", "dufour_phi", "dufour_theta") if sc.has_dufour else ()):
        assert np.allclose(mine[key], theirs[key], rtol=1e-12, atol=0), key
    if not sc.has_dufour:
        assert not np.any(mine["dufour"])
    for law, wall_y, slip in ((case.problem.walls[0], 0.0, case.slip), (case.problem.walls[1], 1.0, case.slip_right)):
        (tau, q), _ = sc.wall(law, float(case.solid_fraction(wall_y)[0]), float(case.granular_temperature(wall_y)[0]),
                              slip)
        assert np.allclose(case.wall(law, wall_y, slip), (tau, q), rtol=1e-12, atol=0)


@pytest.mark.parametrize("name", CASES)
def test_the_case_is_not_trivial(name):
    """Unequal walls, slip at both (different), Θ* varying by a factor ≥ 4, and every source non-zero."""
    case = mms.manufactured(name)
    left, right = case.problem.walls
    assert not case.problem.symmetric and left.specularity != right.specularity
    assert left.wall_restitution != right.wall_restitution
    assert 0 < case.slip != case.slip_right > 0
    y = np.linspace(0.0, 1.0, 201)
    theta = case.granular_temperature(y)[0]
    assert theta.max() / theta.min() > 4
    # τ* changes sign inside: both walls carry part of the weight
    assert case.shear_stress(0.0) > 0 > case.shear_stress(1.0)
    src = case.sources(y)
    for key in ("normal_stress", "energy"):
        assert np.max(np.abs(src[key])) > 0.05, key
    for key in ("wall_flux", "wall_flux_right", "wall_stress", "wall_stress_right"):
        assert abs(src[key]) > 1e-3, key
    assert case.problem.closure.dimension == (2 if name.endswith("2d") else 3)


# ---------------------------------------------------------------------------------------------
# Geometric convergence
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("name", CASES)
def test_geometric_convergence(name):
    """Every error falls like C ρ^-n to the round-off floor.

    Asserted: the least-squares rate of the largest error above the floor is at least
    ``MIN_RATE`` decades per point; max error(24)/max error(12) < 1e-3; every error below
    ``AT_32`` at n = 32 and n = 48 (the floor does not grow).
    """
    _, rows = study(name)
    assert [r["n"] for r in rows] == list(mms.N_POINTS)
    by_n = {r["n"]: r for r in rows}
    assert mms.observed_rate(rows) >= MIN_RATE
    assert mms.largest(by_n[24]) < 1e-3 * mms.largest(by_n[12])
    for n in (32, 48):
        for key in mms.ERRORS:
            assert by_n[n][key] < AT_32, (n, key)
    # the coarsest grid is far from the floor: the rate is measured, not a round-off artefact
    assert mms.largest(by_n[8]) > 1e-5


@pytest.mark.parametrize("name", CASES)
def test_errors_decrease_monotonically_to_the_floor(name):
    """The largest error and the profile errors (φ, Θ, u) decrease at every refinement until the floor.

    The scalar errors (P, τ0, u_s0, u_s1) are single numbers whose error can change sign between
    grids (Lun's P error is 1.6e-8 at n = 12 and 1.8e-8 at n = 16): for them, each doubling of n
    from 8, 12, 16 and 24 cuts the error by 10 or reaches the floor.
    """
    _, rows = study(name)
    floor = mms.FLOOR
    series = {"max": [mms.largest(r) for r in rows]}
    series.update({key: [r[key] for r in rows] for key in ("phi", "theta", "u")})
    for key, errs in series.items():
        for coarse, fine in itertools.pairwise(errs):
            assert fine < coarse or fine < floor, (key, errs)
    by_n = {r["n"]: r for r in rows}
    for key in ("P", "tau0", "us0", "us1"):
        for n in (8, 12, 16, 24):
            assert by_n[2 * n][key] < 0.1 * by_n[n][key] or by_n[2 * n][key] < floor, (key, n)


# ---------------------------------------------------------------------------------------------
# The study can fail
# ---------------------------------------------------------------------------------------------
def _without_dufour(case):
    """The sources with the Dufour-like part (μ_φφ')' of the heat flux left out of S_e."""
    def sources(y):
        out = case.sources(y)
        (_, dphi, d2phi), (_, dtheta, _), co = case._state(y)
        dufour = (co["dufour_phi"] * dphi + co["dufour_theta"] * dtheta) * dphi + co["dufour"] * d2phi
        return {**out, "energy": out["energy"] + dufour}
    return sources


def _right_wall_sign_flipped(case):
    """The sources with the right wall's flux source written with the left wall's sign."""
    def sources(y):
        out = case.sources(y)
        f1 = float(case.flux(np.array([1.0]))[0])
        return {**out, "wall_flux_right": out["wall_flux_right"] - 2.0 * f1}
    return sources


@pytest.mark.parametrize(("name", "wrong"), [("garzo-dufty", _without_dufour), ("lun", _right_wall_sign_flipped)])
def test_a_wrong_source_does_not_converge(name, wrong):
    """A source with one term missing or one sign wrong: the error stalls far above the floor.

    The manufactured solution is sensitive to the Dufour-like term and to the sign of the
    right wall's condition, so the convergence above verifies them.
    """
    case = mms.manufactured(name)
    unforced = solve_kinetic(case.problem, n_points=24)
    errs = [mms.largest(case.errors(mms.solve_forced(case, n, unforced, sources=wrong(case)))) for n in (24, 32)]
    assert min(errs) > 1e-5
    assert errs[1] > 0.5 * errs[0]  # stalled, not converging


# ---------------------------------------------------------------------------------------------
# Found while building the study: the solver's default start and a negative slip
# ---------------------------------------------------------------------------------------------
def test_default_start_never_asks_a_wall_law_for_a_negative_slip(monkeypatch):
    """A forced Lun problem whose first Newton step from a zero slip went negative, refused at
    every step length ('line search failed after 1 Newton iterations').

    The solver now starts each slipping wall at the slip whose stress carries half the weight
    and keeps a slip positive along every step. From the unforced solution (positive slips)
    and continued in the forcing, the same forced problem converges to the manufactured
    solution. From the default start the forced problem may still fail (it has another
    root, a cold plug at one wall), but never by a negative slip.
    """
    import grainflow.steady.kinetic as K

    phi = (0.17, 0.25, 0.05)
    case = mms.Manufactured(mms.make_problem("lun", phi), phi, (math.log(0.2), -1.0, 0.2), pressure=1.0,
                            wall_stress=0.55, slip=0.5)
    assert mms.largest(case.errors(mms.solve_forced(case, 16))) < 1e-5
    tried = []
    law = K._Scaled.wall

    def spy(self, wall, phi, theta, slip):
        tried.append(float(slip))
        return law(self, wall, phi, theta, slip)

    monkeypatch.setattr(K._Scaled, "wall", spy)
    try:
        solve_kinetic(case.problem, n_points=16, sources=case.sources)
    except SolverError as exc:
        assert "line search failed after 1 Newton" not in str(exc)
    assert tried and min(tried) >= 0.0
