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

Neighbourhood. Whom a robot is attracted to is the swarm's topology
(:mod:`hexlib.optimize.topology`), one object per run made by :meth:`ParticleSwarm._topology`;
this class owns the rest of the update (inertia, the random factors, ``v_max``, the boundary).
PSO's topology is :class:`~hexlib.optimize.topology.GlobalBest` (the two terms above); CPSO
(:mod:`hexlib.optimize.cpso`) is this optimiser with the clustered-group topology, which adds
the group term of eq. (7).

Defaults are Table I: ``w_swarm = 0.4``, ``w_self = 0.2``, ``w_inertia = 0.1``.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_choice, check_real
from .base import BaseSwarmOptimizer, check_space
from .topology import GlobalBest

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

    def _topology(self):
        """The neighbourhood of a run (:mod:`hexlib.optimize.topology`); PSO's is the global best."""
        return GlobalBest(self.w_swarm, self.w_self)

    # run-loop hooks -----------------------------------------------------------
    def _start(self, state, x0, rng):
        state.topology = self._topology()  # one per run: it holds the run's groups (CPSO)
        state.u = self.space.to_unit(x0)  # positions and velocities in unit coordinates
        state.vel = np.zeros_like(state.u)
        return x0

    def _needs_feature(self, state, iteration):
        return state.topology.needs_feature(iteration)

    def _propose(self, state, k, rng):
        space = self.space
        u = state.u
        vel = self.w_inertia * state.vel
        # one random factor per term, drawn in the order of the terms (eq. 5: r1, r2; eq. 7: r3)
        for weight, target in state.topology.attractors(state.best_speed, state.best_u):
            vel = vel + weight * self._random_factor(rng, state.n_robots) * (target - u)
        if self.v_max is not None:
            vel = np.clip(vel, -self.v_max, self.v_max)
        vel = np.where(space.active, vel, 0.0)
        state.u, state.vel = space.enforce_unit(u + vel, vel)
        return space.enforce(space.from_unit(state.u))

    def _update(self, state, k, x, ev, rng):
        if k == 0:
            state.best_u = state.u.copy()
        else:
            state.best_u = np.where(state.improved[:, None], state.u, state.best_u)
        return {"group": state.topology.update(k, ev, rng)}

    def _finish(self, state):
        return state.topology.result_fields()
