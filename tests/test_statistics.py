"""The interval helpers (hexlib.statistics) agree with their textbook formulas."""

import math

import numpy as np
import pytest
from scipy import stats

from hexlib.statistics import bootstrap_mean_ci, t_band, t_interval, wilson_interval


def test_t_interval_and_band_match_the_formula():
    x = np.array([1.0, 2.5, 2.0, 4.0, 3.1])
    m, lo, hi = t_interval(x)
    half = stats.t.ppf(0.975, 4) * x.std(ddof=1) / math.sqrt(5)
    assert m == pytest.approx(x.mean()) and lo == pytest.approx(m - half) and hi == pytest.approx(m + half)
    blo, bhi = t_band([m, 7.0], [x.std(ddof=1), 1.0], [5, 1])
    assert blo[0] == pytest.approx(lo) and bhi[0] == pytest.approx(hi) and np.isnan(blo[1]) and np.isnan(bhi[1])
    assert t_interval([3.0, 3.0]) == (3.0, 3.0, 3.0)
    assert np.isnan(t_interval([2.0])[1])
    with pytest.raises(ValueError, match="level"):
        t_interval(x, level=1.5)


def test_wilson_matches_the_score_formula():
    k, n = 7, 20
    z = stats.norm.ppf(0.975)
    p = k / n
    c = (p + z * z / (2 * n)) / (1 + z * z / n)
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    lo, hi = wilson_interval(k, n)
    assert lo == pytest.approx(c - h, abs=1e-12) and hi == pytest.approx(c + h, abs=1e-12)
    assert all(math.isnan(v) for v in wilson_interval(0, 0))
    with pytest.raises(ValueError, match="k"):
        wilson_interval(5, 3)


def test_bootstrap_is_seeded_and_brackets_the_mean():
    x = np.random.default_rng(0).normal(1.0, 1.0, 40)
    a = bootstrap_mean_ci(x, np.random.default_rng(1))
    assert a == bootstrap_mean_ci(x, np.random.default_rng(1))
    assert a[0] < x.mean() < a[1]
    m, lo, hi = t_interval(x)
    assert abs(a[0] - lo) < 0.15 and abs(a[1] - hi) < 0.15
    with pytest.raises(ValueError, match="rng"):
        bootstrap_mean_ci(x, None)
