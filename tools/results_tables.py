"""Fill the README's results tables from the CSVs the notebooks wrote (never typed by hand).

Usage: python tools/results_tables.py [--check]
Rewrites the block between ``<!-- results:start -->`` and ``<!-- results:end -->`` in README.md.
``--check`` exits 1 if the README is out of date with the CSVs (used by the tests).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import pandas as pd

from hexlib import paper as paper_values

ROOT = Path(__file__).resolve().parents[1]
RES = ROOT / "data" / "results"
README = ROOT / "README.md"
START, END = "<!-- results:start -->", "<!-- results:end -->"
F_START, F_END = "<!-- findings:start -->", "<!-- findings:end -->"
R_START, R_END = "<!-- repro:start -->", "<!-- repro:end -->"
A_START, A_END = "<!-- answer:start -->", "<!-- answer:end -->"
CHECK_ONLY = False
PSO, CPSO = paper_values.value("fig10.pso_mean_mm_s"), paper_values.value("fig10.cpso_mean_mm_s")


def calibration_rows():
    """Targets (used to calibrate: not evidence) and held-out checks (pre-registered rules), notebook 03."""
    rows = []
    t = _csv("03_targets.csv")
    if t is not None:
        for _, r in t.iterrows():
            rows.append((f"PSO swarm mean at iteration 10 ≈ {PSO:g} mm/s, {r['n_robots']} robots", f"{PSO:g}",
                         f"{r['mean_mm_s']:.2f} [{r['ci_lo']:.2f}, {r['ci_hi']:.2f}] ({r['seeds']} fresh swarms; "
                         f"{r['attempt']}: V0 {r['drive_voltage_v']:.0f} V, root-height sigma "
                         f"{1e3 * r['root_height_sigma_m']:.2f} mm)",
                         f"target {r['verdict']}",
                         "**calibration target** (notebook 03): the model was tuned to it, so it is not evidence"))
    ce = _csv("07_ceilings.csv")
    if ce is not None:
        for _, r in ce.iterrows():
            which = "calibrated model" if r["pool"] == "d1.0" else "model before calibration"
            rows.append((f"Ceilings of the {which} beside the paper's {PSO:g} (PSO) and {CPSO:g} (CPSO) mm/s",
                         f"{PSO:g} / {CPSO:g}",
                         f"mean of every robot's own best speed {r['oracle_mean_mm_s']:.2f} mm/s; best single setting "
                         f"shared by all robots {r['best_shared_mm_s']:.2f} mm/s (at {r['best_shared_frequency_hz']:.0f} Hz,"
                         f" duty {r['best_shared_duty_cycle']:.1f}; pool `{r['pool']}`, {r['robots']} robots)",
                         "—", "what per-robot tuning could reach, and what a swarm that converges on one setting can "
                         "reach (notebook 07)"))
    h = _csv("03_heldout.csv")
    if h is not None:
        for _, r in h.iterrows():
            rows.append((r["paper"], "see claim", r["ours"], r["verdict"],
                         f"**held out**, pre-registered rule: {r['rule']}"))
    return rows


def _size_text(size: str) -> str:
    """'200' -> '200 robots', '200 vs random' -> '200 robots, vs random groups', '200 simulator' -> ..."""
    if " vs " in size:
        n, ctrl = size.split(" vs ", 1)
        return f"{n} robots, vs {'random groups' if ctrl == 'random' else ctrl}"
    if size.endswith(" simulator"):
        return f"{size.split()[0]} robots, simulator in the loop"
    return f"{size} robots"


def claims_rows():
    """Every claim of data/claims.toml, one row per claim and swarm size: its short name, the verdict of
    its frozen rule (notebook 13), our estimate, the same rule on the model before calibration, and the
    rule itself behind a details element."""
    from hexlib.book.claims import claim_titles

    titles = claim_titles()
    j = _csv("13_claims.csv")
    if j is None:
        return []
    u = _csv("13_claims_uncalibrated.csv")
    before = {} if u is None else {(r["claim"], str(r["size"])): r for _, r in u.iterrows()}
    rows = []
    for _, r in j.iterrows():
        size = str(r["size"])
        ours = r["ours"]
        if isinstance(r.get("overlap"), float) and not math.isnan(r["overlap"]) and r["overlap"] > 0:
            ours += f"; swarm overlap {r['overlap']:.2f}"
        ph = "" if math.isnan(r["p_holm"]) else f" (Holm p {r['p_holm']:.2g})"
        u_r = before.get((r["claim"], size))  # the same swarm size only (the old pool holds 160 robots)
        ub = "—" if u_r is None else f"{u_r['verdict']}: {u_r['ours']}"
        role = "calibration target: reported, not evidence" if r["role"].startswith("calibration") else r["role"]
        rule = (f"<details><summary>rule</summary>{r['paper']} ({r['where']}). {role}; rule: {r['rule']}</details>")
        rows.append((titles.get(r["claim"], r["claim"]), _size_text(size), f"**{r['verdict']}**{ph}", ours, ub, rule))
    return rows


def render() -> str:
    lines = [START, "", "**Calibration (notebook 03).** The targets the model was calibrated to, and the checks held out from it:",
             "", "| Claim of the paper | Paper | Ours | Verdict | Rule / note |", "|---|---|---|---|---|"]
    for claim, paper, ours, verdict, note in calibration_rows():
        lines.append(f"| {claim} | {paper} | {ours} | {verdict} | {note} |")
    lines += ["", "**Every claim by its frozen rule (`data/claims.toml`, notebook 13), on the calibrated model.** Ours: mean "
              "[95 % CI] over independent swarms; the last column applies the same rule to the model before calibration "
              "(`d1.0-uncal`, 50-robot swarms).", "",
              "| Claim | Swarm | Verdict | Ours | Before calibration | Rule |", "|---|---|---|---|---|---|"]
    for claim, size, verdict, ours, before, rule in claims_rows():
        lines.append(f"| {claim} | {size} | {verdict} | {ours} | {before} | {rule} |")
    # wall times are machine facts, not results: `make reproduce` leaves them in build/timings/ and
    # `make bench` in build/bench.csv, so an unchanged tree stays unchanged (git status clean)
    parts = [] if CHECK_ONLY else sorted((ROOT / "build" / "timings").glob("*.csv"))
    if parts:
        rows = [p.read_text().strip().split(",") for p in parts]
        pd.DataFrame({"notebook": [r[0] for r in rows], "seconds": [float(r[1]) for r in rows]}).to_csv(
            ROOT / "build" / "reproduce_timings.csv", index=False)
    lines += ["", "_Generated by `tools/results_tables.py` from `data/results/03_*.csv` and `13_claims*.csv`._", "", END]
    return "\n".join(lines)


# ============================================================================ findings beyond the paper
def _csv(name):
    p = RES / name
    return pd.read_csv(p) if p.exists() else None


def _diff(r, nd=3):
    """A row of hexlib.comparisons.paired_differences as '+0.012 [-0.004, +0.030]', and a verdict from
    whether the 95 % CI excludes 0."""
    txt = f"{r['mean_diff']:+.{nd}f} [{r['ci_lo']:+.{nd}f}, {r['ci_hi']:+.{nd}f}]"
    if r["ci_lo"] > 0:
        verdict = "higher"
    elif r["ci_hi"] < 0:
        verdict = "lower"
    else:
        verdict = "no detectable difference"
    return txt, verdict


def _pair(df, a, b, metric="frac_oracle", **eq):
    if df is None:
        return None
    sel = df[(df["a"] == a) & (df["b"] == b) & (df["metric"] == metric)]
    for k, v in eq.items():
        sel = sel[sel[k].astype(str) == str(v)]
    return None if sel.empty else sel.iloc[0]


def _t_half(x, level=0.95):
    from scipy import stats

    x = pd.Series(x).dropna().to_numpy()
    if x.size < 2:
        return math.nan
    return float(stats.t.ppf(0.5 + level / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))


def _band(row, col, nd=2):
    return f"{row[col]:.{nd}f} [{row[col + '_lo']:.{nd}f}, {row[col + '_hi']:.{nd}f}]"


def findings_rows():
    rows = []
    from hexlib.claims import CONTROL_ARMS, FIG10_SIZES, READING_ARMS, W_GROUPS
    from hexlib.claimspec import arm_label

    def against(table, a, arms, n, tag=""):
        """'arm: +d [lo, hi]' for every arm's row b = arm_label(arm, n, tag) against label a (labels are
        built, never parsed)."""
        parts = []
        for arm in arms:
            sel = table[(table["a"] == a) & (table["b"] == arm_label(arm, n, tag))]
            if len(sel):
                parts.append(f"{arm}: {_diff(sel.iloc[0])[0]}")
        return "; ".join(parts)

    c = _csv("13_controls_table1.csv")
    if c is not None:
        for n in FIG10_SIZES:
            if not (c["a"] == arm_label("pso", n)).any():
                continue
            rows.append((f"Which part of CPSO helps? (each variant − PSO, final swarm-mean speed, {n} robots, Table I)",
                         against(c, arm_label("pso", n), ("cpso",) + CONTROL_ARMS, n), "13"))
            rows.append((f"… and each variant − CPSO with random groups of the same sizes ({n} robots)",
                         against(c, arm_label("cpso[random]", n), ("cpso",) + CONTROL_ARMS[1:], n), "13"))
    w = _csv("13_w_group_search.csv")
    cb = _csv("13_controls_best_w.csv")
    if w is not None and cb is not None:
        means = w.set_index("label")["mean_speed_mm_s"]
        best = max((x for x in W_GROUPS if arm_label("cpso", f"w={x:g}") in means.index),
                   key=lambda x: means[arm_label("cpso", f"w={x:g}")])
        big = next(n for n in FIG10_SIZES if (cb["a"] == arm_label("pso", n)).any())
        rows.append((f"… at the best group weight ({best:g}, chosen on separate swarms), {big} robots, − PSO",
                     against(cb, arm_label("pso", big), ("cpso",) + CONTROL_ARMS, big, f" (w {best:g})"), "13"))
    g = _csv("13_group_sizes.csv")
    rd = _csv("13_readings.csv")
    if g is not None and rd is not None:
        per = g.groupby(["label", "seed"], sort=False)["size"].agg(groups="count", singletons=lambda x: int((x == 1).sum()))
        parts = [f"{lab}: {v['groups'].mean():.1f} [{v['groups'].mean() - _t_half(v['groups'].to_numpy()):.1f}, "
                 f"{v['groups'].mean() + _t_half(v['groups'].to_numpy()):.1f}] groups, "
                 f"{v['singletons'].mean():.1f} singletons" for lab, v in per.groupby(level=0, sort=False)]
        rows.append(("How do the readings of the clustering group 200 robots? (iteration 0, mean per swarm)",
                     "; ".join(parts), "13"))
        big = next(n for n in FIG10_SIZES if (rd["a"] == arm_label("pso", n)).any())
        rows.append((f"CPSO − PSO under each reading ({big} robots, final swarm-mean speed)",
                     against(rd, arm_label("pso", big), ("cpso",) + READING_ARMS, big), "13"))
    ra = _csv("13_sa_pso_ratios.csv")
    if ra is not None:
        rows.append(("PSO / SA under the readings (50 robots; PSO iteration 19, SA after 100 trials)",
                     "; ".join(f"{r['pso']} / {r['sa']}: {r['ratio']:.2f} [{r['ci_lo']:.2f}, {r['ci_hi']:.2f}]"
                               for _, r in ra.iterrows()), "13"))
    sz = _csv("13_swarm_size.csv")
    if sz is not None:
        for alg, d in sz.groupby("algorithm"):
            rows.append((f"{alg.upper()}: iterations to settle and final speed by swarm size",
                         "; ".join(f"{r['n_robots']}: settles at {r['settling_mean']:.1f} [{r['settling_lo']:.1f}, "
                                   f"{r['settling_hi']:.1f}], ends at {r['final_mm_s']:.2f} [{r['final_lo']:.2f}, "
                                   f"{r['final_hi']:.2f}] mm/s" for _, r in d.iterrows()), "13"))
    bl = _csv("13_baselines.csv")
    if bl is not None:
        rows.append(("Does sharing beat the best single-robot optimiser at 50 trials? (deployed / oracle)",
                     "; ".join(f"{r['label']} {r['frac_oracle']:.3f} [{r['frac_oracle_lo']:.3f}, {r['frac_oracle_hi']:.3f}]"
                               for _, r in bl.sort_values("frac_oracle", ascending=False).iterrows()), "13"))
    s6, p6 = _csv("07_summary.csv"), _csv("07_paired.csv")
    if s6 is not None and p6 is not None:
        S = s6.set_index("label")
        n = int(S["n_seeds"].iloc[0])
        parts = [f"{lab} {_band(S.loc[lab], 'frac_oracle')}" for lab in S.index]
        rows.append(("How close to each robot's best do the algorithms get (50 trials per robot)?",
                     f"final deployed / oracle, mean [95 % CI] over {n} swarms: " + "; ".join(parts), "07"))
        for metric, it, what in (("mean_speed_mm_s", "11", "mean speed at iteration 10 (the paper's reading)"),
                                 ("mean_speed_mm_s", "last", "final mean speed (paper's measure)"),
                                 ("frac_oracle", "last", "final deployed / oracle")):
            r = _pair(p6, "pso", "cpso[feature]", metric, iteration=it)
            if r is not None:
                txt, v = _diff(r)
                rows.append((f"CPSO − PSO, {what}", f"{txt} ({v}); CPSO ahead on {r['prob_b_better']:.0%} of "
                             f"swarms, Wilcoxon p = {r['p_wilcoxon']:.2g}", "07"))
        for a, b, what in (("random", "pso", "PSO − random search"), ("random", "cpso[feature]", "CPSO − random search"),
                           ("pso", "sa", "SA − PSO")):
            r = _pair(p6, a, b)
            if r is not None:
                txt, v = _diff(r)
                rows.append((f"{what} (final deployed / oracle)", f"{txt} ({v}); ahead on {r['prob_b_better']:.0%}",
                             "07"))
    sc = _csv("07_simulator_check.csv")
    if sc is not None:
        v = sc.set_index(["objective", "label"])["frac_oracle"]
        rows.append(("Does the random-search lead survive with the simulator in the loop? (final deployed / oracle)",
                     f"one swarm, no CI: simulator PSO {v[('simulator', 'pso')]:.2f}, random "
                     f"{v[('simulator', 'random')]:.2f}; atlas PSO {v[('atlas', 'pso')]:.2f}, random "
                     f"{v[('atlas', 'random')]:.2f}", "07"))
    s7, p7 = _csv("08_summary.csv"), _csv("08_paired.csv")
    if s7 is not None and p7 is not None:
        pso = s7[s7["algorithm"] == "pso"].sort_values("diversity")
        rows.append(("Does PSO get worse as robots grow more diverse? (final score (deployed − worst) / "
                     "(oracle − worst), by diversity)",
                     "PSO: " + "; ".join(f"{r['diversity']:g}: {_band(r, 'mean_norm_score')}"
                                         for _, r in pso.iterrows()), "08"))
        d = p7[(p7["a"].str.startswith("pso@")) & (p7["metric"] == "mean_norm_score")].sort_values("diversity")
        rows.append(("Does clustering matter more as diversity grows? (CPSO − PSO, final score)",
                     "; ".join(f"{r['diversity']:g}: {_diff(r)[0]}" for _, r in d.iterrows()), "08"))
        d = p7[(p7["a"].str.startswith("random@")) & (p7["metric"] == "mean_norm_score")].sort_values("diversity")
        rows.append(("PSO − random search by diversity (final score)",
                     "; ".join(f"{r['diversity']:g}: {_diff(r)[0]}" for _, r in d.iterrows()), "08"))
    p8 = _csv("09_paired.csv")
    if p8 is not None:
        d = p8[(p8["a"] == "cpso once") & (p8["metric"] == "frac_oracle") & (p8["b"] != "pso")]
        rows.append(("Re-clustering every k iterations vs once (paper), deployed / oracle",
                     "; ".join(f"{r['b'].replace('cpso every ', 'k=')}: {_diff(r)[0]}" for _, r in d.iterrows()), "09"))
    s9, p9 = _csv("10_summary.csv"), _csv("10_paired.csv")
    if s9 is not None and p9 is not None:
        d = p9[p9["a"] == "pso"]
        rows.append(("How much does sensing buy? (each CPSO variant − PSO, deployed / oracle)",
                     "; ".join(f"{r['b']}: {_diff(r)[0]}" for _, r in d.iterrows()), "10"))
        gq = _csv("10_grouping_quality.csv")
        if gq is not None:
            parts = []
            for sensing, g in gq.groupby("sensing", sort=False):
                d = (g["within"] - g["overall"]).to_numpy()
                half = _t_half(d)
                parts.append(f"{sensing}: {g['within'].mean():.2f} vs {g['overall'].mean():.2f} "
                             f"(+{d.mean():.2f} [{d.mean() - half:+.2f}, {d.mean() + half:+.2f}])")
            rows.append(("How alike are robots CPSO groups together? (mean landscape correlation in groups vs "
                         "whole swarm, iteration 0)", "; ".join(parts), "10"))
    s10 = _csv("11_summary.csv")
    if s10 is not None:
        parts = []
        for alg, g in s10.groupby("algorithm", sort=False):
            g = g.sort_values("noise_mm_s")
            parts.append(f"{alg} {_band(g.iloc[0], 'frac_oracle')} → {_band(g.iloc[-1], 'frac_oracle')}")
        hi = s10["noise_mm_s"].max()
        rows.append((f"Observation noise 0 → {hi:g} mm/s (final deployed / oracle)", "; ".join(parts), "11"))
    g11 = _csv("12_best_vs_paper.csv")
    if g11 is not None:
        parts = []
        for _, r in g11[g11["stage"] == "confirm"].iterrows():
            note = r.get("note")
            if isinstance(note, str) and note:  # an empty CSV cell reads back as NaN
                parts.append(f"{r['algorithm']}: {note}")
            else:
                parts.append(f"{r['algorithm']}: best `{r['best']}` − Table I = {_diff(r)[0]} on fresh swarms")
        rows.append(("Are the paper's (untuned) weights good? (best grid setting, confirmed on fresh swarms)",
                     "; ".join(parts), "12"))
    return rows


def render_findings() -> str:
    lines = [F_START, "", "| Question | Finding (95 % CI) | Notebook |", "|---|---|---|"]
    for q, f, nb in findings_rows():
        lines.append(f"| {q} | {f} | {nb} |")
    lines += ["", "_Generated by `tools/results_tables.py` from `data/results/07_*.csv` ... `13_*.csv`._", "", F_END]
    return "\n".join(lines)


def render_reproducibility() -> str:
    """The chaos figures of notebook 00 (i): how far one trial's speed spreads over perturbation members."""
    cov = _csv("00_ensemble_coverage.csv")
    lines = [R_START]
    if cov is not None:
        allr = cov[cov["nodes"] == "all"].sort_values("members_per_trial")
        one = cov[(cov["nodes"] != "all")].drop_duplicates("nodes")
        lines.append("")
        for _, r in one.iterrows():
            kind = "random atlas" if r["nodes"] == "random" else "atlas-best"
            lines.append(f"* {kind} nodes ({r['n_nodes']}): the speed of one trial has a median SD of "
                         f"{r['median_sd_all_members_mm_s']:.3f} mm/s over 32 members; above 0.05 mm/s at "
                         f"{r['frac_sd_all_above_0_05']:.0%} of the nodes, above 0.1 at {r['frac_sd_all_above_0_1']:.0%}, "
                         f"largest {r['max_sd_all_members_mm_s']:.2f} mm/s;")
        from hexlib import Ensemble

        default = allr[(allr["first"] == Ensemble().first) & (allr["size"] == Ensemble().size)]
        best = default.iloc[0] if len(default) else allr.iloc[0]
        lines.append(f"* the default adaptive ensemble ({best['candidate']}) costs {best['members_per_trial']:.1f} trials per "
                     f"measured speed and covers {best['member_coverage']:.1%} of independent members within "
                     f"±2 predicted SD (notebook 00, section i; all candidates in `data/results/00_ensemble_coverage.csv`).")
        lines.append("")
    lines.append(R_END)
    return "\n".join(lines)


