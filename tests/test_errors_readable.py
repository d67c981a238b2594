"""Bad input gets an error naming the parameter, the value and the valid range (never a raw numpy one)."""

import numpy as np
import pytest

import hexlib
import hexlib.params as params


@pytest.fixture(scope="module")
def robot():
    return hexlib.nominal_robot()


@pytest.mark.parametrize("kw, msg", [
    (dict(window_s="0.1"), r"window_s='0.1' is not a number: valid range is \[0.0001, 100\] s"),
    (dict(transient_s=None), r"transient_s=None is not a number"),
    (dict(dt_s=1e-4), r"dt_s=0.0001 is invalid: valid range is \[1e-08, 2e-05\] s.*bias the speeds"),
    (dict(dt_max_s=5e-5), r"dt_max_s=5e-05 is invalid"),
])
def test_bad_settings(robot, kw, msg):
    with pytest.raises(ValueError, match=msg):
        hexlib.walking_speed(robot, 500.0, 0.5, **kw)


@pytest.mark.parametrize("f, msg", [
    (None, r"frequency_hz=None is not a number: expected a number in \[5, 2500\]"),
    ("500", r"frequency_hz='500' is not a number"),
    ([500.0, None], r"frequency_hz holds a non-number"),
])
def test_bad_drive_parameters(robot, f, msg):
    n = 2 if isinstance(f, list) else 1
    with pytest.raises(ValueError, match=msg):
        hexlib.walking_speed([robot] * n, f, 0.5)


@pytest.mark.parametrize("args, kw, msg", [
    ((3,), dict(diversity="1"), r"diversity='1' is not a number: valid range is \[0, 5\]"),
    ((3,), dict(diversity=None), r"diversity=None is not a number"),
    ((3,), dict(diversity=7.0), r"diversity=7.0 is invalid: valid range is \[0, 5\]"),
    ((None,), {}, r"n=None is invalid: the number of robots must be an integer >= 1"),
    ((float("nan"),), {}, r"n=nan is invalid"),
    ((2.5,), {}, r"n=2.5 is invalid"),
])
def test_bad_swarm_arguments(args, kw, msg):
    with pytest.raises(ValueError, match=msg):
        hexlib.sample_swarm(*args, np.random.default_rng(0), **kw)


def _write(tmp_path, text):
    p = tmp_path / "nominal_robot.toml"
    p.write_text(text)
    return p


def test_parameter_file_errors_name_file_section_and_key(tmp_path, monkeypatch):
    good = params.NOMINAL_FILE.read_text()
    cases = [
        (good.replace('damping_ratio = { value = 0.03,', 'damping_ratio = {'),
         r"nominal_robot\.toml.*\[leg\] damping_ratio has no 'value'"),
        ("\n".join(line for line in good.splitlines() if not line.startswith("[terrain]")) + "\n", r"nominal_robot\.toml"),
        (good.replace("[leg]", "[leg"), r"nominal_robot\.toml is not valid TOML"),
        (good.replace("[terrain]", "[terrain_x]"), r"nominal_robot\.toml has no \[terrain\] section"),
    ]
    for text, msg in cases:
        p = _write(tmp_path, text)
        monkeypatch.setattr(params, "NOMINAL_FILE", p)
        params.load_package_toml.cache_clear()
        with pytest.raises(ValueError, match=msg):
            params.nominal_robot()
    params.load_package_toml.cache_clear()


def test_missing_parameter_file_says_what_to_do(tmp_path, monkeypatch):
    monkeypatch.setattr(params, "NOMINAL_FILE", tmp_path / "nope.toml")
    with pytest.raises(FileNotFoundError, match=r"nope\.toml.*git checkout -- hexlib/data/nope\.toml"):
        params.nominal_robot()


def test_every_package_data_file_goes_through_the_one_reader(tmp_path, monkeypatch):
    """The paper's numbers and the chosen feature are read like the parameter files: errors name the file."""
    from hexlib import paper, sensing

    monkeypatch.setattr(paper, "PAPER_VALUES_FILE", tmp_path / "paper_values.toml")
    with pytest.raises(FileNotFoundError, match=r"git checkout -- hexlib/data/paper_values\.toml"):
        paper.value("fig10.pso_mean_mm_s")
    bad = _write(tmp_path, "measure = ")
    monkeypatch.setattr(sensing, "CHOSEN_FEATURE_FILE", bad)
    with pytest.raises(ValueError, match="is not valid TOML"):
        sensing.chosen_feature()


# ------------------------------------------------------------------- atlas robot indices and features


@pytest.fixture
def syn_atlas():
    from hexlib.atlas import synthetic_atlas

    return synthetic_atlas(12, np.random.default_rng(0), pool="syn")


