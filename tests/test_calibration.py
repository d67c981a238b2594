"""hexlib.calibration: the pre-registered protocol is executed as written, and its tables are guarded."""


import numpy as np
import pandas as pd
import pytest

import hexlib.calibration as cal
from hexlib.reproducibility import environment_fingerprint
from hexlib.sweep import DEFAULT_BASE_SEED, cell_rng


def test_protocol_is_complete_and_consistent():
    p = cal.load_protocol()
    assert set(p["knobs"]) == set(cal.KNOBS)
    for k in p["knobs"].values():
        lo, hi = k["range"]
        assert lo <= k["prior_centre"] <= hi and k["prior_sd"] > 0
    assert {t["n_robots"] for t in p["targets"].values()} == {50, 200}
    assert len(p["held_out"]) >= 8
    for h in p["held_out"].values():
        assert h["rule"] and h["paper"] and h["metric"]
    assert len(cal.screen_configs(p, 1)) == 5 * 4 * 2


def test_knob_ranges_are_enforced():
    with pytest.raises(ValueError, match=r"drive_voltage_v=250.0 is outside the pre-registered range \[60.0, 200.0\]"):
        cal.check_knobs(250.0, 0.0)
    with pytest.raises(ValueError, match="root_height_sigma_m='x' is not a number"):
        cal.check_knobs(100.0, "x")
    assert cal.check_knobs(100, 0.0001) == (100.0, 0.0001)


def test_refine_line_is_clipped_to_the_range():
    p = cal.load_protocol()
    cfg = cal.screen_configs(p, 2, around={"drive_voltage_v": 190.0, "root_height_sigma_m": 5e-5})
    v = sorted({c["drive_voltage_v"] for c in cfg})
    assert v[0] == 170.0 and v[-1] == 200.0 and np.allclose(np.diff(v), 5.0)


def test_map_loss_follows_the_registered_formula():
    p = cal.load_protocol()
    pts = pd.DataFrame({"drive_voltage_v": [100.0, 130.0], "root_height_sigma_m": [5e-5, 0.0],
                        "m_pso_200_iter10": [3.55, np.nan], "m_pso_50_iter10": [3.905, 3.0]})
    out = cal.map_loss(pts, p)
    assert out["loss"].iloc[0] == pytest.approx(1.0)          # one tolerance off on one target, priors at centre
    assert np.isinf(out["loss"].iloc[1])                       # a diverged / missing level is never chosen


def test_variance_override_touches_only_the_root_height():
    from hexlib.params import variance_spec

    file_sigma = variance_spec()["per_leg"]["root_height_offset_m"]["sigma"]
    assert file_sigma != 1e-5
    spec = cal.variance_with(1e-5)
    base = variance_spec()
    assert spec["per_leg"]["root_height_offset_m"]["sigma"] == 1e-5
    assert base["per_leg"]["root_height_offset_m"]["sigma"] == file_sigma  # the file's value is not mutated
    spec["per_leg"]["root_height_offset_m"]["sigma"] = base["per_leg"]["root_height_offset_m"]["sigma"]
    assert spec == base


def test_level_cell_is_seeded_and_rechecks(tmp_path):
    cfg = dict(drive_voltage_v=120.0, root_height_sigma_m=5e-5, n_robots=3, n_iterations=3)
    a = cal.pso_level_cell(cfg, cell_rng(DEFAULT_BASE_SEED, 1))
    b = cal.pso_level_cell(cfg, cell_rng(DEFAULT_BASE_SEED, 1))
    pd.testing.assert_frame_equal(a, b)
    assert list(a["iteration"]) == [0, 1, 2] and np.all(np.isfinite(a["mean_speed_mm_s"]))
    stored = a.assign(seed=1, **cfg)
    stored.to_csv(tmp_path / "r.csv", index=False)
    back = pd.read_csv(tmp_path / "r.csv")
    here = environment_fingerprint()
    same = cal.recheck_run(back, seed=1, **cfg, stored_fingerprint=here)
    assert [x.rule for x in same] == ["bit-identical"] * 4 and all(x.n_compared == 3 for x in same)
    elsewhere = cal.recheck_run(back, seed=1, **cfg, stored_fingerprint=None, n_members=3)
    assert [x.rule for x in elsewhere] == ["statistical"] * 4
    tampered = back.assign(mean_speed_mm_s=np.nextafter(back["mean_speed_mm_s"].to_numpy(), 0))
    with pytest.raises(AssertionError, match="3 values compared bit for bit"):
        cal.recheck_run(tampered, seed=1, **cfg, stored_fingerprint=here)
    with pytest.raises(AssertionError, match="outside"):
        cal.recheck_run(back.assign(mean_speed_mm_s=back["mean_speed_mm_s"] + 0.5), seed=1, **cfg, n_members=3,
                        stored_fingerprint=None)
    with pytest.raises(ValueError, match="stored_fingerprint='x'"):
        cal.recheck_run(back, seed=1, **cfg, stored_fingerprint="x")


