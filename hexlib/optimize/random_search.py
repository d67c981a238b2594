"""Random search: the honest floor of the studies (no model, no communication, no memory of where
good parameters lie).

Every iteration each robot tries parameters drawn uniformly from the search box, independently of
everything it measured before; it keeps the best trial as its personal best (what it would deploy).
Iteration 0 is the shared initial position (``init``) like the other optimisers, so at equal trial
budgets random search and PSO start from the same measurements.
"""

from __future__ import annotations

from .base import BaseSwarmOptimizer, check_space, update_personal_best

__all__ = ["RandomSearch"]


class RandomSearch(BaseSwarmOptimizer):
    """Uniform random trials per robot, best-so-far kept.

    Parameters
    ----------
    space : SearchSpace, optional
        Box the trials are drawn from (default: the optimisers' default box).
    """

    def __init__(self, space=None):
        self.space = check_space(space)

    def _run(self, objective, n_iterations, rng, x0, history, bar):
        n = objective.n_robots
        x = x0
        v = self._evaluate(objective, x, rng).speed_mm_s
        best_v, best_x = v.copy(), x.copy()
        history.record(0, x, v, best_v, best_x)
        bar.update()
        for k in range(1, n_iterations):
            x = self.space.sample(n, rng)
            v = self._evaluate(objective, x, rng).speed_mm_s
            best_v, best_x = update_personal_best(best_v, best_x, v, x)
            history.record(k, x, v, best_v, best_x)
            bar.update()
        return {"best_params": best_x, "best_speed": best_v}
