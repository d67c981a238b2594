"""Figures and tables of the claims notebook (notebook layer: only notebooks import this)."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd

from .. import paper
from ..claims import load_claims
from ..claimspec import arm_label, claim_specs
from ..comparisons import bands

PAPER_PSO_MM_S, PAPER_CPSO_MM_S = paper.value("fig10.pso_mean_mm_s"), paper.value("fig10.cpso_mean_mm_s")
_COLOURS = {"pso": "tab:blue", "cpso": "tab:orange"}
VERDICT_ORDER = ("reproduced", "not reproduced", "not shown", "contradicted", "reported")


def fig10_figure(curves: pd.DataFrame, sim_curves: pd.DataFrame | None, sizes, seeds_text: str):
    """PSO and CPSO seed-mean curves with 95 % bands, one panel per swarm size; simulator swarms dashed."""
    fig, axes = plt.subplots(1, len(sizes), figsize=(5.2 * len(sizes), 3.8), sharey=True, squeeze=False)
    for ax, n in zip(axes[0], sizes):
        for alg in ("pso", "cpso"):
            c = curves[curves["label"] == arm_label(alg, n)]
            ax.plot(c["iteration"], c["mean"], color=_COLOURS[alg], label=f"{alg.upper()} (tabulated robots)")
            ax.fill_between(c["iteration"], c["lo"], c["hi"], color=_COLOURS[alg], alpha=0.25, lw=0)
            if sim_curves is not None:
                s = sim_curves[sim_curves["label"] == arm_label(alg, n, " simulator")]
                if not s.empty:
                    k = int(s["n_seeds"].iloc[0])
                    ax.plot(s["iteration"], s["mean"], color=_COLOURS[alg], ls="--",
                            label=f"{alg.upper()} (simulator, {k} swarms)")
        ax.axhline(PAPER_PSO_MM_S, color="tab:blue", lw=0.8, ls=":", label=f"paper: PSO {PAPER_PSO_MM_S:g}")
        ax.axhline(PAPER_CPSO_MM_S, color="tab:orange", lw=0.8, ls=":", label=f"paper: CPSO {PAPER_CPSO_MM_S:g}")
        ax.set_title(f"{n} robots")
        ax.set_xlabel("iteration (one trial per robot)")
        ax.grid(alpha=0.3)
    axes[0, 0].set_ylabel("swarm-mean current speed (mm/s)")
    axes[0, -1].legend(fontsize=7, loc="lower right")
    fig.suptitle(f"Fig. 10 at the paper's sizes: mean and 95 % band over {seeds_text}", fontsize=10)
    fig.tight_layout()
    return fig


def group_size_figure(sizes: pd.DataFrame, max_group: int = 10):
    """Distribution of group sizes at iteration 0 for each clustering reading (all seeds pooled)."""
    labels = list(dict.fromkeys(sizes["label"]))
    fig, axes = plt.subplots(1, len(labels), figsize=(2.3 * len(labels), 2.8), sharey=True, squeeze=False)
    bins = np.arange(0.5, max_group + 1.5)
    for ax, lab in zip(axes[0], labels):
        s = sizes[sizes["label"] == lab]
        per_seed = s.groupby("seed")["size"].agg(["count", lambda x: int((x == 1).sum())])
        ax.hist(s["size"], bins=bins, color="tab:purple", alpha=0.8)
        ax.set_title(f"{lab}\n{per_seed['count'].mean():.1f} groups, {per_seed.iloc[:, 1].mean():.1f} singletons",
                     fontsize=8)
        ax.set_xlabel("group size")
    axes[0, 0].set_ylabel("groups (all seeds)")
    fig.tight_layout()
    return fig


def sa_figure(sa_pso: pd.DataFrame, accept: pd.DataFrame):
    """(a) accepted proposals per robot; (b) SA's current-state speed against iterations and against the
    mean number of accepted updates, beside PSO (the caption of Fig. 9 suggests the latter axis)."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 3.8))
    for lab, colour in (("sa", "tab:green"), ("sa[uniform]", "tab:olive")):
        acc = accept[accept["label"] == lab]
        if acc.empty:
            continue
        a.hist(acc["n_accepted"], bins=np.arange(-0.5, acc["n_proposals"].iloc[0] + 1, 2), alpha=0.6, color=colour,
               label=f"{lab}: median {acc['n_accepted'].median():g}")
    a.axvline(20, color="k", ls=":", lw=0.8, label="paper: ~20")
    a.set_xlabel("accepted proposals per robot (of 99)")
    a.set_ylabel("robots")
    a.legend(fontsize=8)
    a.set_title("(a) SA acceptances over all robots", fontsize=10)
    sa = bands(sa_pso[sa_pso["label"] == "sa"], "mean_current_speed_mm_s")
    frac = bands(sa_pso[sa_pso["label"] == "sa"], "frac_accepted")
    pso = bands(sa_pso[sa_pso["label"] == "pso"], "mean_speed_mm_s")
    b.plot(sa["iteration"], sa["mean"], color="tab:green", label="SA current state vs trials")
    b.fill_between(sa["iteration"], sa["lo"], sa["hi"], color="tab:green", alpha=0.2, lw=0)
    accepted = np.cumsum(np.r_[0.0, frac["mean"].to_numpy()[1:]])
    b.plot(accepted, sa["mean"], color="tab:green", ls="--", label="SA current state vs accepted updates")
    b.plot(pso["iteration"], pso["mean"], color="tab:blue", label="PSO current trial")
    b.fill_between(pso["iteration"], pso["lo"], pso["hi"], color="tab:blue", alpha=0.2, lw=0)
    b.set_xlabel("trials per robot / accepted updates per robot")
    b.set_ylabel("swarm-mean speed (mm/s)")
    b.legend(fontsize=8)
    b.grid(alpha=0.3)
    b.set_title("(b) Fig. 9 with bands (50 robots)", fontsize=10)
    fig.tight_layout()
    return fig


