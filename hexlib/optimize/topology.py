"""Neighbourhoods of the particle swarms: where each robot is pulled to (the topologies of pyswarms).

PSO and CPSO share one velocity update (:mod:`hexlib.optimize.pso`, paper eqs. 5 and 7)::

    vel_i <- w_inertia vel_i + sum_t w_t r_t (a_t,i - x_i)

The optimiser owns the inertia, the random factors ``r_t`` (one per term, drawn in the order of
the terms), the velocity clamp and the boundary rule. The *topology* decides the terms: which
position ``a_t,i`` each robot is pulled towards, with which weight ``w_t``. The two algorithms
differ only there:

* :class:`GlobalBest` (PSO, eq. 5): the swarm's best and the robot's own best;
* :class:`ClusteredGroups` (CPSO, eqs. 6-7): the same two, then the best of the robot's group, the
  groups coming from hierarchical clustering on speed and sensing feature with at most
  ``max_group`` robots (:mod:`hexlib.optimize.clustering`), formed at iteration 0 and, with
  ``recluster_every``, again at every multiple of it.

Why the robot's own best is one of the topology's terms: eq. (7) adds the group term after the
personal one and a floating-point sum depends on its order, so the topology lists the terms in the
order of the equations, and a run is the equations as written (bit for bit the runs of the code
before the topology was a separate object).

Interface. The optimiser makes one topology per run when the run starts (its state, the groups,
lives there) and calls

* ``needs_feature(iteration)``: whether that iteration's trials must report the sensing feature;
* ``update(iteration, ev, rng)`` after each evaluation (personal bests updated; the speeds are the
  algorithm's reaction values, -inf for a missing trial): the group labels of the history, or None;
* ``attractors(best_speed, best_u)``: the terms, a list of ``(weight, targets)`` with ``targets``
  broadcastable to (n, 2) unit coordinates;
* ``result_fields()`` at the end: extra fields of the result (CPSO: ``groups``, ``clustering``).

Targets are personal bests (``best_u``, unit coordinates) chosen by personal best speed
(``best_speed``); ties go to the lowest robot index.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from .clustering import cluster_with_max_group

__all__ = ["GlobalBest", "ClusteredGroups", "GROUPINGS"]

#: how CPSO forms its groups (:class:`ClusteredGroups`)
GROUPINGS = ("cluster", "random", "swarm")


class GlobalBest:
    """PSO's topology (eq. 5): every robot sees the whole swarm.

    Terms: ``w_swarm`` towards the personal best of the fastest robot (the swarm's best, ``g``),
    then ``w_self`` towards the robot's own personal best (``p_i``). No groups, no feature.
    """

    def __init__(self, w_swarm, w_self):
        self.w_swarm = w_swarm
        self.w_self = w_self

    def needs_feature(self, iteration) -> bool:
        return False

    def update(self, iteration, ev, rng):
        return None

    def attractors(self, best_speed, best_u) -> list:
        g = best_u[int(np.argmax(best_speed))]
        return [(self.w_swarm, g[None, :]), (self.w_self, best_u)]

    def result_fields(self) -> dict:
        return {}


class ClusteredGroups(GlobalBest):
    """CPSO's topology (eqs. 6-7): the swarm, the robot itself, and the robot's group.

    Terms: those of :class:`GlobalBest`, then ``w_group`` towards the personal best of the fastest
    member (by personal best speed) of the robot's group, ``b_G(i)``.

    Groups are formed on the measurements of iteration 0 and, with ``recluster_every = k``, again
    at every multiple of ``k`` (personal bests are kept; the group bests follow the new members).
    A robot without a measured speed or feature is clustered at the median of the measured robots.
    ``grouping``: ``"cluster"`` (the paper), ``"random"`` (the clustering's group sizes, members by
    a random permutation drawn from the run's generator) or ``"swarm"`` (one group of everyone: the
    group term points at the swarm's best). ``clustering`` are the keyword arguments of
    :func:`~hexlib.optimize.clustering.cluster_with_max_group` (weights, ``max_group``, linkage,
    cut, normalisation, method, packing).

    Every clustering is recorded (iteration, robot, speed, feature, normalised inputs, group) and
    returned by :meth:`result_fields` as the result's ``clustering_``, the last labels as ``groups_``.
    """

    def __init__(self, w_swarm, w_self, w_group, *, grouping="cluster", recluster_every=None, **clustering):
        super().__init__(w_swarm, w_self)
        self.w_group = w_group
        self.grouping = grouping
        self.recluster_every = recluster_every
        self.clustering = clustering
        self.labels = None
        self.records = []

    def is_cluster_iteration(self, iteration) -> bool:
        if iteration == 0:
            return True
        return self.recluster_every is not None and iteration % self.recluster_every == 0

    def needs_feature(self, iteration) -> bool:
        return self.is_cluster_iteration(iteration)

    def update(self, iteration, ev, rng):
        if self.is_cluster_iteration(iteration):
            speed, feature = _impute_missing(ev.speed_mm_s, ev.feature)
            details = cluster_with_max_group((speed, feature), return_details=True, **self.clustering)
            if self.grouping == "cluster":
                self.labels = details.labels
            elif self.grouping == "random":  # same group sizes, members by a random permutation
                self.labels = details.labels[rng.permutation(details.labels.shape[0])]
            elif self.grouping == "swarm":
                self.labels = np.zeros(details.labels.shape[0], dtype=np.int64)
            else:  # CPSO checks its grouping; a hand-built topology is checked here, never guessed
                raise ValueError(f"grouping={self.grouping!r}: valid values are {list(GROUPINGS)}")
            self.records.append(_clustering_record(iteration, speed, feature, details.normalized, self.labels))
        return self.labels

    def attractors(self, best_speed, best_u) -> list:
        labels = self.labels
        leader = np.empty(labels.shape[0], dtype=np.int64)
        for gid in np.unique(labels):
            members = np.flatnonzero(labels == gid)
            leader[members] = members[int(np.argmax(best_speed[members]))]
        return super().attractors(best_speed, best_u) + [(self.w_group, best_u[leader])]

    def result_fields(self) -> dict:
        return {"groups": self.labels.copy(), "clustering": pd.concat(self.records, ignore_index=True)}


def _clustering_record(iteration, speed, feature, normalized, labels) -> pd.DataFrame:
    """One clustering as rows of the result's ``clustering_`` (a multi-column feature: ``feature_0``, ...)."""
    feat = np.asarray(feature, dtype=float)
    feat = feat[:, None] if feat.ndim == 1 else feat
    n = speed.shape[0]
    suffix = [""] if feat.shape[1] == 1 else [f"_{j}" for j in range(feat.shape[1])]
    rec = {
        "iteration": np.full(n, iteration, dtype=np.int64),
        "robot": np.arange(n, dtype=np.int64),
        "speed_mm_s": speed,
    }
    for j, s in enumerate(suffix):
        rec[f"feature{s}"] = feat[:, j]
    rec["speed_norm"] = normalized[:, 0]
    for j, s in enumerate(suffix):
        rec[f"feature_norm{s}"] = normalized[:, 1 + j]
    rec["group"] = labels
    return pd.DataFrame(rec)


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
