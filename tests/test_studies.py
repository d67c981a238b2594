"""hexlib.studies and RandomSearch on a synthetic atlas (no simulation)."""

import numpy as np
import pandas as pd
import pytest

import hexlib.atlas as A
from hexlib.comparisons import bands, final_summary, final_values, paired_differences
from hexlib.optimize import RandomSearch, SearchSpace
from hexlib.studies import SENSING, initial_grouping_quality, study_cell, study_config
from hexlib.sweep import run_sweep


def test_random_search_draws_uniform_and_keeps_best(syn_pool):
    atlas = A.load_atlas(syn_pool)
    obj = A.AtlasObjective(atlas, np.arange(10))
    res = RandomSearch().run(obj, 30, rng=np.random.default_rng(1))
    h = res.history
    assert res.n_trials_ == 300 and h["iteration"].max() == 29
    sp = SearchSpace()
    lo, hi = sp.frequency_hz
    assert h["frequency_hz"].between(lo, hi).all() and h["duty_cycle"].between(*sp.duty_cycle).all()
    best = h.groupby("robot")["speed_mm_s"].max().to_numpy()
    np.testing.assert_array_equal(res.best_speed_mm_s_, best)
    # reproducible from the seed
    res2 = RandomSearch().run(obj, 30, rng=np.random.default_rng(1))
    pd.testing.assert_frame_equal(h, res2.history)


def test_study_config_validation():
    c = study_config(algorithm="cpso", sensing="hidden")
    assert c["label"] == "cpso[hidden]" and c["max_group"] == 10 and c["w_group"] == 0.8
    with pytest.raises(ValueError, match="unknown configuration keys"):
        study_config(alpha=1)
    with pytest.raises(ValueError, match="algorithm"):
        study_config(algorithm="ga")
    with pytest.raises(ValueError, match="sensing"):
        study_config(sensing="sonar")
    with pytest.raises(ValueError, match="noise_mm_s"):
        study_config(noise_mm_s=-1)


@pytest.mark.parametrize("algorithm", ["pso", "cpso", "sa", "random", "individual", "population"])
def test_study_cell_columns_and_invariants(syn_pool, algorithm):
    cfg = study_config(algorithm=algorithm, pool=syn_pool, n_robots=20, n_iter=12)
    out = study_cell(cfg, np.random.default_rng(4))
    assert list(out["iteration"]) == list(range(12))
    assert np.all(np.isfinite(out.select_dtypes("number").to_numpy()))
    # deployed speed never decreases without noise and never beats the oracle
    dep = out["mean_deployed_mm_s"].to_numpy()
    assert np.all(np.diff(dep) >= -1e-12)
    assert np.all(out["frac_oracle"] <= 1 + 1e-12) and np.all(out["mean_regret_mm_s"] >= -1e-12)
    assert np.all((out["mean_norm_score"] >= 0) & (out["mean_norm_score"] <= 1 + 1e-12))
    assert np.all(np.diff(out["mean_norm_score"]) >= -1e-12)
    np.testing.assert_allclose(out["mean_speed_mm_s"], out["mean_true_speed_mm_s"])  # noise 0
    again = study_cell(cfg, np.random.default_rng(4))
    pd.testing.assert_frame_equal(out, again)


def test_pairing_same_swarm_and_start(syn_pool):
    """Same seed -> same robots and the same iteration-0 trial for every algorithm."""
    rows = [study_cell(study_config(algorithm=a, pool=syn_pool, n_robots=20, n_iter=3), np.random.default_rng(9))
            for a in ("pso", "cpso", "random", "sa")]
    first = {r.loc[0, "mean_speed_mm_s"] for r in rows}
    oracle = {r.loc[0, "mean_oracle_mm_s"] for r in rows}
    assert len(first) == 1 and len(oracle) == 1


def test_noise_changes_measured_not_true(syn_pool):
    out = study_cell(study_config(pool=syn_pool, n_robots=20, n_iter=5, noise_mm_s=1.0), np.random.default_rng(2))
    assert not np.allclose(out["mean_speed_mm_s"], out["mean_true_speed_mm_s"])


def test_identical_robots_pool(syn_pool):
    out = study_cell(study_config(pool="syn0", n_robots=8, n_iter=5, algorithm="cpso"), np.random.default_rng(2))
    assert out["mean_oracle_mm_s"].nunique() == 1


def test_every_sensing_variant_runs(syn_pool):
    for s in SENSING:
        out = study_cell(study_config(algorithm="cpso", sensing=s, pool=syn_pool, n_robots=20, n_iter=4,
                                      recluster_every=2), np.random.default_rng(1))
        assert out["n_groups"].iloc[0] >= 2  # max_group 10 forces at least 2 groups of 20 robots