def size_figure(summary: pd.DataFrame):
    """Settling iteration and final swarm-mean speed against swarm size, with 95 % CIs."""
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 3.6))
    for alg, g in summary.groupby("algorithm"):
        c = _COLOURS.get(alg, "k")
        a.errorbar(g["n_robots"], g["settling_mean"], yerr=[g["settling_mean"] - g["settling_lo"],
                   g["settling_hi"] - g["settling_mean"]], color=c, marker="o", capsize=3, label=f"{alg.upper()} mean")
        a.plot(g["n_robots"], g["settling_median"], color=c, ls=":", marker="x", label=f"{alg.upper()} median")
        b.errorbar(g["n_robots"], g["final_mm_s"], yerr=[g["final_mm_s"] - g["final_lo"], g["final_hi"] - g["final_mm_s"]],
                   color=c, marker="o", capsize=3, label=alg.upper())
    for ax in (a, b):
        ax.set_xscale("log")
        ax.set_xticks(sorted(summary["n_robots"].unique()), [str(n) for n in sorted(summary["n_robots"].unique())])
        ax.set_xlabel("robots in the swarm")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    a.set_ylabel("settling iteration (5 % band of the final value)")
    b.set_ylabel("final swarm-mean speed (mm/s)")
    a.set_title("(a) iterations to settle, per swarm", fontsize=10)
    b.set_title("(b) where the swarm ends", fontsize=10)
    fig.tight_layout()
    return fig


def baseline_figure(summary: pd.DataFrame, metric: str = "frac_oracle", xlabel: str = "deployed / oracle at 50 trials"):
    """Mean and 95 % CI of ``metric`` per algorithm, sorted."""
    s = summary.sort_values(metric)
    fig, ax = plt.subplots(figsize=(6.5, 0.45 * len(s) + 1.2))
    y = np.arange(len(s))
    ax.errorbar(s[metric], y, xerr=[s[metric] - s[f"{metric}_lo"], s[f"{metric}_hi"] - s[metric]], fmt="o",
                capsize=3, color="tab:gray")
    ax.set_yticks(y, s["label"])
    ax.set_xlabel(xlabel)
    ax.grid(axis="x", alpha=0.3)
    fig.tight_layout()
    return fig