def test_stale_or_missing_tables_are_refused(tmp_path):
    with pytest.raises(FileNotFoundError, match="make calibration"):
        cal.load_tables(tmp_path)
    (tmp_path / "inputs_digest.txt").write_text("0" * 64 + "\n")
    with pytest.raises(cal.StaleCalibrationError, match="make calibration"):
        cal.load_tables(tmp_path)
    (tmp_path / "inputs_digest.txt").write_text(cal.protocol_digest() + "\n")  # the feature is not recorded
    with pytest.raises(cal.StaleCalibrationError, match="sensing feature"):
        cal.load_tables(tmp_path)
    (tmp_path / "inputs_digest.txt").write_text(cal.protocol_digest() + "\nsensing_feature z_L3_340\n")
    missing = r"stage1_runs.csv is missing \(hexlib looks for its data in \$HEXLIB_DATA_DIR.*run `python -m hexlib.calibration run screen`"
    with pytest.raises(FileNotFoundError, match=missing):
        cal.load_tables(tmp_path)


def test_committed_tables_are_current():
    """The committed tables of every attempt belong to the current model and protocol (else: make calibration)."""
    from hexlib.book.calibration import load_attempts

    attempts = load_attempts(len(cal.read_protocol(cal.CALIBRATION_FILE).get("amendment", [])))
    for a in attempts:
        t = a["tables"]
        assert set(t["targets"]["verdict"]) <= {"met", "not met"} and len(t["targets"]) == 2
        chosen = t["chosen_point"]
        assert cal.check_knobs(chosen["drive_voltage_v"], chosen["root_height_sigma_m"])
        # the chosen point is the minimum of the registered loss over what was screened
        pts = t["screen_points"]
        assert pts["loss"].iloc[0] == pts["loss"].min()
        assert (pts.iloc[0]["drive_voltage_v"], pts.iloc[0]["root_height_sigma_m"]) == (
            chosen["drive_voltage_v"], chosen["root_height_sigma_m"])
        if "heldout" in t:  # judged only where both targets were met
            assert (t["targets"]["verdict"] == "met").all()
            assert len(t["heldout"]) == len(a["protocol"]["held_out"])
    assert attempts[0]["tables"]["targets"]["verdict"].tolist() == ["not met", "not met"]  # registration 1


def test_variants_agree_with_the_parameter_files_and_the_calibration():
    import hexlib.params as params

    v = params.model_variants()
    default = params.load_package_toml(params.VARIANTS_FILE)["default"]["name"]
    robot = params.nominal_robot()
    spec = params.variance_spec()
    assert v[default]["drive_voltage_v"] == robot.drive.voltage_v
    assert v[default]["root_height_sigma_m"] == spec["per_leg"]["root_height_offset_m"]["sigma"]
    # calibrated-v1 is the point the last amendment confirmed
    n = len(cal.read_protocol(cal.CALIBRATION_FILE).get("amendment", []))
    t = cal.load_tables(amendment=n, required={"chosen_point", "targets"})
    assert (t["targets"]["verdict"] == "met").all()
    assert v["calibrated-v1"]["drive_voltage_v"] == t["chosen_point"]["drive_voltage_v"]
    assert v["calibrated-v1"]["root_height_sigma_m"] == t["chosen_point"]["root_height_sigma_m"]
    base, spec1 = params.model_variant("calibrated-v1")
    assert base.drive.voltage_v == 115.0 and spec1["per_leg"]["root_height_offset_m"]["sigma"] == 0.0
    with pytest.raises(ValueError, match="valid variants"):
        params.model_variant("nope")


def test_heldout_rerun_verdicts_beside_the_original():
    """The re-run's two Fig. 10 checks, computed on the original held-out runs, are the original rows
    (the refactored checks are the ones heldout.csv was made with); a changed run flags a change."""
    import pandas as pd

    from hexlib import calibration as C

    d = C.tables_dir(1)
    proto = C.load_protocol(amendment=1)
    original, runs = pd.read_csv(d / "heldout.csv"), pd.read_csv(d / "heldout_runs.csv")
    same = C.heldout_rerun_verdicts(original, runs, proto)
    assert list(same["check"]) == ["fig10_flat_by_10", "cpso_minus_pso_sign"] and not same["changed"].any()
    np.testing.assert_allclose(same["rerun_value"], same["original_value"], rtol=1e-12)
    boosted = runs.copy()
    sel = (boosted["kind"] == "iteration") & (boosted["algorithm"] == "cpso")
    boosted.loc[sel, "mean_speed_mm_s"] += 5.0
    row = C.heldout_rerun_verdicts(original, boosted, proto).set_index("check").loc["cpso_minus_pso_sign"]
    assert row["rerun_verdict"] == "reproduced" and row["changed"]


def test_heldout_rerun_is_read_only_with_todays_stamp(tmp_path, monkeypatch):
    from hexlib import calibration as C

    monkeypatch.setattr(C, "tables_dir", lambda amendment=None: tmp_path)
    assert C.load_heldout_rerun(1) is None
    (tmp_path / "heldout_rerun.csv").write_text("check,changed\nx,False\n")
    with pytest.raises(C.StaleCalibrationError, match="no stamp"):
        C.load_heldout_rerun(1)
    (tmp_path / "heldout_rerun_digest.txt").write_text(C.heldout_rerun_stamp(1))
    assert list(C.load_heldout_rerun(1)["check"]) == ["x"]
    (tmp_path / "heldout_rerun_digest.txt").write_text("0" * 64 + "\n" + C.feature_stamp() + "\n")
    with pytest.raises(C.StaleCalibrationError, match="rerun-heldout --amendment 1"):
        C.load_heldout_rerun(1)
