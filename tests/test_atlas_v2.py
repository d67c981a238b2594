"""atlas-v2: part files of a pool, every node the mean of two drive-phase members with its SE."""

import json

import numpy as np
import pytest

import hexlib.atlas as A
import hexlib.atlas_build as AB


@pytest.fixture
def tiny(tmp_path, monkeypatch):
    """A 3-robot atlas-v2 pool in parts of 2 robots on a 2 x 2 grid, built into tmp_path."""
    monkeypatch.setattr(A, "ATLAS_FREQS_HZ", np.array([250.0, 600.0]))
    monkeypatch.setattr(A, "ATLAS_DUTIES", np.array([0.3, 0.7]))
    monkeypatch.setitem(A.POOLS_V2, "tiny", (1.0, 3, 321))
    monkeypatch.setattr(A, "ATLAS_V2_PART", 2)
    return tmp_path


def test_parts_hold_the_member_mean_and_its_se(tiny):
    from hexlib.model.sim import walking_speed

    assert A.v2_parts("tiny") == [(0, 2), (2, 3)]
    assert set(A.v2_status("tiny", tiny).values()) == {"missing"}
    with pytest.raises(FileNotFoundError, match="build-v2 --pool tiny"):
        A.load_atlas_v2("tiny", tiny)
    written = AB.build_atlas_v2("tiny", directory=tiny, robots_per_cell=1, progress=False, max_parts=1)
    assert [p.name for p in written] == ["robots_00000-00001.npz"]
    assert A.v2_status("tiny", tiny) == {(0, 2): "ok", (2, 3): "missing"}
    assert A.load_atlas_v2("tiny", tiny, partial=True).n_robots == 2
    AB.build_atlas_v2("tiny", directory=tiny, robots_per_cell=1, progress=False)
    a = A.load_atlas_v2("tiny", tiny)
    assert a.n_robots == 3 and a.valid.all() and a.speed_se_mm_s.shape == a.speed_mm_s.shape
    robot = A.v2_pool_robots("tiny", 2, 3)[0]
    m0, m1 = (walking_speed([robot] * 2, [250.0, 600.0], [0.7, 0.3], return_details=True, member=k)
              for k in (0, 1))
    np.testing.assert_array_equal(a.speed_mm_s[2, [0, 1], [1, 0]], (m0.speed_mm_s + m1.speed_mm_s) / 2)
    np.testing.assert_allclose(a.speed_se_mm_s[2, [0, 1], [1, 0]], np.abs(m0.speed_mm_s - m1.speed_mm_s) / 2,
                               rtol=1e-12, atol=1e-15)
    j = a.channel_index("z_L3_340")
    feat = (m0.feature("z", 2, 340.0).astype(np.float32).astype(float)
            + m1.feature("z", 2, 340.0).astype(np.float32).astype(float)) / 2
    np.testing.assert_allclose(a.channels[2, [0, 1], [1, 0], j], feat, rtol=1e-6)
    assert set(a.meta["environments"]) == {"0", "2"}
    assert A.content_digest(a) != A.content_digest(A.Atlas(**{**a.__dict__, "speed_se_mm_s": None}))


def test_damaged_copied_and_stale_parts_are_refused(tiny, monkeypatch):
    AB.build_atlas_v2("tiny", directory=tiny, robots_per_cell=2, progress=False, max_parts=1)
    path = A.v2_part_path("tiny", 0, 2, tiny)
    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files if k != "meta"}
        meta = json.loads(str(z["meta"]))
    doubled = dict(arrays, speed_mm_s=2 * arrays["speed_mm_s"])
    np.savez_compressed(path, meta=np.array(json.dumps(meta)), **doubled)
    with pytest.raises(A.AtlasError, match="do not match their stored sha256"):
        A.load_atlas_v2("tiny", tiny, partial=True)
    assert A.v2_status("tiny", tiny)[(0, 2)] == "unreadable"
    A.save_v2_part(path, arrays, dict(meta, start=2))  # self-consistent, but the wrong robots
    with pytest.raises(A.AtlasError, match="copied or renamed"):
        A.load_atlas_v2("tiny", tiny, partial=True)
    A.save_v2_part(path, arrays, meta)
    assert A.load_atlas_v2("tiny", tiny, partial=True).n_robots == 2
    monkeypatch.setitem(A.POOLS_V2, "tiny", (1.0, 3, 322))  # other robots: every part is stale
    assert A.v2_status("tiny", tiny)[(0, 2)] == "stale"
    with pytest.raises(A.StaleAtlasError, match="stale"):
        A.load_atlas_v2("tiny", tiny, partial=True)


