"""Hierarchical clustering with a maximum group size (CPSO, eq. 6)."""

import numpy as np
import pytest
from scipy.spatial.distance import pdist, squareform
from sklearn.cluster import AgglomerativeClustering

from hexlib.optimize import TwoFamilySwarm, canonical_labels, cluster_with_max_group, weighted_coordinates


def _data(n, seed):
    rng = np.random.default_rng(seed)
    speed = rng.uniform(0.1, 15.0, n)
    feature = rng.normal(2e-5, 1e-5, n)  # metres-scale numbers, as the foot-height feature
    return speed, feature


def _minmax(c):
    return (c - c.min()) / (c.max() - c.min())


@pytest.mark.parametrize("max_group", [1, 2, 3, 7, 10])
@pytest.mark.parametrize("linkage", ["ward", "average", "complete", "single"])
def test_groups_respect_max_group_and_partition_all_robots(max_group, linkage):
    speed, feature = _data(53, seed=max_group)
    labels = cluster_with_max_group((speed, feature), 1.0, 1.0, max_group, linkage=linkage)
    assert labels.shape == (53,)
    sizes = np.bincount(labels)
    assert sizes.max() <= max_group
    # a partition: every robot labelled once, labels 0..G-1 all used
    assert np.all(sizes >= 1)
    assert set(labels.tolist()) == set(range(len(sizes)))
    assert sizes.sum() == 53
    # the default cut starts from ceil(n / max_group) clusters, splits only add groups
    assert len(sizes) >= int(np.ceil(53 / max_group))


@pytest.mark.parametrize("linkage", ["ward", "average", "complete", "single"])
@pytest.mark.parametrize("n_clusters", [1, 2, 4])
def test_equal_to_plain_sklearn_when_max_group_covers_swarm(linkage, n_clusters):
    speed, feature = _data(30, seed=3)
    w_sp, w_ss = 1.0, 2.5
    # eq. (6) coordinates built independently of the library
    coords = np.column_stack([np.sqrt(w_sp) * _minmax(speed), np.sqrt(w_ss) * _minmax(feature)])
    plain = AgglomerativeClustering(n_clusters=n_clusters, linkage=linkage).fit_predict(coords)
    ours = cluster_with_max_group((speed, feature), w_sp, w_ss, max_group=30, linkage=linkage, n_clusters=n_clusters)
    np.testing.assert_array_equal(ours, canonical_labels(plain))


def test_distance_threshold_matches_sklearn():
    speed, feature = _data(25, seed=8)
    coords = np.column_stack([_minmax(speed), _minmax(feature)])
    plain = AgglomerativeClustering(n_clusters=None, distance_threshold=0.5, linkage="average").fit_predict(coords)
    ours = cluster_with_max_group((speed, feature), max_group=25, linkage="average", distance_threshold=0.5)
    assert len(np.unique(plain)) > 1
    np.testing.assert_array_equal(ours, canonical_labels(plain))


@pytest.mark.parametrize("linkage", ["ward", "average", "complete", "single"])
@pytest.mark.parametrize("max_group", [4, 10, 60])
def test_invariant_to_row_order(linkage, max_group):
    speed, feature = _data(40, seed=11)  # continuous random data: no distance ties
    labels = cluster_with_max_group((speed, feature), 1.0, 1.0, max_group, linkage=linkage)
    for seed in range(3):
        perm = np.random.default_rng(seed).permutation(40)
        labels_p = cluster_with_max_group((speed[perm], feature[perm]), 1.0, 1.0, max_group, linkage=linkage)
        back = np.empty_like(labels_p)
        back[perm] = labels_p
        np.testing.assert_array_equal(canonical_labels(back), labels)


def test_weighted_coordinates_reproduce_eq6_distance():
    speed, feature = _data(12, seed=5)
    w_sp, w_ss = 0.7, 3.0
    normalized, coords = weighted_coordinates((speed, feature), w_sp, w_ss)
    vn, pn = _minmax(speed), _minmax(feature)
    np.testing.assert_allclose(normalized[:, 0], vn)
    np.testing.assert_allclose(normalized[:, 1], pn)
    expected = np.sqrt(w_sp * (vn[:, None] - vn[None, :]) ** 2 + w_ss * (pn[:, None] - pn[None, :]) ** 2)
    np.testing.assert_allclose(squareform(pdist(coords)), expected, atol=1e-12)


def test_size_constraint_only_refines_the_unconstrained_clustering():
    speed, feature = _data(60, seed=2)
    free = cluster_with_max_group((speed, feature), max_group=60, n_clusters=3)
    capped = cluster_with_max_group((speed, feature), max_group=6, n_clusters=3)
    assert np.bincount(free).max() > 6  # the constraint is active
    for g in np.unique(capped):
        assert len(np.unique(free[capped == g])) == 1  # each capped group inside one free cluster


def test_small_cluster_kept_and_big_cluster_split_top_down():
    # 12 robots in one tight blob, 3 far away: max_group=5 splits only the big blob
    rng = np.random.default_rng(0)
    speed = np.r_[rng.normal(0.0, 0.01, 12), rng.normal(10.0, 0.01, 3)]
    feature = np.r_[rng.normal(0.0, 0.01, 12), rng.normal(10.0, 0.01, 3)]
    labels = cluster_with_max_group((speed, feature), max_group=5, n_clusters=2)
    small = labels[12:]
    assert len(np.unique(small)) == 1 and np.sum(labels == small[0]) == 3
    big_sizes = np.bincount(labels[:12])
    big_sizes = big_sizes[big_sizes > 0]
    assert big_sizes.max() <= 5 and len(big_sizes) >= 3


