"""tools/reproduction_report.py: regenerated tables judged within their stated uncertainty."""

import importlib.util
from pathlib import Path

import pandas as pd

_spec = importlib.util.spec_from_file_location(
    "reproduction_report", Path(__file__).resolve().parents[1] / "tools" / "reproduction_report.py")
rep = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(rep)


def _claims(est, verdict):
    return pd.DataFrame({"claim": ["C1", "C2"], "estimate": est, "ci_lo": [e - 0.196 for e in est],
                         "ci_hi": [e + 0.196 for e in est], "verdict": verdict})


def test_values_within_and_outside_their_interval():
    old = _claims([1.0, 2.0], ["reproduced", "not shown"])
    # SE = 0.1 on each side: tolerance 4 * sqrt(2) * 0.1 = 0.566
    ok = rep.compare_table(old, _claims([1.5, 2.0], ["reproduced", "not shown"]))
    assert ok["n_outside"] == 0 and ok["n_within"] >= 1 and "within" in ok["status"]
    bad = rep.compare_table(old, _claims([1.6, 2.0], ["reproduced", "not shown"]))
    assert bad["n_outside"] == 1 and "estimate row 0" in bad["worst"]


def test_sd_over_seeds_unstated_values_and_labels():
    old = pd.DataFrame({"label": ["a"], "x_mm_s": [1.0], "x_mm_s_sd": [0.4], "n_seeds": [16], "single_mm_s": [3.0]})
    new = old.assign(x_mm_s=[1.39], single_mm_s=[3.3])  # SE 0.1 each: tolerance 0.566
    r = rep.compare_table(old, new)
    assert r["n_outside"] == 0 and r["n_unstated"] == 1 and "no stated uncertainty" in r["status"]
    only = rep.compare_table(old, old.assign(single_mm_s=[3.3]))
    assert only["status"] == "1 values changed, none with a stated uncertainty"
    assert rep.compare_table(old, old.assign(x_mm_s=[1.6]))["n_outside"] == 1
    assert "labels changed" in rep.compare_table(old, old.assign(label=["b"]))["status"]
    assert "structure changed" in rep.compare_table(old, old.drop(columns="single_mm_s"))["status"]


def test_changed_verdicts_are_listed():
    old = _claims([1.0, 2.0], ["reproduced", "not shown"])
    rows = rep.verdicts("13_claims.csv", old, _claims([1.0, 2.0], ["reproduced", "contradicted"]))
    changed = [v for v in rows if v["old"] != v["new"]]
    assert len(rows) == 2 and len(changed) == 1 and changed[0]["key"] == "C2"


def test_report_on_this_tree_names_every_results_table():
    text, n_changed = rep.build_report()
    names = sorted(p.name for p in (rep.ROOT / "data" / "results").glob("*.csv"))
    assert all(f"| {n} |" in text for n in names)
    assert text.startswith("# Reproduction report") and isinstance(n_changed, int)


def test_the_mm_s_floor_applies_to_mm_s_columns_only():
    """A fraction that moves by 0.008 with a stated SE of 0.0001 is outside its uncertainty (the 0.01
    floor is in mm/s); a speed that moves by 0.008 mm/s is within the floor."""
    old = pd.DataFrame({"frac_oracle": [0.5], "frac_oracle_lo": [0.4998], "frac_oracle_hi": [0.5002],
                        "speed_mm_s": [2.0], "speed_mm_s_lo": [1.9998], "speed_mm_s_hi": [2.0002]})
    frac = rep.compare_table(old, old.assign(frac_oracle=[0.508]))
    assert frac["n_outside"] == 1 and "frac_oracle" in frac["worst"]
    speed = rep.compare_table(old, old.assign(speed_mm_s=[2.008]))
    assert speed["n_outside"] == 0 and speed["n_within"] >= 1
    assert rep.floor_of("mean_speed_mm_s") == rep.floor_of("x_mm_s_sd") > 0 and rep.floor_of("p_holm") == 0.0