def rules_table(specs: dict) -> pd.DataFrame:
    """One row per claim spec (:func:`hexlib.claims.specs`): its text, role, frozen rule, the statistic
    and the decision rule's short name."""
    return pd.DataFrame([{"claim": s.name, "where": s.where, "paper": s.paper, "role": s.role, "rule": s.rule_text,
                          "statistic": s.statistic, "decision": s.rule.code} for s in specs.values()])


def verdict_table(judged: pd.DataFrame) -> pd.DataFrame:
    """The columns a reader needs, in the order of the claims file."""
    cols = ["claim", "size", "paper", "ours", "rule", "p_holm", "overlap", "verdict"]
    return judged[cols].rename(columns={"p_holm": "p (Holm)", "overlap": "swarm overlap"})


def claim_titles() -> dict[str, str]:
    """One short name per claim (``title`` of its ``[decisions]`` entry in data/claims.toml)."""
    return {name: spec.title for name, spec in claim_specs(load_claims()).items()}
#: badge colour of each verdict (the landing page's CSS classes are verdict-<word>)
VERDICT_COLOURS = {"reproduced": "#1a7f37", "not reproduced": "#9a6700", "not shown": "#6e7781",
                   "contradicted": "#cf222e", "reported": "#0969da", "equivalent": "#8250df", "inconclusive": "#6e7781"}


def paper_gain_mm_s() -> float:
    """The paper's CPSO - PSO at Fig. 10 (its two levels, 3.7 - 3.55 mm/s)."""
    return round(PAPER_CPSO_MM_S - PAPER_PSO_MM_S, 6)


#: what the answer says while amendment 2's central claim is not judged (README, book, notebook 15)
CENTRAL_PENDING = ("it is not judged yet: its registered central parts are missing "
                   "(`python -m hexlib.powered status`)")


def central_answer(powered: pd.DataFrame | None) -> str | None:
    """The answer to "does CPSO beat PSO?" from amendment 2's verdicts (``15_verdicts.csv``): the
    verdict at each judged size with its estimate, CI, swarms and what the CI rules out; None while
    the central claim is not judged at any size (one text for the README, the book and notebook 15)."""
    if powered is None:
        return None
    judged = powered[(powered["claim"] == "cpso_gain_fig10") & (powered["verdict"] != "not judged")]
    if judged.empty:
        return None
    paper = paper_gain_mm_s()

    def _rules_out(r):
        lo, hi = float(r.ci_lo), float(r.ci_hi)
        if hi < paper:
            return f"rules out the paper's +{paper:g} mm/s and any gain above {hi:+.2f}"
        if lo > 0.0:
            return f"rules out no gain and any gain below {lo:+.2f}"
        return f"holds both 0 and the paper's +{paper:g} mm/s"

    words = {"contradicted": "No, CPSO ends slower", "reproduced": "Yes", "inconclusive": "Undecided",
             "equivalent": f"Not by more than the +-{paper:g} mm/s margin"}
    vs = set(judged["verdict"])
    head = words.get(vs.pop(), "Undecided") if len(vs) == 1 else "It depends on the swarm size"

    def _one(r):
        n = getattr(r, "n_units", None)  # the swarms the verdict rests on
        return (f"{r.verdict} at {r.size} robots, CPSO - PSO {float(r.estimate):+.2f} [{float(r.ci_lo):+.2f}, "
                f"{float(r.ci_hi):+.2f}] mm/s" + (f" over {int(n)} swarms" if pd.notna(n) else "")
                + f" (the CI {_rules_out(r)})")

    return (f"Does CPSO beat PSO? {head} (amendment 2's powered test, notebook 15): "
            + "; ".join(_one(r) for r in judged.itertuples()) + ".")


