"""Intervals used across the studies: one home, each a thin call into scipy.stats.

* :func:`t_interval` - mean and Student-t interval (``scipy.stats.t.interval`` with the standard error);
* :func:`t_band` - the same, vectorised over groups given their means, sds and counts;
* :func:`wilson_interval` - a proportion's Wilson score interval (``scipy.stats.binomtest``);
* :func:`bootstrap_mean_ci` - percentile bootstrap interval of a mean (``scipy.stats.bootstrap``);
* :func:`iterations_to_steady_state` - when a trace settles; :func:`sign_flips` - how often it zig-zags;
* :func:`partial_spearman` - rank correlation of two variables with a third partialled out.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from ._validation import check_generator, check_int, check_real

__all__ = ["t_interval", "t_band", "wilson_interval", "bootstrap_mean_ci", "iterations_to_steady_state", "sign_flips",
           "partial_spearman"]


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
