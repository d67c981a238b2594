"""Seed statistics of study tables, in one vocabulary.

A study table (:func:`hexlib.studies.run_study`) has one row per (configuration, seed, iteration);
seeds are independent swarms and every configuration of a seed walks the same swarm from the same
start, so differences are paired by seed. Three summaries, one set of column names:

* :func:`bands` - the mean over seeds per iteration with its Student-t interval:
  ``<by>, iteration, mean, sd, n_seeds, lo, hi``;
* :func:`final_summary` - each metric at the last (or a given) iteration:
  ``<by>, n_seeds, trials_per_robot, <metric>, <metric>_sd, <metric>_lo, <metric>_hi``;
* :func:`paired_differences` - ``b - a`` over the seeds both hold (:func:`hexlib.statistics.paired_difference`):
  ``metric, iteration, a, b, n_seeds, mean_a, mean_b, mean_diff, ci_lo, ci_hi, interval, rel_diff,
  p_greater, p_two_sided, p_wilcoxon, p_tost, margin, prob_b_better, prob_ci_lo, prob_ci_hi``.
  ``interval`` says which interval ``ci_lo, ci_hi`` are: ``"t"`` (Student t of the mean difference) or
  ``"bootstrap"`` (percentile bootstrap, drawn from ``rng``); ``p_greater`` is the one-sided t test of
  mean > 0, ``p_tost`` the TOST p-value against ``+-margin`` (NaN without a margin).

The forest plot of a paired table is :func:`hexlib.book.plotting.plot_paired_differences`.
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ._validation import check_generator, check_int, check_real
from .statistics import paired_difference, t_band, wilson_interval

__all__ = ["final_values", "bands", "final_summary", "paired_differences", "PAIRED_COLUMNS"]

#: the columns of :func:`paired_differences`, in order
PAIRED_COLUMNS = ("metric", "iteration", "a", "b", "n_seeds", "mean_a", "mean_b", "mean_diff", "ci_lo", "ci_hi",
                  "interval", "rel_diff", "p_greater", "p_two_sided", "p_wilcoxon", "p_tost", "margin",
                  "prob_b_better", "prob_ci_lo", "prob_ci_hi")


def _by(by) -> list[str]:
    return [by] if isinstance(by, str) else list(by)


def _metric(table: pd.DataFrame, metric: str) -> str:
    if metric not in table.columns:
        raise ValueError(f"metric={metric!r} is not a column; valid: {sorted(table.columns)}")
    return metric


def final_values(table: pd.DataFrame, metric: str, iteration: int | None = None, by="label") -> pd.DataFrame:
    """One row per (``by``, seed): ``metric`` at ``iteration`` (default: the last one of each run)."""
    _metric(table, metric)
    by = _by(by)
    if iteration is None:
        last = table.groupby(by + ["seed"])["iteration"].transform("max")
        sel = table[table["iteration"] == last]
    else:
        sel = table[table["iteration"] == int(iteration)]
        if sel.empty:
            raise ValueError(f"iteration={iteration} is not in the table (0..{table['iteration'].max()})")
    return sel[by + ["seed", metric]].reset_index(drop=True)


def bands(table: pd.DataFrame, metric: str = "mean_speed_mm_s", by="label", level: float = 0.95) -> pd.DataFrame:
    """Mean of ``metric`` over seeds per (``by``, iteration) with its Student-t interval, in the order
    the table lists its configurations."""
    check_real(level, "level", low=0.0, high=1.0, low_open=True, high_open=True)
    _metric(table, metric)
    g = table.groupby(_by(by) + ["iteration"], sort=False)[metric]
    out = g.agg(["mean", "std", "count"]).reset_index().rename(columns={"std": "sd", "count": "n_seeds"})
    out["lo"], out["hi"] = t_band(out["mean"], out["sd"], out["n_seeds"], level)
    return out


def final_summary(table: pd.DataFrame, metrics=("mean_speed_mm_s",), by="label", iteration: int | None = None,
                  level: float = 0.95) -> pd.DataFrame:
    """Mean, SD and t-interval over seeds of each metric at the last (or the given) iteration, per ``by``
    (metrics the table does not hold are refused by name)."""
    metrics = [metrics] if isinstance(metrics, str) else list(metrics)
    by_l = _by(by)
    fv0 = final_values(table, metrics[0], iteration, by=by_l)
    it = table.groupby(by_l, sort=False)["iteration"].max() if iteration is None else None
    frames = []
    for m in metrics:
        fv = final_values(table, m, iteration, by=by_l)
        g = fv.groupby(by_l, sort=False)[m].agg(["mean", "std", "count"])
        lo, hi = t_band(g["mean"], g["std"], g["count"], level)
        frames.append(pd.DataFrame({m: g["mean"], f"{m}_sd": g["std"], f"{m}_lo": lo, f"{m}_hi": hi}, index=g.index))
    head = pd.DataFrame({"n_seeds": fv0.groupby(by_l, sort=False)["seed"].nunique()})
    head["trials_per_robot"] = (it.reindex(head.index) + 1).astype(int) if it is not None else int(iteration) + 1
    return pd.concat([head] + frames, axis=1).reset_index()


def paired_differences(table: pd.DataFrame, pairs, metric: str = "mean_speed_mm_s", iteration: int | None = None, *,
                       interval: str = "t", rng: np.random.Generator | None = None, n_boot: int = 10000,
                       margin: float | None = None, by: str = "label", level: float = 0.95) -> pd.DataFrame:
    """``b - a`` per pair ``(a, b)`` of ``by`` values, paired by seed, at ``iteration`` (default: the
    last of each run), one row per pair (columns :data:`PAIRED_COLUMNS`).

    ``interval="t"``: ``ci_lo, ci_hi`` are the Student-t interval of the mean difference; ``"bootstrap"``:
    the percentile bootstrap interval (``rng`` required, ``n_boot`` resamples). ``margin`` adds the TOST
    p-value against ``+-margin``. Only seeds present for both values count; fewer than two is refused.
    """
    if interval not in ("t", "bootstrap"):
        raise ValueError(f"interval={interval!r}: valid values are 't' and 'bootstrap'")
    if interval == "bootstrap":
        check_generator(rng)
        n_boot = check_int(n_boot, "n_boot", low=100)
    fv = final_values(table, metric, iteration, by=by)
    wide = fv.pivot(index="seed", columns=by, values=metric)
    rows = []
    for a, b in pairs:
        for lab in (a, b):
            if lab not in wide.columns:
                raise ValueError(f"{by}={lab!r} is not in the table; valid: {sorted(wide.columns)}")
        pair = wide[[a, b]].dropna()
        if len(pair) < 2:
            raise ValueError(f"{b!r} - {a!r}: need at least 2 paired seeds, got {len(pair)}")
        r = paired_difference((pair[b] - pair[a]).to_numpy(), level=level, margin=margin,
                              rng=rng if interval == "bootstrap" else None, n_boot=n_boot)
        mean_a = float(pair[a].mean())
        wl, wh = wilson_interval(r.wins, r.n, level)
        lo, hi = (r.ci_lo, r.ci_hi) if interval == "t" else (r.boot_lo, r.boot_hi)
        rows.append(dict(metric=metric, iteration="last" if iteration is None else int(iteration), a=a, b=b,
                         n_seeds=r.n, mean_a=mean_a, mean_b=float(pair[b].mean()), mean_diff=r.mean, ci_lo=lo,
                         ci_hi=hi, interval=interval, rel_diff=r.mean / mean_a if mean_a != 0 else math.nan,
                         p_greater=r.p_greater, p_two_sided=r.p_two_sided, p_wilcoxon=r.p_wilcoxon, p_tost=r.p_tost,
                         margin=math.nan if margin is None else float(margin), prob_b_better=r.wins / r.n,
                         prob_ci_lo=wl, prob_ci_hi=wh))
    return pd.DataFrame(rows, columns=list(PAIRED_COLUMNS))
