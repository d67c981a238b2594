"""Per-robot Bayesian optimisation: the strongest single-robot baseline at equal trial budgets.

Every robot runs its own optuna study (ask/tell interface) over the search box, independently of
the others - no sharing, like SA and random search. Iteration 0 is the shared initial position
(``init``, enqueued as the study's first trial), so it starts from the same measurement as every
other optimiser; from then on each iteration asks each robot's sampler for one trial.

Sampler: ``"tpe"`` (tree-structured Parzen estimator, optuna's default; ``n_startup`` random
trials first, the shared initial one included); optuna's Gaussian-process sampler needs torch,
which this project does not install. Every sampler is seeded from the
run's generator, so the same seed gives the same trials. optuna is an optional dependency
(``pip install 'hexlib[baseline]'``; ``make venv`` installs it).
"""

from __future__ import annotations

import numpy as np

from .._validation import check_choice, check_int
from .base import BaseSwarmOptimizer, check_space

__all__ = ["BayesianSearch", "SAMPLERS"]

SAMPLERS = ("tpe",)
_NAMES = ("frequency_hz", "duty_cycle")


def _optuna():
    try:
        import optuna
    except ImportError as e:  # pragma: no cover - depends on the environment
        raise ImportError("BayesianSearch needs optuna: pip install 'hexlib[baseline]' (make venv installs it)") from e
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    return optuna


class BayesianSearch(BaseSwarmOptimizer):
    """One seeded optuna study per robot; best-so-far kept.

    Parameters
    ----------
    sampler : {"tpe"}
    n_startup : int >= 1
        Random trials (the shared initial one included) before the model is used.
    space : SearchSpace, optional
    """

    def __init__(self, sampler="tpe", n_startup=10, space=None):
        self.sampler = check_choice(sampler, "sampler", SAMPLERS)
        self.n_startup = check_int(n_startup, "n_startup", low=1)
        self.space = check_space(space)

    def _make_study(self, optuna, seed):
        sampler = optuna.samplers.TPESampler(seed=seed, n_startup_trials=self.n_startup)
        return optuna.create_study(direction="maximize", sampler=sampler)

    def _start(self, state, x0, rng):
        optuna = _optuna()
        space = self.space
        state.active = [j for j in range(2) if space.active[j]]
        state.dists = {
            _NAMES[j]: optuna.distributions.FloatDistribution(float(space.lower[j]), float(space.upper[j]))
            for j in state.active
        }
        seeds = rng.integers(0, 2**31 - 1, size=state.n_robots)
        state.studies = [self._make_study(optuna, int(s)) for s in seeds]
        for study, x in zip(state.studies, x0):
            study.enqueue_trial({_NAMES[j]: float(x[j]) for j in state.active})
        return self._ask(state)  # iteration 0 asks the enqueued initial positions

    def _propose(self, state, k, rng):
        return self._ask(state)

    def _ask(self, state):
        state.trials = [study.ask(state.dists) for study in state.studies]
        x = np.array([self.space.fixed_values for _ in range(state.n_robots)], dtype=float)
        for i, t in enumerate(state.trials):
            for j in state.active:
                x[i, j] = t.params[_NAMES[j]]
        return self.space.enforce(x)

    def _update(self, state, k, x, ev, rng):
        for study, t, vi in zip(state.studies, state.trials, ev.speed_mm_s):
            if np.isfinite(vi):
                study.tell(t, float(vi))
            else:  # a missing measurement (hexlib.optimize.session): optuna's failed trial
                study.tell(t, state=_optuna().trial.TrialState.FAIL)
