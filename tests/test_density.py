"""The density law in D dimensions: ν = ν_cell (1 + s/d)^−D, ΔH = (3/D)(1 − ν̄/ν_cell), T = V²/D."""

import math

import numpy as np
import pytest

from grainflow import ChannelProblem, solve
from grainflow.case import Case
from grainflow.density import CELL_PACKING, DensityLaw
from grainflow.dem.cases import dem_setup
from grainflow.errors import InputError


@pytest.mark.parametrize("dimension", [2, 3])
def test_the_mean_of_the_profile_is_the_first_order_law(dimension):
    """ν̄ of the model's own profile, by the exact law ν_cell(1 + s/d)^−D, against ν_cell(1 − DΔH/3).

    The difference is second order in s/d: halving ΔH quarters it (the order is measured).
    """
    law = DensityLaw(dimension)
    y = np.linspace(0, 1, 4001)
    errors = []
    for dh in (0.08, 0.04, 0.02, 0.01):
        s = solve(gamma=0.1, delta=0.02, free_space=dh, wall_restitution=0.7)
        sd = s.evaluate(y)["gap"] / 0.02
        exact = np.trapezoid(law.solid_fraction(sd), y)
        errors.append(abs(exact - law.mean_solid_fraction(dh)) / law.cell_packing)
        # the first-order identity itself: D ∫ s/d dY = D ΔH / 3
        assert dimension * np.trapezoid(sd, y) == pytest.approx(dimension * dh / 3, rel=1e-6)
    order = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(order - 2) < 0.1), (errors, order)


@pytest.mark.parametrize("dimension", [2, 3])
def test_free_space_and_mean_solid_fraction_are_inverse(dimension):
    law = DensityLaw(dimension)
    with pytest.raises(InputError, match="^free_space must be"):
        law.mean_solid_fraction(True)
    for dh in (1e-6, 0.0103, 0.3, 0.9):
        assert law.free_space(law.mean_solid_fraction(dh)) == pytest.approx(dh, rel=1e-12)
    # disks: nu_cell (1 - 2 Delta H/3); spheres: nu_cell (1 - Delta H)
    assert law.mean_solid_fraction(0.3) == pytest.approx(CELL_PACKING[dimension] * (1 - dimension * 0.1))
    assert law.granular_temperature(2.0) == pytest.approx(4.0 / dimension)


def test_bad_density_inputs_name_the_parameter():
    with pytest.raises(InputError, match="^dimension must be 2"):
        DensityLaw(4)
    with pytest.raises(InputError, match="^dimension must be 2"):
        DensityLaw(True)
    with pytest.raises(InputError, match="^cell_packing must be"):
        DensityLaw(2, 1.2)
    with pytest.raises(InputError, match="^solid_fraction must be in"):
        DensityLaw(2).free_space(0.8)  # denser than the square cell
    with pytest.raises(InputError, match="^solid_fraction must be in"):
        DensityLaw(3).free_space(math.nan)


def test_a_dem_solid_fraction_sets_the_model_free_space():
    """The dense example: a DEM at ν̄ = 0.78 of disks is the model at ΔH = (3/2)(1 − 0.78/(π/4)) = 0.0103."""
    case = Case.load("examples/dem/dense.toml")
    channel, _, problem = dem_setup(case)
    assert channel.solid_fraction == 0.78
    assert problem.free_space == pytest.approx(1.5 * (1 - 0.78 / (math.pi / 4)), rel=1e-12)
    assert problem.free_space == pytest.approx(0.0103, abs=1e-4)
    # and the model's own mean solid fraction of that problem is the DEM's
    assert DensityLaw(2).mean_solid_fraction(problem.free_space) == pytest.approx(0.78, rel=1e-12)
    # a solid fraction outside the law's range names the case key
    bad = Case.from_mapping({**case.values, "dem": {**case.values["dem"], "solid_fraction": 0.79}})
    with pytest.raises(InputError, match="^dem.solid_fraction must be in"):
        dem_setup(bad)


@pytest.mark.parametrize("name", ["hot", "plug", "friction", "freefall", "unequal", "ci", "slab3d", "dense"])
def test_every_example_holds_the_same_grains_on_both_sides(name):
    """The DEM's solid fraction is the model's mean ν̄ = ν_cell(1 − DΔH/3) in every example case."""
    channel, _, problem = dem_setup(Case.load(f"examples/dem/{name}.toml"))
    law = DensityLaw(channel.dimension)
    assert law.mean_solid_fraction(problem.free_space) == pytest.approx(channel.solid_fraction, rel=1e-9)


# ---- random and adversarial values at each entry point: a finite answer or the one-line InputError ----
from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

_ANY = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10), st.booleans(), st.none(),
                 st.text(max_size=4))


@settings(max_examples=300, deadline=None)
@given(dimension=_ANY, cell=_ANY, x=_ANY)
def test_the_density_law_answers_every_input(dimension, cell, x):
    try:
        law = DensityLaw(dimension, cell)
    except InputError as exc:
        assert "\n" not in str(exc) and str(exc).split()[0] in ("dimension", "cell_packing")
        return
    assert law.dimension in (2, 3) and 0 < law.cell_packing < 1
    try:
        dh = law.free_space(x)
    except InputError as exc:
        assert str(exc).startswith("solid_fraction must be in") and "\n" not in str(exc)
    else:
        assert not isinstance(x, bool)  # booleans are not numbers here
        assert math.isfinite(dh) and 0 < dh < 1
        assert law.mean_solid_fraction(dh) == pytest.approx(float(x), rel=1e-9)