def test_canonical_inputs():
    from hexlib.model.sim import SimSettings

    assert A.canonical({"v": 115}) == A.canonical({"v": 115.0}) == {"v": 115.0}
    assert A.canonical((1, np.float32(0.5), np.array([2, 3]), True, None)) == [1.0, 0.5, [2.0, 3.0], True, None]
    assert A.canonical(SimSettings())["type"] == "SimSettings"
    with pytest.raises(TypeError, match="cannot represent"):
        A.canonical(object())
    with pytest.raises(ValueError, match="valid atlas-v2 pools"):
        A.v2_parts("d9.9")


def _syn_v2(seed=0):
    rng = np.random.default_rng(seed)
    a = A.synthetic_atlas(6, rng)
    se = rng.uniform(0.0, 0.5, a.speed_mm_s.shape)
    return A.Atlas(**{**a.__dict__, "speed_se_mm_s": se, "meta": dict(a.meta, members=2)})


def test_trial_spread_replays_the_single_trial_sd():
    a = _syn_v2()
    obj = A.AtlasObjective(a, [1, 1, 1, 1] * 2000, trial_spread=True)
    f, d = a.frequency_hz[7], a.duty_cycle[3]
    v = obj.evaluate(f, d, rng=np.random.default_rng(1)).speed_mm_s
    sd = a.speed_se_mm_s[1, 7, 3] * np.sqrt(2)
    assert abs(v.mean() - a.speed_mm_s[1, 7, 3]) < 4 * sd / np.sqrt(v.size)
    assert abs(v.std(ddof=1) / sd - 1) < 4 / np.sqrt(2 * v.size)      # the SE of an SD estimate
    np.testing.assert_array_equal(obj.true_speed(f, d), a.speed_mm_s[1, 7, 3])  # scoring stays noise-free
    mid = 0.5 * (a.frequency_hz[7] + a.frequency_hz[8])  # between nodes the SD is interpolated as the speed is
    np.testing.assert_allclose(obj._trial_sd(np.full(obj.n_robots, mid), np.full(obj.n_robots, d))[0],
                               np.sqrt(2) * 0.5 * (a.speed_se_mm_s[1, 7, 3] + a.speed_se_mm_s[1, 8, 3]))
    same = [A.AtlasObjective(a, [0, 2], trial_spread=True).evaluate(f, d, rng=np.random.default_rng(5)).speed_mm_s
            for _ in range(2)]
    np.testing.assert_array_equal(*same)  # seeded
    assert obj.subset([0, 1]).trial_spread
    plain = A.AtlasObjective(a, [0, 2])
    np.testing.assert_array_equal(plain.evaluate(f, d).speed_mm_s, a.speed_mm_s[[0, 2], 7, 3])  # draws nothing


def test_trial_spread_refusals():
    a = _syn_v2()
    with pytest.raises(ValueError, match="rng must be given"):
        A.AtlasObjective(a, [0], trial_spread=True).evaluate(300.0, 0.5)
    with pytest.raises(ValueError, match="trial_spread must be True or False"):
        A.AtlasObjective(a, [0], trial_spread="yes")
    with pytest.raises(ValueError, match="needs an atlas-v2"):
        A.AtlasObjective(A.synthetic_atlas(2, np.random.default_rng(0)), [0], trial_spread=True)


def test_studies_read_atlas_v2_with_trial_spread(monkeypatch):
    from hexlib import studies

    syn = _syn_v2(3)
    monkeypatch.setattr(A, "load_atlas_v2", lambda pool, directory=None, partial=False: syn)
    # the old keys and tables are untouched: defaults of the optional keys are dropped
    assert studies.study_config(atlas="v1", trial_spread=False) == studies.study_config()
    with pytest.raises(ValueError, match="needs atlas='v2'"):
        studies.study_config(trial_spread=True)
    with pytest.raises(ValueError, match="atlas"):
        studies.study_config(atlas="v3")
    cfg = dict(algorithm="pso", n_robots=4, n_iter=3, atlas="v2")
    plain = studies.study_cell(dict(cfg), np.random.default_rng(7))
    np.testing.assert_array_equal(plain["mean_speed_mm_s"], plain["mean_true_speed_mm_s"])
    spread = [studies.study_cell(dict(cfg, trial_spread=True), np.random.default_rng(7)) for _ in range(2)]
    assert spread[0].equals(spread[1])  # seeded
    assert not np.allclose(spread[0]["mean_speed_mm_s"], spread[0]["mean_true_speed_mm_s"])
    assert studies.study_version([studies.study_config(**cfg)]).count(":v2=") == 1


