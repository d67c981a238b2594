"""Clustered Particle Swarm Optimisation (paper eqs. 6-7).

At the first iteration the robots are grouped by hierarchical clustering on their
normalised measured speed and one normalised on-board sensing feature (distance of
eq. 6, see :mod:`hexlib.optimize.clustering`), with at most ``max_group`` robots per
group. The PSO update of :mod:`hexlib.optimize.pso` then gains a group term (eq. 7,
same reading: attraction towards the *parameters* of the group's best speed)::

    vel_i <- w_inertia vel_i + w_swarm r1 (g - x_i) + w_self r2 (p_i - x_i)
             + w_group r3 (b_G(i) - x_i)

where ``b_G(i)`` is the personal-best position of the fastest member (by personal
best speed) of robot ``i``'s group; ``r3`` is drawn like ``r1, r2`` (per robot, per
dimension, unit coordinates).

CPSO is PSO with another neighbourhood: :class:`ClusteredParticleSwarm` is
:class:`~hexlib.optimize.pso.ParticleSwarm` whose run uses the clustered-group topology
(:class:`~hexlib.optimize.topology.ClusteredGroups`, where the groups are formed and the group
term is made) instead of the global best; this class holds the configuration and gives the run
its sensing feature.

Re-clustering (the paper's future-work variant): with ``recluster_every = k`` the
swarm is clustered again on the measurements of every iteration that is a multiple
of ``k``; personal bests are kept, group bests are recomputed from the new members.

Controls (``grouping``). ``"cluster"`` (default) groups as above. ``"random"`` keeps the group
sizes of that clustering but assigns robots to the groups by a random permutation (does the
*grouping* matter, or only that there are groups?). ``"swarm"`` puts every robot in one group, so
the group term points at the swarm best: PSO with the same total attraction as CPSO (does the
gain come from the extra attraction?).

Sensing feature. With a :class:`~hexlib.optimize.objective.SwarmObjective` the
objective's own feature is used. When ``run`` receives plain ``hexlib`` robots they
are wrapped with ``feature`` (default: the project's feature,
:func:`hexlib.sensing.chosen_feature`: the average foot height of one leg relative to
the body at one drive phase over the measured cycles). The feature is only requested
at clustering iterations.

Defaults are Table I: ``w_swarm = 0.4``, ``w_self = 0.2``, ``w_inertia = 0.1``,
``w_sp = 1``, ``w_ss = 1``, ``w_group = 0.8``, ``max_group = 10``.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .._validation import check_choice, check_int, check_real
from .clustering import LINKAGES, METHODS, NORMALIZATIONS
from .objective import SwarmObjective, as_objective
from .pso import ParticleSwarm
from .topology import GROUPINGS, ClusteredGroups

__all__ = ["ClusteredParticleSwarm", "GROUPINGS", "cluster_table"]


class ClusteredParticleSwarm(ParticleSwarm):
    """PSO with an extra attraction to the best parameters of each robot's cluster.

    Parameters
    ----------
    w_swarm, w_self, w_inertia, v_max, space
        As for :class:`~hexlib.optimize.pso.ParticleSwarm`.
    w_group : float >= 0
        Weight of the group-best attraction (``w_g``, Table I: 0.8).
    w_sp, w_ss : float >= 0
        Weights of normalised speed and sensing feature in eq. (6).
    max_group : int >= 1
        Maximum robots per group (Table I: 10).
    recluster_every : int >= 1 or None
        Re-cluster every this many iterations; None = only at iteration 0 (paper).
    grouping : {"cluster", "random", "swarm"}
        The paper's clustering, or one of the two controls (module docstring).
    linkage, n_clusters, distance_threshold, normalize, pack
        Passed to :func:`~hexlib.optimize.clustering.cluster_with_max_group`.
    cluster_method : {"tree_split", "join"}
        Its ``method``: the cut-and-split of the clustering tree, or the literal joining of closest pairs.
    rand : {"per_dimension", "scalar"}
        As for :class:`~hexlib.optimize.pso.ParticleSwarm` (also for the group term's ``r3``).
    feature : None, FootPhaseFeature or callable
        Feature used when ``run`` wraps plain robots (None: :func:`hexlib.sensing.chosen_feature`).
        Must be None when the swarm is already a SwarmObjective (configure the
        feature on the objective instead).
    """

    def __init__(
        self,
        w_swarm=0.4,
        w_self=0.2,
        w_inertia=0.1,
        w_group=0.8,
        w_sp=1.0,
        w_ss=1.0,
        max_group=10,
        recluster_every=None,
        linkage="ward",
        n_clusters="auto",
        distance_threshold=None,
        normalize="minmax",
        feature=None,
        v_max=None,
        space=None,
        grouping="cluster",
        cluster_method="tree_split",
        pack=True,
        rand="per_dimension",
    ):
        super().__init__(w_swarm=w_swarm, w_self=w_self, w_inertia=w_inertia, v_max=v_max, space=space, rand=rand)
        self.grouping = check_choice(grouping, "grouping", GROUPINGS)
        self.cluster_method = check_choice(cluster_method, "cluster_method", METHODS)
        if not isinstance(pack, (bool, np.bool_)):
            raise ValueError(f"pack must be True or False; got {pack!r}")
        self.pack = bool(pack)
        self.w_group = check_real(w_group, "w_group", low=0.0)
        self.w_sp = check_real(w_sp, "w_sp", low=0.0)
        self.w_ss = check_real(w_ss, "w_ss", low=0.0)
        if self.w_sp == 0 and self.w_ss == 0:
            raise ValueError("w_sp and w_ss must not both be 0 (eq. 6 distance would vanish)")
        self.max_group = check_int(max_group, "max_group", low=1)
        self.recluster_every = None if recluster_every is None else check_int(recluster_every, "recluster_every", low=1)
        self.linkage = check_choice(linkage, "linkage", LINKAGES)
        if n_clusters not in (None, "auto"):
            n_clusters = check_int(n_clusters, "n_clusters", low=1)
        self.n_clusters = n_clusters
        if distance_threshold is not None:
            distance_threshold = check_real(distance_threshold, "distance_threshold", low=0.0)
            if n_clusters not in (None, "auto"):
                raise ValueError("give either n_clusters or distance_threshold, not both")
        self.distance_threshold = distance_threshold
        self.normalize = check_choice(normalize, "normalize", NORMALIZATIONS)
        if feature is not None and not callable(feature):
            raise ValueError(f"feature must be None, a hexlib.sensing.FootPhaseFeature or a callable; got {feature!r}")
        self.feature = feature

    def _prepare_objective(self, swarm):
        if isinstance(swarm, SwarmObjective):
            if self.feature is not None:
                raise ValueError(
                    "feature is only used when run() wraps robots; set it on the SwarmObjective instead"
                )
            objective = swarm
        else:
            from ..sensing import chosen_feature

            objective = as_objective(swarm, feature=chosen_feature() if self.feature is None else self.feature)
        if not objective.has_feature:
            raise ValueError(
                f"ClusteredParticleSwarm needs a sensing feature but {type(objective).__name__} has none"
            )
        return objective

    def _topology(self):
        """The clustered-group neighbourhood of a run (:class:`~hexlib.optimize.topology.ClusteredGroups`)."""
        return ClusteredGroups(
            self.w_swarm,
            self.w_self,
            self.w_group,
            grouping=self.grouping,
            recluster_every=self.recluster_every,
            w_speed=self.w_sp,
            w_sensing=self.w_ss,
            max_group=self.max_group,
            linkage=self.linkage,
            n_clusters=self.n_clusters,
            distance_threshold=self.distance_threshold,
            normalize=self.normalize,
            method=self.cluster_method,
            pack=self.pack,
        )


def cluster_table(result, iteration=None) -> pd.DataFrame:
    """The clustering of a ClusteredParticleSwarm run at one iteration (default: the first) as robot,
    group, group_size, speed_mm_s, feature (raw value of the sensing feature) and the normalised inputs."""
    df = result.clustering_
    if df is None:
        raise ValueError(f"no clustering recorded (only ClusteredParticleSwarm results have one, not {result.algorithm})")
    it = df["iteration"].min() if iteration is None else iteration
    d = df[df["iteration"] == it].sort_values("robot").reset_index(drop=True)
    if d.empty:
        raise ValueError(f"no clustering at iteration {it}")
    size = d.groupby("group")["robot"].transform("size")
    out = d[["robot", "group"]].copy()
    out["group_size"] = size.to_numpy()
    rest = [c for c in d.columns if c not in ("iteration", "robot", "group")]
    return pd.concat([out, d[rest]], axis=1)