@pytest.mark.parametrize("robots, msg", [
    ([0.5], r"; robots\[0\]=0.5 is not an integer"),
    ([[0, 1], [2, 3]], r"; got an array of shape \(2, 2\)"),
    (["a"], r"; robots\[0\]='a' is not an integer"),
    ([True, False], r"; robots\[0\]=True is not an integer"),
], ids=["non-integer", "2-d", "string", "mask"])
def test_atlas_robots_must_be_a_1d_sequence_of_integers(syn_atlas, robots, msg):
    from hexlib.atlas import AtlasObjective

    expect = r"robots must be a 1-d sequence of integers "
    with pytest.raises(ValueError, match=expect + r"\(robot indices of pool 'syn' in \[0, 11\]\)" + msg):
        AtlasObjective(syn_atlas, robots=robots)
    with pytest.raises(ValueError, match=expect + r"\(positions in this swarm of 3 in \[-3, 2\]\)" + msg):
        AtlasObjective(syn_atlas, [0, 1, 2]).subset(robots)


def test_atlas_valid_robot_indices_unchanged(syn_atlas):
    from hexlib.atlas import AtlasObjective

    obj = AtlasObjective(syn_atlas, np.array([3, 1, 3]))
    assert obj.robots.tolist() == [3, 1, 3] and obj.subset([-1, 0]).robots.tolist() == [3, 3]
    np.testing.assert_array_equal(syn_atlas.oracle_speed_mm_s((5, 2)), syn_atlas.oracle_speed_mm_s([5, 2]))


def test_atlas_feature_of_the_wrong_type_lists_the_valid_forms(syn_atlas):
    from hexlib.atlas import AtlasObjective

    forms = r'None, a FootPhaseFeature, a channel name, a list of them, "hidden" or "landscape"'
    with pytest.raises(ValueError, match=rf"feature must be {forms}; got 5$"):
        AtlasObjective(syn_atlas, [0, 1], feature=5)
    with pytest.raises(ValueError, match=rf"feature must be {forms}; got \[5\]"):
        AtlasObjective(syn_atlas, [0, 1], feature=[5])


def test_unknown_atlas_pool_lists_the_pools(tmp_path, monkeypatch):
    import hexlib.atlas as A

    with pytest.raises(ValueError, match=r"pool='d9.9' is not a known pool .*valid pools are \['d0.0', 'd0.5'"):
        A.load_atlas("d9.9")
    with pytest.raises(ValueError, match=r"pool='d9.9' is not a known pool"):
        A.load_atlas("d9.9", tmp_path)
    with pytest.raises(FileNotFoundError, match=r"build --pool d1.0"):  # a known pool: the build hint
        A.load_atlas("d1.0", tmp_path)
    A.save_atlas(A.synthetic_atlas(2, np.random.default_rng(0), pool="mine"), tmp_path / "mine.npz")
    assert A.load_atlas("mine", tmp_path).n_robots == 2  # an existing file still loads


# ------------------------------------------------------------------- simulator settings and sizes


def test_settings_must_be_a_simsettings(robot):
    with pytest.raises(ValueError, match=r"settings must be a hexlib SimSettings or None, got str \('x'\)"):
        hexlib.walking_speed([robot], 500.0, 0.5, settings="x")
    with pytest.raises(ValueError, match=r"got dict"):
        hexlib.walking_speed(robot, 500.0, 0.5, settings={"window_s": 0.2}, transient_s=0.1)


class _HugeBatch:
    """Claims 10**9 robots; iterating it would be the allocation the check must prevent."""

    def __len__(self):
        return 10**9

    def __iter__(self):
        raise AssertionError("the batch was iterated before its size was checked")


def test_requests_that_cannot_fit_in_memory_are_refused_before_allocating(robot):
    from hexlib._validation import memory_limit_bytes
    from hexlib.model.sim import step_counts

    with pytest.raises(ValueError, match=r"n=1000000000 is too large: 1000000000 robots would need about "
                                         r"[\d.]+ TiB \(.* per robot\), more than the memory limit of [\d.]+ GiB"):
        hexlib.sample_swarm(10**9, np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"len\(robots\)=1000000000 is too large: the batch would need about "
                                         r"[\d.]+ TiB .*more than the memory limit"):
        hexlib.walking_speed(_HugeBatch(), 500.0, 0.5)
    assert memory_limit_bytes() > 2**20
    assert step_counts([robot] * 3, 500.0, 0.5).shape == (3,)  # a batch that fits goes on


def test_memory_limit_is_the_one_in_the_message(robot, monkeypatch):
    import hexlib._validation as V

    monkeypatch.setattr(V, "memory_limit_bytes", lambda: 2**20)
    with pytest.raises(ValueError, match=r"len\(robots\)=100 is too large.*memory limit of 1 MiB"):
        hexlib.walking_speed([robot] * 100, 500.0, 0.5)
    with pytest.raises(ValueError, match=r"n=1000 is too large"):
        hexlib.sample_swarm(1000, np.random.default_rng(0))


