"""Amendment 2's parts (hexlib.powered): the registered seeds, the chunk files and the family of 14."""

import dataclasses
import re

import numpy as np
import pandas as pd
import pytest

import hexlib.atlas as A
from hexlib import powered as P
from hexlib.claims import StaleClaimsError, load_claims


def test_parts_follow_the_registration():
    a2 = load_claims()["amendment_2"]
    assert len(P.PARTS["central_200"].seeds) == a2["n_paired_swarms"]["n200"] == 710
    assert len(P.PARTS["central_50"].seeds) == a2["n_paired_swarms"]["n50"] == 520
    for part, text in (("central_200", "2000-2709"), ("central_50", "3000-3519")):
        s = P.PARTS[part].seeds
        assert text in a2["seeds"] and f"{s[0]}-{s[-1]}" == text
    interp = a2["interpretation"]["instrument_all"]
    for part, text in (("sa_pso", "100-119"), ("size", "400-419")):
        s = P.PARTS[part].seeds
        assert re.search(text, interp) and f"{s[0]}-{s[-1]}" == text
    assert "seeds 200-219" in load_claims()["amendment_2"]["claims"]["individual_below_coordinated"]["data"]
    for name, p in P.PARTS.items():
        for c in P.part_configs(name):
            assert c["atlas"] == "v2" and c["trial_spread"] is p.trial_spread
            assert c["pool"] == p.pool or p.kind == "diversity" and c["pool"] in ("d0.0", "d0.5", "d1.0", "d2.0")
    # the size sweep: the five swarms of a seed are consecutive disjoint blocks of one draw of 380
    blocks = sorted({(c["n_robots"], tuple(c["draw_block"])) for c in P.part_configs("size")})
    assert [b for _, (_, b) in blocks] == [0, 10, 30, 80, 180] and {t for _, (t, _) in blocks} == {380}
    assert len(P.FAMILY_TESTS) == 14
    sim, rob = load_claims()["amendment_2"]["seeds"], load_claims()["amendment_2"]["robustness"]["data"]
    for part, text in (("simulated_200", "4000-4019"), ("simulated_50", "4100-4119")):
        s = P.PARTS[part].seeds
        assert text in sim and f"{s[0]}-{s[-1]}" == text
    assert all(f"{P.PARTS[n].seeds[0]}-{P.PARTS[n].seeds[-1]}" == "5000-5519" and "5000-5519" in rob
               for n in P.PARTS if n.startswith("robust_"))
    assert P.PARTS["fresh"].seeds == range(4200, 4201) and "seed 4200" in load_claims()["amendment_2"]["claims"][
        "variability_falls_with_speed"]["data"]
    assert {p.pool for p in P.PARTS.values() if not p.name.startswith(("robust_", "diversity"))} == {"d1.0"}
    # [amendment_2.interpretation] diversity: 24 seeds 6000-6023; block k of group g of one 400 draw per pool
    interp_div = a2["interpretation"]["diversity"]
    d = P.PARTS["diversity"].seeds
    assert (d[0], d[-1]) == (6000, 6023) and "6000 + 8 g + k" in interp_div and "6100 + g" in interp_div
    by_seed = {s: P.part_configs("diversity", s) for s in d}
    assert all([c["pool"] for c in cs] == ["d0.0", "d0.5", "d1.0", "d2.0"] for cs in by_seed.values())
    blocks = {s: {tuple(c["draw_block"]) for c in cs} for s, cs in by_seed.items()}
    assert all(len(b) == 1 for b in blocks.values())
    for g in range(3):  # the 8 seeds of a group: disjoint consecutive blocks of one draw
        assert sorted(next(iter(blocks[6000 + 8 * g + k])) for k in range(8)) == [(400, 50 * k, 6100 + g) for k in range(8)]
    assert P.part_configs("diversity_nospread", 6005)[0]["trial_spread"] is False
    with pytest.raises(ValueError, match="6000-6023"):
        P.part_configs("diversity", 5999)


