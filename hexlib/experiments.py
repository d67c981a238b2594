"""Experiment drivers behind the reproduction notebooks: landscapes, feature scans, paired runs.

Each function maps explicit inputs (robots, grids, an explicit ``numpy.random.Generator``) to a tidy
pandas table, so the notebooks only hold narrative, parameters and plots.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
from scipy.stats import spearmanr

from .model.sim import walking_speed
from .params import LEG_NAMES
from .sensing import FootPhaseFeature

SLOW_MM_S, FAST_MM_S = 2.0, 5.0  # the paper's speed classes (slow < 2 mm/s, fast > 5 mm/s)


def classify_speed(speed_mm_s, slow: float = SLOW_MM_S, fast: float = FAST_MM_S) -> np.ndarray:
    """'slow' / 'medium' / 'fast' per robot, with the paper's thresholds by default."""
    v = np.asarray(speed_mm_s, float)
    if not np.all(np.isfinite(v)):
        raise ValueError("speed_mm_s contains NaN or inf")
    if not slow < fast:
        raise ValueError(f"slow={slow} must be below fast={fast}")
    return np.where(v < slow, "slow", np.where(v > fast, "fast", "medium"))


def _grid(robots, frequency_hz, duty_cycle):
    f = np.asarray(frequency_hz, float).ravel()
    d = np.asarray(duty_cycle, float).ravel()
    if f.size == 0 or d.size == 0:
        raise ValueError("frequency_hz and duty_cycle grids must not be empty")
    n = len(robots)
    ri, fi, di = np.meshgrid(np.arange(n), np.arange(f.size), np.arange(d.size), indexing="ij")
    return ri.ravel(), f[fi.ravel()], d[di.ravel()]


def speed_landscape(robots, frequency_hz, duty_cycle, *, labels=None, chunk: int = 4000, **settings) -> pd.DataFrame:
    """Speed of every robot on the full (frequency x duty cycle) grid, one batch per chunk.

    Returns columns robot, label, frequency_hz, duty_cycle, speed_mm_s, contact_fraction.
    """
    robots = list(robots)
    ri, ff, dd = _grid(robots, frequency_hz, duty_cycle)
    speed = np.empty(ri.size)
    contact = np.empty(ri.size)
    for a in range(0, ri.size, chunk):
        b = min(a + chunk, ri.size)
        det = walking_speed([robots[i] for i in ri[a:b]], ff[a:b], dd[a:b], return_details=True, **settings)
        speed[a:b] = det.speed_mm_s
        contact[a:b] = det.contact_fraction
    lab = np.array([r.label for r in robots]) if labels is None else np.asarray(labels)
    return pd.DataFrame({"robot": ri, "label": lab[ri], "frequency_hz": ff, "duty_cycle": dd,
                         "speed_mm_s": speed, "contact_fraction": contact})


def best_on_grid(landscape: pd.DataFrame) -> pd.DataFrame:
    """Per robot: the grid point with the highest speed (the dense-search 'oracle')."""
    idx = landscape.groupby("robot")["speed_mm_s"].idxmax()
    out = landscape.loc[idx, ["robot", "label", "frequency_hz", "duty_cycle", "speed_mm_s"]]
    return out.rename(columns={"frequency_hz": "best_frequency_hz", "duty_cycle": "best_duty_cycle",
                               "speed_mm_s": "best_speed_mm_s"}).reset_index(drop=True)


def count_local_maxima(landscape: pd.DataFrame, robot: int = 0, min_prominence_mm_s: float = 0.2) -> int:
    """Strict local maxima of one robot's grid landscape (8-neighbourhood) above a prominence floor.

    A maximum counts when it exceeds every neighbour and its lowest neighbour by ``min_prominence``;
    a crude but honest count of how multi-modal the landscape is.
    """
    sub = landscape[landscape.robot == robot]
    piv = sub.pivot(index="duty_cycle", columns="frequency_hz", values="speed_mm_s").to_numpy()
    pad = np.pad(piv, 1, constant_values=-np.inf)
    count = 0
    for i in range(1, pad.shape[0] - 1):
        for j in range(1, pad.shape[1] - 1):
            c = pad[i, j]
            nb = np.delete(pad[i - 1:i + 2, j - 1:j + 2].ravel(), 4)
            finite = nb[np.isfinite(nb)]
            if np.all(c > nb) and (c - finite.min()) >= min_prominence_mm_s:
                count += 1
    return count