def instrument_answer(instrument: pd.DataFrame | None) -> str | None:
    """Whether the simulator-in-the-loop swarms and the tabulated ones agree (amendment 2's instrument
    check, ``15_instrument.csv``), at each swarm size checked; None before any size is checked."""
    if instrument is None or not len(instrument):
        return None
    rows = list(instrument.sort_values("n_robots", ascending=False).itertuples())
    if any(pd.isna(r.agree) for r in rows):
        raise ValueError("instrument check: a row without its agree verdict (15_instrument.csv); re-run notebook 15")
    agree = {bool(r.agree) for r in rows}
    head = ("Yes" if agree == {True} else "No" if agree == {False} else "At some sizes") + \
        f" at {' and '.join(str(int(r.n_robots)) for r in rows)} robots"
    each = [f"at {int(r.n_robots)} the simulator's {int(r.simulated_swarms)} swarms {r.simulated_mm_s:+.2f} mm/s, the "
            f"table's {int(r.tabulated_swarms)} {r.tabulated_mm_s:+.2f}, difference {r.difference_mm_s:+.2f} "
            f"[{r.ci_lo:+.2f}, {r.ci_hi:+.2f}]" for r in rows]
    return (f"Do the simulator and the tabulated swarms agree? {head} (the registered Welch rule on CPSO - PSO): "
            + "; ".join(each) + ".")


def answer_summary(claims: pd.DataFrame, powered: pd.DataFrame | None = None,
                   instrument: pd.DataFrame | None = None) -> dict:
    """The answer first, from notebook 13's verdict table (``13_claims.csv``): the confirmatory claims
    reproduced and not (one entry per claim, by its claim-level verdict), the verdict counts, and the
    CPSO - PSO estimates with their CIs at each swarm size; texts for the README and the book.
    ``powered``: notebook 15's verdicts (``15_verdicts.csv``, amendment 2); once its central claim is
    judged, that verdict answers the CPSO question (it was registered to decide it). ``instrument``:
    its instrument check (``15_instrument.csv``), a line after the answer once a size is checked. Returns
    ``lines`` (the central answer and the instrument line first, ``n_central`` of them, then the claim
    counts), ``counts``, ``gain`` and ``titles``."""
    conf = claims[claims["role"] == "confirmatory"]
    by_claim = conf.drop_duplicates("claim").set_index("claim")["claim_verdict"].copy()
    titles = claim_titles()
    title = {c: titles.get(c, c.replace("_", " ")) for c in by_claim.index}
    a2 = _powered_claim_verdicts(powered)
    newer = [c for c in by_claim.index if c in a2]  # amendment 2 registered these again, with power
    for c in newer:
        by_claim[c] = a2[c]
        title[c] += " (amendment 2)"
    reproduced = [title[c] for c, v in by_claim.items() if v == "reproduced"]
    contradicted = [title[c] for c, v in by_claim.items() if v == "contradicted"]
    other = [title[c] for c, v in by_claim.items() if v not in ("reproduced", "contradicted")]
    gain = claims[claims["claim"] == "cpso_gain_fig10"]
    rows = [dict(size=str(r.size), estimate=float(r.estimate), ci_lo=float(r.ci_lo), ci_hi=float(r.ci_hi),
                 verdict=str(r.verdict)) for r in gain.itertuples()]

    def _g(r):
        where = (f"{r['size'].split()[0]} robots, simulator in the loop (exploratory)" if "simulator" in r["size"]
                 else f"{r['size']} robots")
        return f"{r['estimate']:+.2f} mm/s [{r['ci_lo']:+.2f}, {r['ci_hi']:+.2f}] at {where}"

    tab = [r for r in rows if "simulator" not in r["size"]]
    verdicts = {r["verdict"] for r in tab}
    if verdicts == {"reproduced"}:
        head = "Yes"
    elif "reproduced" in verdicts:
        head = "At some sizes: " + ", ".join(f"{r['verdict']} at {r['size']} robots" for r in tab)
    elif "contradicted" in verdicts:
        head = "No: " + ", ".join(f"{r['verdict']} at {r['size']} robots" for r in tab)
    else:
        head = "Not shown"
    answer = f"Does CPSO beat PSO? {head}: CPSO - PSO " + "; ".join(_g(r) for r in rows) + "."
    paper = paper_gain_mm_s()
    central = None if powered is None else powered[powered["claim"] == "cpso_gain_fig10"]
    judged = None if central is None else central[central["verdict"] != "not judged"]
    if tab and all(r["ci_lo"] < 0.0 < paper < r["ci_hi"] for r in tab):
        answer += (f" The tabulated CIs hold both 0 and the paper's +{paper:g} mm/s: these swarms cannot tell them apart;"
                   " the powered test of amendment 2 (data/claims.toml) decides it")
        answer += "." if judged is None or not judged.empty else f" (notebook 15); {CENTRAL_PENDING}."

    powered_answer = central_answer(powered)
    if powered_answer is not None:  # the test registered to decide it answers
        answer = powered_answer
    where = f"; {len(newer)} judged with power in notebook 15" if newer else ""
    # the central question first (its answer and, once checked, the instrument), then the claim counts
    check = instrument_answer(instrument)
    lines = [answer] + ([check] if check is not None else [])
    n_central = len(lines)
    lines += [
        f"Reproduced ({len(reproduced)} of {len(by_claim)} confirmatory claims{where}): {'; '.join(reproduced) or 'none'}.",
        f"Not reproduced ({len(contradicted) + len(other)}): contradicted, {'; '.join(contradicted) or 'none'}; "
        f"not reproduced or not shown, {'; '.join(other) or 'none'}.",
    ]
    added = {c: v for c, v in a2.items() if c not in by_claim.index}
    if added:  # the statements amendment 2 gave a rule for the first time
        a2_titles = amendment2_claim_titles()
        by_verdict = {}
        for c, v in added.items():
            by_verdict.setdefault(v, []).append(a2_titles.get(c, c.replace("_", " ")))
        order = sorted(by_verdict, key=lambda v: (v != "reproduced", v != "contradicted", v))
        lines.append(f"Amendment 2's new claims ({len(added)}, notebook 15): "
                     + " ".join(f"{v.capitalize()} ({len(by_verdict[v])}): {'; '.join(by_verdict[v])}." for v in order))
    counts = by_claim.value_counts().to_dict()
    return {"lines": lines, "n_central": n_central, "counts": counts, "gain": rows, "titles": title}


