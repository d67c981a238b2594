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


def test_paired_difference_tost_is_the_90_percent_interval_inside_the_margin():
    """TOST at 0.05 rejects exactly when the 90 % t interval lies inside (-margin, +margin); the t
    interval, the one-sided test and the Wilcoxon test are scipy's."""
    from scipy import stats

    from hexlib.statistics import paired_difference

    rng = np.random.default_rng(0)
    agree = 0
    for shift, sd, n in [(0.0, 1.0, 400), (0.1, 1.0, 400), (0.25, 1.0, 50), (0.05, 0.3, 30), (-0.2, 0.5, 100)] * 4:
        d = rng.normal(shift, sd, n)
        r = paired_difference(d, margin=0.15)
        lo90, hi90 = stats.t.interval(0.90, n - 1, loc=d.mean(), scale=stats.sem(d))
        assert r.equivalent(0.05) == (-0.15 < lo90 and hi90 < 0.15)
        agree += r.equivalent(0.05)
        lo, hi = stats.t.interval(0.95, n - 1, loc=d.mean(), scale=stats.sem(d))
        assert (r.ci_lo, r.ci_hi) == (float(lo), float(hi))
        assert r.p_greater == float(stats.ttest_1samp(d, 0.0, alternative="greater").pvalue)
        assert r.p_wilcoxon == float(stats.wilcoxon(d).pvalue)
    assert 0 < agree < 20  # both outcomes occur: the check above can fail either way


def test_paired_difference_edge_cases():
    from hexlib.statistics import paired_difference

    one = paired_difference([0.3])
    assert one.n == 1 and np.isnan(one.ci_lo) and np.isnan(one.p_greater)
    const = paired_difference([0.25, 0.25, 0.25], margin=0.5)
    assert const.ci_lo == const.ci_hi == 0.25 and np.isnan(const.p_tost) and not const.equivalent()
    with pytest.raises(ValueError, match="non-finite"):
        paired_difference([0.1, np.nan])
    with pytest.raises(ValueError, match="margin"):
        paired_difference([0.1, 0.2], margin=-1.0)
    b = paired_difference([0.1, 0.3, -0.2, 0.4], rng=np.random.default_rng(1), n_boot=500)
    assert b.boot_lo <= b.mean <= b.boot_hi and b.wins == 3
