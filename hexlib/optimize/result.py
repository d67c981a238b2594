"""One result type for every swarm optimizer (in the spirit of scipy's OptimizeResult)."""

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

    def plot(self, ax=None, kind="trajectories", **kwargs):
        """Plot with :mod:`hexlib.plotting`.

        kind : {"trajectories", "mean", "sa", "clusters"}
            speed per iteration per robot (Fig. 4/5 style), swarm-mean speed per
            iteration (Fig. 10 style), annealing trace with accepted steps (Fig. 9
            style), or the clustering scatter (CPSO).
        """
        from hexlib import plotting

        kinds = {
            "trajectories": plotting.plot_speed_trajectories,
            "mean": plotting.plot_mean_speed,
            "sa": plotting.plot_annealing_trace,
            "clusters": plotting.plot_clusters,
        }
        if kind not in kinds:
            raise ValueError(f"kind must be one of {tuple(kinds)}; got {kind!r}")
        return kinds[kind](self, ax=ax, **kwargs)

    def __repr__(self):
        return (
            f"SwarmOptimizationResult(algorithm={self.algorithm!r}, n_robots={self.n_robots}, "
            f"n_iterations={self.n_iterations}, n_trials_={self.n_trials_}, "
            f"mean_best_speed_mm_s={float(np.mean(self.best_speed_mm_s_)):.4g}, "
            f"wall_time_s={self.wall_time_s:.3g})"
        )
