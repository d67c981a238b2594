"""Notebook 15 (amendment 2 of ``data/claims.toml``): the registration, the state of its parts, the
held-out re-run, the instrument check and the central figure. The statistics live in
:mod:`hexlib.powered`; this module only reads and draws."""

from __future__ import annotations

import json

import pandas as pd

from .. import powered as P

__all__ = ["answer_lines", "registration_lines", "parts_table", "heldout_rerun_table", "central_figure", "verdict_lines", "level_table",
           "fig10_powered", "diversity_levels", "gain_estimates", "gain_consistency", "gain_reading_lines"]


def answer_lines(verdicts: pd.DataFrame, instrument: pd.DataFrame, parts: dict, directory=None) -> list[str]:
    """The notebook's answer first: the central verdict and the instrument check (the README's texts),
    and, per swarm size not checked yet, the parts it waits for (generated from this run's tables)."""
    from .claims import CENTRAL_PENDING, central_answer, instrument_answer

    lines = [central_answer(verdicts) or f"Does CPSO beat PSO? Amendment 2's powered test: {CENTRAL_PENDING}."]
    check = instrument_answer(instrument)
    if check is not None:
        lines.append(check)
    for n, missing in P.instrument_missing(parts).items():
        if missing:
            have = []
            for name in missing:
                c = P.part_counts(name, directory)
                have.append(f"{name} ({c['ok']} of {c['total']} chunks current)")
            lines.append(f"Instrument check at {n} robots: waits for {' and '.join(have)}; "
                         + " ".join(f"`python -m hexlib.powered run --part {name}`" for name in missing) + ".")
    return lines


def registration_lines(claims: dict) -> list[str]:
    """What amendment 2 fixed before its runs, read from the claims file (one line per decision)."""
    a2 = claims["amendment_2"]
    n = a2["n_paired_swarms"]
    sd = a2["pilot_sd_mm_s"]
    return [
        f"registered {a2['date']} ({a2['status']}): {a2['claim']}",
        f"smallest effect of interest +{a2['smallest_effect_mm_s']:g} mm/s; equivalence margin "
        f"+-{a2['equivalence_margin_mm_s']:g} mm/s",
        f"paired swarms: {n['n200']} of 200 robots, {n['n50']} of 50 (pilot SD {sd['n200']:g} and {sd['n50']:g} mm/s, "
        f"80 % power at the worst Holm step of 14)",
        "instrument: tabulated robots of the 1600-robot atlas-v2 pool d1.0 with each node's single-trial spread replayed",
        "verdict order: reproduced > contradicted > equivalent > inconclusive; Holm once over the family of 14",
    ]


def parts_table(directory=None) -> pd.DataFrame:
    """One row per part: what it judges, its seeds, and how many of its chunk files are current, stale
    (other inputs) or damaged (not the table their manifest recorded)."""
    rows = []
    for name, p in P.PARTS.items():
        c = P.part_counts(name, directory)
        rows.append({"part": name, "judges": p.what, "seeds": f"{p.seeds[0]}-{p.seeds[-1]}", "n_robots": p.n_robots,
                     "trial_spread": p.trial_spread if p.kind not in ("fresh", "simulated") else "simulator",
                     "chunks": c["total"], "ok": c["ok"], "stale": c["stale"], "damaged": c["damaged"]})
    return pd.DataFrame(rows)


def heldout_rerun_table(amendment: int = 1) -> pd.DataFrame | None:
    """The held-out re-run of the calibration amendment (checked against its stamp), or None with a message
    before it is run."""
    from ..calibration import load_heldout_rerun, tables_dir
    from ..reproducibility import describe

    tab = load_heldout_rerun(amendment)
    if tab is None:
        print(f"heldout_rerun.csv does not exist yet: run `python -m hexlib.calibration run rerun-heldout --amendment "
              f"{amendment}` (~20 min on 2 cores)")
        return None
    env = tables_dir(amendment) / "heldout_rerun_environment.json"
    if env.exists():
        print(f"re-run in: {describe(json.loads(env.read_text()))}")
    return tab


def verdict_lines(verdicts: pd.DataFrame) -> list[str]:
    """One line per claim: its verdict word, or what it waits for."""
    return [f"{r.claim} ({r.size}): {r.verdict} - {r.ours}" for r in verdicts.itertuples()]