@pytest.fixture
def syn_v2(monkeypatch):
    rng = np.random.default_rng(0)
    a = A.synthetic_atlas(120, rng)
    syn = A.Atlas(**{**a.__dict__, "speed_se_mm_s": rng.uniform(0, 0.3, a.speed_mm_s.shape),
                     "meta": dict(a.meta, members=2)})
    monkeypatch.setattr(A, "load_atlas_v2", lambda pool, directory=None, partial=False: syn)
    monkeypatch.setitem(P.PARTS, "central_50", dataclasses.replace(P.PARTS["central_50"], seeds=range(3000, 3003),
                                                                  chunk=2))
    return syn


def test_run_and_load_part(tmp_path, syn_v2):
    with pytest.raises(FileNotFoundError, match="python -m hexlib.powered run --part central_50"):
        P.load_part("central_50", tmp_path)
    written = P.run_part("central_50", directory=tmp_path, cache_dir=tmp_path / "cache", progress=False, max_chunks=1)
    assert [p.name for p in written] == ["central_50.3000-3001.csv.gz"]
    assert P.part_status("central_50", tmp_path) == {"central_50.3000-3001": "ok", "central_50.3002-3002": "missing"}
    assert P.part_counts("central_50", tmp_path) == dict(ok=1, missing=1, stale=0, damaged=0, total=2)
    first = written[0].read_bytes()
    P.run_part("central_50", directory=tmp_path, cache_dir=tmp_path / "cache2", progress=False)
    assert (tmp_path / "central_50.3000-3001.csv.gz").read_bytes() == first  # an ok chunk is not run again
    written[0].unlink()  # recomputed from scratch (another cache): the same bytes
    P.run_part("central_50", directory=tmp_path, cache_dir=tmp_path / "cache3", progress=False)
    assert written[0].read_bytes() == first
    t = P.load_part("central_50", tmp_path)
    assert sorted(t["seed"].unique()) == [3000, 3001, 3002] and t["label"].nunique() == 4
    c = P.central_table(t, 50)
    assert len(c) == 3 and np.all(np.isfinite(c.drop(columns="seed").to_numpy()))
    assert not np.allclose(c["pso_mm_s"], c["pso_true_mm_s"])  # the spread is replayed
    good = (tmp_path / "central_50.3002-3002.csv.gz").read_bytes()
    (tmp_path / "central_50.3002-3002.csv.gz").write_bytes(written[0].read_bytes())  # a table under another manifest
    assert P.part_status("central_50", tmp_path)["central_50.3002-3002"] == "damaged"
    assert P.part_counts("central_50", tmp_path) == dict(ok=1, missing=0, stale=0, damaged=1, total=2)
    from hexlib.book.powered_report import parts_table

    row = parts_table(tmp_path).set_index("part").loc["central_50"]
    assert (row["chunks"], row["ok"], row["stale"], row["damaged"]) == (2, 1, 0, 1)
    with pytest.raises(StaleClaimsError, match="damaged"):
        P.load_part("central_50", tmp_path)
    (tmp_path / "central_50.3002-3002.csv.gz").write_bytes(good)
    with pytest.raises(ValueError, match="max_chunks"):
        P.run_part("central_50", directory=tmp_path, max_chunks=0)
    syn_v2.speed_mm_s[0, 0, 0] += 1.0  # other atlas content: every chunk is stale
    A._CACHE.clear()
    assert set(P.part_status("central_50", tmp_path).values()) == {"stale"}
    with pytest.raises(StaleClaimsError, match="stale"):
        P.load_part("central_50", tmp_path)


def _fake_central(n, gain, seeds, rng):
    rows = []
    it = np.arange(50)
    for s in seeds:
        base = 3.0 + rng.normal(0, 0.3)
        for arm, shift in (("pso", 0.0), ("cpso", gain), ("cpso[random]", gain - 0.2), ("cpso[one group]", gain - 0.1)):
            curve = (base + shift + rng.normal(0, 0.05)) * (1 - np.exp(-it / (5 + rng.uniform(0, 3))))
            for k in it:
                rows.append(dict(label=f"{arm}@{n}", seed=s, iteration=k, mean_speed_mm_s=curve[k],
                                 mean_true_speed_mm_s=curve[k] - 0.01))
    return pd.DataFrame(rows)


