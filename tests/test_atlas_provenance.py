"""Atlas provenance: a file built from other inputs, a foreign, truncated or inconsistent file is refused
with an error naming the file and the rebuild command; the sweep cache dies with the atlas it read."""

import json
import shutil

import numpy as np
import pytest

import hexlib.atlas as A
import hexlib.atlas_build as AB
import hexlib.model
import hexlib.params as params
from hexlib.atlas import AtlasError, StaleAtlasError, load_atlas, save_atlas, synthetic_atlas

REBUILD = r"python -m hexlib\.atlas_build build --pool"


@pytest.fixture
def atlas_dir(tmp_path, monkeypatch):
    monkeypatch.setattr(A, "ATLAS_DIR", tmp_path)
    return tmp_path


def _tiny_registered(atlas_dir, monkeypatch):
    """A registered 1-robot pool on a 2 x 2 grid, stored with its inputs digest (no simulation)."""
    monkeypatch.setattr(A, "ATLAS_FREQS_HZ", np.array([50.0, 1000.0]))
    monkeypatch.setattr(A, "ATLAS_DUTIES", np.array([0.1, 0.9]))
    monkeypatch.setitem(A.POOLS, "tiny", (1.0, 1, 7))
    a = synthetic_atlas(1, np.random.default_rng(0), pool="tiny")
    a = A.Atlas(pool="tiny", diversity=1.0, frequency_hz=A.ATLAS_FREQS_HZ.copy(), duty_cycle=A.ATLAS_DUTIES.copy(),
                speed_mm_s=np.ones((1, 2, 2)), channels=np.zeros((1, 2, 2, len(A.CHANNELS))),
                channel_names=A.CHANNEL_NAMES, valid=np.ones(1, bool), hidden=a.hidden[:1],
                hidden_names=a.hidden_names, meta={"n_robots": 1, "inputs_digest": A.pool_digest("tiny")})
    save_atlas(a, atlas_dir / "tiny.npz")
    return a


def test_committed_atlases_carry_the_current_digest():
    for pool in A.POOLS:
        a = load_atlas(pool)
        assert a.meta["inputs_digest"] == A.pool_digest(pool)
        assert AB.atlas_status(pool) == "ok"


def test_model_version_change_makes_atlas_stale(atlas_dir, monkeypatch):
    _tiny_registered(atlas_dir, monkeypatch)
    assert load_atlas("tiny").n_robots == 1
    monkeypatch.setattr(hexlib.model, "MODEL_VERSION", "model-vX")
    with pytest.raises(StaleAtlasError, match=r"tiny\.npz is stale.*" + REBUILD + " tiny"):
        load_atlas("tiny")
    assert AB.atlas_status("tiny") == "stale"
    assert load_atlas("tiny", check=False).n_robots == 1  # still inspectable on request


def test_parameter_file_change_makes_atlas_stale(atlas_dir, monkeypatch, tmp_path):
    """The case that once went unnoticed: damping_ratio 0.03 -> 0.05 in the robot parameter file."""
    _tiny_registered(atlas_dir, monkeypatch)
    text = params.NOMINAL_FILE.read_text()
    assert 'damping_ratio = { value = 0.03' in text
    changed = tmp_path / "nominal_robot.toml"
    changed.write_text(text.replace('damping_ratio = { value = 0.03', 'damping_ratio = { value = 0.05'))
    monkeypatch.setattr(params, "NOMINAL_FILE", changed)
    with pytest.raises(StaleAtlasError, match=REBUILD):
        load_atlas("tiny")


def test_variance_and_settings_changes_make_atlas_stale(atlas_dir, monkeypatch):
    _tiny_registered(atlas_dir, monkeypatch)
    monkeypatch.setitem(A.POOLS, "tiny", (1.0, 1, 8))  # another pool seed = other robots
    with pytest.raises(StaleAtlasError):
        load_atlas("tiny")
    monkeypatch.setitem(A.POOLS, "tiny", (1.0, 1, 7))
    load_atlas("tiny")
    monkeypatch.setattr(A, "ATLAS_DUTIES", np.array([0.1, 0.8]))  # another grid
    with pytest.raises(StaleAtlasError):
        load_atlas("tiny")


