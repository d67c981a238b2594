"""hexlib.atlas: tabulated robots. Stored nodes are real simulations; interpolation is exact at nodes."""

import numpy as np
import pytest

import hexlib.atlas as A
import hexlib.atlas_build as AB
from hexlib.atlas import (
    ATLAS_DUTIES,
    ATLAS_FREQS_HZ,
    CHANNEL_NAMES,
    POOLS,
    AtlasObjective,
    load_atlas,
    save_atlas,
    synthetic_atlas,
)


@pytest.fixture
def syn(tmp_path, monkeypatch):
    atlas = synthetic_atlas(12, np.random.default_rng(0), pool="syn")
    save_atlas(atlas, tmp_path / "syn.npz")
    monkeypatch.setattr(A, "ATLAS_DIR", tmp_path)
    return load_atlas("syn")


def test_save_load_round_trip(syn):
    a = synthetic_atlas(12, np.random.default_rng(0), pool="syn")
    np.testing.assert_array_equal(syn.speed_mm_s, a.speed_mm_s)
    np.testing.assert_allclose(syn.channels, a.channels, rtol=1e-6)  # stored as float32
    assert syn.channel_names == CHANNEL_NAMES and syn.n_robots == 12 and syn.valid.all()


def test_interpolation_exact_at_nodes_and_linear_between(syn):
    obj = AtlasObjective(syn, np.arange(12))
    rng = np.random.default_rng(1)
    fi = rng.integers(0, ATLAS_FREQS_HZ.size, 12)
    di = rng.integers(0, ATLAS_DUTIES.size, 12)
    v = obj.evaluate(ATLAS_FREQS_HZ[fi], ATLAS_DUTIES[di]).speed_mm_s
    np.testing.assert_array_equal(v, syn.speed_mm_s[np.arange(12), fi, di])
    # midpoint along frequency (duty on a node) is the average of the two nodes
    fi = np.minimum(fi, ATLAS_FREQS_HZ.size - 2)
    mid = 0.5 * (ATLAS_FREQS_HZ[fi] + ATLAS_FREQS_HZ[fi + 1])
    v = obj.evaluate(mid, ATLAS_DUTIES[di]).speed_mm_s
    r = np.arange(12)
    np.testing.assert_allclose(v, 0.5 * (syn.speed_mm_s[r, fi, di] + syn.speed_mm_s[r, fi + 1, di]), rtol=1e-12)


def test_bounds_corners_and_oracle(syn):
    obj = AtlasObjective(syn, [0, 1])
    v = obj.evaluate([1000.0, 50.0], [0.9, 0.1]).speed_mm_s
    np.testing.assert_array_equal(v, [syn.speed_mm_s[0, -1, -1], syn.speed_mm_s[1, 0, 0]])
    np.testing.assert_array_equal(obj.oracle_speed_mm_s(), syn.speed_mm_s[[0, 1]].reshape(2, -1).max(axis=1))
    p = syn.oracle_params([0])
    assert obj.subset([0]).evaluate(p[:, 0], p[:, 1]).speed_mm_s[0] == syn.oracle_speed_mm_s([0])[0]
    # nothing on a bilinear surface beats the best node
    rng = np.random.default_rng(2)
    f, d = rng.uniform(50, 1000, (500, 1)), rng.uniform(0.1, 0.9, (500, 1))
    best = max(obj.subset([0]).true_speed(f[i], d[i])[0] for i in range(500))
    assert best <= syn.oracle_speed_mm_s([0])[0] + 1e-12


def test_out_of_range_and_bad_input_are_named(syn):
    obj = AtlasObjective(syn, [0, 1])
    with pytest.raises(ValueError, match=r"frequency_hz\[0\]=1001.0 is invalid: frequency_hz must be finite and within \[50, 1000\]"):
        obj.evaluate([1001.0, 500.0], 0.5)
    with pytest.raises(ValueError, match="duty_cycle"):
        obj.evaluate(500.0, [0.05, 0.5])
    with pytest.raises(ValueError, match=r"frequency_hz\[0\]=nan is invalid"):
        obj.evaluate([np.nan, 500.0], 0.5)
    with pytest.raises(ValueError, match="robot indices"):
        AtlasObjective(syn, [12])
    with pytest.raises(ValueError, match="channel 'nope'"):
        AtlasObjective(syn, [0], feature="nope")
    with pytest.raises(ValueError, match="pool="):
        A.pool_robots("nope")
    with pytest.raises(ValueError, match=r"pool='d9.9' is not a known pool.*valid pools are"):
        load_atlas("d9.9")  # not a build hint: the CLI refuses unknown pools


def test_features_noise_and_counting(syn):
    obj = AtlasObjective(syn, [0, 1, 2], feature=["z_L3_340", "vz_L3_90"], noise_mm_s=0.5)
    with pytest.raises(ValueError, match="rng"):
        obj.evaluate(500.0, 0.5)
    e1 = obj.evaluate(500.0, 0.5, rng=np.random.default_rng(5), need_feature=True)
    e2 = obj.evaluate(500.0, 0.5, rng=np.random.default_rng(5), need_feature=True)
    np.testing.assert_array_equal(e1.speed_mm_s, e2.speed_mm_s)
    assert e1.feature.shape == (3, 2) and obj.count == 6
    assert not np.array_equal(e1.speed_mm_s, obj.true_speed(500.0, 0.5))
    hid = AtlasObjective(syn, np.arange(12), feature="hidden").evaluate(500.0, 0.5, need_feature=True).feature
    np.testing.assert_allclose(hid.mean(axis=0), 0.0, atol=1e-12)  # standardised over the pool
    land = AtlasObjective(syn, [3], feature="landscape").evaluate(500.0, 0.5, need_feature=True).feature
    np.testing.assert_array_equal(land[0], syn.speed_mm_s[3].ravel())


