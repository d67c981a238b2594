"""One environment: bit-identical numbers; another: agreement within the measured uncertainty."""

import json
import os
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import hexlib
from hexlib import Ensemble
from hexlib.reproducibility import (
    BIT_FIELDS,
    compare_simulated,
    describe,
    environment_fingerprint,
    fingerprint_id,
    read_fingerprint,
    recheck_trials,
    same_environment,
    write_fingerprint,
)

SHORT = dict(transient_s=0.05, window_s=0.05)


def test_fingerprint_names_what_decides_the_bits():
    fp = environment_fingerprint()
    for k in BIT_FIELDS + ("lock", "openblas_coretype", "os"):
        assert k in fp, k
    assert fp["numpy"] == np.__version__ and fp["python"] == platform.python_version()
    assert fp["blas"], "threadpoolctl found no BLAS library"
    assert fingerprint_id(fp) == fingerprint_id(json.loads(json.dumps(fp)))
    assert same_environment(fp, fp) and not same_environment(None, fp)
    other = dict(fp, numpy="0.0")
    assert not same_environment(other, fp)
    assert fingerprint_id(fp) in describe(fp) and "unknown" in describe(None)


@pytest.mark.skipif(platform.machine() != "x86_64", reason="OpenBLAS core types are x86-64 names")
def test_another_blas_kernel_is_another_environment():
    code = "import json; from hexlib.reproducibility import environment_fingerprint as f; print(json.dumps(f()))"
    env = dict(os.environ, OPENBLAS_CORETYPE="Sandybridge")
    other = json.loads(subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                                      check=True).stdout)
    here = environment_fingerprint()
    if os.environ.get("OPENBLAS_CORETYPE", "").lower() == "sandybridge":
        assert same_environment(other, here)
    else:
        assert not same_environment(other, here)
        assert other["openblas_coretype"] == "Sandybridge"


def test_fingerprint_file_round_trip(tmp_path):
    p = write_fingerprint(tmp_path / "t.env.json")
    assert same_environment(read_fingerprint(p))
    assert read_fingerprint(tmp_path / "absent.json") is None
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ValueError, match="bad.json"):
        read_fingerprint(tmp_path / "bad.json")


def test_same_environment_means_bit_identical():
    fp = environment_fingerprint()
    a = np.array([1.0, 2.0, 3.0])
    ok = compare_simulated(a, a.copy(), stored_fingerprint=fp, what="x")
    assert ok.passed and ok.rule == "bit-identical" and ok.n_compared == 3 and ok.n_bit_identical == 3
    bad = compare_simulated(a, np.nextafter(a, 9), stored_fingerprint=fp, what="x")
    assert not bad.passed and bad.n_outside == 3
    with pytest.raises(AssertionError, match="3 values compared bit for bit"):
        bad.check()


def test_another_environment_uses_the_statistical_rule():
    a = np.array([1.0, 2.0, 3.0])
    # no fingerprint: unknown environment -> max(0.01, 4 SE)
    ok = compare_simulated(a, a + [0.009, -0.2, 0.0], stored_se=[0.0, 0.06, 0.0], what="speeds")
    assert ok.passed and ok.rule == "statistical"
    bad = compare_simulated(a, a + [0.011, 0.0, 0.0], stored_se=0.0, what="speeds", labels=["n1", "n2", "n3"])
    assert not bad.passed and bad.n_outside == 1 and "n1" in str(bad) and "3 values compared statistically" in str(bad)
    # combined SE of both sides
    assert compare_simulated([0.0], [0.45], stored_se=[0.08], fresh_se=[0.08]).passed
    assert not compare_simulated([0.0], [0.46], stored_se=[0.08], fresh_se=[0.08]).passed


def test_statistical_rule_needs_a_measured_se_and_keeps_the_shape():
    with pytest.raises(ValueError, match="needs a measured SE"):
        compare_simulated([1.0], [1.009], what="speeds")
    # 2-D stored values with 2-D SEs (the golden file's [point, member] layout)
    a = np.array([[1.0, 1.1], [2.0, 2.2]])
    ok = compare_simulated(a, a + 0.2, stored_se=np.full((2, 2), 0.05), fresh_se=np.full((2, 2), 0.05))
    assert ok.passed and ok.n_compared == 4
    assert not compare_simulated(a, a + 0.3, stored_se=np.full((2, 2), 0.05), fresh_se=np.full((2, 2), 0.05)).passed


