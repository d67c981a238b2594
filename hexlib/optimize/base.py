"""Shared scaffolding of the swarm optimizers: configuration, run loop, history, progress.

Conventions common to every optimizer
-------------------------------------
* Configuration goes to the constructor and is validated there (``ValueError``
  naming the parameter and its valid range); :meth:`get_params` returns it.
* ``run(swarm, n_iterations, rng=..., init=None, progress="auto")``: ``swarm`` is a
  :class:`~hexlib.optimize.objective.SwarmObjective` or a sequence of
  ``hexlib.params.Robot``; ``rng`` must be a ``numpy.random.Generator`` and is the
  only source of randomness (same seed, same result).
* One iteration = one trial per robot. Iteration 0 evaluates the initial positions,
  so a run of ``n_iterations`` costs exactly ``n_iterations * n_robots`` trials.
* ``init`` is an (n, 2) array of physical (frequency_hz, duty_cycle), e.g. from
  :func:`~hexlib.optimize.space.initial_positions`, or a previous result (its
  iteration-0 positions), so runs can share their starting point. Without it the
  starts are drawn uniformly in the search space from ``rng``.
"""

from __future__ import annotations

import inspect

import numpy as np

from .._validation import auto_progress_allowed, check_generator, check_int, check_progress
from .objective import SwarmObjective, as_objective
from .result import SwarmOptimizationResult
from .session import RunState, SwarmSession
from .space import SearchSpace

__all__ = ["BaseSwarmOptimizer", "RunState"]  # RunState lives in .session (the run in progress)

#: with ``progress="auto"`` a bar appears once a run has lasted this long (s)
AUTO_PROGRESS_SECONDS = 5.0


def check_space(space):
    if space is None:
        return SearchSpace()
    if not isinstance(space, SearchSpace):
        raise ValueError(f"space must be a SearchSpace or None; got {type(space).__name__}")
    return space


class _Progress:
    """tqdm bar over iterations; ``"auto"`` lets tqdm show it only once the run has lasted
    :data:`AUTO_PROGRESS_SECONDS` (``tqdm(delay=...)``), so short runs leave no output."""

    def __init__(self, mode, total, desc):
        self.bar = None
        if mode is True or (mode == "auto" and auto_progress_allowed()):
            from tqdm.auto import tqdm

            delay = AUTO_PROGRESS_SECONDS if mode == "auto" else 0.0
            self.bar = tqdm(total=total, desc=desc, unit="it", delay=delay)

    def update(self):
        if self.bar is not None:
            self.bar.update(1)

    def close(self):
        if self.bar is not None:
            self.bar.close()


