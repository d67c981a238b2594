"""Particle Swarm Optimisation (paper eq. 5) over a heterogeneous swarm.

Each particle is a different robot with its own speed function; the swarm shares
only the *parameters* at which good speeds were measured.

Reading of eq. (5). The paper writes the attraction terms with speeds
(``v_sw - v_i^k`` and ``v_i - v_i^k``). They are implemented in the standard PSO
meaning: the particle is attracted towards the *parameters* where the swarm's best
speed so far (global best ``g``) and the robot's own best speed so far (personal best
``p_i``) were measured::

    vel_i <- w_inertia * vel_i + w_swarm * r1 * (g - x_i) + w_self * r2 * (p_i - x_i)
    x_i   <- x_i + vel_i

Choices made here:

* Coordinates: positions and velocities live in the unit coordinates of the search
  space (each parameter scaled to [0, 1]) so one set of weights fits both
  frequency (Hz) and duty cycle.
* ``r1``, ``r2`` are independent Uniform[0, 1) draws per robot *and* per dimension,
  redrawn every iteration (``rand="per_dimension"``, default); the paper's ``rand(1)`` read
  as one scalar per robot and term, shared by both dimensions, is ``rand="scalar"``.
* Initial velocities are zero; optional ``v_max`` clamps each velocity component.
* Bests are "best ever measured" (strict improvement replaces); ties in the global
  best go to the lowest robot index.
* Positions leaving the box follow the search space's boundary rule (reflect flips
  the velocity component, clip zeroes it).

Defaults are Table I: ``w_swarm = 0.4``, ``w_self = 0.2``, ``w_inertia = 0.1``.
"""

from __future__ import annotations

import numpy as np

from ._validation import check_choice, check_real
from .base import BaseSwarmOptimizer, check_space

__all__ = ["ParticleSwarm", "RAND_MODES"]

RAND_MODES = ("per_dimension", "scalar")


class ParticleSwarm(BaseSwarmOptimizer):
    """Standard PSO with global and personal bests (Table I defaults).

    Parameters
    ----------
    w_swarm : float >= 0
        Weight of the attraction to the swarm's best parameters (``w_sw``).
    w_self : float >= 0
        Weight of the attraction to the robot's own best parameters (``w_sg``).
    w_inertia : float >= 0
        Weight of the previous velocity (``w_v``).
    v_max : float > 0 or None
        Optional clamp of each velocity component (unit coordinates).
    rand : {"per_dimension", "scalar"}
        Random factors drawn per robot and dimension (default) or one per robot and term.
    space : SearchSpace, optional
    """

    def __init__(self, w_swarm=0.4, w_self=0.2, w_inertia=0.1, v_max=None, space=None, rand="per_dimension"):
        self.w_swarm = check_real(w_swarm, "w_swarm", low=0.0)
        self.w_self = check_real(w_self, "w_self", low=0.0)
        self.w_inertia = check_real(w_inertia, "w_inertia", low=0.0)
        self.v_max = None if v_max is None else check_real(v_max, "v_max", low=0.0, low_open=True)
        self.space = check_space(space)
        self.rand = check_choice(rand, "rand", RAND_MODES)

    def _random_factor(self, rng, n):
        """r in eq. (5): (n, 2) per-dimension draws or (n, 1) scalars broadcast over both dimensions."""
        return rng.random((n, 2) if self.rand == "per_dimension" else (n, 1))

    # hooks for CPSO (per-run state lives in the ``state`` dict) -------------
    def _needs_feature(self, iteration):
        return False

    def _after_evaluation(self, state, iteration, ev, best_v, best_u):
        """Called after each evaluation; returns the group labels or None."""
        return None

    def _extra_attraction(self, state, rng, u, best_v, best_u):
        return 0.0

    def _finish(self, state):
        return {}

    # -----------------------------------------------------------------------
    def _run(self, objective, n_iterations, rng, x0, history, bar):
        space = self.space
        n = objective.n_robots
        active = space.active
        state = {"rng": rng}  # CPSO's random-groups control draws its permutation from the run stream
        x = x0
        u = space.to_unit(x)
        vel = np.zeros_like(u)
        ev = self._evaluate(objective, x, rng, need_feature=self._needs_feature(0))
        speed = ev.speed_mm_s
        best_v, best_u, best_x = speed.copy(), u.copy(), x.copy()
        groups = self._after_evaluation(state, 0, ev, best_v, best_u)
        history.record(0, x, speed, best_v, best_x, group=groups)
        bar.update()
        for k in range(1, n_iterations):
            g = best_u[int(np.argmax(best_v))]
            r1 = self._random_factor(rng, n)
            r2 = self._random_factor(rng, n)
            vel = (
                self.w_inertia * vel
                + self.w_swarm * r1 * (g[None, :] - u)
                + self.w_self * r2 * (best_u - u)
                + self._extra_attraction(state, rng, u, best_v, best_u)
            )
            if self.v_max is not None:
                vel = np.clip(vel, -self.v_max, self.v_max)
            vel = np.where(active, vel, 0.0)
            u, vel = space.enforce_unit(u + vel, vel)
            x = space.enforce(space.from_unit(u))
            ev = self._evaluate(objective, x, rng, need_feature=self._needs_feature(k))
            speed = ev.speed_mm_s
            improved = speed > best_v
            best_v = np.where(improved, speed, best_v)
            best_u = np.where(improved[:, None], u, best_u)
            best_x = np.where(improved[:, None], x, best_x)
            groups = self._after_evaluation(state, k, ev, best_v, best_u)
            history.record(k, x, speed, best_v, best_x, group=groups)
            bar.update()
        out = {"best_params": best_x, "best_speed": best_v}
        out.update(self._finish(state))
        return out
