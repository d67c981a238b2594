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

from ._validation import check_generator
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
    """Write the chosen feature and why it was chosen (JSON), for notebook 06 to read."""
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

    check_generator(rng)
    n = swarm.n_robots if hasattr(swarm, "n_robots") else len(swarm)
    child = rng.spawn(len(optimizers) + 1)
    init = initial_positions(SearchSpace(), n, child[0])
    out = {}
    for (name, opt), g in zip(optimizers.items(), child[1:]):
        out[name] = opt.run(swarm, n_iterations, rng=g, init=init, progress=progress)
    return out


# ============================================================================ optimisation notebooks 04-06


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


def trajectory_summary(result, last: int = 10, min_change_mm_s: float = 0.05) -> pd.DataFrame:
    """Per robot of a :class:`~hexlib.optimize.SwarmOptimizationResult`: where it started, ended and
    peaked, and how steady its last ``last`` iterations were.

    Columns (speeds in mm/s): robot, start (iteration 0), final (last iteration), best (best tried),
    ``last{N}_mean`` / ``last{N}_std`` (population std of the speed over the last N iterations),
    ``last{N}_sign_flips`` (:func:`sign_flips` of the speed over those iterations with
    ``min_change_mm_s``), ``last{N}_freq_std_hz`` and ``last{N}_duty_std`` (std of the tried parameters);
    over the whole run, ``max_freq_step_hz`` / ``max_duty_step``, the largest change of a tried parameter
    from one iteration to the next.
    """
    if int(last) < 2:
        raise ValueError(f"last={last} must be >= 2")
    last = int(last)
    h = result.history.sort_values(["robot", "iteration"])
    n_it = h["iteration"].nunique()
    if last > n_it:
        raise ValueError(f"last={last} exceeds the {n_it} iterations of the run")
    rows = []
    for r, g in h.groupby("robot", sort=True):
        v = g["speed_mm_s"].to_numpy()
        tail = g.iloc[-last:]
        vt = tail["speed_mm_s"].to_numpy()
        rows.append({"robot": int(r), "start": v[0], "final": v[-1], "best": v.max(),
                     f"last{last}_mean": vt.mean(), f"last{last}_std": vt.std(),
                     f"last{last}_sign_flips": sign_flips(vt, min_change_mm_s),
                     f"last{last}_freq_std_hz": tail["frequency_hz"].std(ddof=0),
                     f"last{last}_duty_std": tail["duty_cycle"].std(ddof=0),
                     "max_freq_step_hz": float(np.abs(np.diff(g["frequency_hz"].to_numpy())).max(initial=0.0)),
                     "max_duty_step": float(np.abs(np.diff(g["duty_cycle"].to_numpy())).max(initial=0.0))})
    return pd.DataFrame(rows)


def mean_speed_table(results: dict) -> pd.DataFrame:
    """Swarm-mean tried speed and swarm-mean personal-best speed per iteration of several runs.

    ``results``: mapping name -> result. Columns: iteration, ``{name}_mean_speed_mm_s``,
    ``{name}_mean_best_speed_mm_s`` (names lower-cased), one row per iteration.
    """
    cols = {}
    for name, res in results.items():
        key = str(name).lower()
        cols[f"{key}_mean_speed_mm_s"] = res.mean_speed_per_iteration("speed_mm_s")
        cols[f"{key}_mean_best_speed_mm_s"] = res.mean_speed_per_iteration("best_speed_mm_s")
    out = pd.DataFrame(cols)
    out.index.name = "iteration"
    return out.reset_index()


def cluster_table(result, iteration=None) -> pd.DataFrame:
    """The CPSO clustering of one iteration (default: the first) as robot, group, group_size,
    speed_mm_s, feature (raw value of the sensing feature) and the normalised inputs."""
    df = getattr(result, "clustering_", result)
    if df is None:
        raise ValueError("no clustering recorded (only ClusteredParticleSwarm results have one)")
    it = df["iteration"].min() if iteration is None else iteration
    d = df[df["iteration"] == it].sort_values("robot").reset_index(drop=True)
    if d.empty:
        raise ValueError(f"no clustering at iteration {it}")
    size = d.groupby("group")["robot"].transform("size")
    out = d[["robot", "group"]].copy()
    out["group_size"] = size.to_numpy()
    rest = [c for c in d.columns if c not in ("iteration", "robot", "group")]
    return pd.concat([out, d[rest]], axis=1)


# ============================================================================ notebooks 01-02 (landscape, sensing)


def neighbour_changes(landscape: pd.DataFrame, robot: int = 0) -> pd.DataFrame:
    """Speed change between every pair of grid neighbours of one robot's landscape.

    One row per pair of adjacent grid points along frequency (``direction`` "frequency") or duty
    cycle ("duty"): the lower point (frequency_hz, duty_cycle), the step, both speeds, ``abs_change``
    (mm/s) and ``rel_change`` = abs_change / max(|v1|, |v2|) (0 when both speeds are 0).
    """
    sub = landscape[landscape.robot == robot]
    if sub.empty:
        raise ValueError(f"robot {robot} not in the landscape")
    piv = sub.pivot(index="duty_cycle", columns="frequency_hz", values="speed_mm_s")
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


