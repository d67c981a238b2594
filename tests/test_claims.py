"""Judging the claims by the frozen rules of data/claims.toml (hexlib.claims)."""

import numpy as np
import pandas as pd
import pytest

import hexlib.atlas as A
from hexlib import claims as C
from hexlib.studies import run_study, study_config


def test_claims_file_has_a_rule_for_every_claim_and_the_family_settings():
    cl = C.load_claims()
    assert cl["meta"]["family_correction"] == "holm" and cl["meta"]["alpha"] == 0.05
    for name, c in cl["claims"].items():
        for key in ("where", "paper", "role", "metric", "data", "rule"):
            assert c.get(key), (name, key)
    assert "interpretation" in cl


def test_holm_matches_the_step_down_definition():
    p = [0.01, 0.04, 0.03, 0.005, np.nan]
    np.testing.assert_allclose(C.holm(p)[:4], [0.03, 0.06, 0.06, 0.02])
    assert np.isnan(C.holm(p)[4])
    assert np.all(C.holm([0.5, 0.9]) <= 1.0)


def test_settling_iteration():
    assert C.settling_iteration([0, 1, 2, 3, 3, 3]) == 3
    assert C.settling_iteration([3, 3, 3]) == 0
    assert C.settling_iteration([1, 10, 1.04, 1.0], reference=3) == 2
    assert C.settling_iteration([2.0, 1.0, 1.0, 5.0], reference=2) == 1   # values after the reference ignored
    with pytest.raises(ValueError, match="finite"):
        C.settling_iteration([1.0, np.nan])


def test_verdict_words_follow_the_rules():
    """Every rule of the claims file, through its typed spec (the thresholds of [decisions])."""
    sp = C.specs()

    def v(claim, estimate, p_holm=np.nan, ci_lo=np.nan, ci_hi=np.nan, close=None):
        return sp[claim].rule.verdict(estimate, ci_lo, ci_hi, p_holm, close=close)

    assert v("cpso_gain_fig10", 0.2, 0.01, 0.1, 0.3) == "reproduced"
    assert v("cpso_gain_fig10", -0.2, 1.0, -0.3, -0.1) == "contradicted"
    assert v("cpso_gain_fig10", 0.05, 0.2, -0.1, 0.2) == "not shown"
    assert v("cpso_gain_fig10", 0.2, np.nan, 0.1, 0.3) == "not shown"   # no p-value: no test passed
    assert v("pso_vs_sa", 0.7, 0.001, 0.6, 0.8) == "reproduced"
    assert v("pso_vs_sa", 0.5, 0.001, 0.4, 0.6) == "not reproduced"
    assert v("pso_vs_sa", 1.2, 0.99, 1.1, 1.3) == "contradicted"
    assert v("sa_acceptance", 15) == "reproduced" and v("sa_acceptance", 9) == "not reproduced"
    assert v("sa_acceptance", 10) == "reproduced" and v("sa_acceptance", 30) == "reproduced"
    assert v("pso_settling_50", 3) == "reproduced" and v("pso_settling_50", 10) == "not reproduced"
    assert v("flat_by_10", 16) == "not reproduced" and v("flat_by_10", 15) == "reproduced"
    assert v("more_robots_fewer_iterations", -0.3, 0.01, close=0.05) == "reproduced"
    assert v("more_robots_fewer_iterations", -0.3, 0.01, close=0.20) == "not reproduced"
    assert v("more_robots_fewer_iterations", -0.3, 0.2, close=0.05) == "not reproduced"
    assert v("speed_classes", 0.05) == "reproduced" and v("speed_classes", 0.04) == "not reproduced"
    assert v("individual_unstable", 0.70) == "reproduced" and v("individual_unstable", 0.71) == "not reproduced"
    assert v("population_slight_gain", 0.1, 0.01, 0.05, 0.15) == "reproduced"
    assert v("population_slight_gain", 0.0, 0.01, -0.05, 0.05) == "not reproduced"   # (0, 0.5]: 0 is outside
    assert v("population_slight_gain", -0.3, 1.0, -0.4, -0.2) == "contradicted"
    assert v("diversity_hurts_pso", -0.3, 0.01) == "reproduced"
    assert v("diversity_hurts_pso", 0.3, 0.9) == "contradicted" and v("diversity_hurts_pso", -0.1, 0.3) == "not shown"
    assert v("pso_level_200", 1.0) == "reported"
    assert sp["more_robots_fewer_iterations"].rule.decide_code(0.11374) == "spearman<0&final_close:0.1137"
    with pytest.raises(ValueError, match="close"):
        v("more_robots_fewer_iterations", -0.3, 0.01)


