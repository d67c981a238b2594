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


def claims_rows():
    s4 = _summary("04_summary.csv")
    s5 = _summary("05_summary.csv")
    rows = []
    it = _get(s4, "pso_iterations_to_steady_robot")
    med = _get(s4, "swarm_pso_iterations_to_steady_median")
    rows.append(("PSO settles in ~6 iterations for a robot in a swarm of 50", "6",
                 f"{_fmt(it, 0)} (followed robot); {_fmt(med, 0)} (median over the 50)",
                 "—" if math.isnan(it) else ("holds" if it <= 10 else "does not hold"),
                 "holds if <= 10 iterations (5 % band, notebook 04)"))
    acc = _get(s4, "sa_accepted_steps")
    rows.append(("SA accepts ~20 of its 100 small steps", "20", _fmt(acc, 0),
                 "—" if math.isnan(acc) else ("holds" if 10 <= acc <= 30 else "does not hold"), "holds if 10-30"))
    ratio = _get(s4, "pso_vs_sa_ratio")
    rows.append(("Swarm (PSO) result is lower than single-robot SA (up to ~30 %): same robot", "0.70",
                 _fmt(ratio), "—" if math.isnan(ratio) else ("holds" if ratio < 1.0 else "does not hold"),
                 "PSO final / SA final for the followed robot; holds if < 1"))
    sratio = _get(s4, "swarm_pso_vs_sa_mean_ratio")
    frac = _get(s4, "swarm_frac_robots_lower_with_pso")
    pr = RES / "04_per_robot.csv"
    med_ratio = float(pd.read_csv(pr)["pso_vs_sa_ratio"].median()) if pr.exists() else math.nan
    rows.append(("… the same comparison over all 50 robots (SA run on each)", "0.70",
                 f"{_fmt(sratio)} ratio of means, {_fmt(med_ratio)} median per robot "
                 f"({_fmt(100 * frac, 0)} % of robots lower with PSO)",
                 "—" if math.isnan(sratio) else ("holds" if sratio < 1.0 else "does not hold"),
                 "mean PSO personal best / mean SA final"))
    p = _get(s5, "pso_final_mean_mm_s")
    rows.append(("PSO swarm mean (200 robots) ≈ 3.55 mm/s", "3.55", _fmt(p),
                 "—" if math.isnan(p) else ("same order" if 0.5 * 3.55 <= p <= 2 * 3.55 else "differs"),
                 "absolute speeds depend on the model's ASSUMPTION parameters"))
    c = _get(s5, "cpso_final_mean_mm_s")
    rows.append(("CPSO swarm mean (200 robots) ≈ 3.7 mm/s", "3.7", _fmt(c),
                 "—" if math.isnan(c) else ("same order" if 0.5 * 3.7 <= c <= 2 * 3.7 else "differs"), ""))
    imp = _get(s5, "improvement_pct")
    verdict = "—"
    if not math.isnan(imp):
        verdict = "CPSO better" if imp > 0 else "CPSO not better"
    rows.append(("CPSO improves on PSO by 23 % (abstract, Sec. V) / 6 % (conclusion); 3.55 → 3.7 is 4.2 %",
                 "23 / 6 / 4.2", _fmt(imp, 1, pct=True), verdict, "one seed; statistics over many seeds are issue 5 (not done yet)"))
    return rows


def render() -> str:
    lines = [START, "", "| Claim of the paper | Paper | Ours | Verdict | Rule / note |", "|---|---|---|---|---|"]
    for claim, paper, ours, verdict, note in claims_rows():
        lines.append(f"| {claim} | {paper} | {ours} | {verdict} | {note} |")
    t = RES / "reproduce_timings.csv"
    parts = [] if CHECK_ONLY else sorted((ROOT / "build" / "timings").glob("*.csv"))
    if parts:  # a fresh `make reproduce` left per-notebook timings: collect them
        rows = [p.read_text().strip().split(",") for p in parts]
        pd.DataFrame({"notebook": [r[0] for r in rows], "seconds": [float(r[1]) for r in rows]}).to_csv(t, index=False)
    if t.exists():
        df = pd.read_csv(t)
        total = df["seconds"].sum()
        lines += ["", f"Measured `make reproduce` time on this 2-core machine: {total / 60:.1f} min "
                  f"({', '.join(f'{n} {s:.0f} s' for n, s in zip(df.notebook, df.seconds))})."]
    b = RES / "bench.csv"
    if b.exists():
        df = pd.read_csv(b)
        lines += ["", "Performance (`make bench`, last run):", "", "| quantity | value | target |", "|---|---|---|"]
        for _, r in df.iterrows():
            tgt = "" if pd.isna(r["target"]) else r["target"]
            lines.append(f"| {r['quantity']} | {r['value']:g} | {tgt} |")
    lines += ["", "_Generated by `tools/results_tables.py` from `data/results/*.csv`._", "", END]
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
    global CHECK_ONLY
    CHECK_ONLY = args.check
    text = README.read_text()
    if START not in text or END not in text:
        print(f"README.md has no {START} ... {END} block", file=sys.stderr)
        return 1
    a, rest = text.split(START, 1)
    _, b = rest.split(END, 1)
    new = a + render() + b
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
