"""Intervals used across the studies: one home, each a thin call into scipy.stats.

* :func:`t_interval` - mean and Student-t interval (``scipy.stats.t.interval`` with the standard error);
* :func:`t_band` - the same, vectorised over groups given their means, sds and counts;
* :func:`wilson_interval` - a proportion's Wilson score interval (``scipy.stats.binomtest``);
* :func:`bootstrap_mean_ci` - percentile bootstrap interval of a mean (``scipy.stats.bootstrap``);
* :func:`iterations_to_steady_state` - when a trace settles; :func:`sign_flips` - how often it zig-zags;
* :func:`partial_spearman` - rank correlation of two variables with a third partialled out;
* :func:`paired_difference` - the one paired comparison of the project (b - a over paired units): mean,
  Student-t interval, one- and two-sided t tests, the Wilcoxon test, TOST against an equivalence
  margin (two one-sided t tests) and, with a generator, a bootstrap interval and P(b beats a).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import stats

from ._validation import check_generator, check_int, check_real

__all__ = ["t_interval", "t_band", "wilson_interval", "bootstrap_mean_ci", "iterations_to_steady_state", "sign_flips",
           "partial_spearman", "paired_difference", "PairedDifference"]


def _level(level):
    return check_real(level, "level", low=0.0, high=1.0, low_open=True, high_open=True)


def t_interval(x, level: float = 0.95) -> tuple[float, float, float]:
    """``(mean, lo, hi)`` of ``x``: NaN bounds below two values, a zero-width interval for constant data."""
    level = _level(level)
    x = np.asarray(x, float)
    if x.size == 0:
        raise ValueError("t_interval needs at least one value")
    m = float(x.mean())
    if x.size < 2:
        return m, math.nan, math.nan
    if np.std(x) == 0:
        return m, m, m
    lo, hi = stats.t.interval(level, x.size - 1, loc=m, scale=stats.sem(x))
    return m, float(lo), float(hi)


def t_band(mean, sd, count, level: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Vectorised :func:`t_interval` from per-group ``mean``, ``sd`` (ddof 1) and ``count``: ``(lo, hi)``,
    NaN where a group has fewer than two values."""
    level = _level(level)
    mean, sd, count = (np.asarray(a, float) for a in (mean, sd, count))
    ok = count > 1
    df = np.where(ok, count - 1, 1.0)
    scale = np.where(ok, sd / np.sqrt(np.where(ok, count, 1.0)), 0.0)
    half = stats.t.ppf(0.5 + level / 2, df) * scale
    return np.where(ok, mean - half, np.nan), np.where(ok, mean + half, np.nan)


def wilson_interval(k: int, n: int, level: float = 0.95) -> tuple[float, float]:
    """Wilson score interval of ``k`` successes in ``n`` trials (NaN for ``n = 0``)."""
    level = _level(level)
    n = check_int(n, "n", low=0)
    k = check_int(k, "k", low=0, high=max(n, 0))
    if n == 0:
        return math.nan, math.nan
    ci = stats.binomtest(k, n).proportion_ci(confidence_level=level, method="wilson")
    return float(ci.low), float(ci.high)


