"""Ask/tell: one optimisation run driven from outside, trial by trial (a real swarm on a bench).

``session = optimizer.start(n_robots, n_iterations, rng=rng)`` opens a run; then, per iteration,
``session.ask()`` gives the settings to try (a table: robot, frequency_hz, duty_cycle, iteration,
needs_feature) and ``session.tell(speed_mm_s, feature=None, robots=None)`` takes what was measured,
all at once or in batches; once every active robot of the iteration is told the algorithm reacts and
the next ``ask()`` proposes the next iteration. ``optimizer.run(objective, ...)`` is exactly this loop
with the objective as the measurer, so both give the same history, bests and generator state.

Missing measurements. A speed of NaN means "not measured" (the robot fell over, left the arena, the
camera lost it). The rule, the same for every optimiser:

* the trial is recorded as NaN in the history and counted as a trial; it never becomes a personal best
  (a robot without any measurement has best speed NaN and its start as best setting);
* the algorithm reacts as to a trial slower than any (``-inf``): PSO and CPSO keep the robot's bests,
  Simulated Annealing rejects the proposal, random search is unaffected, the Bayesian search records
  the trial as failed; the Individual and Population algorithms, whose steps use speed differences,
  take the robot's previous speed instead (or, on its first trial, the median of the robots measured
  in that iteration), i.e. no slope information from a missing trial;
* at a CPSO clustering iteration a robot without a speed or feature is clustered at the median of the
  measured robots (it joins a typical group).

A retired robot (:meth:`SwarmSession.retire`) is never asked again; from then on its trials are
missing by the rule above and the other robots carry on. Inf speeds, unknown robots and robots told
twice in an iteration are errors naming the robot.
"""

from __future__ import annotations

import time

import numpy as np
import pandas as pd

from .objective import Evaluation
from .result import HISTORY_COLUMNS

__all__ = ["SwarmSession", "RunState", "History"]


class History:
    """Collects per-iteration arrays and builds the tidy history DataFrame."""

    def __init__(self, n_robots, extra_columns=()):
        self.n = n_robots
        self.rows = []
        self.extra_columns = tuple(extra_columns)

    def record(self, iteration, x, speed, best_speed, best_x, group=None, accepted=None, **extra):
        n = self.n
        row = {
            "iteration": np.full(n, iteration, dtype=np.int64),
            "robot": np.arange(n, dtype=np.int64),
            "frequency_hz": np.array(x[:, 0], dtype=float),
            "duty_cycle": np.array(x[:, 1], dtype=float),
            "speed_mm_s": np.array(speed, dtype=float),
            "best_speed_mm_s": np.array(best_speed, dtype=float),
            "best_frequency_hz": np.array(best_x[:, 0], dtype=float),
            "best_duty_cycle": np.array(best_x[:, 1], dtype=float),
            "group": (np.full(n, -1, dtype=np.int64) if group is None else np.asarray(group, dtype=np.int64)),
            "accepted": None if accepted is None else np.asarray(accepted, dtype=bool),
        }
        for key in self.extra_columns:
            row[key] = np.broadcast_to(np.asarray(extra[key], dtype=float), (n,)).copy()
        self.rows.append(row)

    def frame(self) -> pd.DataFrame:
        cols = {}
        for key in HISTORY_COLUMNS + self.extra_columns:
            if key == "accepted":
                values = np.concatenate(
                    [np.zeros(self.n, bool) if r[key] is None else r[key] for r in self.rows]
                )
                missing = np.concatenate([np.full(self.n, r[key] is None) for r in self.rows])
                cols[key] = pd.arrays.BooleanArray(values, missing)
            else:
                cols[key] = np.concatenate([r[key] for r in self.rows])
        return pd.DataFrame(cols)


class RunState:
    """Mutable per-run state shared by the run loop and an algorithm's hooks.

    The loop owns ``n_robots``, ``n_iterations``, ``rng`` and the personal
    bests (``best_speed``, ``best_x``, and ``improved``: which robots improved at the latest
    evaluation); the hooks keep their own state as further attributes (PSO's unit
    positions and velocities and the swarm's topology, SA's chain, the optuna studies, ...).
    """

    def __init__(self, n_robots, n_iterations, rng):
        self.n_robots = n_robots
        self.n_iterations = n_iterations
        self.rng = rng
        self.best_speed = None
        self.best_x = None
        self.improved = None


def _robot_ids(robot_ids, n):
    if robot_ids is None:
        return tuple(range(n))
    ids = tuple(robot_ids)
    if len(ids) != n:
        raise ValueError(f"robot_ids has {len(ids)} entries for n_robots={n}")
    for r in ids:
        if not isinstance(r, (str, int, np.integer)) or isinstance(r, bool):
            raise ValueError(f"robot id {r!r}: ids must be strings or integers")
    if len(set(ids)) != n:
        dup = sorted({str(r) for r in ids if ids.count(r) > 1})
        raise ValueError(f"robot_ids repeat {dup}: every robot needs its own id")
    return tuple(int(r) if isinstance(r, np.integer) else r for r in ids)


