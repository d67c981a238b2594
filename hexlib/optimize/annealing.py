"""Simulated Annealing (paper Sec. IV-A, eq. 4), run independently on every robot.

Each robot keeps a current state ``d`` with measured speed ``v(d)``. At every step it
tries a small random move ``d' = d + step_size * N(0, I)`` (unit coordinates, then the
search space's boundary rule), measures ``v(d')`` and accepts the move if it is
faster or, otherwise, with the Metropolis probability of eq. (4)::

    P = exp((v(d') - v(d)) / T)

Proposal (``proposal``). ``"local"`` (default) is the small Gaussian move above, its size
``step_size`` fixed in advance; ``"uniform"`` is the paper's literal "random within range": a
proposal drawn uniformly over the whole search space, independent of the current state.

Temperature units: speed differences are in mm/s, so ``T`` is in mm/s; the paper's
defaults are ``T_i = 1``, ``T_f = 0.01`` and cooling factor ``0.9``.

Temperature schedule. With cooling 0.9, going from 1 to 0.01 takes ~44 coolings while
the paper runs a fixed budget of 100 trial steps. Two documented options:

* ``schedule="per_step"`` (default): ``T <- max(T_f, cooling * T)`` after every trial
  step, so step ``k >= 1`` decides at ``max(T_f, T_i * cooling**(k - 1))``: geometric
  cooling that reaches ``T_f`` at step 45 and is held there (near-greedy search for
  the rest of the budget);
* ``schedule="on_accept"``: ``T`` is cooled (same clamp) only when the robot accepts a
  move, following a literal reading of the paper's loop (which advances ``k`` only on
  acceptance); with ~20 acceptances out of 100 steps it ends near ``0.9^20 = 0.12``.

Budget. ``n_iterations`` (default ``n_steps = 100``) counts trials per robot,
iteration 0 being the measurement of the start point, so there are
``n_iterations - 1`` proposals. The history records, per step, the *proposed*
(tried) parameters and their speed, ``accepted``, the ``temperature`` used for the
decision and the chain's state after the decision (``current_*`` columns).
Iteration 0 is marked accepted (it is the initial state).

To anneal a single robot of a swarm (Fig. 9) use ``objective.subset([i])`` or pass
a one-robot swarm.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .._validation import check_choice, check_int, check_real
from .base import BaseSwarmOptimizer, check_space

__all__ = ["SimulatedAnnealing", "PROPOSALS", "acceptance_table"]

PROPOSALS = ("local", "uniform")


class SimulatedAnnealing(BaseSwarmOptimizer):
    """Metropolis annealing of each robot's actuation parameters.

    Parameters
    ----------
    t_initial : float > 0
        Starting temperature ``T_i`` (mm/s); default 1.
    t_final : float, 0 < t_final <= t_initial
        Final temperature ``T_f`` (mm/s), the floor of the schedule; default 0.01.
    cooling : float in (0, 1)
        Multiplicative cooling factor ``delta_T``; default 0.9.
    n_steps : int >= 1
        Default trial budget per robot (used when ``run`` gets no ``n_iterations``);
        default 100.
    step_size : float > 0
        Standard deviation of the proposal step in unit coordinates (fraction of each
        parameter's range); default 0.05.
    schedule : {"per_step", "on_accept"}
        When the temperature is cooled (see module docstring).
    proposal : {"local", "uniform"}
        Gaussian step around the current state, or uniform over the range (module docstring).
    space : SearchSpace, optional
    """

    _extra_columns = (
        "temperature",
        "current_frequency_hz",
        "current_duty_cycle",
        "current_speed_mm_s",
    )

    def __init__(
        self,
        t_initial=1.0,
        t_final=0.01,
        cooling=0.9,
        n_steps=100,
        step_size=0.05,
        schedule="per_step",
        space=None,
        proposal="local",
    ):
        self.t_initial = check_real(t_initial, "t_initial", low=0.0, low_open=True)
        self.t_final = check_real(t_final, "t_final", low=0.0, high=self.t_initial, low_open=True)
        self.cooling = check_real(cooling, "cooling", low=0.0, high=1.0, low_open=True, high_open=True)
        self.n_steps = check_int(n_steps, "n_steps", low=1)
        self.step_size = check_real(step_size, "step_size", low=0.0, low_open=True)
        self.schedule = check_choice(schedule, "schedule", ("per_step", "on_accept"))
        self.space = check_space(space)
        self.proposal = check_choice(proposal, "proposal", PROPOSALS)

    def _default_n_iterations(self):
        return self.n_steps

    def temperatures(self, n_iterations=None):
        """Temperature recorded at each iteration under ``schedule="per_step"``.

        Iteration 0 (start point, no decision) and step 1 both use ``t_initial``; step
        ``k >= 1`` decides at ``max(t_final, t_initial * cooling**(k - 1))``.
        """
        n = self.n_steps if n_iterations is None else check_int(n_iterations, "n_iterations", low=1)
        k = np.maximum(np.arange(n) - 1, 0)
        return np.maximum(self.t_final, self.t_initial * self.cooling**k)

    def _start(self, state, x0, rng):
        state.temp = np.full(state.n_robots, self.t_initial)
        state.n_accepted = np.zeros(state.n_robots, dtype=int)
        return x0

    def _propose(self, state, k, rng):
        space = self.space
        u = space.to_unit(state.x)
        if self.proposal == "local":
            u_try = u + np.where(space.active, self.step_size * rng.standard_normal((state.n_robots, 2)), 0.0)
        else:
            u_try = np.where(space.active, rng.random((state.n_robots, 2)), u)
        u_try, _ = space.enforce_unit(u_try)
        return space.enforce(space.from_unit(u_try))

    def _update(self, state, k, x, ev, rng):
        """Metropolis decision on the proposal ``x``; the history records the proposal."""
        v_try = ev.speed_mm_s
        if k == 0:  # the start point is the initial state, marked accepted
            state.x, state.v = x, v_try
            accept = np.ones(state.n_robots, bool)
            used_temp = state.temp
        else:
            delta = v_try - state.v
            p_accept = np.exp(np.minimum(delta, 0.0) / state.temp)
            accept = (delta > 0) | (rng.random(state.n_robots) < p_accept)
            used_temp = state.temp.copy()
            state.x = np.where(accept[:, None], x, state.x)
            state.v = np.where(accept, v_try, state.v)
            state.n_accepted += accept
            if self.schedule == "per_step":
                state.temp = np.maximum(self.t_final, state.temp * self.cooling)
            else:
                state.temp = np.where(accept, np.maximum(self.t_final, state.temp * self.cooling), state.temp)
        return {
            "accepted": accept,
            "temperature": used_temp,
            "current_frequency_hz": state.x[:, 0],
            "current_duty_cycle": state.x[:, 1],
            "current_speed_mm_s": state.v,
        }

    def _finish(self, state):
        return {
            "extra": {
                "final_params": state.x,
                "final_speed_mm_s": state.v,
                "n_accepted": state.n_accepted,
                "final_temperature": state.temp,
            },
        }


def acceptance_table(result) -> pd.DataFrame:
    """Per robot of a SimulatedAnnealing run: proposals, accepted steps, of which faster / slower than
    the state they replaced, and the last accepted step.

    Iteration 0 (the start point, recorded as accepted) is not a proposal and is not counted.
    """
    h = result.history
    if "current_speed_mm_s" not in h.columns:
        raise ValueError(f"acceptance_table needs a SimulatedAnnealing result, not {result.algorithm}")
    rows = []
    for r, g in h.sort_values(["robot", "iteration"]).groupby("robot", sort=True):
        prev = g["current_speed_mm_s"].shift(1).to_numpy()[1:]
        tried = g["speed_mm_s"].to_numpy()[1:]
        acc = g["accepted"].to_numpy(dtype=bool, na_value=False)[1:]
        its = g["iteration"].to_numpy()[1:]
        faster = acc & (tried > prev)
        rows.append({"robot": int(r), "proposals": int(acc.size), "accepted": int(acc.sum()),
                     "accepted_faster": int(faster.sum()), "accepted_slower": int((acc & ~faster).sum()),
                     "last_accepted_step": int(its[acc].max()) if acc.any() else 0})
    return pd.DataFrame(rows)
