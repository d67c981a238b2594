"""The reproduction report: every regenerated table set beside the committed one (git HEAD).

Usage: python tools/reproduction_report.py [--print] [--strict]   (the last step of `make reproduce`;
`make verify` prints it and exits 1 when a verdict changed)

For each CSV under data/results/ (and each figure under figures/): bit-identical to HEAD, or value by
value within or outside its stated uncertainty.  The uncertainty of a value is the one the table states
beside it: a confidence interval (``ci_lo``/``ci_hi`` for the row's estimate, ``<col>_lo``/``<col>_hi``,
``lo``/``hi`` for ``mean``) or an SD over ``n_seeds`` seeds (``<col>_sd``, as SE = SD / sqrt(n)); a
value is within when the two runs differ by at most max(floor, 4 combined SE), with an interval's SE
taken as its half-width / 1.96; the floor is the re-simulation rule's 0.01 mm/s for columns in mm/s
(``*_mm_s``) and 0 for every other column (fractions, ratios, iterations, p-values have other units).
Values the table states no uncertainty for are counted apart as
"changed, no stated uncertainty" (a single simulated trial moves by up to 10-20 % on another machine;
the verdicts built from them are what is judged).  Every verdict of notebooks 03, 13 and 15 (columns
``verdict`` and ``claim_verdict``) is listed as same or changed; a changed verdict makes ``--strict``
exit 1.  Written to build/reproduction.md.
"""

from __future__ import annotations

import argparse
import io
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

from hexlib.reproducibility import ABS_FLOOR_MM_S as FLOOR  # the project's one re-simulation rule
from hexlib.reproducibility import N_SE, describe, environment_fingerprint

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "build" / "reproduction.md"
VERDICT_FILES = ("03_heldout.csv", "03_targets.csv", "13_claims.csv", "13_claims_uncalibrated.csv", "15_verdicts.csv")
VERDICT_COLUMNS = ("verdict", "claim_verdict")
ESTIMATE_COLUMNS = ("estimate", "value", "mean_diff", "diff", "mean_mm_s", "ratio")
Z95 = 1.959963984540054


def _git(*args) -> bytes | None:
    try:
        return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, check=True).stdout
    except (subprocess.CalledProcessError, FileNotFoundError):
        return None


def committed(path: Path) -> bytes | None:
    return _git("show", f"HEAD:{path.relative_to(ROOT).as_posix()}")


def _se_columns(df: pd.DataFrame) -> dict[str, np.ndarray]:
    """Column -> SE per row, from the uncertainty the table states beside it."""
    se = {}
    cols = set(df.columns)
    n = None
    for c in ("n_seeds", "seeds"):
        if c in cols and pd.api.types.is_numeric_dtype(df[c]):
            n = df[c].to_numpy(float)
    for c in df.columns:
        if f"{c}_lo" in cols and f"{c}_hi" in cols:
            se[c] = (df[f"{c}_hi"] - df[f"{c}_lo"]).to_numpy(float) / (2 * Z95)
        elif f"{c}_sd" in cols and n is not None:
            se[c] = df[f"{c}_sd"].to_numpy(float) / np.sqrt(n)
    if "ci_lo" in cols and "ci_hi" in cols:
        half = (df["ci_hi"] - df["ci_lo"]).to_numpy(float) / (2 * Z95)
        for c in ESTIMATE_COLUMNS:
            if c in cols:
                se.setdefault(c, half)
    if "lo" in cols and "hi" in cols and "mean" in cols:
        se["mean"] = (df["hi"] - df["lo"]).to_numpy(float) / (2 * Z95)
    return se


def floor_of(column: str) -> float:
    """The absolute floor of a column's tolerance: the re-simulation rule's floor is in mm/s, so it
    applies only to columns in mm/s; a unitless column is judged by its stated uncertainty alone."""
    return FLOOR if column.endswith("_mm_s") or "_mm_s_" in column else 0.0


def compare_table(old: pd.DataFrame, new: pd.DataFrame) -> dict:
    """Counts of a value-by-value comparison (see the module docstring)."""
    res = dict(status="", n_values=0, n_identical=0, n_within=0, n_outside=0, n_unstated=0, worst="")
    if list(old.columns) != list(new.columns) or len(old) != len(new):
        res["status"] = f"structure changed ({old.shape} -> {new.shape})"
        return res
    se_old, se_new = _se_columns(old), _se_columns(new)
    uncert_cols = {f"{c}_{s}" for c in old.columns for s in ("lo", "hi", "sd")} | {"ci_lo", "ci_hi", "lo", "hi"}
    worst = (0.0, "")
    text_changed = 0
    for c in old.columns:
        a, b = old[c], new[c]
        if not (pd.api.types.is_numeric_dtype(a) and pd.api.types.is_numeric_dtype(b)):
            text_changed += int((a.astype(str) != b.astype(str)).sum())
            continue
        x, y = a.to_numpy(float), b.to_numpy(float)
        same = (x == y) | (np.isnan(x) & np.isnan(y))
        res["n_values"] += x.size
        res["n_identical"] += int(same.sum())
        diff_idx = ~same
        if not diff_idx.any():
            continue
        if c in se_old or c in se_new:
            s = np.sqrt(np.nan_to_num(se_old.get(c, 0.0)) ** 2 + np.nan_to_num(se_new.get(c, 0.0)) ** 2)
            s = np.broadcast_to(s, x.shape)
            tol = np.maximum(floor_of(c), N_SE * s)
            d = np.abs(x - y)
            out = diff_idx & ~(d <= tol)
            res["n_within"] += int((diff_idx & ~out).sum())
            res["n_outside"] += int(out.sum())
            if out.any():
                k = int(np.nanargmax(np.where(out, d / tol, -1)))
                if d[k] / tol[k] > worst[0]:
                    worst = (d[k] / tol[k], f"{c} row {k}: {x[k]:.4g} -> {y[k]:.4g} (tolerance {tol[k]:.3g})")
        elif c in uncert_cols:
            res["n_within"] += int(diff_idx.sum())  # the uncertainty itself, judged with its estimate
        else:
            res["n_unstated"] += int(diff_idx.sum())
    res["worst"] = worst[1]
    if text_changed:
        res["status"] = f"{text_changed} labels changed"
    elif res["n_outside"]:
        res["status"] = f"{res['n_outside']} values outside their uncertainty"
    elif res["n_within"] and res["n_unstated"]:
        res["status"] = f"within stated uncertainty; {res['n_unstated']} values with no stated uncertainty changed"
    elif res["n_within"]:
        res["status"] = "within stated uncertainty"
    elif res["n_unstated"]:
        res["status"] = f"{res['n_unstated']} values changed, none with a stated uncertainty"
    else:
        res["status"] = "equal values (formatting differs)"
    return res