class SwarmSession:
    """A run in progress (made by :meth:`BaseSwarmOptimizer.start`; see the module docstring)."""

    def __init__(self, optimizer, n_robots, n_iterations, rng, x0, robot_ids=None, bar=None):
        self.optimizer = optimizer
        self.n_robots = int(n_robots)
        self.n_iterations = int(n_iterations)
        self.robot_ids = _robot_ids(robot_ids, self.n_robots)
        self._index = {r: i for i, r in enumerate(self.robot_ids)}
        self.rng = rng
        self.state = RunState(self.n_robots, self.n_iterations, rng)
        self.history = History(self.n_robots, optimizer._extra_columns)
        self.retired = np.zeros(self.n_robots, dtype=bool)
        self.iteration = 0
        self.n_trials = 0
        self._bar = bar
        self._t0 = time.perf_counter()
        self._x = optimizer._start(self.state, x0, rng)
        self._reset_buffers()

    # ------------------------------------------------------------------ what to run
    @property
    def done(self) -> bool:
        return self.iteration >= self.n_iterations or bool(self.retired.all())

    @property
    def needs_feature(self) -> bool:
        """Whether this iteration's trials must report the sensing feature (CPSO clustering iterations)."""
        return bool(self.optimizer._needs_feature(self.state, self.iteration))

    def positions(self) -> np.ndarray:
        """(n_robots, 2) settings of the current iteration (proposed on first use)."""
        self._check_open()
        if self._x is None:
            self._x = self.optimizer._propose(self.state, self.iteration, self.rng)
        return self._x

    @property
    def pending(self) -> list:
        """Ids of the active robots not yet told in this iteration."""
        return [self.robot_ids[i] for i in np.flatnonzero(~self._told & ~self.retired)]

    def ask(self) -> pd.DataFrame:
        """The trials still to run in this iteration: robot, frequency_hz, duty_cycle, iteration, needs_feature."""
        x = self.positions()
        idx = np.flatnonzero(~self._told & ~self.retired)
        return pd.DataFrame({"robot": [self.robot_ids[i] for i in idx], "frequency_hz": x[idx, 0],
                             "duty_cycle": x[idx, 1], "iteration": self.iteration,
                             "needs_feature": self.needs_feature})

    # ------------------------------------------------------------------ measurements
    def tell(self, speed_mm_s, feature=None, robots=None) -> None:
        """Measured speeds (mm/s; NaN = not measured) of some or all pending robots.

        ``robots``: their ids, in the order of ``speed_mm_s`` (default: every pending robot, in the
        order of :meth:`ask`); a pandas Series or dict of speeds carries its ids itself. ``feature``:
        one value (or row) per robot, required on iterations that need it for measured robots.
        """
        self._check_open()
        if self._x is None:
            raise ValueError(f"tell() before ask(): iteration {self.iteration} has not been proposed yet")
        if isinstance(speed_mm_s, dict):
            speed_mm_s = pd.Series(speed_mm_s)
        if isinstance(speed_mm_s, pd.Series):
            if robots is not None:
                raise ValueError("give the robots either as the index of speed_mm_s or as robots=, not both")
            robots, speed_mm_s = list(speed_mm_s.index), speed_mm_s.to_numpy()
        if robots is None:
            robots = self.pending
        robots = list(robots)
        speed = np.asarray(speed_mm_s, dtype=float).reshape(-1)
        if speed.size != len(robots):
            raise ValueError(f"speed_mm_s has {speed.size} values for {len(robots)} robots")
        idx = self._indices(robots)
        bad = np.isinf(speed)
        if bad.any():
            raise ValueError(f"speed_mm_s of robots {[robots[j] for j in np.flatnonzero(bad)]} is infinite; "
                             "give a measured speed, or NaN for a trial that was not measured")
        feat = None
        if feature is not None:
            feat = np.asarray(feature, dtype=float)
            if feat.shape[0] != len(robots) or feat.ndim not in (1, 2):
                raise ValueError(f"feature must have one value (or row) per robot: shape {feat.shape} for {len(robots)} robots")
        elif self.needs_feature and np.isfinite(speed).any():
            raise ValueError(f"iteration {self.iteration} needs the sensing feature of every measured robot "
                             f"({type(self.optimizer).__name__} clusters on it): give feature=")
        if feat is not None:
            if self._feature is None:
                self._feature = np.full((self.n_robots,) + feat.shape[1:], np.nan)
            self._feature[idx] = feat
        self._speed[idx] = speed
        self._told[idx] = True
        self.n_trials += len(idx)
        self._maybe_complete()

    def retire(self, robot) -> None:
        """Take ``robot`` out of the run: never asked again, its trials missing from now on."""
        self._check_open()
        i = self._indices([robot], allow_told=True)[0]
        if self.retired[i]:
            raise ValueError(f"robot {robot!r} is already retired")
        self.retired[i] = True  # an untold robot's speed is already NaN: missing by the rule
        if self._x is not None:
            self._maybe_complete()

    # ------------------------------------------------------------------ result
    def result(self):
        """The run so far (every completed iteration) as a :class:`SwarmOptimizationResult`."""
        from .result import SwarmOptimizationResult

        if self.iteration == 0:
            raise ValueError("no iteration has been completed yet: tell() the measurements of iteration 0 first")
        out = {"best_params": self.state.best_x.copy(), "best_speed": _nan_for_missing(self.state.best_speed)}
        out.update(self.optimizer._finish(self.state))
        return SwarmOptimizationResult(
            algorithm=type(self.optimizer).__name__, config=self.optimizer.get_params(), history=self.history.frame(),
            best_params_=out["best_params"], best_speed_mm_s_=out["best_speed"], n_trials_=int(self.n_trials),
            n_iterations=int(self.iteration), space=self.optimizer.space, groups_=out.get("groups"),
            clustering_=out.get("clustering"), wall_time_s=time.perf_counter() - self._t0, extra=out.get("extra", {}))

    def close_progress(self) -> None:
        """Close the progress bar (``run`` does, at the end or on an error; harmless without one)."""
        if self._bar is not None:
            self._bar.close()

    # ------------------------------------------------------------------ internals
    def _check_open(self):
        if self.done:
            why = "every robot is retired" if self.retired.all() else f"all {self.n_iterations} iterations are done"
            raise ValueError(f"the run is over ({why}): read result()")

    def _indices(self, robots, allow_told=False):
        idx = []
        for r in robots:
            key = int(r) if isinstance(r, np.integer) else r
            if key not in self._index:
                raise ValueError(f"robot {r!r} is not in this swarm; its robots are {list(self.robot_ids)}")
            i = self._index[key]
            if self.retired[i]:
                raise ValueError(f"robot {r!r} is retired: it takes no more trials")
            if not allow_told and (self._told[i] or i in idx):
                raise ValueError(f"robot {r!r} was already told in iteration {self.iteration} (a duplicate measurement)")
            idx.append(i)
        return np.array(idx, dtype=np.int64)

    def _reset_buffers(self):
        self._speed = np.full(self.n_robots, np.nan)
        self._told = np.zeros(self.n_robots, dtype=bool)
        self._feature = None

    def _maybe_complete(self):
        if np.all(self._told | self.retired):
            feature = self._feature
            if feature is not None and not self.needs_feature:
                feature = None
            self._complete(Evaluation(speed_mm_s=self._speed.copy(), feature=feature))

    def tell_evaluation(self, ev) -> None:
        """A whole iteration at once: an :class:`Evaluation` of every robot at :meth:`positions` (the
        path of ``run``, where the objective measures)."""
        self._check_open()
        if self._x is None:
            raise ValueError(f"tell_evaluation() before positions(): iteration {self.iteration} has not been proposed yet")
        if np.any(self.retired | self._told):
            raise ValueError("tell_evaluation() takes a whole iteration: robots were told or retired already")
        self.n_trials += self.n_robots
        self._complete(ev)

    def _complete(self, ev):
        """The algorithm's reaction to a whole iteration's measurements."""
        opt, state, k, x = self.optimizer, self.state, self.iteration, self._x
        speed = ev.speed_mm_s
        missing = ~np.isfinite(speed)
        any_missing = bool(missing.any())
        if k == 0:
            if any_missing:
                state.best_speed = np.where(missing, -np.inf, speed)
            else:
                state.best_speed = speed.copy()
            state.best_x = x.copy()
            state.improved = ~missing
        else:
            if any_missing:
                with np.errstate(invalid="ignore"):
                    state.improved = ~missing & (speed > state.best_speed)
            else:
                state.improved = speed > state.best_speed
            state.best_speed = np.where(state.improved, speed, state.best_speed)
            state.best_x = np.where(state.improved[:, None], x, state.best_x)
        if any_missing:
            react = Evaluation(speed_mm_s=opt._missing_speed(state, k, speed, missing), feature=ev.feature)
            with np.errstate(invalid="ignore"):
                columns = opt._update(state, k, x, react, self.rng) or {}
        else:
            columns = opt._update(state, k, x, ev, self.rng) or {}
        # -inf is only the algorithms' reaction value of a missing trial: the history shows NaN
        columns = {key: _nan_for_missing(v) for key, v in columns.items()}
        self.history.record(k, x, speed, _nan_for_missing(state.best_speed), state.best_x, **columns)
        if self._bar is not None:
            self._bar.update()
        self.iteration += 1
        self._x = None
        self._reset_buffers()


def _nan_for_missing(values):
    """-inf (the reaction value of a missing trial) as NaN for the outside world."""
    if not isinstance(values, np.ndarray):
        return values
    v = values
    if v.dtype.kind == "f" and np.isneginf(v).any():
        return np.where(np.isneginf(v), np.nan, v)
    return values
