"""Random search: the honest floor of the studies (no model, no communication, no memory of where
good parameters lie).

Every iteration each robot tries parameters drawn uniformly from the search box, independently of
everything it measured before; it keeps the best trial as its personal best (what it would deploy).
Iteration 0 is the shared initial position (``init``) like the other optimisers, so at equal trial
budgets random search and PSO start from the same measurements.
"""

from __future__ import annotations

from .base import BaseSwarmOptimizer, check_space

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

    def _propose(self, state, k, rng):
        return self.space.sample(state.n_robots, rng)