def central_figure(parts: dict, margin_mm_s: float, effect_mm_s: float):
    """Per-swarm CPSO - PSO at iteration 49 for each central part present, with the mean and its 95 %
    CI beside 0, the paper's effect and the equivalence margin; None when no central part exists."""
    import matplotlib.pyplot as plt

    from ..statistics import t_interval

    sizes = [n for n in (200, 50) if f"central_{n}" in parts]
    if not sizes:
        print("no central part yet: run `python -m hexlib.powered run --part central_200 --part central_50`")
        return None
    fig, axes = plt.subplots(1, len(sizes), figsize=(5.5 * len(sizes), 3.6), squeeze=False)
    for ax, n in zip(axes[0], sizes):
        c = P.central_table(parts[f"central_{n}"], n)
        d = (c["cpso_mm_s"] - c["pso_mm_s"]).to_numpy()
        m, lo, hi = t_interval(d)
        ax.hist(d, bins=40, color="0.75")
        ax.axvspan(-margin_mm_s, margin_mm_s, color="tab:green", alpha=0.12, label=f"+-{margin_mm_s:g} mm/s margin")
        ax.axvline(0, color="k", lw=0.8)
        ax.axvline(effect_mm_s, color="tab:orange", ls=":", label=f"paper +{effect_mm_s:g} mm/s")
        ax.axvline(m, color="tab:blue", label=f"mean {m:+.3f} [{lo:+.3f}, {hi:+.3f}]")
        ax.axvspan(lo, hi, color="tab:blue", alpha=0.3)
        ax.set(title=f"{n} robots: {d.size} paired swarms", xlabel="CPSO - PSO at iteration 49 (mm/s)",
               ylabel="swarms")
        ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    return fig


def level_table(parts: dict, iterations=(10, 49)) -> pd.DataFrame:
    """The swarm-mean measured speed of PSO and CPSO (mean over swarms, its SE and the number of swarms) at
    ``iterations``, per instrument whose part exists: the simulator on fresh robots, the tabulated pool
    with the replayed single-trial spread and without it. Issue question: does the replayed spread bring
    the tabulated swarms to the simulated ones' level?"""
    from ..claimspec import arm_label

    sources = [("simulated_{n}", "simulator, fresh robots", " simulator"), ("central_{n}", "tabulated, spread replayed", ""),
               ("central_{n}_nospread", "tabulated, no spread", "")]
    rows = []
    for n in (200, 50):
        for part, what, tag in sources:
            t = parts.get(part.format(n=n))
            if t is None:
                continue
            for arm in ("pso", "cpso"):
                for it in iterations:
                    v = t[(t["label"] == arm_label(arm, n, tag)) & (t["iteration"] == it)]["mean_speed_mm_s"]
                    if v.empty:
                        continue
                    rows.append(dict(n_robots=n, instrument=what, arm=arm, iteration=it, mean_mm_s=float(v.mean()),
                                     se_mm_s=float(v.std(ddof=1) / len(v) ** 0.5) if len(v) > 1 else float("nan"),
                                     swarms=len(v)))
    return pd.DataFrame(rows)


def diversity_levels(parts: dict) -> pd.DataFrame:
    """diversity_hurts_pso, level by level: per diversity part present (with the replayed spread, the
    registered one, and without it) and diversity level, the mean over the level's swarms of PSO's
    ``frac_oracle`` at iteration 49 (the swarm's summed deployed speed over its summed oracle speed) with
    its 95 % t interval. Descriptive: the verdict is the
    within-seed Spearman test of the family (section 2)."""
    from ..statistics import t_interval

    rows = []
    for part, what in (("diversity", "tabulated, spread replayed (registered)"), ("diversity_nospread", "tabulated, no spread")):
        t = parts.get(part)
        if t is None:
            continue
        for d, g in P.diversity_table(t).groupby("diversity"):
            m, lo, hi = t_interval(g["frac_oracle"].to_numpy())
            rows.append(dict(part=part, instrument=what, diversity=float(d), swarms=len(g), frac_oracle=m, ci_lo=lo,
                             ci_hi=hi))
    return pd.DataFrame(rows)