def test_claim_specs_are_checked_against_the_file():
    from hexlib.claimspec import ARMS, Rule, arm_label, claim_specs

    cl = C.load_claims()
    sp = claim_specs(cl)
    assert list(sp) == list(cl["claims"])
    assert all(s.table in C.BLOCKS and s.title for s in sp.values())
    assert sp["cpso_sensing_helps"].pairs(200) == [("cpso[random]@200", "cpso@200"), ("cpso[one group]@200", "cpso@200")]
    assert arm_label("cpso[random]", 50, " (w 1.6)") == "cpso[random]@50 (w 1.6)" and ARMS["cpso[join]"].config
    broken = {**cl, "decisions": {k: v for k, v in cl["decisions"].items() if k != "sa_acceptance"}}
    with pytest.raises(ValueError, match="sa_acceptance"):
        claim_specs(broken)
    for bad, msg in (({"threshold": 3}, "unknown keys"), ({"arms": ["pso[fast]"]}, "pso\\[fast\\]"),
                     ({"contradicted": "sometimes"}, "contradicted"), ({"otherwise": "maybe"}, "otherwise")):
        edited = {**cl, "decisions": {**cl["decisions"], "sa_acceptance": {**cl["decisions"]["sa_acceptance"], **bad}}}
        with pytest.raises(ValueError, match=msg):
            claim_specs(edited)
    with pytest.raises(ValueError, match="valid arms"):
        arm_label("psoo", 10)
    with pytest.raises(ValueError, match="equivalent="):
        Rule("x", test=True, equivalence_margin_mm_s=0.1).verdict(0.0, -0.1, 0.1, 0.5)


@pytest.fixture
def syn_pools(tmp_path, monkeypatch):
    for name, n, d in (("syn", 60, 1.0), ("syn0", 1, 0.0), ("syn05", 30, 0.5), ("syn2", 30, 2.0)):
        A.save_atlas(A.synthetic_atlas(n, np.random.default_rng(len(name)), pool=name, diversity=d), tmp_path / f"{name}.npz")
    monkeypatch.setattr(A, "ATLAS_DIR", tmp_path)
    monkeypatch.setattr(C, "DIVERSITY_POOLS", {0.0: "syn0", 0.5: "syn05", 1.0: "syn", 2.0: "syn2"})
    monkeypatch.setattr(C, "FIG10_SIZES", (20, 10))
    monkeypatch.setattr(C, "SIZES", (5, 10, 20))
    return "syn"


def test_every_claim_gets_a_row_and_a_verdict_on_a_synthetic_pool(syn_pools):
    seeds = range(4)
    kw = dict(pool=syn_pools, sizes=C.FIG10_SIZES, n_iter=12, progress=False)
    tables = {
        "fig10": C.run_block("fig10", seeds, **kw),
        "controls": C.run_block("controls", seeds, **kw),
        "sa_pso": C.run_block("sa_pso", seeds, pool=syn_pools, progress=False),
        "indiv": C.run_block("indiv", seeds, pool=syn_pools, progress=False),
        "size": C.run_block("size", seeds, pool=syn_pools, sizes=C.SIZES, n_iter=12, progress=False),
        "diversity": C.run_block("diversity", seeds, pool=syn_pools, n_iter=12, n_robots=10, progress=False),
        "sa_accept": C.sa_acceptance(dict(algorithm="sa", n_robots=50, n_iter=100, pool=syn_pools, label="sa"),
                                     seeds),
    }
    out = C.judge(tables, rng=np.random.default_rng(0))
    again = C.judge(tables, rng=np.random.default_rng(0))
    pd.testing.assert_frame_equal(out, again)
    cl = C.load_claims()["claims"]
    assert set(out["claim"]) == set(cl)
    allowed = {"reproduced", "not reproduced", "contradicted", "not shown", "reported"}
    assert set(out["verdict"]) <= allowed
    fam = out["p_holm"].notna()
    assert fam.sum() >= 8 and np.all(out.loc[fam, "p_holm"] >= out.loc[fam, "p_raw"] - 1e-15)
    assert out.loc[out["role"] != "confirmatory", "verdict"].eq("reported").all()
    assert out["ours"].str.len().min() > 5


def test_sa_acceptance_matches_the_study_cell(syn_pools):
    cfg = dict(algorithm="sa", n_robots=12, n_iter=30, pool=syn_pools, label="sa")
    acc = C.sa_acceptance(cfg, [3])
    tab = run_study([cfg], [3], progress=False)
    frac = tab[tab["iteration"] > 0]["frac_accepted"].mean()
    assert acc["n_accepted"].mean() / 29 == pytest.approx(frac, rel=1e-12)
    with pytest.raises(ValueError, match="algorithm='sa'"):
        C.sa_acceptance(dict(cfg, algorithm="pso"), [0])


