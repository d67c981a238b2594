"""Tables of particular notebooks (notebook layer): phase-plot samples, paired runs, mean-speed tables."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .._validation import check_generator
from ..params import LEG_NAMES

__all__ = ["foot_phase_samples", "paired_runs", "mean_speed_table"]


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