def fig10_powered(parts: dict, paper_pso_mm_s: float, paper_cpso_mm_s: float, read_at: int = 10):
    """The paper's Fig. 10 with the registered swarms: per central part present, the swarm-mean measured
    speed of PSO and CPSO at every iteration, the mean over the swarms with its 95 % t band, the
    simulator-in-the-loop swarms of the instrument check dashed where their part exists, and the
    paper's two values where it reads its curves; None when no central part exists."""
    import matplotlib.pyplot as plt
    import numpy as np
    from scipy import stats

    from ..claims import seed_curves
    from ..claimspec import arm_label

    sizes = [n for n in (200, 50) if f"central_{n}" in parts]
    if not sizes:
        print("no central part yet: run `python -m hexlib.powered run --part central_200 --part central_50`")
        return None
    fig, axes = plt.subplots(1, len(sizes), figsize=(5.8 * len(sizes), 3.8), squeeze=False, sharey=True)
    for ax, n in zip(axes[0], sizes):
        # the registered instrument (tabulated), and where it exists the simulator check (dashed)
        sources = [(parts[f"central_{n}"], "", "", "-", 0.25)]
        if f"simulated_{n}" in parts:
            sources.append((parts[f"simulated_{n}"], " simulator", ", simulator, fresh robots", "--", 0.08))
        for t, suffix, what, style, alpha in sources:
            for arm, colour in (("pso", "tab:blue"), ("cpso", "tab:orange")):
                cur = seed_curves(t, arm_label(arm, n, suffix), P.METRIC)  # iterations x seeds
                m = cur.mean(axis=1).to_numpy()
                half = (stats.t.ppf(0.975, cur.shape[1] - 1) * cur.std(axis=1, ddof=1).to_numpy()
                        / np.sqrt(cur.shape[1]))
                it = cur.index.to_numpy()
                ax.plot(it, m, style, color=colour, label=f"{arm.upper()} (mean of {cur.shape[1]} swarms{what}, 95 % band)")
                ax.fill_between(it, m - half, m + half, color=colour, alpha=alpha, lw=0)
        if n == 200:  # the paper's Fig. 10 is a 200-robot swarm
            ax.plot([read_at], [paper_pso_mm_s], "s", mfc="none", color="tab:blue", label=f"paper PSO ({paper_pso_mm_s:g})")
            ax.plot([read_at], [paper_cpso_mm_s], "o", mfc="none", color="tab:orange",
                    label=f"paper CPSO ({paper_cpso_mm_s:g})")
        ax.set(title=f"{n} robots", xlabel="iteration (trials per robot - 1)", ylabel="swarm-mean measured speed (mm/s)")
        ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return fig


def _row(part, source, instrument, n, swarms, mean, lo, hi, sd=None, superseded=False):
    """One estimate of CPSO - PSO with its SE (from the per-swarm SD, else from its 95 % t interval);
    ``part``: the key code finds the row by (an amendment 2 part name, or where else it comes from);
    ``superseded``: the same swarms were run again (left out of the consistency test)."""
    import math

    from scipy import stats

    if sd is None and swarms > 1:
        sd = (hi - lo) / (2 * stats.t.ppf(0.975, swarms - 1)) * math.sqrt(swarms)
    se = sd / math.sqrt(swarms) if sd is not None and swarms > 1 else float("nan")
    return dict(n_robots=n, part=part, source=source, instrument=instrument, swarms=swarms, estimate_mm_s=float(mean),
                ci_lo=float(lo), ci_hi=float(hi), sd_mm_s=sd, se_mm_s=se, superseded=superseded)