# ------------------------------------------------------------------- swarm_variance.toml


def _variance_file_error(tmp_path, monkeypatch, old, new, n_replacements=1):
    good = params.VARIANCE_FILE.read_text()
    assert good.count(old) == n_replacements
    p = tmp_path / "swarm_variance.toml"
    p.write_text(good.replace(old, new))
    monkeypatch.setattr(params, "VARIANCE_FILE", p)
    params.load_package_toml.cache_clear()
    try:
        with pytest.raises(ValueError) as err:
            hexlib.sample_swarm(2, np.random.default_rng(0))
    finally:
        params.load_package_toml.cache_clear()
    return str(err.value)


@pytest.mark.parametrize("old, new, msg", [
    ("clip_lo = 0.7, clip_hi = 1.3", "clip_lo = 1.4, clip_hi = 1.3",
     r"swarm_variance\.toml: \[per_leg\] ei_scale has clip_lo=1\.4 > clip_hi=1\.3: clip_lo must be <= clip_hi"),
    ('com_offset_x_m = { kind = "add_normal", sigma = 1.0e-3', 'com_offset_x_m = { kind = "add_normal", sigma = -1.0e-3',
     r"swarm_variance\.toml: \[per_robot\] com_offset_x_m sigma=-0\.001 is invalid: a standard deviation must be >= 0"),
    ("clip_lo = 0.5, clip_hi = 1.5, ", "clip_lo = 0.5, ",
     r"swarm_variance\.toml: \[per_leg\] gain_scale \(kind 'scale_normal'\) has no 'clip_hi'"),
    ("phys_lo = -8.0, ", "",
     r"swarm_variance\.toml: \[terrain\] slope_deg \(kind 'range'\) has no 'phys_lo'"),
    ("chassis_mass_scale = ", "chassis_mass = ",
     r"swarm_variance\.toml: \[per_robot\] has no entry 'chassis_mass_scale'"),
], ids=["clip_lo>clip_hi", "negative-sigma", "missing-clip_hi", "missing-phys_lo", "missing-entry"])
def test_variance_file_errors_name_file_entry_and_key(tmp_path, monkeypatch, old, new, msg):
    import re

    text = _variance_file_error(tmp_path, monkeypatch, old, new)
    assert re.search(msg, text), text
    assert str(tmp_path) in text  # the file actually read


# ------------------------------------------------------------------- sweeps


def _sweep_cell(config, rng):
    import time

    time.sleep(config["sleep_s"])
    return {"x": float(rng.uniform())}


def test_cache_dir_that_is_a_file_is_refused_up_front(tmp_path):
    import warnings

    from hexlib.sweep import describe_sweep, run_sweep

    f = tmp_path / "cache.txt"
    f.write_text("not a directory")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "unreadable cache file" warning either
        with pytest.raises(ValueError, match=r"cache_dir='.*cache\.txt' is a file, not a directory"):
            run_sweep(_sweep_cell, [{"sleep_s": 0.0}], [0], cache_dir=f, progress=False)
        with pytest.raises(ValueError, match=r"cache_dir='.*cache\.txt/sub' is inside '.*cache\.txt', which is a file"):
            describe_sweep(_sweep_cell, [{"sleep_s": 0.0}], [0], cache_dir=f / "sub")
    assert f.read_text() == "not a directory"


class _InterruptingBar:
    """A progress bar whose first update raises ``error``: Ctrl-C (or a failure) in the sweep's own loop."""

    error = KeyboardInterrupt

    def __init__(self, *args, **kwargs):
        pass

    def update(self, n):
        raise self.error

    def close(self):
        pass


@pytest.mark.filterwarnings("ignore:.*tasks which were still being processed:UserWarning")
@pytest.mark.parametrize("error", [KeyboardInterrupt, OSError])
def test_interrupted_loky_sweep_shuts_its_workers_down(monkeypatch, error):
    import time

    import tqdm.auto

    import hexlib.sweep as S

    psutil = pytest.importorskip("psutil")
    calls = []
    shutdown = S._shutdown_loky_workers
    monkeypatch.setattr(S, "_shutdown_loky_workers", lambda: (calls.append(1), shutdown()))
    monkeypatch.setattr(tqdm.auto, "tqdm", type("Bar", (_InterruptingBar,), {"error": error}))
    configs = [{"sleep_s": 0.0}] + [{"sleep_s": 60.0 + i} for i in range(3)]  # the slow cells keep running

    def workers():
        return [p for p in psutil.Process().children(recursive=True) if "LokyProcess" in " ".join(p.cmdline())]

    with pytest.raises(error):  # re-raised
        S.run_sweep(_sweep_cell, configs, [0], n_jobs=2, backend="loky", progress=True)
    assert calls == [1]
    deadline = time.monotonic() + 10.0
    while workers() and time.monotonic() < deadline:
        time.sleep(0.2)
    assert workers() == []
