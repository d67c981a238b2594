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