def render_answer() -> str:
    """The three lines a reader sees first: what was reproduced, what was not, the CPSO answer."""
    from hexlib.book.claims import NO_VERDICTS_TEXT, answer_from

    s = answer_from(RES)
    if s is None:
        return "\n".join([A_START, "", f"_{NO_VERDICTS_TEXT}_", "", A_END])
    # the same split as the book and the dashboard (hexlib.book.claims.answer_html): the head in bold
    lines = [A_START, ""] + [f"- **{head}:**{rest}" for head, _, rest in (t.partition(":") for t in s["lines"])]
    lines += ["", "_Generated by `tools/results_tables.py` from `data/results/13_claims.csv` (notebook 13) and "
              "`15_verdicts.csv` and `15_instrument.csv` (notebook 15); the claims table is under "
              "[Results vs the paper](#results-vs-the-paper)._",
              "", A_END]
    return "\n".join(lines)


def _replace_block(text, start, end, block):
    if start not in text or end not in text:
        raise SystemExit(f"README.md has no {start} ... {end} block")
    a, rest = text.split(start, 1)
    _, b = rest.split(end, 1)
    return a + block + b


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    global CHECK_ONLY
    CHECK_ONLY = args.check
    text = README.read_text()
    new = _replace_block(text, START, END, render())
    new = _replace_block(new, F_START, F_END, render_findings())
    new = _replace_block(new, R_START, R_END, render_reproducibility())
    new = _replace_block(new, A_START, A_END, render_answer())
    if args.check:
        if new != text:
            print("README results block is out of date: run `python tools/results_tables.py`", file=sys.stderr)
            return 1
        return 0
    README.write_text(new)
    print("README results block updated")
    return 0


if __name__ == "__main__":
    sys.exit(main())
