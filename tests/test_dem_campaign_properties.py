"""Random and adversarial input to the campaign loader and the DEM statistics: an answer or one InputError."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from grainflow.dem.analysis import blocking_error, plug_fraction, width_mean
from grainflow.dem.campaign import Campaign
from grainflow.errors import InputError

values = st.one_of(st.none(), st.booleans(), st.integers(-5, 10**6), st.floats(allow_nan=True, allow_infinity=True),
                   st.text(max_size=6), st.lists(st.floats(-1, 2), max_size=3))
keys = st.sampled_from(["gamma", "delta", "free_space", "restitution", "solid_fraction", "dimension", "seed",
                        "length", "segment", "block_time", "wall_gap", "friction", "np", "bogus"])
sections = st.dictionaries(st.sampled_from(["channel", "wall", "dem", "si", "nonsense"]),
                           st.dictionaries(keys, values, max_size=3), max_size=3)
names = st.one_of(st.sampled_from(["a", "b", "run-1"]), st.text(max_size=5), st.integers())


@settings(max_examples=60, deadline=None)
@given(head=st.dictionaries(st.sampled_from(["name", "test", "grid_name", "other"]),
                            st.one_of(names, st.lists(names, max_size=2)), max_size=3),
       base=sections,
       runs=st.lists(st.builds(lambda n, s: {"name": n, **s}, names, sections), max_size=3),
       grid=st.dictionaries(st.sampled_from(["dem.seed", "channel.gamma", "dem", "x.y"]),
                            st.one_of(values, st.lists(values, max_size=2)), max_size=2))
def test_a_campaign_file_loads_or_says_why_not(head, base, runs, grid):
    data = {"campaign": head, "base": base, "run": runs}
    if grid:
        data["grid"] = grid
    try:
        c = Campaign.from_mapping(data)
    except InputError as exc:
        assert "\n" not in str(exc) and str(exc)
        return
    assert len(set(c.names)) == len(c.names) and set(c.test) <= set(c.names)


@settings(max_examples=80, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=8, max_size=300))
def test_blocking_gives_a_finite_error(x):
    out = blocking_error(np.array(x))
    assert math.isfinite(out["error"]) and out["error"] >= 0 and isinstance(out["converged"], bool)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-100, 100), min_size=5, max_size=60), st.booleans(), st.floats(1e-4, 10))
def test_the_rigid_core_is_a_fraction_of_the_width(u, with_errors, error):
    y = (np.arange(len(u)) + 0.5) / len(u)
    value, err = plug_fraction(y, np.array(u), np.full(len(u), error) if with_errors else None, draws=10)
    assert 0.0 <= value <= 1.0 and err >= 0.0


@settings(max_examples=60, deadline=None)
@given(st.lists(st.one_of(st.floats(-100, 100), st.just(math.nan)), min_size=1, max_size=60))
def test_the_width_mean_lies_within_the_profile(u):
    u = np.array(u)
    y = (np.arange(len(u)) + 0.5) / len(u)
    m = width_mean(y, u)
    if np.isfinite(u).any():
        assert np.nanmin(u) - 1e-9 <= m <= np.nanmax(u) + 1e-9
    else:
        assert math.isnan(m)