def test_draw_swarm(syn):
    idx = syn.draw_swarm(5, np.random.default_rng(3))
    assert idx.size == 5 and np.unique(idx).size == 5
    np.testing.assert_array_equal(idx, syn.draw_swarm(5, np.random.default_rng(3)))
    with pytest.raises(ValueError, match="exceeds"):
        syn.draw_swarm(13, np.random.default_rng(3))
    one = synthetic_atlas(1, np.random.default_rng(0))
    np.testing.assert_array_equal(one.draw_swarm(4, np.random.default_rng(0)), [0, 0, 0, 0])
    with pytest.raises(ValueError, match="diversity 0"):
        AtlasObjective(one, [0, 0], feature="hidden")


def test_build_small_grid_matches_walking_speed(tmp_path, monkeypatch):
    """The build path on a 3 x 2 grid, 2 robots: every stored node equals a direct simulation."""
    from hexlib.model.sim import walking_speed

    monkeypatch.setattr(A, "ATLAS_FREQS_HZ", np.array([50.0, 400.0, 1000.0]))
    monkeypatch.setattr(A, "ATLAS_DUTIES", np.array([0.1, 0.9]))
    monkeypatch.setitem(A.POOLS, "tiny", (1.0, 2, 123))
    path = AB.build_atlas("tiny", directory=tmp_path, stop=2, robots_per_cell=1, progress=False)
    a = load_atlas("tiny", tmp_path)
    robots = A.pool_robots("tiny")
    det = walking_speed([robots[1]] * 2, [400.0, 1000.0], [0.1, 0.9], return_details=True)
    np.testing.assert_array_equal(a.speed_mm_s[1, [1, 2], [0, 1]], det.speed_mm_s)
    j = a.channel_index("z_L3_340")
    np.testing.assert_array_equal(a.channels[1, [1, 2], [0, 1], j], det.feature("z", 2, 340.0).astype(np.float32))
    assert path.exists() and a.valid.all() and a.hidden.shape == (2, len(a.hidden_names))
    assert (tmp_path / "cache" / "tiny").is_dir()  # resumable cells


@pytest.mark.parametrize("pool", sorted(POOLS))
def test_committed_atlas_nodes_are_real_simulations(pool):
    """Three random nodes of every committed pool re-simulated by the one re-simulation rule: bit-identical
    in the environment that built the atlas, within max(0.01 mm/s, 4 SE) of a 32-member ensemble
    elsewhere (hexlib.reproducibility). Elsewhere each value has a measured ~0.5 % chance of falling
    outside (notebook 00 (i): the committed atlas value outside the rule at 2 of 380 nodes), so the
    15 speeds and 15 features judged here make a red test on a new machine a few per cent likely; it
    names the nodes, which is worth an issue."""
    from hexlib.reproducibility import recheck_trials

    a = load_atlas(pool)
    d, n, seed = POOLS[pool]
    assert a.n_robots == n and a.diversity == d
    assert np.all(np.isfinite(a.speed_mm_s[a.valid])) and np.all(np.isfinite(a.channels[a.valid]))
    rng = np.random.default_rng(sum(map(ord, pool)))  # fixed per pool (str hash is salted)
    r = rng.choice(a.valid_robots, 3)
    fi = rng.integers(0, a.frequency_hz.size, 3)
    di = rng.integers(0, a.duty_cycle.size, 3)
    robots = A.pool_robots(pool)
    j = a.channel_index("z_L3_340")
    checks = recheck_trials(a.speed_mm_s[r, fi, di], [robots[i] for i in r], a.frequency_hz[fi], a.duty_cycle[di],
                            stored_fingerprint=a.fingerprint, what=f"atlas {pool}",
                            stored_feature=a.channels[r, fi, di, j], feature=("z", 2, 340.0))
    for c in checks:
        assert c.n_compared == 3
        c.check()
    h, _ = A.hidden_parameters([robots[i] for i in r])
    np.testing.assert_array_equal(a.hidden[r], h)  # the robots themselves are the same on every machine


def test_worst_speed_and_sliding_mask(syn):
    np.testing.assert_array_equal(syn.worst_speed_mm_s([0]), syn.speed_mm_s[0].min())
    with pytest.raises(ValueError, match="mu_static"):
        syn.slides_on_slope()  # the synthetic atlas has no terrain parameters


def test_committed_pools_sliding_robots():
    """Only the 2x-spread pool holds robots that cannot stand on their slope (see notebook 08)."""
    assert not load_atlas("d1.0").slides_on_slope().any()
    assert not load_atlas("d0.5").slides_on_slope().any()
    assert load_atlas("d2.0").slides_on_slope().sum() == 7


def test_a_feature_object_reads_its_channel(syn):
    """The feature is named by its type: a FootPhaseFeature reads the channel it is stored under."""
    from hexlib.sensing import chosen_feature

    f, d = np.full(4, 420.0), np.full(4, 0.33)
    by_type = AtlasObjective(syn, [0, 1, 2, 3], feature=chosen_feature()).evaluate(f, d, need_feature=True)
    by_name = AtlasObjective(syn, [0, 1, 2, 3], feature=chosen_feature().channel_name).evaluate(f, d, need_feature=True)
    np.testing.assert_array_equal(by_type.feature, by_name.feature)
    two = AtlasObjective(syn, [0, 1], feature=[chosen_feature(), "contact_fraction"]).evaluate(f[:2], d[:2], need_feature=True)
    assert two.feature.shape == (2, 2)