def foot_phase_samples(traj, robot, measure: str = "z", window_only: bool = True) -> pd.DataFrame:
    """Foot displacement relative to the body vs drive phase, from a :func:`hexlib.simulate` run.

    The displacement is the same quantity as the ``"z"`` / ``"x"`` measure of ``walking_speed``
    (modal deflection projected on the body axes, i.e. foot position minus its undeformed position,
    static sag included).  ``robot`` must be the simulated robot.  With ``window_only`` only the
    measured window (the cycles the speed and the phase statistics come from) is kept.  Long format:
    time_s, cycle (drive cycle index since the drive started), phase_deg (tripod A), leg, leg_name,
    ``{measure}_um``.
    """
    from .model.assemble import leg_modes

    if measure not in ("z", "x"):
        raise ValueError(f"measure={measure!r}: valid values are 'z', 'x'")
    a = leg_modes(robot).alpha_rad[None, :]
    qv, qh = traj.q[:, :, 0], traj.q[:, :, 1]
    disp = qv * np.cos(a) - qh * np.sin(a) if measure == "z" else qv * np.sin(a) + qh * np.cos(a)
    sel = traj.time_s >= (traj.window_start_s if window_only else traj.drive_start_s)
    t = traj.time_s[sel]
    cyc = np.floor((t - traj.drive_start_s) * traj.frequency_hz + 1e-9).astype(int)
    ph = traj.phase[sel] * 360.0
    n = t.size
    return pd.DataFrame({"time_s": np.repeat(t, 6), "cycle": np.repeat(cyc, 6), "phase_deg": np.repeat(ph, 6),
                         "leg": np.tile(np.arange(6), n), "leg_name": np.tile(np.array(LEG_NAMES), n),
                         f"{measure}_um": disp[sel].ravel() * 1e6})


def relative_cycle_variability(details, measure: str = "z") -> np.ndarray:
    """Cycle-to-cycle std relative to the size of the motion, per robot (dimensionless).

    Per leg: mean over phases of the cycle-to-cycle std of ``measure``, divided by the peak-to-peak
    of its cycle-averaged curve; then averaged over the six legs.  Unlike
    :func:`hexlib.sensing.cycle_variability` (absolute, m) it does not grow just because the legs
    move more.
    """
    k = details.measures.index(measure)
    sd = details.phase_std[:, k].mean(axis=2)
    ptp = np.ptp(details.phase_mean[:, k], axis=2)
    return np.mean(np.divide(sd, ptp, out=np.full_like(sd, np.nan), where=ptp > 0), axis=1)


def feature_scan_null(details, speed_mm_s=None, measure: str = "z", n_perm: int = 200,
                      rng: np.random.Generator | None = None, stat: str = "mean") -> np.ndarray:
    """Permutation null of the best |Spearman rho| of a feature scan over one measure.

    The speeds are shuffled ``n_perm`` times; each time the largest |rho| over all (leg, phase)
    candidates of ``measure`` is recorded.  A selected feature whose |rho| is well above this
    distribution is not an artefact of scanning many candidates.
    """
    from scipy.stats import rankdata

    check_generator(rng)
    v = details.speed_mm_s if speed_mm_s is None else np.asarray(speed_mm_s, float)
    arr = details.phase_mean if stat == "mean" else details.phase_std
    x = arr[:, details.measures.index(measure)].reshape(v.size, -1)
    keep = np.ptp(x, axis=0) > 0
    rx = rankdata(x[:, keep], axis=0)
    rx = (rx - rx.mean(0)) / rx.std(0)
    rv = rankdata(v)
    rv = (rv - rv.mean()) / rv.std()
    out = np.empty(int(n_perm))
    for i in range(int(n_perm)):
        out[i] = np.max(np.abs(rx.T @ rng.permutation(rv))) / v.size
    return out


def steady_state_per_robot(result, column: str = "best_speed_mm_s", rel_tol: float = 0.05) -> pd.Series:
    """:func:`iterations_to_steady_state` of every robot's ``column`` trace (indexed by robot)."""
    mat = result.speed_matrix(column)
    out = pd.Series({int(r): iterations_to_steady_state(mat[r].to_numpy(), rel_tol) for r in mat.columns})
    out.index.name = "robot"
    out.name = f"steady_{column}"
    return out


def annealing_acceptance(result) -> pd.DataFrame:
    """Per robot of a :class:`~hexlib.optimize.SimulatedAnnealing` result: proposals, accepted steps,
    of which faster / slower than the state they replaced, and the last accepted step.

    Iteration 0 (the start point, recorded as accepted) is not a proposal and is not counted.
    """
    h = result.history
    if "current_speed_mm_s" not in h.columns:
        raise ValueError("annealing_acceptance needs a SimulatedAnnealing result")
    rows = []
    for r, g in h.sort_values(["robot", "iteration"]).groupby("robot", sort=True):
        prev = g["current_speed_mm_s"].shift(1).to_numpy()[1:]
        tried = g["speed_mm_s"].to_numpy()[1:]
        acc = g["accepted"].to_numpy(dtype=bool, na_value=False)[1:]
        its = g["iteration"].to_numpy()[1:]
        faster = acc & (tried > prev)
        rows.append({"robot": int(r), "proposals": int(acc.size), "accepted": int(acc.sum()),
                     "accepted_faster": int(faster.sum()), "accepted_slower": int((acc & ~faster).sum()),
                     "last_accepted_step": int(its[acc].max()) if acc.any() else 0})
    return pd.DataFrame(rows)