def _powered_claim_verdicts(powered: pd.DataFrame | None) -> dict[str, str]:
    """One verdict per claim judged in notebook 15's table: the verdict of its rows when they agree (the
    central claim has one row per swarm size), else "not reproduced"; rows not judged are left out."""
    if powered is None:
        return {}
    out = {}
    for c, g in powered[powered["verdict"] != "not judged"].groupby("claim", sort=False):
        vs = set(g["verdict"])
        out[c] = vs.pop() if len(vs) == 1 else "not reproduced"
    return out


def amendment2_claim_titles() -> dict[str, str]:
    """A short name per claim of ``[amendment_2.claims]``: its ``where`` after the section reference."""
    a2 = load_claims()["amendment_2"]["claims"]
    return {c: str(spec["where"]).split(": ", 1)[-1] for c, spec in a2.items() if isinstance(spec, dict) and "where" in spec}


def amendment2_verdict_lines(results_dir, claims) -> list[str]:
    """One line per claim of ``claims``: amendment 2's verdict (notebook 15, ``15_verdicts.csv`` in
    ``results_dir``) with its estimate, or one line saying to run notebook 15."""
    from pathlib import Path

    path, fam = Path(results_dir) / "15_verdicts.csv", Path(results_dir) / "15_family.csv"
    if not path.exists():
        return ["Notebook 15 judges these statements with the registered runs of amendment 2 (run it for the verdicts)."]
    table = pd.read_csv(path)
    family = pd.read_csv(fam) if fam.exists() else pd.DataFrame(columns=["test", "claim", "n_units"])

    def units(claim, size) -> str:
        """The independent units of the family tests behind one verdict row (a test named ...@N belongs
        to swarm size N)."""
        g = family[family["claim"] == claim]
        if "test" in g and g["test"].astype(str).str.contains("@").any():
            sizes = {x.strip() for x in str(size).split(",")}
            g = g[g["test"].astype(str).map(lambda t: "@" not in t or t.rsplit("@", 1)[1] in sizes)]
        ns = sorted({int(n) for n in g["n_units"] if n and n == n}, reverse=True)
        return " and ".join(map(str, ns))

    out = []
    for c in claims:
        for r in table[table["claim"] == c].itertuples():
            n = units(c, r.size)
            out.append(f"Notebook 15 (amendment 2), {c} ({r.size}): {r.verdict} ({r.ours}"
                       + (f"; {n} independent units" if r.verdict != "not judged" and n else "") + ").")
    return out