def test_draw_block_swarms_of_one_seed_are_disjoint(monkeypatch):
    from hexlib import studies

    syn = _syn_v2(4)
    monkeypatch.setattr(A, "load_atlas_v2", lambda pool, directory=None, partial=False: syn)
    swarms = [studies.run_detail(dict(algorithm="pso", n_robots=n, n_iter=2, atlas="v2", draw_block=[6, a]),
                                 np.random.default_rng(11))[2] for n, a in ((2, 0), (4, 2))]
    assert not set(swarms[0]) & set(swarms[1]) and len(set(swarms[0]) | set(swarms[1])) == 6
    with pytest.raises(ValueError, match="start \\+ n_robots"):
        studies.study_config(n_robots=5, draw_block=[6, 2])
    with pytest.raises(ValueError, match="integers"):
        studies.study_config(draw_block=[6.0, 0])
    assert studies.study_config(draw_block=None) == studies.study_config()


def test_draw_block_with_a_draw_seed_shares_the_draw_across_seeds(monkeypatch):
    """[total, start, draw_seed]: cells of different seeds (own starts and streams) draw their blocks from
    one draw, so they can be disjoint; a one-robot pool gives copies of its robot."""
    from hexlib import studies

    syn = _syn_v2(4)
    monkeypatch.setattr(A, "load_atlas_v2", lambda pool, directory=None, partial=False: syn)

    def cell(start, seed, atlas=syn):
        cfg = dict(algorithm="pso", n_robots=3, n_iter=2, atlas="v2", draw_block=[6, start, 77])
        res, _, robots, _ = studies.run_detail(cfg, np.random.default_rng(seed))
        return robots, res.initial_positions()

    (r0, x0), (r1, _), (r0b, x0b) = cell(0, 1), cell(3, 2), cell(0, 5)
    assert not set(r0) & set(r1) and len(set(r0) | set(r1)) == 6  # disjoint blocks of one draw
    assert np.array_equal(r0, r0b) and not np.allclose(x0, x0b)  # same block, another start
    other = studies.run_detail(dict(algorithm="pso", n_robots=3, n_iter=2, atlas="v2", draw_block=[6, 0, 78]),
                               np.random.default_rng(1))[2]
    assert not np.array_equal(r0, other)  # the draw seed, not the cell's seed, fixes the draw
    one = A.Atlas(**{**syn.__dict__, "speed_mm_s": syn.speed_mm_s[:1], "speed_se_mm_s": syn.speed_se_mm_s[:1],
                     "channels": syn.channels[:1], "valid": syn.valid[:1], "hidden": syn.hidden[:1]})
    monkeypatch.setattr(A, "load_atlas_v2", lambda pool, directory=None, partial=False: one)
    assert list(studies.run_detail(dict(algorithm="pso", n_robots=3, n_iter=2, atlas="v2", draw_block=[6, 3, 77]),
                                   np.random.default_rng(1))[2]) == [0, 0, 0]
    with pytest.raises(ValueError, match="draw_seed must be >= 0"):
        studies.study_config(n_robots=3, draw_block=[6, 0, -1])
    with pytest.raises(ValueError, match="integers"):
        studies.study_config(n_robots=3, draw_block=[6, 0, 1, 2])