def test_family_verdicts_by_the_registered_rules(monkeypatch):
    monkeypatch.setattr(P, "N_PERMUTATIONS", 200)
    monkeypatch.setattr(P, "N_BOOTSTRAP", 200)
    rng = np.random.default_rng(3)
    parts = {"central_200": _fake_central(200, 1.0, range(30), rng),
             "central_50": _fake_central(50, -0.5, range(30), rng),
             "fresh": pd.DataFrame({"speed_mm_s": np.arange(50.0), "variability_m": -np.arange(50.0) + rng.normal(0, 1, 50),
                                    "feature_m": rng.normal(0, 1, 50)})}
    tab, verdicts = P.family(parts, rng=np.random.default_rng(1))
    assert len(tab) == 14 and tab["p_holm"].notna().all()
    assert (tab.loc[~tab["judged"], "p_raw"] == 1.0).all()
    v = verdicts.set_index(["claim", "size"])["verdict"]
    assert v[("cpso_gain_fig10", 200)] == "reproduced"
    assert v[("cpso_gain_fig10", 50)] == "contradicted"
    assert v[("variability_falls_with_speed", 400)] == "reproduced"
    assert v[("feature_tracks_speed", 400)] == "not shown"
    assert v[("pso_vs_sa", 50)] == "not judged" and v[("diversity_hurts_pso", 50)] == "not judged"
    # Holm once over the 14: the adjusted p of the strongest test is at most 14 x its raw p
    k = tab["p_raw"].idxmin()
    assert tab.loc[k, "p_holm"] == pytest.approx(min(1.0, 14 * tab.loc[k, "p_raw"]))


def test_instrument_check_welch_rule():
    rng = np.random.default_rng(5)
    tab = _fake_central(50, 0.3, range(40), rng)
    sim_rows = []
    for s in range(8):
        for arm, v in (("pso", 3.0), ("cpso", 3.3 + rng.normal(0, 0.05))):
            sim_rows.append(dict(label=f"{arm}@50 simulator", seed=s, iteration=49, mean_speed_mm_s=v))
    out = P.instrument_check({"central_50": tab, "simulated_50": pd.DataFrame(sim_rows)})
    assert list(out["n_robots"]) == [50] and bool(out["agree"].iloc[0])
    assert out["ci_lo"].iloc[0] < out["difference_mm_s"].iloc[0] < out["ci_hi"].iloc[0]
    far = pd.DataFrame(sim_rows).assign(mean_speed_mm_s=lambda t: t["mean_speed_mm_s"]
                                        + np.where(t["label"].str.startswith("cpso"), 2.0, 0.0))
    assert not P.instrument_check({"central_50": tab, "simulated_50": far})["agree"].iloc[0]
    assert P.instrument_check({"central_50": tab}).empty


def test_robustness_rows_use_the_central_rule_without_holm():
    rng = np.random.default_rng(9)
    t = _fake_central(50, 0.6, range(40), rng)
    t = t[t["label"].isin(["pso@50", "cpso@50"])]
    out = P.robustness_table({"robust_V110-s0.05": t})
    assert list(out["pool"]) == ["V110-s0.05"] and out["drive_voltage_v"].iloc[0] == 110.0
    assert out["root_height_sigma_mm"].iloc[0] == pytest.approx(0.05) and out["verdict"].iloc[0] == "reproduced"
    assert P.part_configs("robust_d1.0-uncal")[0]["pool"] == "d1.0-uncal"
    assert {len(P.PARTS[f"robust_{k}"].seeds) for k in A.POOL_V2_KNOBS} == {520}


def test_family_undefined_p_counts_as_one_and_sensing_needs_all_four(monkeypatch):
    monkeypatch.setattr(P, "N_PERMUTATIONS", 100)
    rng = np.random.default_rng(4)
    same = _fake_central(200, 0.0, range(10), rng)
    same.loc[same["label"] == "cpso@200", "mean_speed_mm_s"] = same.loc[same["label"] == "pso@200", "mean_speed_mm_s"].to_numpy()
    one = same["label"] == "cpso[one group]@200"  # the one-group control beats CPSO at 200
    same.loc[one, "mean_speed_mm_s"] = same.loc[same["label"] == "cpso@200", "mean_speed_mm_s"].to_numpy() + 0.3
    parts = {"central_200": same, "central_50": _fake_central(50, 1.0, range(30), rng)}
    tab, verdicts = P.family(parts, rng=np.random.default_rng(2))
    row = tab.set_index("test").loc["cpso_gain_fig10@200"]
    assert row["p_raw"] == 1.0 and tab["p_raw"].notna().all()
    k = tab["p_raw"].idxmin()  # Holm still over 14
    assert tab.loc[k, "p_holm"] == pytest.approx(min(1.0, 14 * tab.loc[k, "p_raw"]))
    v = verdicts.set_index("claim")["verdict"]
    assert v["cpso_sensing_helps"] == "not reproduced"  # one of the four controls is not beaten
    assert "cpso - cpso[random]@50: reproduced" in verdicts.set_index("claim").loc["cpso_sensing_helps", "ours"]


