"""The lab state and its command line (hexlib.lab): a day on the bench, interrupted and resumed."""

import json

import numpy as np
import pandas as pd
import pytest

from hexlib.lab import Lab, LabStateError, main
from hexlib.optimize import ClusteredParticleSwarm, TwoFamilySwarm

N, ITER, SEED = 10, 6, 7


def _measure(obj, table, ids):
    """What the bench measures for the robots of ``table`` (the objective's robots by id)."""
    idx = [ids.index(r) for r in table["robot"]]
    x = np.zeros((obj.n_robots, 2))
    x[:, 0], x[:, 1] = 500.0, 0.5
    x[idx] = table[["frequency_hz", "duty_cycle"]].to_numpy()
    ev = obj.evaluate(x[:, 0], x[:, 1], need_feature=True)
    return pd.DataFrame({"robot": table["robot"], "speed_mm_s": ev.speed_mm_s[idx], "feature": ev.feature[idx]})


def test_a_lab_day_through_the_command_line_is_run_bit_for_bit(tmp_path, capsys):
    """new / ask / tell in two batches per iteration / status / deploy, every command a fresh process
    state loaded from the file (an interruption between any two): the same run as run()."""
    obj = TwoFamilySwarm(N, np.random.default_rng(4))
    ref = ClusteredParticleSwarm().run(obj, ITER, rng=np.random.default_rng(SEED), progress=False)
    state = tmp_path / "day1.lab"
    assert main(["new", "--algorithm", "cpso", "--robots", str(N), "--iterations", str(ITER), "--seed", str(SEED),
                 "--state", str(state)]) == 0
    ids = [f"R{i + 1:02d}" for i in range(N)]
    for k in range(ITER):
        assert main(["ask", "--state", str(state), "--out", str(tmp_path / "settings.csv")]) == 0
        asked = pd.read_csv(tmp_path / "settings.csv")
        assert (asked["iteration"] == k).all() and len(asked) == N
        measured = _measure(obj, asked, ids)
        for part, rows in enumerate((slice(0, 4), slice(4, None))):
            measured.iloc[rows].to_csv(tmp_path / f"m{k}_{part}.csv", index=False)
            assert main(["tell", "--state", str(state), str(tmp_path / f"m{k}_{part}.csv")]) == 0
    assert main(["status", "--state", str(state)]) == 0
    assert "(done)" in capsys.readouterr().out
    assert main(["deploy", "--state", str(state), "--out", str(tmp_path / "deploy.csv")]) == 0
    dep = pd.read_csv(tmp_path / "deploy.csv")
    np.testing.assert_array_equal(dep[["frequency_hz", "duty_cycle"]].to_numpy(), ref.best_params_)
    np.testing.assert_array_equal(dep["best_speed_mm_s"].to_numpy(), ref.best_speed_mm_s_)
    res = Lab.load(state).session.result()
    pd.testing.assert_frame_equal(res.history, ref.history)
    pd.testing.assert_frame_equal(res.clustering_, ref.clustering_)


def test_resume_mid_iteration_and_retire(tmp_path):
    obj = TwoFamilySwarm(N, np.random.default_rng(4))
    ids = [f"R{i + 1:02d}" for i in range(N)]
    lab = Lab.new(tmp_path / "s.lab", "pso", N, ITER, SEED)
    m = _measure(obj, lab.ask(), ids)
    lab.tell(m.iloc[:3])
    lab = Lab.load(tmp_path / "s.lab")  # interrupted after a batch
    assert lab.session.pending == ids[3:]
    lab.tell(m.iloc[3:])
    lab.retire("R05")
    lab = Lab.load(tmp_path / "s.lab")
    assert "R05" not in set(lab.ask()["robot"]) and lab.status()["retired"] == ["R05"]
    t = lab.ask()
    m = _measure(obj, t, ids)
    m.loc[m["robot"] == "R02", "speed_mm_s"] = np.nan  # R02 fell over
    lab.tell(m)
    dep = Lab.load(tmp_path / "s.lab").deploy()
    assert dep.loc[dep["robot"] == "R02", "measured_trials"].item() == 1
    assert dep["retired"].sum() == 1


def test_refused_states_and_bad_measurements_are_named(tmp_path):
    lab = Lab.new(tmp_path / "s.lab", "cpso", 3, 4, 0)
    with pytest.raises(LabStateError, match="exists"):
        Lab.new(tmp_path / "s.lab", "cpso", 3, 4, 0)
    rec = json.loads((tmp_path / "s.lab").read_text())
    for key, value, match in (("schema", "other/9", "schema"), ("hexlib_version", "0.0.1", "written by hexlib")):
        (tmp_path / "bad.lab").write_text(json.dumps(dict(rec, **{key: value})))
        with pytest.raises(LabStateError, match=match):
            Lab.load(tmp_path / "bad.lab")
    with pytest.raises(LabStateError, match="does not exist"):
        Lab.load(tmp_path / "none.lab")
    (tmp_path / "junk.lab").write_text("{not json")
    with pytest.raises(LabStateError, match="not a readable lab state"):
        Lab.load(tmp_path / "junk.lab")
    ok = pd.DataFrame({"robot": ["R01", "R02", "R03"], "speed_mm_s": [1.0, 2.0, 3.0], "feature": [0.1, 0.2, 0.3]})
    with pytest.raises(ValueError, match=r"lack column\(s\) \['speed_mm_s'\]"):
        lab.tell(ok.drop(columns="speed_mm_s"))
    with pytest.raises(ValueError, match=r"\['R09'\] are not in this run"):
        lab.tell(ok.assign(robot=["R01", "R02", "R09"]))
    with pytest.raises(ValueError, match=r"\['R01'\] appear more than once"):
        lab.tell(ok.assign(robot=["R01", "R01", "R03"]))
    with pytest.warns(UserWarning, match="m/s"):
        lab.tell(ok.assign(speed_mm_s=[0.001, 0.002, 0.003]))
    # an edited state: its stored settings are not what the optimiser asks on replay
    rec = json.loads((tmp_path / "s.lab").read_text())
    rec["events"][0]["asked"][0][0] += 1e-9
    (tmp_path / "edited.lab").write_text(json.dumps(rec))
    with pytest.raises(LabStateError, match="does not give the settings that were asked"):
        Lab.load(tmp_path / "edited.lab")


def test_command_line_errors_are_messages(tmp_path, capsys):
    assert main(["status", "--state", str(tmp_path / "none.lab")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["new", "--algorithm", "nope", "--robots", "2", "--state", str(tmp_path / "x.lab")]) == 2
    assert "nope" in capsys.readouterr().err
    assert main(["new", "--algorithm", "pso", "--robots", "2", "--state", str(tmp_path / "p.lab")]) == 0
    assert main(["tell", "--state", str(tmp_path / "p.lab"), str(tmp_path / "missing.csv")]) == 2
    assert "missing.csv does not exist" in capsys.readouterr().err
    assert main(["deploy", "--state", str(tmp_path / "p.lab")]) == 2
    assert "no iteration is complete" in capsys.readouterr().err
