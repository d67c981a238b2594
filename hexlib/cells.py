"""One experiment cell: draw a swarm, give it a shared start, run one optimiser on it.

Every study, calibration run and claim runs its optimisers through :func:`run_cell`; what differs
between them is only where the robots come from (tabulated atlas robots, fresh simulated robots,
noisy or not) and what is summarised afterwards, which they hand in as a *swarm maker* and read
off the returned :class:`CellRun`.

Random streams. The cell's generator is split once, ``swarm, start, run = rng.spawn(3)``, in that
order for every configuration: the swarm maker draws from ``swarm``, the initial positions come
from ``start`` and the optimiser (with the observation noise) draws from ``run``. Two cells given
the same seed therefore optimise the same robots from the same start whatever their optimiser
(paired comparisons).

Optimisers. :data:`OPTIMIZERS` names every algorithm; :func:`make_optimizer` builds one from a
flat configuration by reading exactly the parameters the optimiser's constructor declares, under
their own names, so a configuration is validated once, by the optimiser itself.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ._validation import check_choice, check_generator, check_int
from .optimize import (
    BayesianSearch,
    ClusteredParticleSwarm,
    IndividualAlgorithm,
    ParticleSwarm,
    PopulationAlgorithm,
    RandomSearch,
    SimulatedAnnealing,
    initial_positions,
)
from .optimize.base import BaseSwarmOptimizer
from .optimize.objective import SwarmObjective
from .optimize.result import SwarmOptimizationResult

__all__ = ["OPTIMIZERS", "ALGORITHMS", "CellRun", "CellStreams", "cell_streams", "make_optimizer", "run_cell"]

#: algorithm name -> optimiser class (the names of the study tables and of ``data/claims.toml``)
OPTIMIZERS: dict[str, type[BaseSwarmOptimizer]] = {
    "pso": ParticleSwarm,
    "cpso": ClusteredParticleSwarm,
    "sa": SimulatedAnnealing,
    "random": RandomSearch,
    "individual": IndividualAlgorithm,
    "population": PopulationAlgorithm,
    "bayes": BayesianSearch,
}
ALGORITHMS = tuple(OPTIMIZERS)


def make_optimizer(algorithm: str, config: dict | None = None, **params) -> BaseSwarmOptimizer:
    """The optimiser ``algorithm``, configured from ``config`` and ``params``.

    ``config`` is a flat configuration shared by several algorithms (a study table row): only the keys
    the optimiser declares are read from it, the others belong to other optimisers or to the cell.
    ``params`` are for this optimiser alone, and a name it does not declare is an error. The
    optimiser's constructor validates every value.
    """
    cls = OPTIMIZERS[check_choice(algorithm, "algorithm", ALGORITHMS)]
    names = cls._param_names()
    unknown = sorted(set(params) - set(names))
    if unknown:
        raise ValueError(f"{cls.__name__} has no parameter(s) {unknown}; its parameters are {names}")
    kwargs = {k: v for k, v in (config or {}).items() if k in names}
    kwargs.update(params)
    return cls(**kwargs)


@dataclass(frozen=True)
class CellStreams:
    """The three independent streams of a cell, in spawn order."""

    swarm: np.random.Generator
    start: np.random.Generator
    run: np.random.Generator


def cell_streams(rng: np.random.Generator) -> CellStreams:
    """Split a cell's generator into its swarm, start and run streams (always in this order)."""
    check_generator(rng)
    return CellStreams(*rng.spawn(3))


@dataclass(frozen=True)
class CellRun:
    """What one cell ran: the optimiser's result (its ``initial_positions()`` is the shared start), the
    swarm maker's robots (whatever it returned as their identity: pool indices or Robot objects) and
    the objective."""

    result: SwarmOptimizationResult
    robots: object
    objective: SwarmObjective


#: a swarm maker takes the cell's swarm stream and returns (robots, objective)
SwarmMaker = Callable[[np.random.Generator], "tuple[object, SwarmObjective]"]


def run_cell(make_swarm: SwarmMaker, optimizer: BaseSwarmOptimizer, n_iterations: int,
             rng: np.random.Generator) -> CellRun:
    """One optimiser run of ``n_iterations`` trials per robot on the swarm ``make_swarm`` draws.

    ``make_swarm(swarm_rng)`` returns ``(robots, objective)``; the start is drawn uniformly in the
    optimiser's search space from the start stream (module docstring).
    """
    if not isinstance(optimizer, BaseSwarmOptimizer):
        raise ValueError(f"optimizer must be a hexlib optimiser (see hexlib.cells.make_optimizer); "
                         f"got {type(optimizer).__name__}")
    n_iterations = check_int(n_iterations, "n_iterations", low=1)
    streams = cell_streams(rng)
    robots, objective = make_swarm(streams.swarm)
    init = initial_positions(optimizer.space, objective.n_robots, streams.start)
    res = optimizer.run(objective, n_iterations, rng=streams.run, init=init, progress=False)
    return CellRun(res, robots, objective)
