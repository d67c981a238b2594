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
from .clustering import LINKAGES, METHODS, NORMALIZATIONS, cluster_with_max_group
from .objective import SwarmObjective, as_objective
from .pso import ParticleSwarm

__all__ = ["ClusteredParticleSwarm", "GROUPINGS", "cluster_table"]

GROUPINGS = ("cluster", "random", "swarm")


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

    # hooks ------------------------------------------------------------------
    def _start(self, state, x0, rng):
        state.labels = None
        state.clusterings = []
        return super()._start(state, x0, rng)

    def _is_cluster_iteration(self, iteration):
        if iteration == 0:
            return True
        return self.recluster_every is not None and iteration % self.recluster_every == 0

    def _needs_feature(self, iteration):
        return self._is_cluster_iteration(iteration)

    def _after_evaluation(self, state, iteration, ev, best_v, best_u):
        if self._is_cluster_iteration(iteration):
            speed, feature = _impute_missing(ev.speed_mm_s, ev.feature)
            details = cluster_with_max_group(
                (speed, feature),
                w_speed=self.w_sp,
                w_sensing=self.w_ss,
                max_group=self.max_group,
                linkage=self.linkage,
                n_clusters=self.n_clusters,
                distance_threshold=self.distance_threshold,
                normalize=self.normalize,
                method=self.cluster_method,
                pack=self.pack,
                return_details=True,
            )
            if self.grouping == "cluster":
                state.labels = details.labels
            elif self.grouping == "random":  # same group sizes, members by a random permutation
                state.labels = details.labels[state.rng.permutation(details.labels.shape[0])]
            else:
                state.labels = np.zeros(details.labels.shape[0], dtype=np.int64)
            feat = np.asarray(feature, dtype=float)
            feat = feat[:, None] if feat.ndim == 1 else feat
            n = ev.speed_mm_s.shape[0]
            rec = {
                "iteration": np.full(n, iteration, dtype=np.int64),
                "robot": np.arange(n, dtype=np.int64),
                "speed_mm_s": speed,
            }
            for j in range(feat.shape[1]):
                suffix = "" if feat.shape[1] == 1 else f"_{j}"
                rec[f"feature{suffix}"] = feat[:, j]
            rec["speed_norm"] = details.normalized[:, 0]
            for j in range(feat.shape[1]):
                suffix = "" if feat.shape[1] == 1 else f"_{j}"
                rec[f"feature_norm{suffix}"] = details.normalized[:, 1 + j]
            rec["group"] = state.labels
            state.clusterings.append(pd.DataFrame(rec))
        return state.labels

    def _extra_attraction(self, state, rng, u, best_v, best_u):
        labels = state.labels
        leader = np.empty(labels.shape[0], dtype=np.int64)
        for gid in np.unique(labels):
            members = np.flatnonzero(labels == gid)
            leader[members] = members[int(np.argmax(best_v[members]))]
        r3 = self._random_factor(rng, u.shape[0])
        return self.w_group * r3 * (best_u[leader] - u)

    def _finish(self, state):
        return {
            "groups": state.labels.copy(),
            "clustering": pd.concat(state.clusterings, ignore_index=True),
        }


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


def _impute_missing(speed, feature):
    """A robot without a measured speed or feature clusters at the median of the measured robots
    (hexlib.optimize.session); measured values pass unchanged (the same arrays when none is missing)."""
    speed = np.asarray(speed, dtype=float)
    feature = None if feature is None else np.asarray(feature, dtype=float)
    bad = ~np.isfinite(speed)
    if feature is not None:
        fbad = ~np.isfinite(feature) if feature.ndim == 1 else ~np.isfinite(feature).all(axis=1)
        bad = bad | fbad
    if not bad.any():
        return speed, feature
    if bad.all():
        raise ValueError("no robot of this clustering iteration was measured (speed and feature): nothing to cluster on")
    speed = np.where(bad, np.median(speed[~bad]), speed)
    if feature is not None:
        med = np.median(feature[~bad], axis=0)
        feature = np.where(bad if feature.ndim == 1 else bad[:, None], med, feature)
    return speed, feature