def verdicts(name: str, old: pd.DataFrame, new: pd.DataFrame) -> list[dict]:
    rows = []
    keys = [c for c in ("check", "claim", "target", "size", "where", "attempt") if c in old.columns]
    for c in VERDICT_COLUMNS:
        if c not in old.columns:
            continue
        if c not in new.columns or len(old) != len(new):
            rows.append(dict(table=name, column=c, key="(whole table)", old="present", new="structure changed"))
            continue
        for i in range(len(old)):
            key = ", ".join(str(old[k].iloc[i]) for k in keys) or f"row {i}"
            rows.append(dict(table=name, column=c, key=key, old=str(old[c].iloc[i]), new=str(new[c].iloc[i])))
    return rows


def build_report() -> tuple[str, int]:
    lines, changed_verdicts, all_verdicts = [], [], []
    tables = []
    for path in sorted((ROOT / "data" / "results").glob("*.csv")):
        old_bytes, new_bytes = committed(path), path.read_bytes()
        if old_bytes is None:
            tables.append((path.name, dict(status="new file (not committed)")))
            continue
        if old_bytes == new_bytes:
            tables.append((path.name, dict(status="bit-identical")))
            res_old = res_new = pd.read_csv(io.BytesIO(new_bytes))
        else:
            res_old, res_new = pd.read_csv(io.BytesIO(old_bytes)), pd.read_csv(io.BytesIO(new_bytes))
            tables.append((path.name, compare_table(res_old, res_new)))
        if path.name in VERDICT_FILES:
            for v in verdicts(path.name, res_old, res_new):
                all_verdicts.append(v)
                if v["old"] != v["new"]:
                    changed_verdicts.append(v)
    figures = sorted((ROOT / "figures").glob("*.png"))
    fig_changed = [f.name for f in figures if committed(f) not in (None, f.read_bytes())]
    n_bit = sum(1 for _, r in tables if r["status"] == "bit-identical")
    n_out = sum(1 for _, r in tables if any(w in r["status"] for w in ("outside", "labels changed", "structure changed")))
    head = ("**bit-identical**: every regenerated table and figure equals the committed one"
            if n_bit == len(tables) and not fig_changed else
            f"**{n_bit} of {len(tables)} tables bit-identical**; {len(tables) - n_bit} regenerated with other values")
    lines += ["# Reproduction report", "", head + ".", "",
              f"Verdicts of notebooks 03, 13 and 15: **{len(all_verdicts) - len(changed_verdicts)} of {len(all_verdicts)} "
              f"same**" + (f", **{len(changed_verdicts)} changed**" if changed_verdicts else "") + ".", "",
              f"Tables with values outside their stated uncertainty or changed labels: {n_out}.", "",
              f"This run: {describe(environment_fingerprint())}", "",
              "Committed tables were compared with git HEAD. Bit-identity is expected only in the environment "
              "that built them; elsewhere the tables agree statistically (see README, *Reproducible*).", ""]
    if changed_verdicts:
        lines += ["## Changed verdicts", "", "| table | column | row | committed | now |", "|---|---|---|---|---|"]
        lines += [f"| {v['table']} | {v['column']} | {v['key']} | {v['old']} | {v['new']} |" for v in changed_verdicts]
        lines.append("")
    lines += ["## Tables", "", "| table | status | values | identical | within | outside | unstated changed | worst |",
              "|---|---|---|---|---|---|---|---|"]
    for name, r in tables:
        lines.append(f"| {name} | {r['status']} | {r.get('n_values', '')} | {r.get('n_identical', '')} | "
                     f"{r.get('n_within', '')} | {r.get('n_outside', '')} | {r.get('n_unstated', '')} | {r.get('worst', '')} |")
    lines += ["", "## Figures", "", f"{len(figures) - len(fig_changed)} of {len(figures)} figures byte-identical"
              + (": changed " + ", ".join(fig_changed) if fig_changed else "") + ".", ""]
    lines += ["## Verdicts", "", "| table | column | row | committed | now |", "|---|---|---|---|---|"]
    lines += [f"| {v['table']} | {v['column']} | {v['key']} | {v['old']} | {v['new']} |" for v in all_verdicts]
    return "\n".join(lines) + "\n", len(changed_verdicts)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--print", action="store_true", help="print the report")
    ap.add_argument("--strict", action="store_true", help="exit 1 when a verdict changed")
    args = ap.parse_args(argv)
    text, n_changed = build_report()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    OUT.write_text(text)
    if args.print:
        print(text)
    print(f"wrote {OUT.relative_to(ROOT)}: {n_changed} verdicts changed")
    return 1 if (args.strict and n_changed) else 0


if __name__ == "__main__":
    sys.exit(main())