def notebook13_verdict_lines(results_dir, claims, where: str = "on 20 swarms") -> list[str]:
    """One line per claim of ``claims``: notebook 13's verdict and estimate from ``13_claims.csv`` in
    ``results_dir`` (what a single-swarm notebook's reading closes with), or one line saying to run it."""
    from pathlib import Path

    path = Path(results_dir) / "13_claims.csv"
    if not path.exists():
        return [f"Notebook 13 judges these statements {where} (run it for the verdicts)."]
    table = pd.read_csv(path).drop_duplicates("claim").set_index("claim")
    return [f"Notebook 13 {where}, {table.loc[c, 'paper']}: {table.loc[c, 'verdict']} ({table.loc[c, 'ours']})."
            for c in claims if c in table.index]


def answer_from(results_dir) -> dict | None:
    """:func:`answer_summary` of the verdict tables in ``results_dir``: ``13_claims.csv`` and, when it
    exists, ``15_verdicts.csv`` and ``15_instrument.csv``; None before notebook 13 has run (one reading for README, book, dashboard)."""
    from pathlib import Path

    d = Path(results_dir)
    if not (d / "13_claims.csv").exists():
        return None
    powered = pd.read_csv(d / "15_verdicts.csv") if (d / "15_verdicts.csv").exists() else None
    instrument = pd.read_csv(d / "15_instrument.csv") if (d / "15_instrument.csv").exists() else None
    return answer_summary(pd.read_csv(d / "13_claims.csv"), powered, instrument)


#: the styles of :func:`answer_html` and :func:`badge_html` (the book and the dashboard include them)
ANSWER_CSS = """
.answer { border-left: 4px solid #0969da; padding: 0.4em 1em; background: #f6f8fa; margin-bottom: 1em; }
.answer li { margin: 0.3em 0; }
.badge { display: inline-block; padding: 0.1em 0.55em; border-radius: 0.8em; color: #fff; font-size: 0.85em;
         font-weight: 600; white-space: nowrap; }
"""


def badge_html(verdict: str, text: str | None = None) -> str:
    """A verdict as a coloured badge (:data:`VERDICT_COLOURS`)."""
    import html

    colour = VERDICT_COLOURS.get(verdict, "#6e7781")
    return f'<span class="badge" style="background:{colour}">{html.escape(text or verdict)}</span>'


#: what the answer block says before notebook 13 has written its verdicts (:func:`answer_from` is None)
NO_VERDICTS_TEXT = "No verdicts yet: run make reproduce (notebook 13)."
NO_VERDICTS_HTML = f"<p><em>{NO_VERDICTS_TEXT}</em></p>"


def answer_html(summary: dict | None, part: str = "all") -> str:
    """The answer block of :func:`answer_summary` as HTML: its lines (heads in bold) and the verdict
    counts as badges; one rendering for the book's landing page and the dashboard. ``part``: "all";
    "central", the lines answering the central question (no badges); "rest", the other lines and the badges
    (the landing page shows its figure between the two). ``summary`` None (no verdicts yet):
    :data:`NO_VERDICTS_HTML` for "all" and "central", nothing for "rest"."""
    import html

    if part not in ("all", "central", "rest"):
        raise ValueError(f"part={part!r}: valid parts are all, central, rest")
    if summary is None:
        return "" if part == "rest" else NO_VERDICTS_HTML
    parts = {"all": slice(None), "central": slice(None, summary["n_central"]), "rest": slice(summary["n_central"], None)}
    items = "".join(f"<li><strong>{html.escape(head)}:</strong>{html.escape(rest)}</li>"
                    for head, _, rest in (line.partition(":") for line in summary["lines"][parts[part]]))
    badges = " ".join(badge_html(v, f"{v}: {n}") for v, n in sorted(summary["counts"].items()))
    if part == "central":
        return f'<div class="answer"><ul>{items}</ul></div>'
    return f'<div class="answer"><ul>{items}</ul></div>\n<p>Confirmatory claims by verdict: {badges}</p>'