def test_clustering_on_families_beats_pso_on_synthetic(syn_pool):
    """Two-family synthetic pool: CPSO clustering on the (family-revealing) hidden parameters beats PSO."""
    configs = [study_config(algorithm="pso", pool=syn_pool, n_robots=40, n_iter=30),
               study_config(algorithm="cpso", sensing="hidden", pool=syn_pool, n_robots=40, n_iter=30)]
    table = run_sweep(study_cell, configs, range(8), n_jobs=1, progress=False)
    cmp = paired_differences(table, [("pso", "cpso[hidden]")], "mean_deployed_mm_s", interval="bootstrap",
                             rng=np.random.default_rng(0)).iloc[0]
    assert cmp["n_seeds"] == 8 and cmp["mean_diff"] > 0 and cmp["ci_lo"] > 0


def _toy_table():
    rows = []
    for seed in range(10):
        for lab, shift in (("a", 0.0), ("b", 1.0)):
            for it in range(3):
                rows.append({"label": lab, "seed": seed, "iteration": it, "m": it + shift + 0.1 * seed})
    return pd.DataFrame(rows)


def test_statistics_helpers():
    t = _toy_table()
    fv = final_values(t, "m")
    assert len(fv) == 20 and set(fv.columns) == {"label", "seed", "m"}
    assert np.allclose(fv[fv.label == "a"]["m"], 2 + 0.1 * np.arange(10))
    band = bands(t, "m")
    row = band[(band.label == "a") & (band.iteration == 2)].iloc[0]
    assert row["mean"] == pytest.approx(2.45) and row["lo"] < 2.45 < row["hi"] and row["n_seeds"] == 10
    cmp = paired_differences(t, [("a", "b")], "m", interval="bootstrap", rng=np.random.default_rng(0)).iloc[0]
    assert cmp["mean_diff"] == pytest.approx(1.0) and cmp["ci_lo"] == pytest.approx(1.0)
    assert cmp["prob_b_better"] == 1.0 and cmp["p_wilcoxon"] < 0.01
    assert 0.6 < cmp["prob_ci_lo"] < 1.0
    s = final_summary(t, ["m"])
    assert s.set_index("label").loc["b", "m"] == pytest.approx(3.45)
    with pytest.raises(ValueError, match="metric"):
        final_values(t, "nope")
    with pytest.raises(ValueError, match="'c'"):
        paired_differences(t, [("a", "c")], "m")
    with pytest.raises(ValueError, match="iteration=7"):
        final_values(t, "m", iteration=7)


def test_paired_differences_detect_no_difference():
    rng = np.random.default_rng(3)
    rows = [{"label": lab, "seed": s, "iteration": 0, "m": rng.normal()} for s in range(40) for lab in "ab"]
    cmp = paired_differences(pd.DataFrame(rows), [("a", "b")], "m", interval="bootstrap",
                             rng=np.random.default_rng(0)).iloc[0]
    assert cmp["ci_lo"] < 0 < cmp["ci_hi"] and cmp["p_two_sided"] > 0.01


def test_initial_grouping_quality_reproduces_the_run(syn_pool):
    from hexlib.sweep import DEFAULT_BASE_SEED, cell_rng

    cfg = study_config(algorithm="cpso", sensing="hidden", pool=syn_pool, n_robots=20, n_iter=2)
    q = initial_grouping_quality(cfg, 3)
    run = study_cell(cfg, cell_rng(DEFAULT_BASE_SEED, 3))
    assert q["n_groups"] == run["n_groups"].iloc[0]
    # hidden parameters reveal the two families, so groups are far more alike than the swarm
    assert q["within"] > q["overall"] + 0.3
    with pytest.raises(ValueError, match="cpso"):
        initial_grouping_quality(study_config(pool=syn_pool), 0)


def test_simulator_cell_scores_like_the_atlas_and_validates():
    """Simulator in the loop on the real pool robots: same swarm, start and oracle as the atlas cell,
    speeds within interpolation error; unsupported options are refused."""
    from hexlib.studies import simulator_cell

    with pytest.raises(ValueError, match="noise_mm_s = 0"):
        simulator_cell(study_config(noise_mm_s=0.5, n_robots=2, n_iter=1), np.random.default_rng(0))
    with pytest.raises(ValueError, match="atlas-only"):
        simulator_cell(study_config(algorithm="cpso", sensing="hidden", n_robots=2, n_iter=1),
                       np.random.default_rng(0))
    cfg = study_config(algorithm="random", n_robots=3, n_iter=1)
    sim = simulator_cell(cfg, np.random.default_rng(5))
    atl = study_cell(cfg, np.random.default_rng(5))
    # one off-grid trial per robot: same robots and oracle, speeds close (interpolation error only)
    assert sim["mean_oracle_mm_s"].iloc[0] == atl["mean_oracle_mm_s"].iloc[0]
    assert abs(sim["mean_speed_mm_s"].iloc[0] - atl["mean_speed_mm_s"].iloc[0]) < 1.0
    assert np.isfinite(sim.select_dtypes("number").to_numpy()).all()
