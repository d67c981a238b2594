"""The swarms' topologies (hexlib.optimize.topology): the attractors each gives on tiny hand-made swarms."""

import numpy as np
import pytest

from hexlib.optimize import ClusteredParticleSwarm, ParticleSwarm, SearchSpace, TwoFamilySwarm, initial_positions
from hexlib.optimize.objective import Evaluation
from hexlib.optimize.topology import ClusteredGroups, GlobalBest

# four robots: personal best speeds and (unit) personal best positions
BEST_SPEED = np.array([2.0, 1.0, 3.0, 4.0])
BEST_U = np.array([[0.1, 0.2], [0.3, 0.4], [0.5, 0.6], [0.7, 0.8]])
# iteration 0: robots 0, 1 slow with feature 0, robots 2, 3 fast with feature 1 -> groups {0, 1}, {2, 3}
EV = Evaluation(speed_mm_s=np.array([1.0, 1.1, 5.0, 5.2]), feature=np.array([0.0, 0.05, 1.0, 0.95]))


def _groups(**kw):
    topo = ClusteredGroups(0.4, 0.2, 0.8, max_group=2, **kw)
    topo.update(0, EV, np.random.default_rng(0))
    return topo


def test_global_best_pulls_towards_the_swarm_best_then_the_own_best():
    topo = GlobalBest(0.4, 0.2)
    (w1, a1), (w2, a2) = topo.attractors(BEST_SPEED, BEST_U)
    assert (w1, w2) == (0.4, 0.2)
    np.testing.assert_array_equal(np.broadcast_to(a1, (4, 2)), np.tile(BEST_U[3], (4, 1)))  # robot 3 is fastest
    np.testing.assert_array_equal(a2, BEST_U)
    # ties go to the lowest robot index
    (_, tie), _ = topo.attractors(np.array([1.0, 4.0, 4.0, 0.0]), BEST_U)
    np.testing.assert_array_equal(tie[0], BEST_U[1])
    assert not topo.needs_feature(0) and topo.update(0, EV, None) is None and topo.result_fields() == {}


def test_clustered_groups_add_the_group_best_after_the_global_terms():
    topo = _groups()
    np.testing.assert_array_equal(topo.labels, [0, 0, 1, 1])
    terms = topo.attractors(BEST_SPEED, BEST_U)
    assert [w for w, _ in terms] == [0.4, 0.2, 0.8]
    for (_, a), (_, b) in zip(terms[:2], GlobalBest(0.4, 0.2).attractors(BEST_SPEED, BEST_U)):
        np.testing.assert_array_equal(a, b)
    # leaders by personal best speed: robot 0 (2.0 > 1.0) in group 0, robot 3 (4.0 > 3.0) in group 1
    np.testing.assert_array_equal(terms[2][1], BEST_U[[0, 0, 3, 3]])
    fields = topo.result_fields()
    np.testing.assert_array_equal(fields["groups"], [0, 0, 1, 1])
    clus = fields["clustering"]
    assert list(clus.columns) == ["iteration", "robot", "speed_mm_s", "feature", "speed_norm", "feature_norm", "group"]
    np.testing.assert_array_equal(clus["speed_mm_s"], EV.speed_mm_s)


def test_one_group_points_at_the_swarm_best_and_random_groups_keep_the_sizes():
    one = _groups(grouping="swarm")
    np.testing.assert_array_equal(one.labels, [0, 0, 0, 0])
    np.testing.assert_array_equal(one.attractors(BEST_SPEED, BEST_U)[2][1], np.tile(BEST_U[3], (4, 1)))
    rand = _groups(grouping="random")
    perm = np.random.default_rng(0).permutation(4)  # drawn from the run's generator at the clustering
    np.testing.assert_array_equal(rand.labels, np.array([0, 0, 1, 1])[perm])


def test_clustering_iterations_and_missing_trials():
    topo = ClusteredGroups(0.4, 0.2, 0.8, recluster_every=2, max_group=2)
    assert [topo.needs_feature(k) for k in range(5)] == [True, False, True, False, True]
    # a missing trial (-inf, the reaction value) clusters at the median of the measured robots
    ev = Evaluation(speed_mm_s=np.array([1.0, -np.inf, 5.0, 5.2]), feature=EV.feature)
    topo.update(0, ev, None)
    np.testing.assert_array_equal(topo.records[0]["speed_mm_s"], [1.0, 5.0, 5.0, 5.2])
    labels = topo.labels
    assert topo.update(1, EV, None) is labels  # not a clustering iteration: the groups stay
    topo.update(2, EV, None)
    assert len(topo.result_fields()["clustering"]) == 8  # iterations 0 and 2
    once = ClusteredGroups(0.4, 0.2, 0.8, max_group=2)
    assert [once.needs_feature(k) for k in range(3)] == [True, False, False]


def test_each_swarm_runs_its_own_topology():
    """PSO runs the global best, CPSO the clustered groups built from its parameters; one topology per run."""
    swarm = TwoFamilySwarm(8, np.random.default_rng(0))
    x0 = initial_positions(SearchSpace(), 8, np.random.default_rng(1))
    pso = ParticleSwarm().start(8, 2, rng=np.random.default_rng(2), init=x0)
    assert type(pso.state.topology) is GlobalBest
    cpso_opt = ClusteredParticleSwarm(max_group=3, recluster_every=4, w_group=1.2, normalize="rank")
    s1 = cpso_opt.start(8, 2, rng=np.random.default_rng(2), init=x0)
    s2 = cpso_opt.start(8, 2, rng=np.random.default_rng(2), init=x0)
    topo = s1.state.topology
    assert type(topo) is ClusteredGroups and topo is not s2.state.topology
    assert (topo.w_swarm, topo.w_self, topo.w_group, topo.recluster_every) == (0.4, 0.2, 1.2, 4)
    assert topo.clustering["max_group"] == 3 and topo.clustering["normalize"] == "rank"
    x = s1.positions()
    s1.tell_evaluation(swarm.evaluate(x[:, 0], x[:, 1], need_feature=True))
    assert topo.labels is not None and s2.state.topology.labels is None


def test_empty_clustering_is_refused():
    topo = ClusteredGroups(0.4, 0.2, 0.8)
    with pytest.raises(ValueError, match="nothing to cluster on"):
        topo.update(0, Evaluation(speed_mm_s=np.full(3, -np.inf), feature=np.full(3, np.nan)), None)


def test_a_hand_built_topology_refuses_an_unknown_grouping():
    from types import SimpleNamespace

    topo = ClusteredGroups(0.4, 0.2, 0.8, grouping="bogus", max_group=2)
    ev = SimpleNamespace(speed_mm_s=np.array([1.0, 2.0, 3.0, 4.0]), feature=np.array([[0.0], [1.0], [0.0], [1.0]]))
    with pytest.raises(ValueError, match="grouping='bogus'"):
        topo.update(0, ev, np.random.default_rng(0))