def test_group_sizes_follow_max_group_and_readings(syn_pools):
    base = dict(algorithm="cpso", n_robots=40, pool=syn_pools, label="c")
    for extra in ({}, {"cluster_method": "join"}, {"pack": False}, {"normalize": "rank"}):
        g = C.group_sizes(study_config(**base, **extra), [0, 1])
        assert g.groupby("seed")["size"].sum().eq(40).all() and g["size"].max() <= 10


def test_best_group_weight_picks_the_highest_final_mean():
    t = pd.DataFrame({"label": ["cpso@w=0.4", "cpso@w=0.8", "cpso@w=0.4", "cpso@w=0.8"], "iteration": [9] * 4,
                      "algorithm": "cpso", "w_group": [0.4, 0.8, 0.4, 0.8], "seed": [0, 0, 1, 1],
                      "mean_speed_mm_s": [1.0, 2.0, 1.5, 1.9]})
    assert C.best_group_weight(t) == 0.8
    with pytest.raises(ValueError, match="w_group"):
        C.best_group_weight(t.assign(algorithm="pso"))


def test_block_configs_are_valid_and_unknown_blocks_are_refused():
    for block in ("fig10", "controls", "readings", "sa_pso", "indiv", "w_group", "size", "baselines", "diversity"):
        cfgs = C.block_configs(block)
        labels = [study_config(**c)["label"] for c in cfgs]
        assert len(set(labels)) == len(labels), block
    assert any("w=2.4" in c["label"] for c in C.block_configs("w_group"))
    assert len(C.block_configs("controls", w_group=1.6, tag=" (w 1.6)")) == 10
    with pytest.raises(ValueError, match="valid blocks"):
        C.block_configs("fig11")


def test_fresh_simulator_cell_is_seeded_and_the_committed_table_is_checked(tmp_path):
    cfg = dict(algorithm="cpso", n_robots=3, n_iter=2)
    a = C.fresh_simulator_cell(cfg, np.random.default_rng(1))
    b = C.fresh_simulator_cell(cfg, np.random.default_rng(1))
    pd.testing.assert_frame_equal(a, b)
    assert list(a["iteration"]) == [0, 1] and np.all(np.isfinite(a["mean_speed_mm_s"]))
    with pytest.raises(ValueError, match="algorithm"):
        C.fresh_simulator_cell(dict(cfg, algorithm="sa"), np.random.default_rng(1))
    with pytest.raises(FileNotFoundError, match="python -m hexlib.claims simulate"):
        C.load_simulator_table(tmp_path)
    a.to_csv(tmp_path / "fig10_simulator.csv", index=False)
    (tmp_path / "fig10_simulator_digest.txt").write_text("0" * 64 + "\n")
    with pytest.raises(C.StaleClaimsError, match="python -m hexlib.claims simulate"):
        C.load_simulator_table(tmp_path)
    (tmp_path / "fig10_simulator_digest.txt").write_text(C.simulator_digest() + "\nsensing_feature z_L1_90\n")
    with pytest.raises(C.StaleClaimsError, match="computed with z_L1_90"):
        C.load_simulator_table(tmp_path)
    (tmp_path / "fig10_simulator_digest.txt").write_text(C.simulator_digest() + "\nsensing_feature z_L3_340\n")
    assert len(C.load_simulator_table(tmp_path)) == 2


def test_amendment2_verdict_outcomes_and_precedence():
    """The four outcomes of amendment 2's rule, in the registered precedence."""
    from hexlib.claims import amendment2_verdict
    from hexlib.statistics import paired_difference

    rng = np.random.default_rng(2)
    m = 0.15
    assert amendment2_verdict(paired_difference(rng.normal(0.3, 0.9, 700), margin=m), 0.001, margin=m) == "reproduced"
    assert amendment2_verdict(paired_difference(rng.normal(-0.4, 0.9, 700), margin=m), 0.9, margin=m) == "contradicted"
    assert amendment2_verdict(paired_difference(rng.normal(0.0, 0.9, 700), margin=m), 0.5, margin=m) == "equivalent"
    assert amendment2_verdict(paired_difference(rng.normal(0.1, 0.9, 20), margin=m), 0.3, margin=m) == "inconclusive"
    # below 0 and inside the margin at once: contradicted comes first
    both = paired_difference(rng.normal(-0.05, 0.2, 2000), margin=m)
    assert both.ci_hi < 0 and both.equivalent()
    assert amendment2_verdict(both, 1.0, margin=m) == "contradicted"
    with pytest.raises(ValueError, match="margin"):
        amendment2_verdict(paired_difference([0.1, 0.2, 0.3]), 0.5, margin=m)