def gain_estimates(parts: dict, results_dir) -> pd.DataFrame:
    """Every estimate of CPSO - PSO at iteration 49 the project has made, one row each with its swarms,
    per-swarm SD, SE and 95 % interval: notebook 03's held-out simulator swarms (before the packing change)
    and their re-run with today's clustering, notebook 13's tabulated swarms (atlas-v1, 400-robot pool)
    and its simulator swarms, and amendment 2's parts that exist (tabulated with and without the replayed
    spread, the simulator on fresh robots). Rows whose input file or part is missing are left out."""
    from pathlib import Path

    from ..claimspec import arm_label
    from ..statistics import t_interval

    d = Path(results_dir)
    rows = []
    ho = d / "03_heldout.csv"
    if ho.exists():
        r = pd.read_csv(ho).set_index("check").loc["cpso_minus_pso_sign"]
        rows.append(_row("nb03_heldout", "notebook 03 held-out (old clustering)", "simulator, fresh robots", 200, 5, r.value, r.ci_lo,
                         r.ci_hi, superseded=(d / "15_heldout_rerun.csv").exists()))
    rr = d / "15_heldout_rerun.csv"
    if rr.exists():
        r = pd.read_csv(rr).set_index("check").loc["cpso_minus_pso_sign"]
        rows.append(_row("nb03_heldout_rerun", "notebook 03 held-out, re-run (today's clustering)", "simulator, fresh robots", 200, 5,
                         r.rerun_value, r.ci_lo, r.ci_hi))
    f = d / "13_fig10_differences.csv"
    if f.exists():
        t = pd.read_csv(f)
        for r in t[(t["metric"] == "mean_speed_mm_s") & (t["iteration"].astype(str) == "last")].itertuples():
            size, _, tag = str(r.a).split("@")[1].partition(" ")
            what = "simulator, fresh robots" if tag == "simulator" else "tabulated atlas-v1 (400-robot pool)"
            key = f"nb13_{'simulated' if tag == 'simulator' else 'tabulated'}_{size}"
            rows.append(_row(key, "notebook 13", what, int(size), int(r.n_seeds), r.mean_diff, r.ci_lo, r.ci_hi))
    for n in (200, 50):
        for part, what, tag in ((f"central_{n}", "tabulated atlas-v2, spread replayed (registered)", ""),
                                (f"central_{n}_nospread", "tabulated atlas-v2, no spread", ""),
                                (f"simulated_{n}", "simulator, fresh robots", " simulator")):
            t = parts.get(part)
            if t is None:
                continue
            dif = P._per_seed(t, arm_label("cpso", n, tag), P.LAST) - P._per_seed(t, arm_label("pso", n, tag), P.LAST)
            dif = dif.dropna().to_numpy()
            m, lo, hi = t_interval(dif)
            rows.append(_row(part, f"amendment 2 ({part})", what, n, dif.size, m, lo, hi, float(dif.std(ddof=1))))
    return pd.DataFrame(rows)


def gain_consistency(estimates: pd.DataFrame) -> pd.DataFrame:
    """Are the estimates of :func:`gain_estimates` of one swarm size one effect seen through chance?
    Per size: Cochran's Q over its rows that are not superseded (weights 1 / SE^2; chi-square with rows - 1 df) and, per row against
    the registered tabulated estimate when it exists, the difference with its normal 95 % interval and the
    two-sided chi-square p of the row's per-swarm SD given the registered SD. Descriptive: the rows are not
    all independent of each other, and none of this is a registered test."""
    import numpy as np
    from scipy import stats

    out = []
    for n, g in estimates.groupby("n_robots", sort=False):
        g = g[g["se_mm_s"] > 0]
        use = g[~g["superseded"].astype(bool)]
        q, p_q = _q(use["estimate_mm_s"].to_numpy(), use["se_mm_s"].to_numpy())
        ref = g[g["part"] == f"central_{n}"]
        for r in g.itertuples():
            row = dict(n_robots=n, part=r.part, source=r.source, instrument=r.instrument, swarms=r.swarms,
                       estimate_mm_s=r.estimate_mm_s, sd_mm_s=r.sd_mm_s, superseded=bool(r.superseded), cochran_q=q,
                       q_df=len(use) - 1, p_q=p_q)
            if not ref.empty and r.part != ref["part"].iloc[0]:
                rf = ref.iloc[0]
                diff = r.estimate_mm_s - rf.estimate_mm_s
                half = stats.norm.ppf(0.975) * float(np.hypot(r.se_mm_s, rf.se_mm_s))
                x = (r.swarms - 1) * r.sd_mm_s ** 2 / rf.sd_mm_s ** 2
                cdf = float(stats.chi2.cdf(x, r.swarms - 1))
                row.update(minus_registered_mm_s=diff, lo=diff - half, hi=diff + half, sd_ratio=r.sd_mm_s / rf.sd_mm_s,
                           p_sd=min(1.0, 2 * min(cdf, 1 - cdf)))
            out.append(row)
    return pd.DataFrame(out)


def _q(est, se):
    import numpy as np
    from scipy import stats

    w = 1.0 / np.asarray(se) ** 2
    m = np.asarray(est)
    q = float(np.sum(w * (m - np.sum(w * m) / np.sum(w)) ** 2))
    return q, float(stats.chi2.sf(q, len(m) - 1)) if len(m) > 1 else float("nan")


