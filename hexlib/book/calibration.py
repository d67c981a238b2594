"""Figures and tables of the calibration notebook (notebook layer: only notebooks import this)."""

from __future__ import annotations

import numpy as np
import pandas as pd

from .. import paper
from ..comparisons import bands


def load_attempts(amendment: int | None) -> list[dict]:
    """The registration and (if given) amendments 1..``amendment``: protocol, tables, digest, name."""
    from ..calibration import load_protocol, load_tables, protocol_digest

    out = []
    for k in [None] + ([] if amendment is None else list(range(1, int(amendment) + 1))):
        name = "registration 1" if k is None else f"amendment {k}"
        tables = load_tables(amendment=k, required={"stage1_runs", "screen_points", "chosen_point", "confirm_runs",
                                                    "targets"})
        out.append({"name": name, "amendment": k, "protocol": load_protocol(amendment=k), "tables": tables,
                    "digest": protocol_digest(amendment=k)})
    return out


def amendment_table(amendment: int | None) -> pd.DataFrame:
    """What each amendment changed and why (as committed)."""
    from ..calibration import CALIBRATION_FILE, read_protocol

    amends = read_protocol(CALIBRATION_FILE).get("amendment", [])[: (amendment or 0)]
    rows = []
    for a in amends:
        changed = {k: v for k, v in a.items() if k not in ("number", "date", "reason")}
        rows.append({"amendment": a["number"], "date": a["date"], "reason": a["reason"],
                     "procedure changed": "; ".join(f"{k} = {v}" for k, v in changed.items())})
    return pd.DataFrame(rows)


def settings_tried(attempts: list[dict]) -> pd.DataFrame:
    """Every setting screened in every attempt, with its target means, swarms and loss."""
    parts = []
    for a in attempts:
        t = knob_table(a["tables"]["screen_points"])
        t.insert(0, "attempt", a["name"])
        parts.append(t)
    return pd.concat(parts, ignore_index=True)


def targets_table(attempts: list[dict]) -> pd.DataFrame:
    """The confirmation verdicts of every attempt, with the setting it confirmed."""
    parts = []
    for a in attempts:
        t = a["tables"]["targets"].copy()
        c = a["tables"]["chosen_point"]
        t.insert(0, "attempt", a["name"])
        t.insert(1, "drive_voltage_v", c["drive_voltage_v"])
        t.insert(2, "root_height_sigma_m", c["root_height_sigma_m"])
        parts.append(t)
    return pd.concat(parts, ignore_index=True)


def heldout_table(attempt: dict) -> pd.DataFrame:
    """The held-out verdicts of the judged attempt, or every check marked 'not evaluated'."""
    if "heldout" in attempt["tables"]:
        return attempt["tables"]["heldout"]
    rules = attempt["protocol"]["held_out"]
    return pd.DataFrame([{"check": k, "paper": v["paper"], "rule": v["rule"], "value": float("nan"),
                          "ci_lo": float("nan"), "ci_hi": float("nan"),
                          "ours": "not evaluated: no attempt met both targets", "verdict": "not evaluated"}
                         for k, v in rules.items()])


def protocol_tables(protocol: dict) -> dict:
    """The pre-registered protocol as three tables: knobs, targets, held-out rules."""
    knobs = pd.DataFrame([{"knob": k, "range": v["range"], "prior_centre": v["prior_centre"],
                           "prior_sd": v["prior_sd"], "why": v["physical_reason"]}
                          for k, v in protocol["knobs"].items()])
    targets = pd.DataFrame([{"target": k, "n_robots": v["n_robots"], "paper_mm_s": v["paper_value_mm_s"],
                             "tolerance": f"+-{100 * v['tolerance_rel']:.0f} %", "source": v["source"]}
                            for k, v in protocol["targets"].items()])
    held = pd.DataFrame([{"check": k, "paper": v["paper"], "rule": v["rule"]} for k, v in protocol["held_out"].items()])
    return {"knobs": knobs, "targets": targets, "held_out": held}


def plot_screen(points: pd.DataFrame, protocol: dict, chosen: dict, axes=None):
    """Target levels over every screened setting: one panel per target, x = V0, a line per sigma."""
    import matplotlib.pyplot as plt

    names = list(protocol["targets"])
    if axes is None:
        _, axes = plt.subplots(1, len(names), figsize=(6 * len(names), 4), sharey=True)
    sigmas = sorted(points["root_height_sigma_m"].unique())
    cmap = plt.get_cmap("viridis")
    s_lo, s_hi = protocol["knobs"]["root_height_sigma_m"]["range"]  # one colour per sigma in every figure
    for ax, name in zip(np.atleast_1d(axes), names):
        t = protocol["targets"][name]
        lo, hi = t["paper_value_mm_s"] * (1 - t["tolerance_rel"]), t["paper_value_mm_s"] * (1 + t["tolerance_rel"])
        ax.axhspan(lo, hi, color="0.85", label=f"target {t['paper_value_mm_s']} mm/s +-{100 * t['tolerance_rel']:.0f} %")
        for s in sigmas:
            sub = points[points["root_height_sigma_m"] == s].sort_values("drive_voltage_v")
            ax.plot(sub["drive_voltage_v"], sub[f"m_{name}"], "o-", ms=4, color=cmap((s - s_lo) / (s_hi - s_lo)),
                    label=f"root-height sigma {s * 1e3:.2f} mm")
        ax.plot([chosen["drive_voltage_v"]], [points.iloc[0][f"m_{name}"]], "*", ms=16, color="C3", label="chosen (MAP)")
        ax.set_xlabel("drive amplitude V0 (V)")
        ax.set_title(f"{t['n_robots']} robots: PSO swarm mean at iteration 10 (screen seeds)", fontsize="medium")
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("mean current speed (mm/s)")
    np.atleast_1d(axes)[0].legend(fontsize="small", loc="upper left")
    return axes


