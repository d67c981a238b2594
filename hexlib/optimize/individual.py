"""Individual Algorithm (paper eq. 1): each robot follows its own finite-difference slope.

For every optimised parameter ``d`` (frequency or duty cycle) of robot ``i``::

    d_i^{k+1} = d_i^k + alpha * (v_i^k - v_i^{k-1}) / (d_i^k - d_i^{k-1}) + n_i^k,
    n_i^k ~ Uniform(-n_max, n_max)

Units. As in the paper, this algorithm works in *physical* units, and its defaults
are the paper's empirical values: frequency ``alpha = 10``, ``|n| <= 0.1`` Hz; duty
cycle ``alpha = 0.01``, ``|n| <= 0.001`` (0.1 %). ``alpha`` therefore has units of
(parameter unit)^2 / (mm/s).

Decisions taken here (not specified by the paper):

* First step: eq. (1) needs two past points. Iteration 0 measures the initial
  position; iteration 1 is a random perturbation ``d^1 = d^0 + Uniform(-s, s)`` with
  ``s = first_step`` per parameter (default 10 Hz and 0.02); eq. (1) is used from
  iteration 2 on.
* Division guard: when ``|d^k - d^{k-1}| <= min_delta`` for a parameter (it did not
  move, e.g. stuck on a clipped bound or a zero noise draw) the slope term of that
  parameter is skipped and only the noise is applied.
* ``max_step`` (default None = off, as in the paper) optionally caps the slope term
  per parameter; the paper notes the two-parameter update is unstable.
* Positions leaving the bounds follow the search space's boundary rule.
"""

from __future__ import annotations

import numpy as np

from .._validation import per_parameter
from .base import BaseSwarmOptimizer, check_space

__all__ = ["IndividualAlgorithm"]


class FiniteDifferenceOptimizer(BaseSwarmOptimizer):
    def _check_common(self, alpha, noise, min_delta, max_step, space):
        self.alpha = tuple(per_parameter(alpha, "alpha", low=0.0))
        self.noise = tuple(per_parameter(noise, "noise", low=0.0))
        self.min_delta = tuple(per_parameter(min_delta, "min_delta", low=0.0))
        ms = per_parameter(max_step, "max_step", low=0.0, low_open=True, allow_none=True)
        self.max_step = None if ms is None else tuple(ms)
        self.space = check_space(space)

    def _missing_speed(self, state, k, speed, missing):
        """A missing trial carries no slope: the robot's previous speed, on its first trial the median
        of the robots measured in the iteration (equal values, so no slope; 0 if none was measured)."""
        measured = speed[~missing]
        fill = float(np.median(measured)) if measured.size else 0.0
        prev = getattr(state, "v", None)
        if prev is not None:
            fill = np.where(np.isfinite(prev), prev, fill)
        return np.where(missing, fill, speed)

    def _slope_step(self, dv, dx):
        """alpha * dv/dx per parameter with the division guard and optional cap."""
        dv = np.asarray(dv, float)[:, None] * np.ones_like(dx)
        moved = np.abs(dx) > np.asarray(self.min_delta)
        slope = np.where(moved, dv / np.where(moved, dx, 1.0), 0.0)
        step = np.asarray(self.alpha) * slope
        if self.max_step is not None:
            cap = np.asarray(self.max_step)
            step = np.clip(step, -cap, cap)
        return step

    def _noise(self, rng, n):
        return rng.uniform(-1.0, 1.0, size=(n, 2)) * np.asarray(self.noise)

    def _move(self, x, step):
        step = np.where(self.space.active, step, 0.0)
        return self.space.enforce(x + step)


class IndividualAlgorithm(FiniteDifferenceOptimizer):
    """Per-robot finite-difference hill climbing, eq. (1) of the paper.

    Parameters
    ----------
    alpha : float, pair or mapping
        Gain per parameter (frequency_hz, duty_cycle); default (10, 0.01).
    noise : float, pair or mapping
        Half-width ``n_max`` of the uniform noise per parameter; default (0.1, 0.001).
    first_step : float, pair or mapping
        Half-width of the random first move (iteration 1); default (10.0, 0.02).
    min_delta : float, pair or mapping
        A parameter change at or below this counts as "did not change" and disables
        the slope term (division guard); default (1e-9, 1e-12).
    max_step : None, float, pair or mapping
        Optional cap on ``|alpha * slope|`` per parameter.
    space : SearchSpace, optional
        Bounds, optimised parameters and boundary rule (default: full 2-D space).
    """

    def __init__(
        self,
        alpha=(10.0, 0.01),
        noise=(0.1, 0.001),
        first_step=(10.0, 0.02),
        min_delta=(1e-9, 1e-12),
        max_step=None,
        space=None,
    ):
        self._check_common(alpha, noise, min_delta, max_step, space)
        self.first_step = tuple(per_parameter(first_step, "first_step", low=0.0))

    def _start(self, state, x0, rng):
        state.x = state.v = state.x_prev = state.v_prev = None
        return x0

    def _update(self, state, k, x, ev, rng):
        state.x_prev, state.v_prev, state.x, state.v = state.x, state.v, x, ev.speed_mm_s

    def _propose(self, state, k, rng):
        if k == 1:
            step = rng.uniform(-1.0, 1.0, size=(state.n_robots, 2)) * np.asarray(self.first_step)
        else:
            step = self._slope_step(state.v - state.v_prev, state.x - state.x_prev) + self._noise(rng, state.n_robots)
        return self._move(state.x, step)
