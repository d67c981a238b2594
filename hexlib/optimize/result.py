"""One result type for every swarm optimizer (in the spirit of scipy's OptimizeResult).

What every run has is here: the history, the bests, and the analyses that read any history. What
only one algorithm records (its own history columns, ``extra`` keys, CPSO's ``groups_`` and
``clustering_``) is read by functions of that algorithm's module, as scipy keeps method-specific
outputs as keys of its one OptimizeResult rather than methods of it:
:func:`hexlib.optimize.annealing.acceptance_table`, :func:`hexlib.optimize.cpso.cluster_table`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pandas as pd

__all__ = ["SwarmOptimizationResult", "HISTORY_COLUMNS"]

#: Columns present in every history (algorithms may append their own, e.g. SA's
#: ``temperature``).
HISTORY_COLUMNS = (
    "iteration",
    "robot",
    "frequency_hz",
    "duty_cycle",
    "speed_mm_s",
    "best_speed_mm_s",
    "best_frequency_hz",
    "best_duty_cycle",
    "group",
    "accepted",
)


@dataclass
class SwarmOptimizationResult:
    """Full record of one optimisation run over a swarm.

    Attributes
    ----------
    algorithm : str
        Name of the optimizer class.
    config : dict
        Constructor parameters of the optimizer.
    history : pandas.DataFrame
        Tidy table, one row per trial (iteration, robot): the tried parameters
        ``frequency_hz``, ``duty_cycle``, the measured ``speed_mm_s``, the personal best
        so far ``best_speed_mm_s`` / ``best_frequency_hz`` / ``best_duty_cycle``, the
        ``group`` label (-1 when the algorithm does not group) and ``accepted``
        (nullable boolean; only Simulated Annealing fills it).
    best_params_ : ndarray (n, 2)
        Per-robot best (frequency_hz, duty_cycle) found.
    best_speed_mm_s_ : ndarray (n,)
        Speed measured at ``best_params_``.
    n_trials_ : int
        Number of trials run (one trial = one robot evaluated once).
    n_iterations : int
        Number of iterations (trials per robot).
    groups_ : ndarray (n,) or None
        Final group labels (CPSO).
    clustering_ : DataFrame or None
        CPSO only: inputs and outputs of every clustering (iteration, robot, speed,
        normalised speed and feature, group).
    wall_time_s : float
        Wall-clock duration of the run.
    space : SearchSpace
        The search space used.
    """

    algorithm: str
    config: dict
    history: pd.DataFrame
    best_params_: np.ndarray
    best_speed_mm_s_: np.ndarray
    n_trials_: int
    n_iterations: int
    space: object = None
    groups_: np.ndarray | None = None
    clustering_: pd.DataFrame | None = None
    wall_time_s: float = 0.0
    extra: dict = field(default_factory=dict)

    @property
    def n_robots(self) -> int:
        return int(self.best_speed_mm_s_.shape[0])

    def mean_speed_per_iteration(self, column="speed_mm_s") -> pd.Series:
        """Swarm-average of ``column`` at each iteration (indexed by iteration)."""
        s = self.history.groupby("iteration", sort=True)[column].mean()
        s.name = f"mean_{column}"
        return s

    def speed_matrix(self, column="speed_mm_s") -> pd.DataFrame:
        """``column`` as an (iteration x robot) table."""
        return self.history.pivot(index="iteration", columns="robot", values=column)

    def initial_positions(self) -> np.ndarray:
        """(n, 2) parameters tried at iteration 0; pass as ``init=`` to share starts."""
        first = self.history[self.history["iteration"] == self.history["iteration"].min()]
        first = first.sort_values("robot")
        return first[["frequency_hz", "duty_cycle"]].to_numpy(dtype=float)

    def final_positions(self) -> np.ndarray:
        """(n, 2) parameters tried at the last iteration."""
        last = self.history[self.history["iteration"] == self.history["iteration"].max()]
        return last.sort_values("robot")[["frequency_hz", "duty_cycle"]].to_numpy(dtype=float)

    # ------------------------------------------------------------------ analyses of the run
    def steady_state_per_robot(self, column: str = "best_speed_mm_s", rel_tol: float = 0.05) -> pd.Series:
        """Per robot, the first iteration from which its ``column`` trace stays within ``rel_tol`` of
        its final value (:func:`hexlib.statistics.iterations_to_steady_state`), indexed by robot."""
        from hexlib.statistics import iterations_to_steady_state

        mat = self.speed_matrix(column)
        out = pd.Series({int(r): iterations_to_steady_state(mat[r].to_numpy(), rel_tol) for r in mat.columns})
        out.index.name = "robot"
        out.name = f"steady_{column}"
        return out

    def trajectory_summary(self, last: int = 10, min_change_mm_s: float = 0.05) -> pd.DataFrame:
        """Per robot: where it started, ended and peaked, and how steady its last ``last`` iterations were.

        Columns (speeds in mm/s): robot, start (iteration 0), final (last iteration), best (best tried),
        ``last{N}_mean`` / ``last{N}_std`` (population std of the speed over the last N iterations),
        ``last{N}_sign_flips`` (:func:`hexlib.statistics.sign_flips` of the speed over those iterations
        with ``min_change_mm_s``), ``last{N}_freq_std_hz`` and ``last{N}_duty_std`` (std of the tried
        parameters); over the whole run, ``max_freq_step_hz`` / ``max_duty_step``, the largest change of
        a tried parameter from one iteration to the next.
        """
        from hexlib.statistics import sign_flips

        if int(last) < 2:
            raise ValueError(f"last={last} must be >= 2")
        last = int(last)
        h = self.history.sort_values(["robot", "iteration"])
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

    def __repr__(self):
        return (
            f"SwarmOptimizationResult(algorithm={self.algorithm!r}, n_robots={self.n_robots}, "
            f"n_iterations={self.n_iterations}, n_trials_={self.n_trials_}, "
            f"mean_best_speed_mm_s={float(np.mean(self.best_speed_mm_s_)):.4g}, "
            f"wall_time_s={self.wall_time_s:.3g})"
        )
