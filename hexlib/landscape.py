"""Speed landscapes: the one grid evaluation over robots x frequency x duty cycle, and its readings.

* :func:`speed_landscape` - every robot on a full (frequency x duty cycle) grid, in simulator batches;
* :func:`best_per_robot` / :func:`best_on_grid` - the fastest grid point of every robot;
* :func:`count_local_maxima` - how multi-modal one robot's landscape is;
* :func:`neighbour_changes` - speed change between neighbouring grid points;
* :func:`classify_speed` with the paper's speed classes :data:`SLOW_MM_S` / :data:`FAST_MM_S`.
"""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy import ndimage

from . import paper
from ._validation import grid_axis
from .model.assemble import FREQ_MAX_HZ, FREQ_MIN_HZ
from .model.sim import DUTY_MAX, DUTY_MIN, as_robots, walking_speed

__all__ = ["SLOW_MM_S", "FAST_MM_S", "classify_speed", "speed_landscape", "best_per_robot", "best_on_grid",
           "count_local_maxima", "neighbour_changes"]

#: the paper's speed classes (slow < 2 mm/s, fast > 5 mm/s)
SLOW_MM_S, FAST_MM_S = paper.value("speed_classes.slow_mm_s"), paper.value("speed_classes.fast_mm_s")

#: per-trial quantities of :class:`hexlib.model.SpeedDetails` a landscape can carry besides the speed
DETAIL_COLUMNS = ("contact_fraction", "lateral_speed_mm_s", "mean_height_m", "dt_s", "n_cycles")


def classify_speed(speed_mm_s, slow: float = SLOW_MM_S, fast: float = FAST_MM_S) -> np.ndarray:
    """'slow' / 'medium' / 'fast' per robot, with the paper's thresholds by default."""
    v = np.asarray(speed_mm_s, float)
    if not np.all(np.isfinite(v)):
        raise ValueError("speed_mm_s contains NaN or inf")
    if not slow < fast:
        raise ValueError(f"slow={slow} must be below fast={fast}")
    return np.where(v < slow, "slow", np.where(v > fast, "fast", "medium"))


def speed_landscape(robots, frequency_hz, duty_cycle, *, labels=None, chunk: int = 4000,
                    details=("contact_fraction",), **settings) -> pd.DataFrame:
    """Speed of every robot on the full (frequency x duty cycle) grid, one simulator batch per chunk.

    ``frequency_hz`` (Hz) and ``duty_cycle`` (open interval (0, 1)): scalars or 1-d grids; keyword
    ``settings`` go to :func:`hexlib.walking_speed`. Returns one row per trial, robot-major, then
    frequency, then duty cycle: robot (index), label, frequency_hz, duty_cycle, speed_mm_s and the
    requested ``details`` columns (any of :data:`DETAIL_COLUMNS`). Every robot is integrated on its
    own, so the chunking does not change a number.
    """
    robots = as_robots(robots)
    f = grid_axis("frequency_hz", frequency_hz, FREQ_MIN_HZ, FREQ_MAX_HZ, lo_open=False)
    d = grid_axis("duty_cycle", duty_cycle, DUTY_MIN, DUTY_MAX, lo_open=True, hi_open=True)
    bad = [c for c in details if c not in DETAIL_COLUMNS]
    if bad:
        raise ValueError(f"details={tuple(details)!r}: valid columns are {DETAIL_COLUMNS}")
    n = len(robots)
    ri, fi, di = (a.ravel() for a in np.meshgrid(np.arange(n), np.arange(f.size), np.arange(d.size), indexing="ij"))
    ff, dd = f[fi], d[di]
    speed = np.empty(ri.size)
    extra = {c: np.empty(ri.size) for c in details}
    for a in range(0, ri.size, chunk):
        b = min(a + chunk, ri.size)
        det = walking_speed([robots[i] for i in ri[a:b]], ff[a:b], dd[a:b], return_details=True, **settings)
        speed[a:b] = det.speed_mm_s
        for c in details:
            extra[c][a:b] = getattr(det, c)
    lab = np.array([r.label for r in robots]) if labels is None else np.asarray(labels)
    return pd.DataFrame({"robot": ri, "label": lab[ri], "frequency_hz": ff, "duty_cycle": dd,
                         "speed_mm_s": speed, **extra})