def test_golden_check_in_another_environment():
    """tools/reference_golden.py judges the committed reference by the statistical rule on a foreign
    machine (a faked fingerprint) and finds a shifted member outside."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("reference_golden", Path(__file__).resolve().parents[1] / "tools" / "reference_golden.py")
    golden = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(golden)
    data = golden.load()
    foreign = dict(data, environment=dict(data["environment"], cpu_model="another CPU"))
    m = golden.members(data)
    ok = golden.check_against(m[:, [0]], foreign, member_ids=[0])
    assert ok.rule == "statistical" and ok.passed and ok.n_compared == len(golden.POINTS)
    shifted = m[:, [0]].copy()
    shifted[0, 0] += 1.0
    bad = golden.check_against(shifted, foreign, member_ids=[0])
    assert bad.n_outside == 1 and "100 Hz, D 0.5, member 0" in str(bad)
    # the committed fingerprint: bit-identity where it was written (this CI machine), the rule elsewhere
    expected = "bit-identical" if same_environment(data["environment"]) else "statistical"
    here = golden.check_against(m[:, [0]], data, member_ids=[0])
    assert here.rule == expected and here.passed


def test_recheck_of_stored_ensemble_means_in_the_same_environment():
    r = hexlib.sample_swarm(2, np.random.default_rng(4))
    ens = Ensemble.full(3)
    det = hexlib.walking_speed(r, [300.0, 600.0], [0.5, 0.5], ensemble=ens, return_details=True, **SHORT)
    (same,) = recheck_trials(det.speed_mm_s, r, [300.0, 600.0], [0.5, 0.5], stored_fingerprint=environment_fingerprint(),
                             what="t", stored_ensemble=ens, settings=hexlib.SimSettings(**SHORT))
    assert same.rule == "bit-identical" and same.passed


def test_compare_refuses_bad_input():
    with pytest.raises(ValueError, match="stored has 2 values, fresh 1"):
        compare_simulated([1.0, 2.0], [1.0])
    with pytest.raises(ValueError, match="non-finite"):
        compare_simulated([np.nan], [1.0])
    with pytest.raises(ValueError, match="stored_se must be finite and >= 0; value 0 is -1.0"):
        compare_simulated([1.0], [1.0], stored_se=[-1.0])
    with pytest.raises(ValueError, match="nothing to compare"):
        compare_simulated([], [])


def test_ensemble_member_zero_is_the_plain_trial():
    r = hexlib.nominal_robot()
    f, d = np.array([300.0, 650.0, 900.0]), np.array([0.5, 0.5, 0.5])
    plain = hexlib.walking_speed([r] * 3, f, d, **SHORT)
    det = hexlib.walking_speed([r] * 3, f, d, ensemble=Ensemble(size=6, first=2), return_details=True, **SHORT)
    np.testing.assert_array_equal(det.member_speed_mm_s[:, 0], plain)
    m1 = hexlib.walking_speed([r] * 3, f, d, member=1, **SHORT)
    np.testing.assert_array_equal(det.member_speed_mm_s[:, 1], m1)
    assert not np.array_equal(m1, plain)
    # a phase member is the plain trial with the drive started later by frac(k * 0.618) periods
    from hexlib.model.sim import PHASE_STEP

    for k in (1, 5):
        mk = hexlib.walking_speed([r] * 3, f, d, member=k, **SHORT)
        manual = [hexlib.walking_speed(r, fi, di, settle_s=0.02 + np.mod(k * PHASE_STEP, 1.0) / fi, **SHORT)[0]
                  for fi, di in zip(f, d)]
        np.testing.assert_array_equal(mk, manual)
    dt_member = hexlib.walking_speed([r] * 3, f, d, ensemble=Ensemble.full(2, kind="dt"), return_details=True, **SHORT)
    np.testing.assert_array_equal(dt_member.member_speed_mm_s[:, 0], plain)
    # adaptive: the extra members run exactly where the first two spread beyond the agreement band
    spread = np.abs(det.member_speed_mm_s[:, 0] - det.member_speed_mm_s[:, 1])
    np.testing.assert_array_equal(det.n_members, np.where(spread > 0.005, 6, 2))
    for k in range(3):
        m = det.member_speed_mm_s[k, :det.n_members[k]]
        assert np.all(np.isfinite(m)) and np.all(np.isnan(det.member_speed_mm_s[k, det.n_members[k]:]))
        assert det.speed_mm_s[k] == pytest.approx(m.mean(), rel=1e-12)
        assert det.speed_se_mm_s[k] == pytest.approx(m.std(ddof=1) / np.sqrt(m.size), rel=1e-9)
    assert det.speed_se_mm_s.shape == det.speed_mm_s.shape
    # same seed-free perturbations: the ensemble is bit-identical when repeated
    again = hexlib.walking_speed([r] * 3, f, d, ensemble=Ensemble(size=6, first=2), return_details=True, **SHORT)
    np.testing.assert_array_equal(again.member_speed_mm_s, det.member_speed_mm_s)


def test_ensemble_input_errors():
    r = hexlib.nominal_robot()
    with pytest.raises(ValueError, match="Ensemble size=1"):
        Ensemble(size=1)
    with pytest.raises(ValueError, match="first=9 exceeds size=8"):
        Ensemble(size=8, first=9)
    with pytest.raises(ValueError, match="ensemble='x'"):
        hexlib.walking_speed(r, 300.0, 0.5, ensemble="x", **SHORT)
    with pytest.raises(ValueError, match="member=-1"):
        hexlib.walking_speed(r, 300.0, 0.5, member=-1, **SHORT)
    with pytest.raises(ValueError, match="offset"):
        hexlib.walking_speed(r, 300.0, 0.5, member=2, ensemble=True, **SHORT)
    det = hexlib.walking_speed(r, 300.0, 0.5, return_details=True, **SHORT)
    assert det.speed_se_mm_s is None
    with pytest.raises(ValueError, match="needs details measured with an ensemble"):
        det.feature("z", 2, 340.0, stat="mean_sd")


def test_recheck_in_the_building_environment_is_bit_for_bit():
    r = hexlib.sample_swarm(3, np.random.default_rng(4))
    f, d = np.array([250.0, 500.0, 800.0]), np.array([0.3, 0.5, 0.7])
    det = hexlib.walking_speed(r, f, d, return_details=True)
    here = environment_fingerprint()
    speed, feat = recheck_trials(det.speed_mm_s, r, f, d, stored_fingerprint=here, what="t",
                                 stored_feature=det.feature("z", 2, 340.0).astype(np.float32), feature=("z", 2, 340.0))
    assert speed.rule == feat.rule == "bit-identical" and speed.passed and feat.passed
    tampered = det.speed_mm_s.copy()
    tampered[1] = np.nextafter(tampered[1], 0)
    (bad,) = recheck_trials(tampered, r, f, d, stored_fingerprint=here, what="t")
    assert not bad.passed and bad.n_outside == 1
    # unknown environment: the statistical rule with a fresh ensemble, which a 1-ulp change passes
    (stat,) = recheck_trials(tampered, r, f, d, stored_fingerprint=None, what="t", ensemble=Ensemble.full(4))
    assert stat.rule == "statistical" and stat.passed and stat.n_compared == 3


def test_code_follows_the_registered_rule():
    from hexlib import reproducibility as R

    reg = R.registration()["resimulation"]
    assert reg["abs_floor_mm_s"] == R.ABS_FLOOR_MM_S and reg["n_se"] == R.N_SE
    assert hexlib.Ensemble().agree_mm_s == R.registration()["ensemble_choice"]["agree_mm_s"]


def test_coverage_study_small():
    from hexlib.book.model_analysis import ensemble_coverage

    nodes, summary, chosen = ensemble_coverage(("d1.0",), n_random=3, n_best=1, rng=np.random.default_rng(0), n_members=8)
    assert len(nodes) == 4 and set(summary["candidate"]) == {"first 2, size 8", "first 3, size 8"}
    assert summary["member_coverage"].between(0, 1).all() and summary["members_per_trial"].between(2, 8).all()
    assert chosen["size"] == 8 and chosen["verdict"]


def test_bit_identical_across_processes():
    """One environment: a fresh interpreter gives the same bits (speeds as hex floats)."""
    code = ("import numpy as np, hexlib; r = hexlib.sample_swarm(3, np.random.default_rng(11)); "
            "v = hexlib.walking_speed(r, [260.0, 610.0, 990.0], [0.3, 0.5, 0.7], transient_s=0.05, window_s=0.05); "
            "print(' '.join(float(x).hex() for x in v))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split()
    here = hexlib.walking_speed(hexlib.sample_swarm(3, np.random.default_rng(11)), [260.0, 610.0, 990.0],
                                [0.3, 0.5, 0.7], transient_s=0.05, window_s=0.05)
    assert out == [float(x).hex() for x in here]


def test_default_ensemble_is_the_registered_choice():
    """hexlib.Ensemble() is the candidate that notebook 00 (i) chose by the rule of data/reproducibility.toml."""
    import pandas as pd

    from hexlib.reproducibility import registration

    spec = registration()["ensemble_choice"]
    cov = pd.read_csv(Path(__file__).resolve().parents[1] / "data" / "results" / "00_ensemble_coverage.csv")
    allr = cov[cov["nodes"] == "all"]
    ok = allr[(allr["member_coverage"] >= spec["min_member_coverage"]) & (allr["rule_false_alarm"] <= spec["max_rule_false_alarm"])]
    pick = ok.sort_values(["members_per_trial", "size"]).iloc[0] if len(ok) else allr.sort_values("member_coverage").iloc[-1]
    assert (hexlib.Ensemble().first, hexlib.Ensemble().size) == (int(pick["first"]), int(pick["size"]))