def test_feature_separates_two_families():
    swarm = TwoFamilySwarm(20, np.random.default_rng(4))
    speed = np.random.default_rng(5).uniform(0.1, 10.0, 20)
    labels = cluster_with_max_group((speed, swarm.feature_), 1.0, 1.0, max_group=10)
    np.testing.assert_array_equal(labels, canonical_labels(swarm.families_))


def test_zero_sensing_weight_ignores_feature():
    speed, feature = _data(30, seed=9)
    a = cluster_with_max_group((speed, feature), 1.0, 0.0, max_group=8)
    b = cluster_with_max_group(speed, 1.0, 1.0, max_group=8)
    np.testing.assert_array_equal(a, b)
    c = cluster_with_max_group((speed, feature), 1.0, 1.0, max_group=8)
    assert not np.array_equal(a, c)


def test_stacked_array_input_and_degenerate_sizes():
    speed, feature = _data(15, seed=1)
    a = cluster_with_max_group(np.column_stack([speed, feature]), max_group=4)
    b = cluster_with_max_group((speed, feature), max_group=4)
    np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(cluster_with_max_group((speed[:1], feature[:1]), max_group=3), [0])
    np.testing.assert_array_equal(cluster_with_max_group((speed[:5], feature[:5]), max_group=1), np.arange(5))


# --------------------------------------------------------------- ties, packing, the literal reading
def test_tied_measurements_give_near_the_fewest_groups():
    """Two blocks of 100 identical robots: the plain split peels singletons (182 groups); packed, the
    grouping needs the minimum of 20, and no group mixes the two blocks."""
    x = np.r_[np.zeros(100), np.ones(100)]
    plain = cluster_with_max_group(x, max_group=10, pack=False)
    packed = cluster_with_max_group(x, max_group=10)
    assert np.unique(plain).size > 150
    sizes = np.bincount(packed)
    assert sizes.size == 20 and sizes.max() <= 10
    assert all(np.unique(x[packed == g]).size == 1 for g in range(sizes.size))
    # a coarse sensor (values rounded to 5 levels) stays near ceil(n / max_group) too
    coarse = np.round(np.random.default_rng(3).normal(size=200), 0)
    sizes = np.bincount(cluster_with_max_group(coarse, max_group=10))
    assert sizes.max() <= 10 and sizes.size <= 25 and (sizes == 1).sum() <= 3


def test_explicit_cut_is_kept_when_packing():
    speed, feature = _data(60, seed=2)
    labels = cluster_with_max_group((speed, feature), 1.0, 1.0, max_group=60, n_clusters=4)
    assert np.unique(labels).size == 4  # nothing to split: the caller's four clusters stay four


@pytest.mark.parametrize("linkage", ["ward", "average", "complete", "single"])
def test_literal_join_respects_max_group_and_is_maximal(linkage):
    speed, feature = _data(80, seed=4)
    labels = cluster_with_max_group((speed, feature), 1.0, 1.0, max_group=7, linkage=linkage, method="join")
    sizes = np.bincount(labels)
    assert sizes.max() <= 7 and sizes.sum() == 80
    # maximal: no two groups could still be joined within the limit
    s = np.sort(sizes)
    assert s[0] + s[1] > 7
    x = np.r_[np.zeros(30), np.ones(30)]
    tied = cluster_with_max_group(x, max_group=10, method="join", linkage=linkage)
    assert np.bincount(tied).size == 6 and all(np.unique(x[tied == g]).size == 1 for g in range(6))


def test_literal_join_follows_the_ward_tree_while_no_limit_bites():
    speed, feature = _data(30, seed=6)
    a = cluster_with_max_group((speed, feature), 1.0, 1.0, max_group=30, method="join")
    assert np.unique(a).size == 1  # everything joins into one group when the limit allows it
    from sklearn.cluster import AgglomerativeClustering

    _, coords = weighted_coordinates((speed, feature))
    # with a limit of 2 the literal reading pairs mutual nearest neighbours first, like Ward's first merges
    b = cluster_with_max_group((speed, feature), 1.0, 1.0, max_group=2, method="join")
    first = AgglomerativeClustering(n_clusters=29, linkage="ward").fit(coords).labels_
    pair = [g for g in np.unique(first) if (first == g).sum() == 2][0]
    members = np.flatnonzero(first == pair)
    assert b[members[0]] == b[members[1]]


def test_rank_normalisation():
    normalized, _ = weighted_coordinates((np.array([5.0, 1.0, 1.0, 100.0]), np.array([0.0, 1.0, 2.0, 3.0])),
                                         normalize="rank")
    np.testing.assert_allclose(normalized[:, 0], [2 / 3, 1 / 6, 1 / 6, 1.0], rtol=0, atol=1e-12)
    np.testing.assert_allclose(normalized[:, 1], [0, 1 / 3, 2 / 3, 1])