def plot_confirm(confirm: pd.DataFrame, targets: pd.DataFrame, ax=None):
    """Mean PSO curves of the fresh confirmation swarms with 95 % bands; the target band at iteration 10."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    cur = bands(confirm, "mean_speed_mm_s", by="n_robots")
    for j, (n, g) in enumerate(cur.groupby("n_robots")):
        ax.plot(g["iteration"], g["mean"], "-", color=f"C{j}", label=f"{n} robots, mean of {g['n_seeds'].iloc[0]} swarms")
        ax.fill_between(g["iteration"], g["lo"], g["hi"], color=f"C{j}", alpha=0.25, lw=0)
    lo, hi = targets["band_lo"].iloc[0], targets["band_hi"].iloc[0]
    ax.errorbar([10], [(lo + hi) / 2], yerr=[[(hi - lo) / 2]], fmt="none", ecolor="k", capsize=6, lw=2,
                label=f"paper {paper.value('fig10.pso_mean_mm_s'):g} mm/s +-10 % (target, iteration 10)")
    ax.set_xlabel("iteration (0 = uniform random start)")
    ax.set_ylabel("swarm-mean current speed (mm/s)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small", loc="lower right")
    return ax


def plot_fig10(heldout: pd.DataFrame, ax=None, title="Fig. 10 setting on the calibrated model"):
    """PSO (dashed) vs CPSO (solid), 200 simulated robots, mean over the swarms with 95 % t bands."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(7, 4))
    cur = bands(heldout[heldout["kind"] == "iteration"], "mean_speed_mm_s", by="algorithm")
    for a, style, col in (("pso", "--", "C0"), ("cpso", "-", "k")):
        g = cur[cur["algorithm"] == a].sort_values("iteration")
        ax.plot(g["iteration"], g["mean"], style, color=col,
                label=f"{a.upper()} (mean of {g['n_seeds'].iloc[0]} swarms of 200, 95 % band)")
        ax.fill_between(g["iteration"], g["lo"], g["hi"], color=col, alpha=0.2, lw=0)
    pso, cpso = paper.value("fig10.pso_mean_mm_s"), paper.value("fig10.cpso_mean_mm_s")
    ax.axhline(pso, color="C0", lw=0.8, alpha=0.6)
    ax.axhline(cpso, color="k", lw=0.8, alpha=0.6)
    ax.text(ax.get_xlim()[1], pso, f" paper PSO {pso:g}", va="top", ha="right", fontsize="x-small", color="C0")
    ax.text(ax.get_xlim()[1], cpso, f" paper CPSO {cpso:g}", va="bottom", ha="right", fontsize="x-small")
    ax.set_xlabel("iteration")
    ax.set_ylabel("swarm-mean current speed (mm/s)")
    ax.set_title(title, fontsize="medium")
    ax.legend(fontsize="small", loc="lower right")
    ax.grid(alpha=0.3)
    return ax


def plot_heldout(heldout: pd.DataFrame, axes=None):
    """(a) PSO vs CPSO, 200 robots, mean of the swarms with 95 % bands; (b) SA accepted proposals per robot."""
    import matplotlib.pyplot as plt

    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(13, 4))
    plot_fig10(heldout, ax=axes[0], title="(a) Fig. 10 setting on the calibrated model")
    rob = heldout[(heldout["kind"] == "robot") & (heldout["algorithm"] == "sa")]
    axes[1].hist(rob["accepted"], bins=np.arange(-0.5, 100, 4), color="0.45")
    axes[1].axvspan(10, 30, color="C2", alpha=0.15, label="pre-registered band 10-30 (paper: ~20)")
    axes[1].axvline(rob["accepted"].median(), color="k", label=f"median {rob['accepted'].median():.0f}")
    axes[1].set_xlabel("accepted SA proposals of 99 (per robot)")
    axes[1].set_ylabel("robots")
    axes[1].set_title(f"(b) SA acceptance over all {len(rob)} robots", fontsize="medium")
    axes[1].legend(fontsize="small")
    return axes


def knob_table(points: pd.DataFrame) -> pd.DataFrame:
    """Every setting tried, readable units."""
    t = points.copy()
    t["root_height_sigma_mm"] = t.pop("root_height_sigma_m") * 1e3
    cols = ["drive_voltage_v", "root_height_sigma_mm"] + [c for c in t if c.startswith(("m_", "n_"))] + ["loss"]
    return t[cols]


__all__ = ["load_attempts", "amendment_table", "settings_tried", "targets_table", "heldout_table",
           "protocol_tables", "plot_fig10", "plot_screen", "plot_confirm",
           "plot_heldout", "knob_table"]