def test_copied_pool_is_refused(atlas_dir):
    save_atlas(synthetic_atlas(4, np.random.default_rng(0), pool="synA"), atlas_dir / "synA.npz")
    shutil.copy(atlas_dir / "synA.npz", atlas_dir / "synB.npz")
    with pytest.raises(AtlasError, match=r"synB\.npz holds pool 'synA', not 'synB'.*" + REBUILD + " synB"):
        load_atlas("synB")


def test_wrong_shape_is_refused(atlas_dir):
    a = synthetic_atlas(4, np.random.default_rng(0), pool="syn")
    path = save_atlas(a, atlas_dir / "syn.npz")
    with np.load(path) as z:
        d = {k: z[k] for k in z.files}
    meta = json.loads(str(d["meta"]))
    meta["n_robots"] = 4
    d["meta"] = np.array(json.dumps(meta))
    d["speed_mm_s"] = d["speed_mm_s"][:3]
    np.savez_compressed(path, **d)
    with pytest.raises(AtlasError, match=r"array speed_mm_s has shape \(3, 39, 9\), its metadata says \(4, 39, 9\)"):
        load_atlas("syn")


@pytest.mark.parametrize("damage", ["truncate", "text", "foreign_npz", "pickle"])
def test_unreadable_files_name_the_file_and_the_fix(atlas_dir, damage):
    path = save_atlas(synthetic_atlas(4, np.random.default_rng(0), pool="syn"), atlas_dir / "syn.npz")
    if damage == "truncate":
        path.write_bytes(path.read_bytes()[:500])
    elif damage == "text":
        path.write_text("not an atlas")
    elif damage == "foreign_npz":
        np.savez(path, x=np.arange(3))
    else:
        np.savez(path, speed_mm_s=np.array([{"a": 1}], dtype=object), channels=0, valid=0, hidden=0,
                 frequency_hz=0, duty_cycle=0, meta=np.array([{"a": 1}], dtype=object))
    with pytest.raises(AtlasError, match=r"syn\.npz.*" + REBUILD + " syn") as e:
        load_atlas("syn")
    assert "allow_pickle" not in str(e.value)


def test_sweep_cache_dies_with_the_atlas(atlas_dir, monkeypatch, tmp_path):
    """A study cached on one atlas is recomputed after the atlas is rebuilt with other numbers."""
    import hexlib.studies as st

    a = synthetic_atlas(12, np.random.default_rng(0), pool="syn")
    save_atlas(a, atlas_dir / "syn.npz")
    cfg = [dict(pool="syn", algorithm="pso", n_robots=6, n_iter=3)]
    cache = tmp_path / "cache"
    t1 = st.run_study(cfg, [0], cache_dir=cache, progress=False)
    a10 = A.Atlas(**{**a.__dict__, "speed_mm_s": a.speed_mm_s * 10})
    save_atlas(a10, atlas_dir / "syn.npz")
    t2 = st.run_study(cfg, [0], cache_dir=cache, progress=False)
    col = "mean_speed_mm_s" if "mean_speed_mm_s" in t1 else t1.select_dtypes("number").columns[-1]
    np.testing.assert_allclose(t2[col].to_numpy(), 10 * t1[col].to_numpy(), rtol=1e-9)


def test_cli_check_and_if_stale(atlas_dir, monkeypatch, capsys):
    _tiny_registered(atlas_dir, monkeypatch)
    assert AB.main(["check", "--pool", "d1.0"]) in (0, 1)  # parses; real pools live elsewhere here
    monkeypatch.setattr(hexlib.model, "MODEL_VERSION", "model-vX")
    assert AB.atlas_status("tiny") == "stale"