def test_registered_v2_pools_and_their_knobs():
    """The atlas-v2 pools of amendment 2: 1600 robots at the calibrated model, the 3 x 2 robustness grid
    and uncalibrated-v1 at 400 each, the diversity pools; a knob setting reaches the robots."""
    assert A.POOLS_V2["d1.0"] == (1.0, 1600, 61001)
    rob = {k: v for k, v in A.POOL_V2_KNOBS.items() if k.startswith("V")}
    assert sorted(rob.values()) == [(v, s) for v in (110.0, 115.0, 120.0) for s in (0.0, 5e-5)]
    assert all(A.POOLS_V2[k][1] == 400 for k in rob) and A.POOLS_V2["d1.0-uncal"][1] == 400
    assert len({seed for _, _, seed in A.POOLS_V2.values()}) == len(A.POOLS_V2)  # every pool its own robots
    assert A.v2_pool_robots("V120-s0.05", 0, 1)[0].drive.voltage_v == 120.0
    assert A.v2_pool_robots("d1.0-uncal", 0, 1)[0].drive.voltage_v == 100.0
    assert A.v2_pool_robots("d1.0", 0, 1)[0].drive.voltage_v == 115.0


def _committed_parts():
    return sorted((A.ATLAS_DIR / "v2").glob("*/robots_*.npz"))


@pytest.mark.parametrize("path", _committed_parts(), ids=lambda p: f"{p.parent.name}/{p.stem}")
def test_committed_v2_parts_are_real_simulations(path):
    """Two random nodes of every committed atlas-v2 part re-simulated by the one re-simulation rule:
    the two-member mean bit for bit in the environment that built the part, elsewhere within
    max(0.01 mm/s, 4 SE) of a 32-member ensemble (the stored mean's SE from the fresh member SD / sqrt 2)."""
    from hexlib.reproducibility import recheck_trials

    pool = path.parent.name
    start, stop = (int(x) for x in path.stem.split("_")[1].split("-"))
    arrays, meta = A.read_v2_part(path, pool, start, stop + 1)
    rng = np.random.default_rng(sum(map(ord, path.stem)))
    r = rng.choice(np.flatnonzero(arrays["valid"]), 2)
    fi = rng.integers(0, A.ATLAS_FREQS_HZ.size, 2)
    di = rng.integers(0, A.ATLAS_DUTIES.size, 2)
    robots = A.v2_pool_robots(pool, start, stop + 1)
    (check,) = recheck_trials(arrays["speed_mm_s"][r, fi, di], [robots[i] for i in r], A.ATLAS_FREQS_HZ[fi],
                              A.ATLAS_DUTIES[di], stored_fingerprint=meta["environment"], what=f"atlas-v2 {path.stem}",
                              stored_members=meta["members"])
    assert check.n_compared == 2
    check.check()


def test_a_parameter_file_change_makes_v2_parts_stale(tiny, monkeypatch, tmp_path):
    import hexlib.params as params

    AB.build_atlas_v2("tiny", directory=tiny, robots_per_cell=2, progress=False, max_parts=1)
    assert A.v2_status("tiny", tiny)[(0, 2)] == "ok"
    text = params.NOMINAL_FILE.read_text()
    changed = tmp_path / "nominal_robot.toml"
    changed.write_text(text.replace('damping_ratio = { value = 0.03', 'damping_ratio = { value = 0.05'))
    assert changed.read_text() != text
    monkeypatch.setattr(params, "NOMINAL_FILE", changed)  # in the same process: no memo may hide it
    assert A.v2_status("tiny", tiny)[(0, 2)] == "stale"
    with pytest.raises(A.StaleAtlasError):
        A.load_atlas_v2("tiny", tiny, partial=True)


def test_partial_loads_refuse_a_gap(tiny):
    AB.build_atlas_v2("tiny", directory=tiny, robots_per_cell=1, progress=False)
    A.v2_part_path("tiny", 0, 2, tiny).unlink()
    with pytest.raises(FileNotFoundError, match="without a gap"):
        A.load_atlas_v2("tiny", tiny, partial=True)


def test_non_finite_or_negative_se_is_refused(tiny):
    AB.build_atlas_v2("tiny", directory=tiny, robots_per_cell=2, progress=False, max_parts=1)
    path = A.v2_part_path("tiny", 0, 2, tiny)
    arrays, meta = A.read_v2_part(path, "tiny", 0, 2)
    for bad, match in ((np.nan, "speed_se_mm_s of valid robots are not finite"), (-1.0, "negative speed_se_mm_s")):
        se = arrays["speed_se_mm_s"].copy()
        se[0, 0, 0] = bad
        A.save_v2_part(path, dict(arrays, speed_se_mm_s=se), {k: v for k, v in meta.items() if k != "content_sha256"})
        with pytest.raises(A.AtlasError, match=match):
            A.read_v2_part(path, "tiny", 0, 2)
