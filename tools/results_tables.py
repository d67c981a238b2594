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

ROOT = Path(__file__).resolve().parents[1]
RES = ROOT / "data" / "results"
README = ROOT / "README.md"
START, END = "<!-- results:start -->", "<!-- results:end -->"
F_START, F_END = "<!-- findings:start -->", "<!-- findings:end -->"
CHECK_ONLY = False


def _summary(name: str):
    p = RES / name
    if not p.exists():
        return None
    df = pd.read_csv(p)
    return df.set_index("quantity")


def _get(df, key, col="ours"):
    if df is None or key not in df.index:
        return math.nan
    return float(df.loc[key, col])


def _fmt(x, nd=2, pct=False):
    if x is None or (isinstance(x, float) and math.isnan(x)):
        return "—"
    return f"{x:.{nd}f}{' %' if pct else ''}"


def calibration_rows():
    """Targets (used to calibrate: not evidence) and held-out checks (pre-registered rules), notebook 03."""
    rows = []
    t = _csv("03_targets.csv")
    if t is not None:
        for _, r in t.iterrows():
            rows.append((f"PSO swarm mean at iteration 10 ≈ 3.55 mm/s, {r['n_robots']} robots", "3.55",
                         f"{r['mean_mm_s']:.2f} [{r['ci_lo']:.2f}, {r['ci_hi']:.2f}] ({r['seeds']} fresh swarms; "
                         f"{r['attempt']}: V0 {r['drive_voltage_v']:.0f} V, root-height sigma "
                         f"{1e3 * r['root_height_sigma_m']:.2f} mm)",
                         f"target {r['verdict']}",
                         "**calibration target** (notebook 03): the model was tuned to it, so it is not evidence"))
    h = _csv("03_heldout.csv")
    if h is not None:
        for _, r in h.iterrows():
            rows.append((r["paper"], "see claim", r["ours"], r["verdict"],
                         f"**held out**, pre-registered rule: {r['rule']}"))
    return rows


def claims_rows():
    s4 = _summary("05_summary.csv")
    s5 = _summary("06_summary.csv")
    rows = []
    it = _get(s4, "pso_iterations_to_steady_robot")
    med = _get(s4, "swarm_pso_iterations_to_steady_median")
    post = ("pre-calibration model, one seed; rule written after the numbers were known "
            "(the held-out row above is the pre-registered test)")
    rows.append(("PSO settles in ~6 iterations for a robot in a swarm of 50", "6",
                 f"{_fmt(it, 0)} (followed robot); {_fmt(med, 0)} (median over the 50)",
                 "—" if math.isnan(it) else ("holds" if it <= 10 else "does not hold"),
                 "holds if <= 10 iterations (5 % band, notebook 05); " + post))
    acc = _get(s4, "sa_accepted_steps")
    rows.append(("SA accepts ~20 of its 100 small steps", "20", _fmt(acc, 0),
                 "—" if math.isnan(acc) else ("holds" if 10 <= acc <= 30 else "does not hold"),
                 "holds if 10-30, followed robot; " + post))
    ratio = _get(s4, "pso_vs_sa_ratio")
    rows.append(("Swarm (PSO) result is lower than single-robot SA (up to ~30 %): same robot", "0.70",
                 _fmt(ratio), "—" if math.isnan(ratio) else ("holds" if ratio < 1.0 else "does not hold"),
                 "PSO final / SA final for the followed robot; holds if < 1; " + post))
    sratio = _get(s4, "swarm_pso_vs_sa_mean_ratio")
    frac = _get(s4, "swarm_frac_robots_lower_with_pso")
    pr = RES / "05_per_robot.csv"
    med_ratio = float(pd.read_csv(pr)["pso_vs_sa_ratio"].median()) if pr.exists() else math.nan
    rows.append(("… the same comparison over all 50 robots (SA run on each)", "0.70",
                 f"{_fmt(sratio)} ratio of means, {_fmt(med_ratio)} median per robot "
                 f"({_fmt(100 * frac, 0)} % of robots lower with PSO)",
                 "—" if math.isnan(sratio) else ("holds" if sratio < 1.0 else "does not hold"),
                 "mean PSO personal best / mean SA final; " + post))
    p = _get(s5, "pso_final_mean_mm_s")
    ce = _csv("07_ceilings.csv")
    ceil = ""
    if ce is not None and "d1.0" in set(ce["pool"]):
        r = ce.set_index("pool").loc["d1.0"]
        ceil = (f"; the model's ceilings: mean of each robot's own best {r['oracle_mean_mm_s']:.2f} mm/s, "
                f"best single shared setting {r['best_shared_mm_s']:.2f} mm/s (pool d1.0, notebook 07)")
    rows.append(("PSO swarm mean (200 robots) ≈ 3.55 mm/s, end of the Fig. 10 run", "3.55", _fmt(p), "—",
                 "pre-calibration model, one seed, iteration 49 (the calibration target above is iteration 10)" + ceil))
    c = _get(s5, "cpso_final_mean_mm_s")
    rows.append(("CPSO swarm mean (200 robots) ≈ 3.7 mm/s", "3.7", _fmt(c), "—", "pre-calibration model, one seed, iteration 49"))
    imp = _get(s5, "improvement_pct")
    verdict = "—"
    if not math.isnan(imp):
        verdict = "CPSO better" if imp > 0 else "CPSO not better"
    rows.append(("CPSO improves on PSO by 23 % (abstract, Sec. V) / 6 % (conclusion); 3.55 → 3.7 is 4.2 %",
                 "23 / 6 / 4.2", _fmt(imp, 1, pct=True), verdict,
                 "pre-calibration model, one seed; the pre-registered test is the held-out CPSO - PSO row; "
                 "over 30 swarms see *Findings beyond the paper*"))
    return rows


def render() -> str:
    lines = [START, "", "| Claim of the paper | Paper | Ours | Verdict | Rule / note |", "|---|---|---|---|---|"]
    for claim, paper, ours, verdict, note in calibration_rows() + claims_rows():
        lines.append(f"| {claim} | {paper} | {ours} | {verdict} | {note} |")
    # wall times are machine facts, not results: `make reproduce` leaves them in build/timings/ and
    # `make bench` in build/bench.csv, so an unchanged tree stays unchanged (git status clean)
    parts = [] if CHECK_ONLY else sorted((ROOT / "build" / "timings").glob("*.csv"))
    if parts:
        rows = [p.read_text().strip().split(",") for p in parts]
        pd.DataFrame({"notebook": [r[0] for r in rows], "seconds": [float(r[1]) for r in rows]}).to_csv(
            ROOT / "build" / "reproduce_timings.csv", index=False)
    lines += ["", "_Generated by `tools/results_tables.py` from `data/results/*.csv`._", "", END]
    return "\n".join(lines)


# ============================================================================ findings beyond the paper
def _csv(name):
    p = RES / name
    return pd.read_csv(p) if p.exists() else None


def _diff(r, nd=3):
    """'+0.012 [-0.004, +0.030]' and a verdict from whether the 95 % CI excludes 0."""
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
    lines += ["", "_Generated by `tools/results_tables.py` from `data/results/07_*.csv` ... `12_*.csv`._", "", F_END]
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
