"""Error bars of time averages of correlated series: blocking against the exact variance of an AR(1) mean."""

import math

import numpy as np
import pytest

from grainflow.dem.analysis import block_statistics, blocking_error


def ar1(rng, size, rho, count=1):
    """``count`` stationary AR(1) series x_t = ρ x_{t−1} + √(1 − ρ²) ε_t (unit variance), as columns."""
    x = np.empty((size, count))
    x[0] = rng.standard_normal(count)
    noise = math.sqrt(1 - rho**2) * rng.standard_normal((size, count))
    for t in range(1, size):
        x[t] = rho * x[t - 1] + noise[t]
    return x


def exact_error(size, rho):
    """The standard error of the mean of N values of the unit-variance AR(1) process (exact)."""
    k = np.arange(1, size)
    return math.sqrt((1 + 2 * np.sum((1 - k / size) * rho**k)) / size)


def test_blocking_finds_the_exact_error_of_a_correlated_mean():
    rng = np.random.default_rng(7)
    rho, size = 0.95, 2**14  # integrated correlation time (1 + ρ)/(1 − ρ) = 39 samples
    x = ar1(rng, size, rho, count=50)
    out = blocking_error(x)
    exact = exact_error(size, rho)
    assert np.mean(out["converged"]) > 0.85  # the plateau is reached (within its noise) in nearly every run
    # each column's estimate scatters by its own uncertainty (blocks of ≥ 8): the mean over 50 is tight
    assert np.mean(out["error"]) == pytest.approx(exact, rel=0.08)
    naive = x.std(axis=0, ddof=1).mean() / math.sqrt(size)
    assert naive < 0.2 * exact  # what block means shorter than the correlation time give


def test_blocking_errors_cover_the_spread_of_independent_runs():
    # the test the DEM's error bars must pass: among independent runs (seeds) the mean is within
    # 1.96 errors of the truth about 95 % of the time; ten short blocks' standard error is not
    rng = np.random.default_rng(11)
    rho, size, runs = 0.9, 2048, 400
    x = ar1(rng, size, rho, count=runs)
    means = x.mean(axis=0)  # the truth is 0
    honest = blocking_error(x)["error"]
    short_blocks = x.reshape(size // 4, 4, runs).mean(axis=1)  # blocks of a fifth of the correlation time
    _, naive = block_statistics(short_blocks)
    cover = np.mean(np.abs(means) < 1.96 * honest)
    assert 0.90 <= cover <= 0.995
    assert np.mean(np.abs(means) < 1.96 * naive) < 0.85


def test_uncorrelated_values_keep_the_plain_standard_error():
    rng = np.random.default_rng(3)
    x = rng.standard_normal((4096, 20))
    out = blocking_error(x)
    plain = x.std(axis=0, ddof=1) / math.sqrt(4096)
    assert np.all(out["converged"])
    # the level chosen past a correlation time of one value: the plain error, within the noise of its level
    assert np.mean(out["error"] / plain) == pytest.approx(1.0, abs=0.1)


def test_blocking_refuses_too_short_a_series():
    with pytest.raises(ValueError, match="min_blocks = 8"):
        blocking_error(np.arange(5.0))