def test_a_number_written_as_an_integer_is_the_same_input(atlas_dir, monkeypatch, tmp_path):
    """115 and 115.0 in a parameter file are one input: the canonical digest does not mark the atlas
    stale (the repr-based digest the files were first stamped with did)."""
    _tiny_registered(atlas_dir, monkeypatch)
    text = params.NOMINAL_FILE.read_text()
    assert "voltage_v = { value = 115.0," in text
    legacy = A.legacy_pool_digest("tiny")
    changed = tmp_path / "nominal_robot.toml"
    changed.write_text(text.replace("voltage_v = { value = 115.0,", "voltage_v = { value = 115,"))
    monkeypatch.setattr(params, "NOMINAL_FILE", changed)
    assert load_atlas("tiny").n_robots == 1
    assert A.legacy_pool_digest("tiny") != legacy


def test_edited_arrays_are_refused(atlas_dir, monkeypatch):
    """Doubled speeds or another grid under copied metadata, and a NaN node, are refused by name."""
    a = _tiny_registered(atlas_dir, monkeypatch)
    path = atlas_dir / "tiny.npz"
    with np.load(path) as z:
        d = {k: z[k] for k in z.files}
    np.savez_compressed(path, **dict(d, speed_mm_s=2 * d["speed_mm_s"]))
    with pytest.raises(AtlasError, match=r"tiny\.npz: its arrays do not match their stored sha256.*" + REBUILD):
        load_atlas("tiny")
    save_atlas(A.Atlas(**{**a.__dict__, "speed_mm_s": np.where(np.eye(2, dtype=bool)[None], np.nan, 1.0)}), path)
    with pytest.raises(AtlasError, match="2 speeds of valid robots are not finite"):
        load_atlas("tiny")
    save_atlas(A.Atlas(**{**a.__dict__, "frequency_hz": np.array([50.0, 975.0])}), path)  # self-consistent file
    with pytest.raises(StaleAtlasError, match=r"its grid \(2 x 2\) is not today's"):
        load_atlas("tiny")


def test_restamp_only_when_the_inputs_are_todays(atlas_dir, monkeypatch):
    a = _tiny_registered(atlas_dir, monkeypatch)
    path = atlas_dir / "tiny.npz"
    with np.load(path) as z:
        d = {k: z[k] for k in z.files}
    meta = json.loads(str(d["meta"]))
    old = {k: v for k, v in meta.items() if k != "content_sha256"}
    np.savez_compressed(path, **dict(d, meta=np.array(json.dumps(dict(old, inputs_digest=A.legacy_pool_digest("tiny"))))))
    with pytest.raises(AtlasError, match="carries no content hash.*restamp --pool tiny"):
        load_atlas("tiny")
    assert AB.main(["restamp", "--pool", "tiny"]) == 0
    b = load_atlas("tiny")
    assert A.content_digest(b) == A.content_digest(a) and b.meta["restamped_from"] == A.legacy_pool_digest("tiny")
    assert A.restamp_atlas("tiny") == "current"
    np.savez_compressed(path, **dict(d, meta=np.array(json.dumps(dict(old, inputs_digest="0" * 64)))))
    with pytest.raises(StaleAtlasError, match="cannot be restamped"):
        A.restamp_atlas("tiny")


#: content digests of the committed atlases, computed from their files as committed before the restamp
#: (bfe276e): a restamp or any later rewrite must leave the arrays the studies read untouched
COMMITTED_CONTENT = {
    "d1.0": "c0639a4be71922c946866c24cf69a44e85a4b69d08ba0b3d83a8f2357103f3fc",
    "d2.0": "dc335cd1239cd2775dc5774942404b3d81b0de4188bec6faa82a9ef5258d136c",
    "d0.5": "6c6006bcd84521e32973eb0f88fdef97d40032df1da110c7414b74bd2b767b97",
    "d0.0": "5b7e6b85ed2adba54e02014a26f09b61f1d0837deb132542306cc3cff0522741",
    "d1.0-uncal": "87c6bbc4b728ce0b06727f2bfd4b90ae967e81174205955987f2360fa50083af",
}


def test_committed_atlas_arrays_are_the_ones_the_studies_ran_on():
    assert set(COMMITTED_CONTENT) == set(A.POOLS)
    for pool, digest in COMMITTED_CONTENT.items():
        assert A.content_digest(load_atlas(pool)) == digest, pool
