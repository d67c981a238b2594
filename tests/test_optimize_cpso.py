"""Clustered PSO (eqs. 6-7) on synthetic heterogeneous swarms."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from hexlib.optimize import (  # noqa: E402
    BumpSwarm,
    ClusteredParticleSwarm,
    ParticleSwarm,
    SearchSpace,
    Sphere,
    TwoFamilySwarm,
    canonical_labels,
    cluster_with_max_group,
    initial_positions,
)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def test_cpso_improves_mean_speed_on_bump_swarm():
    for seed in range(3):
        swarm = BumpSwarm(30, np.random.default_rng(seed))
        res = ClusteredParticleSwarm().run(swarm, 25, rng=np.random.default_rng(50 + seed))
        mean = res.mean_speed_per_iteration()
        assert mean.iloc[-5:].mean() > mean.iloc[0] + 1.0
        assert res.best_speed_mm_s_.mean() > 0.5 * swarm.optimum_speed_.mean()


def test_cpso_beats_pso_on_two_family_swarm():
    gains = []
    for seed in range(4):
        swarm = TwoFamilySwarm(20, np.random.default_rng(seed))
        x0 = initial_positions(SearchSpace(), 20, np.random.default_rng(100 + seed))
        pso = ParticleSwarm().run(swarm, 30, rng=np.random.default_rng(seed), init=x0)
        cpso = ClusteredParticleSwarm().run(swarm, 30, rng=np.random.default_rng(seed), init=x0)
        p = pso.mean_speed_per_iteration().iloc[-5:].mean()
        c = cpso.mean_speed_per_iteration().iloc[-5:].mean()
        assert c > p, (seed, p, c)
        # PSO drags the whole swarm to one family's optimum; the other family pays.
        # With groups, the worse-off family does much better.
        def worst_family(res, swarm=swarm):
            h = res.history[res.history.iteration >= 25]
            fam = swarm.families_[h["robot"].to_numpy()]
            return min(h["speed_mm_s"][fam == f].mean() for f in (0, 1))

        assert worst_family(cpso) > 1.5 * worst_family(pso)
        # and the feature recovered the families
        np.testing.assert_array_equal(cpso.groups_, canonical_labels(swarm.families_))
        gains.append(c / p - 1.0)
    assert np.mean(gains) > 0.2


def test_shared_init_gives_identical_iteration_zero_rows():
    swarm = TwoFamilySwarm(16, np.random.default_rng(1))
    x0 = initial_positions(None, 16, np.random.default_rng(2))
    pso = ParticleSwarm().run(swarm, 5, rng=np.random.default_rng(3), init=x0)
    cpso = ClusteredParticleSwarm().run(swarm, 5, rng=np.random.default_rng(3), init=x0)
    cols = ["iteration", "robot", "frequency_hz", "duty_cycle", "speed_mm_s",
            "best_speed_mm_s", "best_frequency_hz", "best_duty_cycle"]
    a = pso.history[pso.history.iteration == 0][cols].reset_index(drop=True)
    b = cpso.history[cpso.history.iteration == 0][cols].reset_index(drop=True)
    pd.testing.assert_frame_equal(a, b)
    assert (cpso.history["group"] >= 0).all() and (pso.history["group"] == -1).all()
    # later iterations differ (the group term acts)
    assert not np.allclose(pso.final_positions(), cpso.final_positions())


def test_group_sizes_and_history_labels():
    swarm = BumpSwarm(25, np.random.default_rng(3))
    res = ClusteredParticleSwarm(max_group=4).run(swarm, 6, rng=np.random.default_rng(4))
    h = res.history
    for _, hi in h.groupby("iteration"):
        sizes = hi["group"].value_counts()
        assert sizes.max() <= 4 and sizes.sum() == 25
    # clustered once (iteration 0): labels constant over iterations
    assert (h.groupby("robot")["group"].nunique() == 1).all()
    np.testing.assert_array_equal(res.groups_, h[h.iteration == 5].sort_values("robot")["group"])
    c = res.clustering_
    assert set(c["iteration"]) == {0} and len(c) == 25
    assert c["speed_norm"].min() == 0.0 and c["speed_norm"].max() == 1.0
    np.testing.assert_allclose(c["feature"], swarm.feature_)
    np.testing.assert_array_equal(c["group"], res.groups_)


def test_reclustering_every_k_iterations():
    swarm = BumpSwarm(20, np.random.default_rng(5))
    res = ClusteredParticleSwarm(max_group=5, recluster_every=4).run(swarm, 13, rng=np.random.default_rng(6))
    assert sorted(set(res.clustering_["iteration"])) == [0, 4, 8, 12]
    h = res.history
    labels = h.pivot(index="iteration", columns="robot", values="group")
    for k in range(1, 13):
        if k % 4:
            np.testing.assert_array_equal(labels.loc[k], labels.loc[k - 1])
    # each clustering is done on that iteration's measured speeds
    for k in (4, 8, 12):
        np.testing.assert_allclose(
            res.clustering_[res.clustering_.iteration == k]["speed_mm_s"],
            h[h.iteration == k].sort_values("robot")["speed_mm_s"],
        )


def test_update_equation_matches_eq7_by_hand():
    space = SearchSpace()
    swarm = TwoFamilySwarm(6, np.random.default_rng(0))
    x0 = initial_positions(space, 6, np.random.default_rng(1))
    cpso = ClusteredParticleSwarm(w_swarm=0.4, w_self=0.2, w_inertia=0.1, w_group=0.8, max_group=3)
    res = cpso.run(swarm, 2, rng=np.random.default_rng(9), init=x0)

    u0 = space.to_unit(x0)
    v0 = swarm.evaluate(x0[:, 0], x0[:, 1]).speed_mm_s
    labels = cluster_with_max_group((v0, swarm.feature_), 1.0, 1.0, max_group=3)
    np.testing.assert_array_equal(res.groups_, labels)
    g = u0[np.argmax(v0)]
    leader = np.array([np.flatnonzero(labels == labels[i])[np.argmax(v0[labels == labels[i]])] for i in range(6)])
    rng = np.random.default_rng(9)
    r1, _r2, r3 = rng.random((6, 2)), rng.random((6, 2)), rng.random((6, 2))
    u1 = u0 + 0.4 * r1 * (g - u0) + 0.8 * r3 * (u0[leader] - u0)
    u1, _ = space.enforce_unit(u1)
    h1 = res.history[res.history.iteration == 1].sort_values("robot")
    np.testing.assert_allclose(h1[["frequency_hz", "duty_cycle"]].to_numpy(), space.from_unit(u1), rtol=1e-12)


def test_cpso_deterministic():
    swarm = TwoFamilySwarm(12, np.random.default_rng(2), noise_mm_s=0.3)
    a = ClusteredParticleSwarm(max_group=4).run(swarm, 8, rng=np.random.default_rng(11))
    b = ClusteredParticleSwarm(max_group=4).run(swarm, 8, rng=np.random.default_rng(11))
    pd.testing.assert_frame_equal(a.history, b.history)
    pd.testing.assert_frame_equal(a.clustering_, b.clustering_)


def test_cpso_requires_a_feature():
    with pytest.raises(ValueError, match="sensing feature"):
        ClusteredParticleSwarm().run(Sphere(5), 3, rng=np.random.default_rng(0))
    with pytest.raises(ValueError, match="feature"):
        ClusteredParticleSwarm(feature=lambda d: d.speed_mm_s).run(
            TwoFamilySwarm(4, np.random.default_rng(0)), 3, rng=np.random.default_rng(0)
        )


def test_cluster_plot():
    swarm = TwoFamilySwarm(10, np.random.default_rng(0))
    res = ClusteredParticleSwarm().run(swarm, 3, rng=np.random.default_rng(1))
    from hexlib.book.plotting import plot_clusters

    ax = plot_clusters(res)
    offsets = ax.collections[0].get_offsets()
    assert offsets.shape == (10, 2)
    np.testing.assert_allclose(offsets[:, 1], res.clustering_["speed_norm"])
    assert "speed" in ax.get_ylabel().lower() and "feature" in ax.get_xlabel().lower()


# --------------------------------------------------------------- controls of the CPSO claim
def test_random_groups_keep_the_cluster_sizes_and_swarm_grouping_is_one_group():
    swarm = TwoFamilySwarm(60, np.random.default_rng(0))
    x0 = initial_positions(SearchSpace(), 60, np.random.default_rng(1))
    clus = ClusteredParticleSwarm().run(swarm, 3, rng=np.random.default_rng(2), init=x0)
    rand = ClusteredParticleSwarm(grouping="random").run(swarm, 3, rng=np.random.default_rng(2), init=x0)
    one = ClusteredParticleSwarm(grouping="swarm").run(swarm, 3, rng=np.random.default_rng(2), init=x0)
    assert sorted(np.bincount(rand.groups_)) == sorted(np.bincount(clus.groups_))
    assert not np.array_equal(canonical_labels(rand.groups_), clus.groups_)
    # random groups mix the two families (robot i is in family i % 2) far more than the clustering does
    fam = np.arange(60) % 2

    def purity(labels):
        return np.mean([max(np.mean(fam[labels == g]), 1 - np.mean(fam[labels == g])) for g in np.unique(labels)])

    assert purity(clus.groups_) > purity(rand.groups_) + 0.1
    assert np.all(one.groups_ == 0)
    # the history records the groups actually used
    h = rand.history[rand.history.iteration == 0].sort_values("robot")
    np.testing.assert_array_equal(h["group"].to_numpy(), rand.groups_)


def test_swarm_grouping_is_pso_with_a_second_attraction_to_the_swarm_best():
    space = SearchSpace()
    swarm = TwoFamilySwarm(6, np.random.default_rng(0))
    x0 = initial_positions(space, 6, np.random.default_rng(1))
    res = ClusteredParticleSwarm(grouping="swarm").run(swarm, 2, rng=np.random.default_rng(9), init=x0)
    u0 = space.to_unit(x0)
    v0 = swarm.evaluate(x0[:, 0], x0[:, 1]).speed_mm_s
    g = u0[np.argmax(v0)]
    rng = np.random.default_rng(9)
    r1, _r2, r3 = rng.random((6, 2)), rng.random((6, 2)), rng.random((6, 2))
    u1, _ = space.enforce_unit(u0 + 0.4 * r1 * (g - u0) + 0.8 * r3 * (g - u0))
    h1 = res.history[res.history.iteration == 1].sort_values("robot")
    np.testing.assert_allclose(h1[["frequency_hz", "duty_cycle"]].to_numpy(), space.from_unit(u1), rtol=1e-12)
    with pytest.raises(ValueError, match="grouping"):
        ClusteredParticleSwarm(grouping="kmeans")