def test_family_streams_are_independent_of_other_parts(monkeypatch):
    monkeypatch.setattr(P, "N_PERMUTATIONS", 200)
    rng = np.random.default_rng(6)
    fresh = pd.DataFrame({"speed_mm_s": rng.normal(0, 1, 60), "variability_m": rng.normal(0, 1, 60),
                          "feature_m": rng.normal(0, 1, 60)})
    alone, _ = P.family({"fresh": fresh}, rng=np.random.default_rng(1))
    with_more, _ = P.family({"fresh": fresh, "central_50": _fake_central(50, 0.2, range(5), rng)},
                            rng=np.random.default_rng(1))
    pick = lambda t: t.set_index("test").loc[["variability_falls_with_speed", "feature_tracks_speed"], "p_raw"]  # noqa: E731
    pd.testing.assert_series_equal(pick(alone), pick(with_more))


def _fake_diversity(slope, rng):
    rows = []
    for s in range(6000, 6024):
        base = rng.normal(0.85, 0.03)
        for d in (0.0, 0.5, 1.0, 2.0):
            rows.append(dict(label=f"pso@d{d:g}", seed=s, iteration=49, frac_oracle=base + slope * d + rng.normal(0, 0.01)))
    return pd.DataFrame(rows)


def test_diversity_test_permutes_labels_within_seeds(monkeypatch):
    monkeypatch.setattr(P, "N_PERMUTATIONS", 300)
    rng = np.random.default_rng(8)
    ddf = P.diversity_table(_fake_diversity(-0.02, rng))
    assert len(ddf) == 96 and list(ddf.groupby("group").size()) == [32, 32, 32]
    tab, verdicts = P.family({"diversity": _fake_diversity(-0.02, rng)}, rng=np.random.default_rng(1))
    row = tab.set_index("test").loc["diversity_hurts_pso"]
    assert row["judged"] and row["estimate"] < -0.2 and row["p_raw"] == pytest.approx(1 / 301)
    v = verdicts.set_index("claim")["verdict"]
    assert v["diversity_hurts_pso"] == "reproduced"
    _, up = P.family({"diversity": _fake_diversity(+0.02, rng)}, rng=np.random.default_rng(1))
    assert up.set_index("claim").loc["diversity_hurts_pso", "verdict"] == "contradicted"
    # the seed effect is large and shared by a seed's four swarms: a permutation within seeds still
    # sees a weak trend that a pooled test would drown
    weak = _fake_diversity(-0.008, rng)
    t, _ = P.family({"diversity": weak}, rng=np.random.default_rng(1))
    p_within = t.set_index("test").loc["diversity_hurts_pso", "p_raw"]
    dd = P.diversity_table(weak)
    _, p_pooled = P._spearman_perm(dd["diversity"], dd["frac_oracle"], "less", np.random.default_rng(1))
    assert p_within < 0.01 < p_pooled
    with pytest.raises(ValueError, match="no PSO rows"):
        P.diversity_table(weak.assign(label="pso@50"))