class BaseSwarmOptimizer:
    """Base class: owns configuration, validation and the run loop.

    The loop is the same for every algorithm and runs through an ask/tell session
    (:class:`~hexlib.optimize.session.SwarmSession`, opened by :meth:`start`; :meth:`run` is that
    session with the objective as the measurer). Per run, with ``state`` a :class:`RunState`::

        x = _start(state, x0, rng)                       # positions of iteration 0
        for k in 0 .. n_iterations - 1:
            if k > 0: x = _propose(state, k, rng)        # positions to try (ask)
            speeds = measured at x                       # one trial per robot (tell)
            (update the personal bests: strictly faster replaces; a missing trial never does)
            columns = _update(state, k, x, ev, rng)      # the algorithm's reaction
            history.record(k, x, speeds, bests, **columns); progress.update()
        result fields = {best_params, best_speed} | _finish(state)

    ``_update`` returns the extra keyword arguments of the history row (``group``,
    ``accepted``, the ``_extra_columns``); ``_missing_speed`` says what it reacts to when
    trials were not measured. Random numbers are drawn from ``rng`` only inside the hooks
    and the evaluation, in this order, so each algorithm's draw order is fixed by its hooks.
    """

    #: columns appended to the history by this algorithm
    _extra_columns: tuple = ()

    # ----------------------------------------------------------------- config
    @classmethod
    def _param_names(cls):
        sig = inspect.signature(cls.__init__)
        return [p for p in sig.parameters if p != "self"]

    def get_params(self) -> dict:
        """Constructor parameters (scikit-learn style)."""
        return {name: getattr(self, name) for name in self._param_names()}

    def __repr__(self):
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"

    # ----------------------------------------------------------------- helpers
    def _default_n_iterations(self):
        return None

    def _prepare_objective(self, swarm) -> SwarmObjective:
        return as_objective(swarm)

    def _initial(self, init, n, rng):
        if init is None:
            return self.space.sample(n, rng)
        if isinstance(init, SwarmOptimizationResult):
            init = init.initial_positions()
        return self.space.validate_positions(init, n=n, name="init")

    # ----------------------------------------------------------------- run
    def run(self, swarm, n_iterations=None, rng=None, init=None, progress="auto") -> SwarmOptimizationResult:
        """Optimise every robot of ``swarm`` for ``n_iterations`` trials each.

        Parameters
        ----------
        swarm : SwarmObjective or sequence of hexlib.params.Robot
        n_iterations : int >= 1
            Trials per robot, iteration 0 (initial positions) included.
        rng : numpy.random.Generator
            Single source of randomness (initial positions, algorithm draws,
            observation noise).
        init : (n, 2) array or SwarmOptimizationResult, optional
            Shared initial positions (physical units).
        progress : bool or "auto"
            tqdm bar over iterations. ``"auto"`` (default) starts one only when the
            run is predicted, from the iterations done so far, to take more than
            ``AUTO_PROGRESS_SECONDS`` (5 s); ``False`` never shows one.
        """
        progress = check_progress(progress)
        objective = self._prepare_objective(swarm)
        # the ask/tell loop with the objective as the measurer (hexlib.optimize.session)
        session = self.start(objective.n_robots, n_iterations, rng=rng, init=init, progress=progress)
        try:
            while not session.done:
                x = session.positions()
                session.tell_evaluation(self._evaluate(objective, x, rng, need_feature=session.needs_feature))
        finally:
            session.close_progress()
        return session.result()

    def start(self, n_robots, n_iterations=None, *, rng, init=None, robot_ids=None, progress=False) -> SwarmSession:
        """Open an ask/tell run over ``n_robots`` robots measured from outside (a real swarm).

        ``rng`` is the only source of the algorithm's randomness, as in :meth:`run`; ``init`` the shared
        start and ``progress`` the bar over iterations as there; ``robot_ids`` names the robots (default
        0..n-1). See :mod:`hexlib.optimize.session` for the asking, telling and the rule for missing
        measurements.
        """
        if n_iterations is None:
            n_iterations = self._default_n_iterations()
        n_iterations = check_int(n_iterations, "n_iterations", low=1)
        n = check_int(n_robots, "n_robots", low=1)
        check_generator(rng)
        x0 = self._initial(init, n, rng)
        bar = _Progress(check_progress(progress), n_iterations, type(self).__name__)
        return SwarmSession(self, n, n_iterations, rng, x0, robot_ids=robot_ids, bar=bar)

    # ----------------------------------------------------------------- hooks
    def _start(self, state, x0, rng):
        """Set up the run's state; return the positions of iteration 0 (default ``x0``)."""
        return x0

    def _propose(self, state, k, rng):  # pragma: no cover
        """Return the (n, 2) physical positions to try at iteration ``k >= 1``."""
        raise NotImplementedError

    def _needs_feature(self, state, iteration):
        """Whether the evaluation of ``iteration`` must measure the sensing feature."""
        return False

    def _missing_speed(self, state, k, speed, missing):
        """The speeds the algorithm reacts to when some trials of iteration ``k`` were not measured
        (``missing``): by default slower than any trial (see :mod:`hexlib.optimize.session`)."""
        return np.where(missing, -np.inf, speed)

    def _update(self, state, k, x, ev, rng):
        """React to the evaluation ``ev`` of ``x`` at iteration ``k`` (personal bests already
        updated); return extra keyword arguments for the history row, or None."""
        return None

    def _finish(self, state):
        """Extra result fields (``groups``, ``clustering``, ``extra``) at the end of the run."""
        return {}

    # ----------------------------------------------------------------- utils
    @staticmethod
    def _evaluate(objective, x, rng, need_feature=False):
        return objective.evaluate(x[:, 0], x[:, 1], rng=rng, need_feature=need_feature)


def update_personal_best(best_speed, best_x, speed, x):
    """Keep the best (strictly faster) trial per robot; returns new arrays."""
    improved = speed > best_speed
    best_speed = np.where(improved, speed, best_speed)
    best_x = np.where(improved[:, None], x, best_x)
    return best_speed, best_x
