"""The one comparison vocabulary of study tables (hexlib.comparisons)."""

import numpy as np
import pandas as pd
import pytest

from hexlib import comparisons as cmp
from hexlib.statistics import paired_difference, t_interval


def _table(seed=0, n_seeds=8, n_iter=5):
    rng = np.random.default_rng(seed)
    rows = []
    for label, shift in (("a", 0.0), ("b", 0.3), ("c", -0.2)):
        for s in range(n_seeds):
            base = rng.normal(2.0, 0.5)
            for it in range(n_iter):
                rows.append(dict(label=label, seed=s, iteration=it, mean_speed_mm_s=base + shift * it / n_iter,
                                 frac_oracle=rng.uniform(0.2, 0.9)))
    return pd.DataFrame(rows)


def test_paired_differences_are_the_project_paired_difference_by_seed():
    t = _table()
    out = cmp.paired_differences(t, [("a", "b"), ("a", "c")])
    assert list(out.columns) == list(cmp.PAIRED_COLUMNS) and len(out) == 2
    last = t[t["iteration"] == 4].pivot(index="seed", columns="label", values="mean_speed_mm_s")
    r = paired_difference((last["b"] - last["a"]).to_numpy())
    row = out.iloc[0]
    assert (row["mean_diff"], row["ci_lo"], row["ci_hi"], row["p_greater"], row["p_wilcoxon"]) == (
        r.mean, r.ci_lo, r.ci_hi, r.p_greater, r.p_wilcoxon)
    assert row["interval"] == "t" and row["iteration"] == "last" and row["n_seeds"] == 8
    assert np.isnan(row["p_tost"]) and np.isnan(row["margin"])
    assert row["prob_ci_lo"] <= row["prob_b_better"] <= row["prob_ci_hi"]


def test_paired_differences_bootstrap_margin_and_iteration():
    t = _table()
    a = cmp.paired_differences(t, [("a", "b")], interval="bootstrap", rng=np.random.default_rng(3), n_boot=500,
                               margin=0.5, iteration=2)
    b = cmp.paired_differences(t, [("a", "b")], interval="bootstrap", rng=np.random.default_rng(3), n_boot=500,
                               margin=0.5, iteration=2)
    pd.testing.assert_frame_equal(a, b)  # seeded
    t_row = cmp.paired_differences(t, [("a", "b")], iteration=2).iloc[0]
    row = a.iloc[0]
    assert row["interval"] == "bootstrap" and row["iteration"] == 2 and row["margin"] == 0.5
    assert row["ci_lo"] != t_row["ci_lo"] and row["mean_diff"] == t_row["mean_diff"]
    assert 0.0 <= row["p_tost"] <= 1.0


def test_paired_differences_refuse_bad_requests():
    t = _table()
    with pytest.raises(ValueError, match="'z' is not in the table"):
        cmp.paired_differences(t, [("a", "z")])
    with pytest.raises(ValueError, match="interval='wald'"):
        cmp.paired_differences(t, [("a", "b")], interval="wald")
    with pytest.raises(ValueError, match="rng must be a numpy.random.Generator"):
        cmp.paired_differences(t, [("a", "b")], interval="bootstrap")
    with pytest.raises(ValueError, match="at least 2 paired seeds"):
        cmp.paired_differences(t[t["seed"] == 0], [("a", "b")])
    with pytest.raises(ValueError, match="metric='speed'"):
        cmp.paired_differences(t, [("a", "b")], metric="speed")
    with pytest.raises(ValueError, match="iteration=9"):
        cmp.paired_differences(t, [("a", "b")], iteration=9)


def test_bands_and_final_summary_match_the_t_interval():
    t = _table()
    b = cmp.bands(t)
    assert list(b.columns) == ["label", "iteration", "mean", "sd", "n_seeds", "lo", "hi"]
    g = t[(t["label"] == "c") & (t["iteration"] == 3)]["mean_speed_mm_s"]
    row = b[(b["label"] == "c") & (b["iteration"] == 3)].iloc[0]
    np.testing.assert_allclose([row["mean"], row["lo"], row["hi"]], t_interval(g.to_numpy()), rtol=1e-14)
    assert list(b["label"].unique()) == ["a", "b", "c"]   # the table's order, not sorted
    s = cmp.final_summary(t, ["mean_speed_mm_s", "frac_oracle"])
    assert list(s.columns[:3]) == ["label", "n_seeds", "trials_per_robot"]
    assert s["trials_per_robot"].eq(5).all() and s["n_seeds"].eq(8).all()
    assert {"frac_oracle_sd", "frac_oracle_lo", "frac_oracle_hi"} <= set(s.columns)
    s2 = cmp.final_summary(t, "frac_oracle", iteration=1)
    assert s2["trials_per_robot"].eq(2).all()
    with pytest.raises(ValueError, match="level"):
        cmp.bands(t, level=1.5)
