"""Tables of particular notebooks (notebook layer): phase-plot samples, paired runs, mean-speed tables."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .._validation import check_generator
from ..params import LEG_NAMES

__all__ = ["foot_phase_samples", "paired_runs", "mean_speed_table", "single_run_reading"]


def foot_phase_samples(traj, robot, measure: str = "z", window_only: bool = True) -> pd.DataFrame:
    """Foot displacement relative to the body vs drive phase, from a :func:`hexlib.simulate` run.

    The displacement is the same quantity as the ``"z"`` / ``"x"`` measure of ``walking_speed``
    (modal deflection projected on the body axes, i.e. foot position minus its undeformed position,
    static sag included).  ``robot`` must be the simulated robot.  With ``window_only`` only the
    measured window (the cycles the speed and the phase statistics come from) is kept.  Long format:
    time_s, cycle (drive cycle index since the drive started), phase_deg (tripod A), leg, leg_name,
    ``{measure}_um``.
    """
    from ..model.assemble import leg_modes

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


def paired_runs(optimizers: dict, swarm, n_iterations: int, rng: np.random.Generator, progress=False) -> dict:
    """Run several optimisers on the same swarm from identical initial positions.

    The initial positions and every optimiser's own random stream are spawned from ``rng``
    (``Generator.spawn``), so the runs are independent yet reproducible.
    """
    from ..optimize import SearchSpace, initial_positions

    check_generator(rng)
    n = swarm.n_robots if hasattr(swarm, "n_robots") else len(swarm)
    child = rng.spawn(len(optimizers) + 1)
    init = initial_positions(SearchSpace(), n, child[0])
    out = {}
    for (name, opt), g in zip(optimizers.items(), child[1:]):
        out[name] = opt.run(swarm, n_iterations, rng=g, init=init, progress=progress)
    return out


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


def _pct(x) -> str:
    return f"{x:+.1f} %"


def single_run_reading(ms: pd.DataFrame, report_iter: int, steady: tuple, frac_cpso_higher_best: float,
                       median_best_diff_mm_s: float) -> str:
    """The reading of notebook 06's one paired PSO/CPSO run, written from its numbers (so it stays true
    when the run is repeated on another machine, where a chaotic simulator moves every number).

    ``ms``: :func:`mean_speed_table`; ``steady``: (PSO, CPSO) iterations to the steady state."""
    pm, cm = ms["pso_mean_speed_mm_s"].to_numpy(), ms["cpso_mean_speed_mm_s"].to_numpy()
    pb, cb = ms["pso_mean_best_speed_mm_s"].to_numpy(), ms["cpso_mean_best_speed_mm_s"].to_numpy()
    r, last = min(report_iter, len(pm) - 1), len(pm) - 1
    ahead = cm > pm
    lead = ("CPSO" if ahead[last] else "PSO")
    changes = int(np.sum(ahead[1:] != ahead[:-1]))
    d_r, d_end = 100 * (cm[r] - pm[r]) / pm[r], 100 * (cm[last] - pm[last]) / pm[last]
    first_cross = int(np.argmax(ahead != ahead[0])) if changes else None
    order = (f"{'CPSO' if ahead[0] else 'PSO'} is ahead at the start"
             + (f" and the lead first changes at iteration {first_cross}; the order of the two mean curves changes "
                f"{changes} times in {last + 1} iterations" if changes else " and stays ahead at every iteration"))
    return (
        f"Mean speed of this one run (one swarm, one seed): both start from {pm[0]:.2f} mm/s; {order}. "
        f"At iteration {r}: PSO {pm[r]:.2f}, CPSO {cm[r]:.2f} mm/s (CPSO {_pct(d_r)}). At iteration {last}: PSO "
        f"{pm[last]:.2f}, CPSO {cm[last]:.2f} mm/s (CPSO {_pct(d_end)}), so {lead} ends ahead in this run. "
        f"Mean personal bests at the end: PSO {pb[last]:.2f}, CPSO {cb[last]:.2f} mm/s "
        f"({_pct(100 * (cb[last] - pb[last]) / pb[last])}). CPSO gives the higher personal best for "
        f"{frac_cpso_higher_best:.0%} of the robots (median paired difference {median_best_diff_mm_s:+.2f} mm/s). "
        f"The 5 % steady-state criterion gives iteration {steady[0]} for PSO and {steady[1]} for CPSO; at iteration "
        f"{r} PSO is at {pm[r] / pm[last]:.0%} of its final mean and CPSO at {cm[r] / cm[last]:.0%}."
    )
