"""Population Algorithm (paper eq. 2): each robot moves on the slope towards the swarm average.

For every optimised parameter ``d`` of robot ``i`` at iteration ``k``, with
``dbar^k`` and ``vbar^k`` the swarm means of that parameter and of the speed::

    d_i^{k+1} = d_i^k + alpha * (vbar^k - v_i^k) / (dbar^k - d_i^k) + n_i^k,
    n_i^k ~ Uniform(-n_max, n_max)

The slope between a robot and the swarm centroid plays the role of eq. (1)'s
finite difference, so no previous point is needed: the update starts at iteration 1
from the measurements of iteration 0.

Units and defaults are those of :mod:`hexlib.optimize.individual` (physical units,
frequency ``alpha = 10``, ``|n| <= 0.1`` Hz; duty ``alpha = 0.01``, ``|n| <= 0.001``).
Division guard: when ``|dbar^k - d_i^k| <= min_delta`` (robot at the swarm mean, and
always for a single-robot swarm) the slope term is skipped and only noise is applied.
"""

from __future__ import annotations

from .individual import FiniteDifferenceOptimizer

__all__ = ["PopulationAlgorithm"]


class PopulationAlgorithm(FiniteDifferenceOptimizer):
    """Swarm-average-driven finite-difference update, eq. (2) of the paper.

    Parameters
    ----------
    alpha, noise, min_delta, max_step, space
        As for :class:`~hexlib.optimize.individual.IndividualAlgorithm`.
    """

    def __init__(
        self,
        alpha=(10.0, 0.01),
        noise=(0.1, 0.001),
        min_delta=(1e-9, 1e-12),
        max_step=None,
        space=None,
    ):
        self._check_common(alpha, noise, min_delta, max_step, space)

    def _update(self, state, k, x, ev, rng):
        state.x, state.v = x, ev.speed_mm_s

    def _propose(self, state, k, rng):
        x, v = state.x, state.v
        dbar = x.mean(axis=0)
        vbar = v.mean()
        step = self._slope_step(vbar - v, dbar[None, :] - x) + self._noise(rng, state.n_robots)
        return self._move(x, step)