def gain_reading_lines(consistency: pd.DataFrame) -> list[str]:
    """The reading of :func:`gain_consistency`, generated from its numbers: per swarm size the registered
    estimate, each other estimate's distance from it (and its SD's), Cochran's Q, and the row whose
    removal lowers Q most with the Q that is left."""
    import numpy as np

    out = []
    for n, g in consistency.groupby("n_robots", sort=False):
        ref = g[g["part"] == f"central_{n}"]
        if ref.empty:
            out.append(f"{n} robots: no registered estimate yet (central_{n} is missing).")
            continue
        rf = ref.iloc[0]
        out.append(f"{n} robots: the registered estimate is {rf.estimate_mm_s:+.3f} mm/s over {rf.swarms} swarms "
                   f"(per-swarm SD {rf.sd_mm_s:.2f} mm/s).")
        for r in g[g["part"] != rf.part].itertuples():
            tag = " (superseded by its re-run)" if r.superseded else ""
            where = "inside" if r.lo <= 0 <= r.hi else "outside"
            out.append(f"  {r.source}{tag}, {r.instrument}, {r.swarms} swarms: {r.estimate_mm_s:+.2f} mm/s, "
                       f"{r.minus_registered_mm_s:+.2f} [{r.lo:+.2f}, {r.hi:+.2f}] from the registered estimate "
                       f"(0 {where} the interval); SD {r.sd_ratio:.2f} x the registered one (chi-square p {r.p_sd:.2g}).")
        use = g[~g["superseded"].astype(bool)]
        line = (f"  Cochran's Q over the {len(use)} current estimates: {rf.cochran_q:.1f} on {rf.q_df} df "
                f"(p {rf.p_q:.2g})")
        reading = []
        if len(use) > 2:  # leave one out: which estimate carries the heterogeneity
            se = (use["sd_mm_s"] / np.sqrt(use["swarms"])).to_numpy()
            est = use["estimate_mm_s"].to_numpy()
            drops = [(_q(np.delete(est, k), np.delete(se, k)), use.iloc[k]) for k in range(len(use))]
            (q2, p2), out_row = min(drops, key=lambda t: t[0][0])
            line += f"; without {out_row.source} ({out_row.instrument}) {q2:.1f} on {len(use) - 2} df (p {p2:.2g})"
            reading = _outlier_reading(n, use, out_row, rf, p2)
        out += [line + "."] + reading
    return out


def _outlier_reading(n, use, out_row, rf, p_left) -> list[str]:
    """What the row Cochran's Q singles out is, read from the other rows: a small draw of the same
    instrument the registered simulator part measured with enough swarms (chance), or the registered
    estimate itself (its instrument's replayed spread); nothing when the numbers say neither."""
    if p_left < 0.05:  # the rest is not one effect either: no single row explains it
        return []
    sim = use[use["part"] == f"simulated_{n}"]
    if out_row.part != rf.part and len(sim) and out_row.instrument == sim["instrument"].iloc[0] \
            and sim["part"].iloc[0] != out_row.part:
        r = sim.iloc[0]
        if r.lo <= 0 <= r.hi and r.p_sd >= 0.05:
            return [f"  Reading: the same instrument with {r.swarms} registered swarms agrees with the registered "
                    f"estimate ({r.minus_registered_mm_s:+.2f} [{r.lo:+.2f}, {r.hi:+.2f}]) with its spread (SD "
                    f"{r.sd_ratio:.2f} x, p {r.p_sd:.2g}); {out_row.source}'s {out_row.swarms} swarms, SD {out_row.sd_ratio:.2f} x "
                    f"(p {out_row.p_sd:.2g}), are an unusually tight draw of it, not another result."]
    if out_row.part == rf.part:
        twin = use[use["part"] == f"central_{n}_nospread"]
        if len(twin):
            t = twin.iloc[0]
            return [f"  Reading: without the registered estimate the others are one effect; of their distance from "
                    f"it, the replayed single-trial spread accounts for {t.minus_registered_mm_s:+.2f} [{t.lo:+.2f}, "
                    f"{t.hi:+.2f}] mm/s (the same swarms without it)."]
    return []
