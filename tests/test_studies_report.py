"""hexlib.book.studies_report and NotebookRun.overlap_report on a synthetic atlas (no simulation)."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from hexlib import studies as st
from hexlib.book import setup
from hexlib.book import studies_report as sr
from hexlib.comparisons import final_summary, final_values


def test_overlap_report_rows_saved_and_staged(syn_pool, tmp_path):
    nb = setup("98_", tmp_path / "fig", tmp_path / "res")
    t = nb.overlap_report(syn_pool, [5, 10], range(4))
    assert list(t["n_robots"]) == [5, 10] and "stage" not in t
    assert t.iloc[0].to_dict() == st.swarm_overlap(syn_pool, 5, range(4))
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "res" / "98_swarm_overlap.csv"), t)
    t = nb.overlap_report([syn_pool, "syn2"], 5, range(3))
    assert list(t["pool"]) == [syn_pool, "syn2"]
    t = nb.overlap_report(syn_pool, 5, {"selection": range(3), "confirmation": range(100, 103)})
    assert list(t.columns)[-1] == "stage" and list(t["stage"]) == ["selection", "confirmation"]
    assert t.iloc[1].drop("stage").to_dict() == st.swarm_overlap(syn_pool, 5, range(100, 103))


def test_statistics_pipeline_on_atlas_runs(syn_pool):
    table = sr.algorithm_runs(["pso", "cpso", "sa", "random"], range(3), pool=syn_pool, n_robots=10, n_iter=4, n_jobs=1)
    summary = sr.statistics_summary(table, 2)
    assert list(summary["label"]) == ["pso", "cpso[feature]", "sa", "random"]
    expect = final_values(table, "mean_speed_mm_s", 2).groupby("label")["mean_speed_mm_s"].mean()
    assert summary.set_index("label")["mean_speed_iter10_mm_s"].to_dict() == expect.to_dict()
    paired = sr.statistics_paired(table, 2, np.random.default_rng(0))
    assert len(paired) == 8 and list(paired["iteration"])[:2] == [2, "last"]
    large_paired = sr.large_paired(table, 2, np.random.default_rng(1))
    assert list(large_paired.columns)[0] == "n_robots" and set(large_paired["n_robots"]) == {10}
    fid = pd.DataFrame({"simulated_mm_s": [1.0, 2.0, 3.0], "atlas_mm_s": [1.1, 1.9, 3.3]})
    fid["error_mm_s"] = fid["atlas_mm_s"] - fid["simulated_mm_s"]
    assert sr.fidelity_text(fid).startswith("3 off-grid points: median |error| 0.100 mm/s")
    last = table[table["iteration"] == 3]
    cmp_sim = last[last["label"].isin(["pso", "random"])].assign(objective="atlas")
    text = sr.statistics_headline(table, summary, paired, fid, cmp_sim, large_paired, sim_n_iter=4)
    assert text.startswith("3 swarms of 10 robots from pool syn, 4 trials per robot")
    assert "10 robots, cpso - pso (frac_oracle, iteration last)" in text
    assert "n_robots" not in table.drop(columns=sr.CONFIG_COLUMNS)
    for fig in (sr.statistics_figure(table), sr.paired_figure(paired), sr.large_figure(table)):
        plt.close(fig)


def test_diversity_pipeline_pairs_every_pool(syn_pool):
    # the columns of sr.pool_table the study reads (synthetic atlases carry no slope to stand on)
    pools = pd.DataFrame({"pool": [syn_pool, "syn2"], "diversity": [1.0, 2.0], "cannot_stand": [0, 0]})
    table = sr.diversity_runs(pools, ["pso", "cpso", "random"], range(3), n_robots=8, n_iter=3, n_jobs=1)
    assert set(sr.DIVERSITY_COLUMNS) <= set(table.columns)
    summ = sr.diversity_summary(table, pools)
    paired = sr.diversity_paired(table, pools, np.random.default_rng(0))
    assert len(paired) == 2 * 2 * 2 and set(paired["diversity"]) == {1.0, 2.0}
    text = sr.diversity_headline(table, summ, paired, pools)
    assert text.startswith("3 swarms of 8 per diversity level, 3 trials per robot")
    plt.close(sr.diversity_figure(summ, paired, ["pso", "cpso", "random"], n_iter=3))


def test_reclustering_pipeline_tables_text_and_figure(syn_pool):
    table = sr.reclustering_runs([2], range(3), pool=syn_pool, n_robots=10, n_iter=4, n_jobs=1)
    assert list(dict.fromkeys(table["label"])) == ["pso", "cpso once", "cpso every 2"]
    assert set(sr.RECLUSTERING_COLUMNS) <= set(table.columns)
    paired = sr.paired_against(table, ["pso", "cpso once"], ["frac_oracle"], np.random.default_rng(0))
    assert list(zip(paired["a"], paired["b"])) == [("pso", "cpso once"), ("pso", "cpso every 2"),
                                                   ("cpso once", "pso"), ("cpso once", "cpso every 2")]
    summ = final_summary(table, ["mean_speed_mm_s", "frac_oracle", "mean_regret_mm_s"])
    text = sr.reclustering_headline(summ, paired)
    assert len(text.splitlines()) == 3 + 4 and "cpso every 2 - cpso once:" in text
    assert sr.runs_text(table).startswith("9 runs, 36 rows")
    fig = sr.reclustering_figure(table, paired)
    assert "over 3 swarms" in fig.axes[0].get_title()
    plt.close(fig)


def test_sensing_pipeline_maps_the_grouping_quality(syn_pool):
    variants = ["speed", "hidden"]
    table = sr.sensing_runs(variants, range(2), pool=syn_pool, n_robots=10, n_iter=3, n_jobs=1)
    quality = sr.grouping_quality(variants, range(2), pool=syn_pool, n_robots=10, n_iter=3)
    assert list(zip(quality["sensing"], quality["seed"])) == [("speed", 0), ("speed", 1), ("hidden", 0), ("hidden", 1)]
    summ = sr.sensing_summary(table, quality)
    row = summ.set_index("label").loc["cpso[hidden]"]
    assert row["group_landscape_corr"] == quality.loc[quality["sensing"] == "hidden", "within"].mean()
    assert summ.set_index("label")["group_landscape_corr"].isna()["pso"]
    paired = sr.paired_against(table, ["pso"], ["frac_oracle"], np.random.default_rng(0))
    assert "pso: deployed/oracle" in sr.sensing_headline(summ, paired)
    plt.close(sr.sensing_figure(paired, quality))


def test_noise_pipeline_pairs_levels_and_algorithms(syn_pool):
    algorithms = ["pso", "cpso", "sa", "random"]
    table = sr.noise_runs([0.0, 0.5], algorithms, range(3), pool=syn_pool, n_robots=8, n_iter=3, n_jobs=1)
    assert set(sr.NOISE_COLUMNS) <= set(table.columns)
    summ = sr.noise_summary(table)
    paired = sr.noise_paired(table, [0.0, 0.5], algorithms, np.random.default_rng(0))
    assert len(paired) == 3 + 3 + len(algorithms) and "sa noise 0.5 - sa noise 0" in sr.noise_headline(summ, paired)
    plt.close(sr.noise_figure(summ, algorithms))


def test_sensitivity_best_and_confirmation(syn_pool):
    configs = sr.sensitivity_configs(max_group=[5, 10], w_group=[0.0, 0.8], w_swarm=[0.4], w_self=[0.2],
                                     w_inertia=[0.1, 0.4], pool=syn_pool, n_robots=8, n_iter=3)
    assert set(sr.TABLE_I.values()) <= {c["label"] for c in configs}
    sel = st.run_study(configs, range(3))
    grid = sr.sensitivity_grid(sel, "frac_oracle")
    best = sr.best_settings(grid)
    for a, lab in best.items():
        assert grid.loc[grid["label"] == lab, "mean"].item() == grid.loc[grid["algorithm"] == a, "mean"].max()
    gain = sr.confirm_best(configs, sel, best, range(100, 103), metric="frac_oracle", rng=np.random.default_rng(0),
                           n_jobs=1)
    assert set(gain["algorithm"]) == {"cpso", "pso"}
    assert sr.cpso_map(grid).shape == (2, 2)
    assert "CPSO grid (selection, 3 swarms)" in sr.sensitivity_headline(grid, gain, n_seeds=3)
