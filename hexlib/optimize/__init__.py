"""Optimizers of robot actuation parameters over heterogeneous swarms.

Every particle is a different robot with its own speed function. One run loop
(:class:`~hexlib.optimize.base.BaseSwarmOptimizer`) evaluates, keeps the personal bests,
records the history and advances the progress bar; each algorithm only supplies its
hooks (one iteration = one trial per robot):

* :class:`IndividualAlgorithm` - eq. (1), per-robot finite differences;
* :class:`PopulationAlgorithm` - eq. (2), finite differences against the swarm mean;
* :class:`SimulatedAnnealing` - Sec. IV-A / eq. (4), Metropolis acceptance per robot;
* :class:`ParticleSwarm` - eq. (5), Table I weights;
* :class:`ClusteredParticleSwarm` - eqs. (6)-(7), hierarchical groups of at most
  ``max_group`` robots plus a group-best attraction;
* :class:`RandomSearch` - uniform random trials, the floor of the studies (not in the paper).

PSO and CPSO share one velocity update and differ only in their neighbourhood, an object of
:mod:`hexlib.optimize.topology` (global best, clustered groups).

All return a :class:`SwarmOptimizationResult`. The simulator is only imported when a
:class:`RobotSwarmObjective` is evaluated.
"""

from .annealing import SimulatedAnnealing
from .bayes import BayesianSearch
from .clustering import canonical_labels, cluster_with_max_group, weighted_coordinates
from .cpso import ClusteredParticleSwarm
from .individual import IndividualAlgorithm
from .objective import Evaluation, RobotSwarmObjective, SwarmObjective, as_objective
from .population import PopulationAlgorithm
from .pso import ParticleSwarm
from .random_search import RandomSearch
from .result import HISTORY_COLUMNS, SwarmOptimizationResult
from .space import SearchSpace, initial_positions
from .synthetic import BumpSwarm, Sphere, TwoFamilySwarm

__all__ = [
    "BayesianSearch",
    "BumpSwarm",
    "ClusteredParticleSwarm",
    "Evaluation",
    "HISTORY_COLUMNS",
    "IndividualAlgorithm",
    "ParticleSwarm",
    "PopulationAlgorithm",
    "RandomSearch",
    "RobotSwarmObjective",
    "SearchSpace",
    "SimulatedAnnealing",
    "Sphere",
    "SwarmObjective",
    "SwarmOptimizationResult",
    "TwoFamilySwarm",
    "as_objective",
    "canonical_labels",
    "cluster_with_max_group",
    "initial_positions",
    "weighted_coordinates",
]