def test_diversity_levels_summarise_each_level_of_each_part():
    from hexlib.book.powered_report import diversity_levels
    from hexlib.statistics import t_interval

    rng = np.random.default_rng(9)
    reg, nos = _fake_diversity(-0.02, rng), _fake_diversity(-0.01, rng)
    out = diversity_levels({"diversity": reg, "diversity_nospread": nos})
    assert list(out["part"]) == ["diversity"] * 4 + ["diversity_nospread"] * 4
    assert list(out["diversity"])[:4] == [0.0, 0.5, 1.0, 2.0] and (out["swarms"] == 24).all()
    assert list(out["instrument"]) == (["tabulated, spread replayed (registered)"] * 4
                                       + ["tabulated, no spread"] * 4)
    for part, table in (("diversity", reg), ("diversity_nospread", nos)):  # each part read from its own table
        want = table[table["label"] == "pso@d2"]["frac_oracle"].to_numpy()
        row = out[(out["part"] == part) & (out["diversity"] == 2.0)].iloc[0]
        assert (row["frac_oracle"], row["ci_lo"], row["ci_hi"]) == pytest.approx(t_interval(want))
    assert diversity_levels({}).empty


def test_level_table_reads_each_instrument_present():
    from hexlib.book.powered_report import level_table

    rng = np.random.default_rng(2)
    tab = _fake_central(50, 0.3, range(6), rng)
    sim = tab[tab["label"].isin(["pso@50", "cpso@50"])].assign(label=lambda t: t["label"] + " simulator")
    out = level_table({"central_50": tab, "simulated_50": sim})
    assert set(out["instrument"]) == {"simulator, fresh robots", "tabulated, spread replayed"}
    assert len(out) == 8 and (out["swarms"] == 6).all()
    row = out[(out["instrument"] == "tabulated, spread replayed") & (out["arm"] == "cpso") & (out["iteration"] == 49)]
    want = tab[(tab["label"] == "cpso@50") & (tab["iteration"] == 49)]["mean_speed_mm_s"]
    assert row["mean_mm_s"].iloc[0] == pytest.approx(want.mean())
    assert row["se_mm_s"].iloc[0] == pytest.approx(want.std(ddof=1) / np.sqrt(6))
    assert level_table({}).empty


