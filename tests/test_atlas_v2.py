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