def best_per_robot(table: pd.DataFrame, column: str = "speed_mm_s", robot: str = "robot") -> pd.DataFrame:
    """The row of the largest ``column`` for every ``robot`` of a grid table (sorted by robot; ties: first row)."""
    if not isinstance(table, pd.DataFrame):
        raise ValueError(f"table must be a pandas DataFrame of a grid evaluation, got {type(table).__name__}")
    for c in (robot, column):
        if c not in table.columns:
            raise ValueError(f"table has no column {c!r}; columns are {list(table.columns)}")
    if table.empty:
        raise ValueError("table is empty")
    idx = table.groupby(robot)[column].idxmax()
    return table.loc[idx.to_numpy()].reset_index(drop=True)


def best_on_grid(landscape: pd.DataFrame) -> pd.DataFrame:
    """Per robot of a :func:`speed_landscape`: the fastest grid point (the dense-search 'oracle'), as
    robot, label, best_frequency_hz, best_duty_cycle, best_speed_mm_s."""
    out = best_per_robot(landscape)[["robot", "label", "frequency_hz", "duty_cycle", "speed_mm_s"]]
    return out.rename(columns={"frequency_hz": "best_frequency_hz", "duty_cycle": "best_duty_cycle",
                               "speed_mm_s": "best_speed_mm_s"})


def _robot_grid(landscape: pd.DataFrame, robot: int) -> pd.DataFrame:
    sub = landscape[landscape.robot == robot]
    if sub.empty:
        raise ValueError(f"robot {robot} not in the landscape")
    return sub.pivot(index="duty_cycle", columns="frequency_hz", values="speed_mm_s")


def count_local_maxima(landscape: pd.DataFrame, robot: int = 0, min_prominence_mm_s: float = 0.2) -> int:
    """Strict local maxima of one robot's grid landscape (8-neighbourhood) above a prominence floor.

    A maximum counts when it exceeds every neighbour and its lowest neighbour by ``min_prominence``;
    a crude but honest count of how multi-modal the landscape is.
    """
    v = _robot_grid(landscape, robot).to_numpy()
    ring = np.ones((3, 3), bool)
    ring[1, 1] = False
    nb_max = ndimage.maximum_filter(v, footprint=ring, mode="constant", cval=-np.inf)
    nb_min = ndimage.minimum_filter(v, footprint=ring, mode="constant", cval=np.inf)
    return int(np.count_nonzero((v > nb_max) & (v - nb_min >= min_prominence_mm_s)))


def neighbour_changes(landscape: pd.DataFrame, robot: int = 0) -> pd.DataFrame:
    """Speed change between every pair of grid neighbours of one robot's landscape.

    One row per pair of adjacent grid points along frequency (``direction`` "frequency") or duty
    cycle ("duty"): the lower point (frequency_hz, duty_cycle), the step, both speeds, ``abs_change``
    (mm/s) and ``rel_change`` = abs_change / max(|v1|, |v2|) (0 when both speeds are 0).
    """
    piv = _robot_grid(landscape, robot)
    v = piv.to_numpy()
    f = piv.columns.to_numpy(float)
    d = piv.index.to_numpy(float)
    rows = []
    for name, a, b, f0, d0, step in (
        ("frequency", v[:, :-1], v[:, 1:], np.broadcast_to(f[None, :-1], v[:, :-1].shape),
         np.broadcast_to(d[:, None], v[:, :-1].shape), np.broadcast_to(np.diff(f)[None, :], v[:, :-1].shape)),
        ("duty", v[:-1, :], v[1:, :], np.broadcast_to(f[None, :], v[:-1, :].shape),
         np.broadcast_to(d[:-1, None], v[:-1, :].shape), np.broadcast_to(np.diff(d)[:, None], v[:-1, :].shape)),
    ):
        ch = np.abs(b - a)
        den = np.maximum(np.abs(a), np.abs(b))
        rel = np.divide(ch, den, out=np.zeros_like(ch), where=den > 0)
        rows.append(pd.DataFrame({"direction": name, "frequency_hz": f0.ravel(), "duty_cycle": d0.ravel(),
                                  "step": step.ravel(), "speed_1_mm_s": a.ravel(), "speed_2_mm_s": b.ravel(),
                                  "abs_change": ch.ravel(), "rel_change": rel.ravel()}))
    return pd.concat(rows, ignore_index=True)