def bootstrap_mean_ci(x, rng: np.random.Generator, n_boot: int = 10000, level: float = 0.95) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean of ``x``; ``rng`` drives the resampling."""
    check_generator(rng)
    level = _level(level)
    n_boot = check_int(n_boot, "n_boot", low=100)
    x = np.asarray(x, float)
    if x.size < 2 or np.std(x) == 0:
        m = float(x.mean()) if x.size else math.nan
        return m, m
    res = stats.bootstrap((x,), np.mean, n_resamples=n_boot, confidence_level=level, method="percentile",
                          random_state=rng)
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def iterations_to_steady_state(mean_speed, rel_tol: float = 0.05) -> int:
    """First iteration from which the trace stays within ``rel_tol`` of its final value."""
    m = np.asarray(mean_speed, float)
    if m.size == 0 or not np.all(np.isfinite(m)):
        raise ValueError("mean_speed must be a non-empty finite sequence")
    final = m[-1]
    ok = np.abs(m - final) <= rel_tol * max(abs(final), 1e-12)
    bad = np.flatnonzero(~ok)
    return 0 if bad.size == 0 else int(bad[-1] + 1)


def sign_flips(values, min_change: float = 0.0) -> int:
    """Number of direction reversals of a sequence (zig-zags).

    The successive differences are taken, those with ``|difference| <= min_change`` are dropped (so
    jitter below that size neither counts nor breaks a run), and the sign changes between the
    remaining consecutive differences are counted.
    """
    x = np.asarray(values, float).ravel()
    if not np.all(np.isfinite(x)):
        raise ValueError("values contain NaN or inf")
    if min_change < 0:
        raise ValueError(f"min_change={min_change} must be >= 0")
    d = np.diff(x)
    d = d[np.abs(d) > min_change]
    return int(np.count_nonzero(np.sign(d[1:]) != np.sign(d[:-1])))


def partial_spearman(x, y, z) -> float:
    """Spearman correlation of ``x`` and ``y`` after removing what both share with ``z``: the partial
    correlation formula applied to the three pairwise ``scipy.stats.spearmanr`` coefficients."""
    r_xy = stats.spearmanr(x, y).statistic
    r_xz = stats.spearmanr(x, z).statistic
    r_yz = stats.spearmanr(y, z).statistic
    return float((r_xy - r_xz * r_yz) / np.sqrt((1 - r_xz**2) * (1 - r_yz**2)))


@dataclass(frozen=True)
class PairedDifference:
    """What :func:`paired_difference` measured; NaN where a statistic is undefined (see there)."""

    n: int
    mean: float                 # mean of d = b - a
    ci_lo: float                # Student-t interval of the mean at ``level``
    ci_hi: float
    sd: float                   # SD of d (ddof 1)
    p_greater: float            # one-sided t test, mean > 0
    p_two_sided: float          # two-sided t test, mean != 0
    p_wilcoxon: float           # two-sided Wilcoxon signed-rank test
    margin: float | None = None  # TOST equivalence margin (same units as d)
    p_tost: float = math.nan    # max of the two one-sided tests against -margin and +margin
    boot_lo: float = math.nan   # percentile bootstrap interval of the mean (with a generator)
    boot_hi: float = math.nan
    wins: int = 0               # units with d > 0
    level: float = 0.95

    def equivalent(self, alpha: float = 0.05) -> bool:
        """TOST at ``alpha``: both one-sided tests reject, i.e. the (1 - 2 alpha) interval lies inside the margin."""
        return self.margin is not None and bool(self.p_tost < alpha)


def paired_difference(d, *, level: float = 0.95, margin: float | None = None, rng: np.random.Generator | None = None,
                      n_boot: int = 10000) -> PairedDifference:
    """The paired comparison of the project over units (swarms) with differences ``d = b - a``.

    t statistics are undefined for a single unit and for constant differences (every p is then NaN; the
    interval is NaN or of zero width), the Wilcoxon test when every difference is zero; with ``margin`` the TOST p-value is the
    larger of the one-sided t tests of mean > -margin and mean < +margin; with ``rng`` a percentile
    bootstrap interval of the mean is drawn from it.
    """
    level = _level(level)
    d = np.asarray(d, float).ravel()
    if d.size == 0:
        raise ValueError("paired_difference needs at least one paired unit, got none")
    if not np.all(np.isfinite(d)):
        raise ValueError(f"paired differences hold {int((~np.isfinite(d)).sum())} non-finite values: drop unpaired units first")
    m, lo, hi = t_interval(d, level)
    varies = d.size > 1 and np.std(d) > 0
    p_g = float(stats.ttest_1samp(d, 0.0, alternative="greater").pvalue) if varies else math.nan
    p_2 = float(stats.ttest_1samp(d, 0.0).pvalue) if varies else math.nan
    # Wilcoxon signed-rank drops zero differences; undefined when every difference is zero
    p_w = float(stats.wilcoxon(d).pvalue) if np.any(d != 0) else math.nan
    p_tost = math.nan
    if margin is not None:
        margin = check_real(margin, "margin", low=0.0, low_open=True)
        if varies:
            p_lo = stats.ttest_1samp(d, -margin, alternative="greater").pvalue
            p_hi = stats.ttest_1samp(d, margin, alternative="less").pvalue
            p_tost = float(max(p_lo, p_hi))
    b_lo = b_hi = math.nan
    if rng is not None:
        b_lo, b_hi = bootstrap_mean_ci(d, rng, n_boot, level)
    sd = float(np.std(d, ddof=1)) if d.size > 1 else math.nan
    return PairedDifference(n=int(d.size), mean=m, ci_lo=lo, ci_hi=hi, sd=sd, p_greater=p_g,
                            p_two_sided=p_2, p_wilcoxon=p_w, margin=margin, p_tost=p_tost, boot_lo=b_lo, boot_hi=b_hi,
                            wins=int((d > 0).sum()), level=level)