def feature_scan(details, speed_mm_s=None, measures=None, stat: str = "mean") -> pd.DataFrame:
    """Spearman rank correlation of every candidate feature with speed across a swarm.

    Candidates are (measure, leg, drive phase) of :class:`hexlib.model.SpeedDetails`; the table has
    columns measure, leg, leg_name, phase_deg, spearman_rho, abs_rho, feature_spread (std across
    robots), sorted by abs_rho descending.
    """
    v = details.speed_mm_s if speed_mm_s is None else np.asarray(speed_mm_s, float)
    arr = details.phase_mean if stat == "mean" else details.phase_std
    measures = details.measures if measures is None else measures
    rows = []
    for meas in measures:
        k = details.measures.index(meas)
        for leg in range(arr.shape[2]):
            for b, ph in enumerate(details.phase_deg):
                x = arr[:, k, leg, b]
                if np.ptp(x) == 0:
                    rho = 0.0
                else:
                    rho = float(spearmanr(x, v).statistic)
                rows.append({"measure": meas, "leg": leg, "leg_name": LEG_NAMES[leg], "phase_deg": float(ph),
                             "stat": stat, "spearman_rho": rho, "abs_rho": abs(rho), "feature_spread": float(x.std())})
    return pd.DataFrame(rows).sort_values("abs_rho", ascending=False, kind="stable").reset_index(drop=True)


def select_feature(scan: pd.DataFrame, measure: str = "z", stat: str = "mean") -> FootPhaseFeature:
    """The candidate of ``measure`` with the largest |rank correlation| with speed (ties: first row)."""
    sub = scan[(scan.measure == measure) & (scan.stat == stat)]
    if sub.empty:
        raise ValueError(f"no candidates with measure={measure!r}, stat={stat!r} in the scan")
    best = sub.iloc[0]
    return FootPhaseFeature(measure=measure, leg=int(best.leg), phase_deg=float(best.phase_deg), stat=stat)


def save_feature_choice(feature: FootPhaseFeature, path, criterion: str, score: float) -> None:
    """Write the chosen feature and why it was chosen (JSON), for notebook 05 to read."""
    d = {"measure": feature.measure, "leg": int(feature.leg), "leg_name": LEG_NAMES[feature.leg],
         "phase_deg": float(feature.phase_deg), "stat": feature.stat, "criterion": criterion, "score": float(score)}
    Path(path).write_text(json.dumps(d, indent=2) + "\n")


def load_feature_choice(path) -> FootPhaseFeature:
    return FootPhaseFeature.from_json(path)


def iterations_to_steady_state(mean_speed, rel_tol: float = 0.05) -> int:
    """First iteration from which the mean speed stays within ``rel_tol`` of its final value."""
    m = np.asarray(mean_speed, float)
    if m.size == 0 or not np.all(np.isfinite(m)):
        raise ValueError("mean_speed must be a non-empty finite sequence")
    final = m[-1]
    ok = np.abs(m - final) <= rel_tol * max(abs(final), 1e-12)
    bad = np.flatnonzero(~ok)
    return 0 if bad.size == 0 else int(bad[-1] + 1)


def paired_runs(optimizers: dict, swarm, n_iterations: int, rng: np.random.Generator, progress=False) -> dict:
    """Run several optimisers on the same swarm from identical initial positions.

    The initial positions and every optimiser's own random stream are spawned from ``rng``
    (``Generator.spawn``), so the runs are independent yet reproducible.
    """
    from .optimize import initial_positions
    from .optimize.space import SearchSpace

    if not isinstance(rng, np.random.Generator):
        raise ValueError(f"rng must be a numpy.random.Generator, got {type(rng).__name__}")
    n = swarm.n_robots if hasattr(swarm, "n_robots") else len(swarm)
    child = rng.spawn(len(optimizers) + 1)
    init = initial_positions(SearchSpace(), n, child[0])
    out = {}
    for (name, opt), g in zip(optimizers.items(), child[1:]):
        out[name] = opt.run(swarm, n_iterations, rng=g, init=init, progress=progress)
    return out