def test_fig10_powered_draws_bands_per_central_part(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    from hexlib.book.powered_report import fig10_powered

    rng = np.random.default_rng(12)
    assert fig10_powered({}, 3.55, 3.7) is None
    fig = fig10_powered({"central_200": _fake_central(200, 0.2, range(25), rng),
                         "central_50": _fake_central(50, 0.1, range(25), rng)}, 3.55, 3.7)
    axes = fig.axes
    assert [a.get_title() for a in axes] == ["200 robots", "50 robots"]
    # two mean curves per panel, and the paper's two points on the 200-robot panel only
    assert len(axes[0].lines) == 4 and len(axes[1].lines) == 2 and len(axes[0].collections) == 2
    fig.savefig(tmp_path / "fig10.png")


def test_status_names_each_chunk_by_its_seeds(capsys, tmp_path, monkeypatch):
    monkeypatch.setattr(P, "A2_DIR", tmp_path)
    monkeypatch.setattr(P, "PARTS", {k: v for k, v in P.PARTS.items() if k in ("fresh", "simulated_50")})
    monkeypatch.setattr(P, "part_status", lambda name, directory=None: {f"{name}.1-2": "missing"})
    P.PARTS["robust_V110-s0.05"] = dataclasses.replace(P.PARTS["fresh"], name="robust_V110-s0.05")
    assert P.main(["status"]) == 0
    out = capsys.readouterr().out
    assert "robust_V110-s0.05: 1-2 missing" in out and "fresh: 1-2 missing" in out


def test_gain_estimates_and_their_consistency(tmp_path):
    """Every CPSO - PSO estimate in one table; Cochran's Q finds an estimate far off, not one within chance."""
    from hexlib.book.powered_report import gain_consistency, gain_estimates

    rng = np.random.default_rng(21)
    tab = _fake_central(200, 0.2, range(60), rng)
    sim = tab[tab["label"].isin(["pso@200", "cpso@200"]) & (tab["seed"] < 20)].assign(
        label=lambda t: t["label"] + " simulator")
    pd.DataFrame([dict(metric="mean_speed_mm_s", iteration="last", a="pso@200 simulator", b="cpso@200 simulator",
                       n_seeds=5, mean_diff=-3.0, ci_lo=-3.1, ci_hi=-2.9),
                  dict(metric="mean_speed_mm_s", iteration=10, a="pso@200", b="cpso@200", n_seeds=20, mean_diff=9.0,
                       ci_lo=8.0, ci_hi=10.0)]).to_csv(tmp_path / "13_fig10_differences.csv", index=False)
    est = gain_estimates({"central_200": tab, "simulated_200": sim}, tmp_path)
    assert list(est["source"]) == ["notebook 13", "amendment 2 (central_200)", "amendment 2 (simulated_200)"]
    assert list(est["part"]) == ["nb13_simulated_200", "central_200", "simulated_200"]
    d = (P._per_seed(tab, "cpso@200", 49) - P._per_seed(tab, "pso@200", 49)).to_numpy()
    reg = est.iloc[1]
    assert reg["swarms"] == 60 and reg["estimate_mm_s"] == pytest.approx(d.mean())
    assert reg["se_mm_s"] == pytest.approx(d.std(ddof=1) / np.sqrt(60))
    # from a t interval: the SD that gives it back
    assert est.iloc[0]["sd_mm_s"] == pytest.approx(0.1 / 2.776445 * np.sqrt(5), rel=1e-5)
    far = gain_consistency(est)
    assert far["p_q"].iloc[0] < 1e-6 and far["minus_registered_mm_s"].iloc[0] == pytest.approx(-3.0 - d.mean())
    near = gain_consistency(est.iloc[1:])
    assert near["p_q"].iloc[0] > 0.05 and near["lo"].iloc[1] < 0 < near["hi"].iloc[1]
    assert np.isnan(near["minus_registered_mm_s"].iloc[0])  # the registered row is not compared with itself


def test_gain_reading_lines_follow_the_numbers():
    from hexlib.book.powered_report import gain_consistency, gain_reading_lines

    def row(part, source, instrument, swarms, est, sd, superseded=False):
        return dict(n_robots=200, part=part, source=source, instrument=instrument, swarms=swarms, estimate_mm_s=est,
                    ci_lo=np.nan, ci_hi=np.nan, sd_mm_s=sd, se_mm_s=sd / np.sqrt(swarms), superseded=superseded)

    # source texts unlike the part names: only the part key can find the registered row and its twins
    est_rows = [row("central_200", "registered", "tab", 700, -0.2, 0.9),
                row("nb13_simulated_200", "notebook 13", "sim", 5, -0.7, 0.2),
                row("nb03_heldout", "old", "sim", 5, 0.1, 0.8, superseded=True),
                row("central_200_nospread", "nospread", "tab", 700, -0.1, 0.9)]
    table = gain_consistency(pd.DataFrame(est_rows))
    lines = gain_reading_lines(table)
    assert lines[0] == "200 robots: the registered estimate is -0.200 mm/s over 700 swarms (per-swarm SD 0.90 mm/s)."
    half = 1.959964 * np.hypot(0.2 / np.sqrt(5), 0.9 / np.sqrt(700))
    assert f"-0.50 [{-0.5 - half:+.2f}, {-0.5 + half:+.2f}] from the registered estimate (0 outside the interval)" in lines[1]
    assert "(superseded by its re-run)" in lines[2] and "(0 inside the interval)" in lines[2]
    # Q over the three current rows, and the row whose removal lowers it most is notebook 13's
    se = np.array([0.9 / np.sqrt(700), 0.2 / np.sqrt(5), 0.9 / np.sqrt(700)])
    est = np.array([-0.2, -0.7, -0.1])
    w = 1 / se**2
    q = np.sum(w * (est - np.sum(w * est) / np.sum(w)) ** 2)
    assert lines[-1].startswith(f"  Cochran's Q over the 3 current estimates: {q:.1f} on 2 df")
    assert "without notebook 13 (sim)" in lines[-1]
    assert gain_reading_lines(table.iloc[1:2])[0].startswith("200 robots: no registered estimate yet")
    assert not any("Reading:" in t for t in lines)  # no registered simulator part: nothing to read it by

    # a small tight draw of the instrument the registered simulator part measured with enough swarms: chance
    sim = row("simulated_200", "sim part", "sim", 20, -0.3, 0.95)
    lines = gain_reading_lines(gain_consistency(pd.DataFrame(est_rows + [sim])))
    assert lines[-1].startswith("  Reading: the same instrument with 20 registered swarms agrees with the registered "
                                "estimate") and "notebook 13's 5 swarms, SD 0.22 x" in lines[-1]
    # ... but not when that part itself disagrees with the registered estimate
    off = row("simulated_200", "sim part", "sim", 20, 0.9, 0.95)
    assert not any("Reading:" in t for t in gain_reading_lines(gain_consistency(pd.DataFrame(est_rows + [off]))))
    # the registered estimate singled out: its no-spread twin says how much the replayed spread accounts for
    rows50 = [dict(r, n_robots=50, part=r["part"].replace("200", "50"))
              for r in (row("central_200", "registered", "tab", 500, -0.1, 1.0),
                        row("central_200_nospread", "twin", "tab", 500, 0.04, 0.9),
                        row("nb13_tabulated_200", "nb13", "tab", 20, 0.2, 0.8),
                        row("simulated_200", "sim part", "sim", 20, 0.5, 1.3))]
    last = gain_reading_lines(gain_consistency(pd.DataFrame(rows50)))[-1]
    assert last.startswith("  Reading: without the registered estimate the others are one effect") and "+0.14 [" in last


def test_answer_lines_put_the_verdict_and_the_instrument_check_first(tmp_path):
    """Notebook 15 opens with the central answer and, per size, the instrument check or the parts it waits for."""
    from hexlib.book.powered_report import answer_lines

    verdicts = pd.DataFrame([dict(claim="cpso_gain_fig10", size=200, verdict="contradicted", estimate=-0.2,
                                  ci_lo=-0.26, ci_hi=-0.13, n_units=710, ours="-"),
                             dict(claim="cpso_gain_fig10", size=50, verdict="not judged", estimate=float("nan"),
                                  ci_lo=float("nan"), ci_hi=float("nan"), n_units=None, ours="-")])
    instrument = pd.DataFrame([dict(n_robots=50, simulated_mm_s=0.5, simulated_swarms=20, tabulated_mm_s=-0.1,
                                    tabulated_swarms=520, difference_mm_s=0.6, ci_lo=-0.06, ci_hi=1.25, agree=True)])
    parts = {"central_200": None, "simulated_50": None, "central_50": None}  # only the names matter here
    lines = answer_lines(verdicts, instrument, parts, directory=tmp_path)
    assert lines[0].startswith("Does CPSO beat PSO? No, CPSO ends slower") and "over 710 swarms" in lines[0]
    assert "50 robots" not in lines[0]  # a size not judged yet is not answered
    assert lines[1] == ("Do the simulator and the tabulated swarms agree? Yes at 50 robots (the registered Welch "
                        "rule on CPSO - PSO): at 50 the simulator's 20 swarms +0.50 mm/s, the table's 520 -0.10, "
                        "difference +0.60 [-0.06, +1.25].")
    assert lines[2] == ("Instrument check at 200 robots: waits for simulated_200 (0 of 10 chunks current); "
                        "`python -m hexlib.powered run --part simulated_200`.")
    assert len(lines) == 3
    # a complete simulator part without its central part waits for the central one, not for itself
    only_sim = answer_lines(verdicts, instrument.iloc[:0], {"simulated_200": None}, directory=tmp_path)
    assert only_sim[1].startswith("Instrument check at 200 robots: waits for central_200 (0 of 2 chunks current)")
    assert "simulated_200" not in only_sim[1]
    assert "waits for simulated_50 (0 of 2 chunks current) and central_50 (0 of 1 chunks current)" in only_sim[2]
    none = answer_lines(verdicts.assign(verdict="not judged"), instrument.iloc[:0], {}, directory=tmp_path)
    assert none[0].startswith("Does CPSO beat PSO? Amendment 2's powered test: it is not judged yet")
    assert len(none) == 3
    disagree = answer_lines(verdicts, instrument.assign(agree=False), parts, directory=tmp_path)
    assert disagree[1].startswith("Do the simulator and the tabulated swarms agree? No at 50 robots")
    both = pd.concat([instrument.assign(n_robots=200), instrument.assign(agree=False)])
    assert "At some sizes at 200 and 50 robots" in answer_lines(verdicts, both, parts, directory=tmp_path)[1]
    with pytest.raises(ValueError, match="agree verdict"):
        answer_lines(verdicts, instrument.assign(agree=None), parts, directory=tmp_path)
