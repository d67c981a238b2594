"""Studies, tables, figures and headline texts of the atlas-study notebooks (notebook layer).

Every study runs :func:`hexlib.studies.run_study` on tabulated robots; the functions here build its
configurations, summarise and pair its runs, draw its figure and write its headline numbers, one
section per notebook:

* 07 statistics and ceiling: :func:`ceilings`, :func:`pool_text`, :func:`oracle_figure`,
  :func:`fidelity_summary`, :func:`fidelity_text`, :func:`algorithm_runs`, :func:`statistics_summary`,
  :func:`statistics_paired`, :func:`statistics_figure`, :func:`paired_figure`, :func:`simulator_check`,
  :func:`large_paired`, :func:`large_figure`, :func:`statistics_headline`;
* 08 diversity: :func:`pool_table`, :func:`diversity_runs`, :func:`diversity_summary`,
  :func:`diversity_paired`, :func:`diversity_figure`, :func:`diversity_headline`;
* 09 re-clustering: :func:`reclustering_runs`, :func:`paired_against` (every label against baselines),
  :func:`reclustering_figure`, :func:`reclustering_headline`;
* 10 sensing richness: :func:`sensing_runs`, :func:`grouping_quality`, :func:`quality_summary`,
  :func:`sensing_summary`, :func:`sensing_figure`, :func:`sensing_headline`;
* 11 observation noise: :func:`noise_runs`, :func:`noise_summary`, :func:`noise_paired`, :func:`noise_figure`,
  :func:`noise_headline`;
* 12 sensitivity: :func:`sensitivity_configs`, :func:`sensitivity_grid`, :func:`best_settings`,
  :func:`cpso_map`, :func:`pso_grid`, :func:`confirm_best`, :func:`sensitivity_headline`.

Tables keep the column names of :mod:`hexlib.studies`; figures are returned for the notebook to save,
texts for it to print. The ``*_COLUMNS`` lists name the columns a notebook writes to its runs CSV, the
``*_SHOWN`` lists those it displays.
"""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from scipy.stats import spearmanr

from .. import comparisons as cmp
from .. import studies as st
from ..atlas import atlas_digest, load_atlas
from ..sweep import run_sweep
from . import plotting as hp

__all__ = ["runs_text"]


# ============================================================================ shared by several notebooks
def runs_text(table: pd.DataFrame) -> str:
    """How many runs (label x seed) and rows a study table holds, and its labels in study order."""
    labels = list(dict.fromkeys(table["label"]))
    return f"{table.groupby(['label', 'seed']).ngroups} runs, {len(table)} rows; labels {labels}"


def _interval(r) -> str:
    """A paired row's mean difference and bootstrap interval, signed."""
    return f"{r['mean_diff']:+.3f} [{r['ci_lo']:+.3f}, {r['ci_hi']:+.3f}]"


def _n_seeds(table: pd.DataFrame) -> int:
    """The number of swarms (seeds) a study table holds."""
    return table["seed"].nunique()


__all__ += ["paired_against"]


def paired_against(table: pd.DataFrame, baselines, metrics, rng: np.random.Generator) -> pd.DataFrame:
    """:func:`hexlib.comparisons.paired_differences` (bootstrap intervals) of every other label against
    each baseline, for each metric (metrics outermost); ``rng`` drives every bootstrap in turn."""
    labels = list(dict.fromkeys(table["label"]))
    return pd.concat([_paired(table, [(ref, lab) for lab in labels if lab != ref], m, rng)
                      for m in metrics for ref in baselines], ignore_index=True)


def _paired(table, pairs, metric, rng, iteration=None) -> pd.DataFrame:
    """The notebooks' paired differences: percentile bootstrap intervals drawn from ``rng``."""
    return cmp.paired_differences(table, pairs, metric, iteration, interval="bootstrap", rng=rng)


def _paired_row(table, metric, a, b, *, rng) -> dict:
    """One paired difference ``b - a`` (:func:`_paired`) as a dict."""
    return _paired(table, [(a, b)], metric, rng).iloc[0].to_dict()


def _paired_line(r, p_value: bool = True) -> str:
    """A paired row in one headline line: b - a, the interval, the Wilcoxon p (unless ``p_value`` is
    false) and how often b was ahead."""
    p = f"p {r['p_wilcoxon']:.2g}, " if p_value else ""
    return f"{r['b']} - {r['a']}: {_interval(r)}, {p}ahead on {r['prob_b_better']:.0%}"


# ============================================================================ 07 statistics and ceiling
__all__ += ["ALGORITHM_NAMES", "CONFIG_COLUMNS", "SUMMARY_SHOWN", "PAIRED_SHOWN", "LARGE_COLUMNS", "LARGE_PAIRED_SHOWN",
            "ceilings", "pool_text", "oracle_figure", "fidelity_summary", "fidelity_text", "algorithm_runs",
            "statistics_summary", "statistics_paired", "statistics_figure", "paired_figure", "simulator_check",
            "large_paired", "large_figure", "statistics_headline"]

#: how notebook 07's figures name its study labels
ALGORITHM_NAMES = {"pso": "PSO", "cpso[feature]": "CPSO (speed + feature)", "sa": "SA (per robot)",
                   "random": "random search", "individual": "Individual (eq. 1)", "population": "Population (eq. 2)"}
#: configuration columns that are the same in every row of notebook 07's main study (left out of its CSV)
CONFIG_COLUMNS = ["pool", "n_robots", "n_iter", "noise_mm_s", "w_swarm", "w_self", "w_inertia", "w_group", "max_group",
                  "recluster_every", "sensing"]
SUMMARY_SHOWN = ["mean_speed_mm_s", "mean_speed_mm_s_lo", "mean_speed_mm_s_hi", "mean_deployed_mm_s", "frac_oracle",
                 "frac_oracle_lo", "frac_oracle_hi", "mean_regret_mm_s", "n_seeds"]
PAIRED_SHOWN = ["metric", "iteration", "a", "b", "mean_a", "mean_b", "mean_diff", "ci_lo", "ci_hi", "p_wilcoxon",
                "prob_b_better", "prob_ci_lo", "prob_ci_hi"]
LARGE_COLUMNS = ["label", "seed", "iteration", "mean_speed_mm_s", "mean_deployed_mm_s", "frac_oracle", "n_groups"]
LARGE_PAIRED_SHOWN = ["metric", "iteration", "mean_a", "mean_b", "mean_diff", "ci_lo", "ci_hi", "p_wilcoxon",
                      "prob_b_better"]


def ceilings(pools) -> pd.DataFrame:
    """Two ceilings per pool: the mean of every robot's own best speed (``oracle_mean_mm_s``, what
    per-robot optimisation could reach) and the best single setting shared by all robots."""
    rows = []
    for pool in pools:
        a = load_atlas(pool)
        shared, f_sh, d_sh = a.best_shared(a.valid_robots)
        rows.append({"pool": pool, "robots": int(a.valid.sum()), "oracle_mean_mm_s": a.oracle_speed_mm_s(a.valid_robots).mean(),
                     "best_shared_mm_s": shared, "best_shared_frequency_hz": f_sh, "best_shared_duty_cycle": d_sh})
    return pd.DataFrame(rows)


def pool_text(atlas) -> str:
    """The pool in three lines: its size and grid, its robots' oracle speeds, and the mean over all grid
    nodes (what a random trial gives on average)."""
    oracle = atlas.oracle_speed_mm_s(atlas.valid_robots)
    grid_mean = atlas.speed_mm_s[atlas.valid].mean()
    return "\n".join([
        f"pool {atlas.pool}: {atlas.n_robots} robots, {atlas.valid.sum()} valid, diversity {atlas.diversity}, "
        f"grid {atlas.frequency_hz.size} x {atlas.duty_cycle.size}, data digest {atlas_digest(atlas)}",
        f"oracle speed over the pool: mean {oracle.mean():.2f}, median {np.median(oracle):.2f}, "
        f"min {oracle.min():.2f}, max {oracle.max():.2f} mm/s; {np.mean(oracle < 1):.0%} of robots below 1 mm/s",
        f"mean speed over all grid nodes (what a random trial gives on average): {grid_mean:.2f} mm/s",
    ])


def oracle_figure(atlas):
    """(a) histogram of the robots' oracle speeds; (b) where their best nodes lie, coloured by speed."""
    oracle = atlas.oracle_speed_mm_s(atlas.valid_robots)
    best = atlas.oracle_params(atlas.valid_robots)
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(12, 4))
    ax0.hist(oracle, bins=30, color="0.4")
    ax0.set_xlabel("oracle (best tabulated) speed (mm/s)")
    ax0.set_ylabel("robots")
    ax0.set_title("(a) each robot's ceiling", fontsize="medium")
    sc = ax1.scatter(best[:, 0], best[:, 1], c=oracle, s=18, cmap="viridis")
    fig.colorbar(sc, ax=ax1, label="oracle speed (mm/s)")
    ax1.set_xlabel("frequency of the best node (Hz)")
    ax1.set_ylabel("duty cycle of the best node")
    ax1.set_title("(b) where the ceilings are (colour: oracle speed)", fontsize="medium")
    return fig


def fidelity_summary(fid: pd.DataFrame) -> dict:
    """Errors of a :func:`hexlib.atlas.fidelity_check` table (atlas - simulator, mm/s), the Spearman rho of
    the two speeds and the spread of the simulated speeds."""
    v_sim, v_atl, err = (fid[c].to_numpy() for c in ("simulated_mm_s", "atlas_mm_s", "error_mm_s"))
    return {"n_points": len(fid), "median_abs_error_mm_s": float(np.median(np.abs(err))),
            "mean_abs_error_mm_s": np.abs(err).mean(), "max_abs_error_mm_s": np.abs(err).max(),
            "spearman_rho": spearmanr(v_sim, v_atl).statistic, "simulated_mean_mm_s": v_sim.mean(),
            "simulated_sd_mm_s": v_sim.std()}


def fidelity_text(fid: pd.DataFrame) -> str:
    """:func:`fidelity_summary` in one line."""
    s = fidelity_summary(fid)
    return (f"{s['n_points']} off-grid points: median |error| {s['median_abs_error_mm_s']:.3f} mm/s, mean |error| "
            f"{s['mean_abs_error_mm_s']:.3f}, max {s['max_abs_error_mm_s']:.2f}; Spearman rho {s['spearman_rho']:.3f}; "
            f"simulated speeds: mean {s['simulated_mean_mm_s']:.2f}, sd {s['simulated_sd_mm_s']:.2f} mm/s")


def simulated_reading_lines(fid: pd.DataFrame, cmp_sim: pd.DataFrame, sim_n_iter: int) -> list[str]:
    """Notebook 07's two readings that rest on fresh simulations (the off-grid fidelity check and the
    simulator-in-the-loop re-check), generated from the run: simulated speeds are chaotic observables,
    so on another machine these numbers move within their uncertainty and the sentences follow them."""
    s = fidelity_summary(fid)
    over = int((fid["error_mm_s"] > 0).sum())
    lines = [f"Tabulated robots off grid: at {s['n_points']} random off-grid settings the atlas differs from a direct "
             f"simulation by {s['median_abs_error_mm_s']:.2f} mm/s (median; mean {s['mean_abs_error_mm_s']:.2f}, worst "
             f"{s['max_abs_error_mm_s']:.2f}), with a rank correlation of {s['spearman_rho']:.2f}, against a spread (sd) of "
             f"simulated speeds of {s['simulated_sd_mm_s']:.2f} mm/s (mean {s['simulated_mean_mm_s']:.2f}); the atlas is "
             f"above the simulation at {over} of the {s['n_points']} points (07_atlas_fidelity.png)."]
    get = cmp_sim.groupby(["objective", "label"])["frac_oracle"].mean().to_dict()  # mean over the swarms
    if all((o, a) in get for o in ("simulator", "atlas") for a in ("pso", "random")):
        gs, ga = get[("simulator", "random")] - get[("simulator", "pso")], get[("atlas", "random")] - get[("atlas", "pso")]
        seeds = sorted(set(cmp_sim["seed"]))
        many = len(seeds) > 1
        lead = "leads PSO" if gs > 0 else "trails PSO" if gs < 0 else "ties with PSO"
        if gs * ga <= 0:
            compare = "The atlas and the simulator disagree on which of the two is ahead."
        elif abs(gs) >= abs(ga):
            compare = ("The gap is as wide or wider on the simulator: no sign that the atlas overstates it.")
        else:
            compare = f"The gap is narrower on the simulator: the atlas overstates it by about {abs(ga) - abs(gs):.2f} of the oracle."
        lines.append(
            f"Re-checked on the simulator itself ({len(seeds)} swarm{'s' if many else ''}, seed{'s' if many else ''} "
            f"{', '.join(map(str, seeds))}, {sim_n_iter} trials per robot, every trial a full simulation"
            f"{', means over the swarms' if many else ''}): random search {lead}, {get[('simulator', 'random')]:.3f} of the "
            f"oracle against {get[('simulator', 'pso')]:.3f} (gap {gs:+.2f}); the atlas runs of the same configuration give "
            f"{get[('atlas', 'random')]:.3f} and {get[('atlas', 'pso')]:.3f} (gap {ga:+.2f}). " + compare
            + (f" {len(seeds)} swarms are a small sample." if many else " One swarm is not a statistic."))
    return lines


def _algorithm_configs(algorithms, pool, n_robots, n_iter):
    return [dict(algorithm=a, pool=pool, n_robots=n_robots, n_iter=n_iter) for a in algorithms]


def algorithm_runs(algorithms, seeds, *, pool, n_robots, n_iter, n_jobs) -> pd.DataFrame:
    """Every algorithm (library defaults: Table I weights) on the same swarms and starts, one run per seed."""
    return st.run_study(_algorithm_configs(algorithms, pool, n_robots, n_iter), seeds, n_jobs=n_jobs)


def statistics_summary(table: pd.DataFrame, report_iter: int) -> pd.DataFrame:
    """Final mean and interval of the four scores per label, plus the mean speed at ``report_iter``
    (column ``mean_speed_iter10_mm_s``: the paper reads its curves near iteration 10)."""
    metrics = ["mean_speed_mm_s", "mean_deployed_mm_s", "frac_oracle", "mean_regret_mm_s"]
    summary = cmp.final_summary(table, metrics)
    summary["mean_speed_iter10_mm_s"] = summary["label"].map(
        cmp.final_values(table, "mean_speed_mm_s", report_iter).groupby("label")["mean_speed_mm_s"].mean())
    return summary


def statistics_paired(table: pd.DataFrame, report_iter: int, rng: np.random.Generator) -> pd.DataFrame:
    """Notebook 07's paired comparisons: CPSO against PSO on the paper's curve (at ``report_iter`` and at
    the end) and on what the robots are left with, and the fractions of the oracle of random search, PSO,
    CPSO and SA against each other."""
    pairs = [("mean_speed_mm_s", "pso", "cpso[feature]", report_iter),
             ("mean_speed_mm_s", "pso", "cpso[feature]", None),
             ("mean_deployed_mm_s", "pso", "cpso[feature]", None),
             ("frac_oracle", "pso", "cpso[feature]", None),
             ("frac_oracle", "random", "pso", None),
             ("frac_oracle", "random", "cpso[feature]", None),
             ("frac_oracle", "pso", "sa", None),
             ("frac_oracle", "random", "sa", None)]
    return pd.concat([_paired(table, [(a, b)], m, rng, it) for m, a, b, it in pairs], ignore_index=True)


def statistics_figure(table: pd.DataFrame):
    """(a) the paper's curve (mean speed of the current trials) and (b) the deployed fraction of the
    oracle per iteration, every algorithm with its 95 % band over the swarms."""
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(14, 5))
    hp.plot_bands(cmp.bands(table, "mean_speed_mm_s"), ax=ax0, names=ALGORITHM_NAMES)
    ax0.set_ylabel("mean speed of the current trials (mm/s)")
    ax0.set_title(f"(a) the paper's curve: mean speed per iteration, 95 % CI over {_n_seeds(table)} swarms",
                  fontsize="medium")
    hp.plot_bands(cmp.bands(table, "frac_oracle"), ax=ax1, names=ALGORITHM_NAMES)
    ax1.set_xlabel("trials per robot - 1 (iteration)")
    ax1.set_ylabel("deployed speed / oracle speed")
    ax1.set_title("(b) what the swarm would walk at if stopped now, as a fraction of the oracle", fontsize="medium")
    ax1.axhline(1.0, color="k", lw=0.8)
    ax1.set_ylim(0, 1.45)
    ax1.legend(fontsize="small", loc="upper center", ncol=3)  # above the oracle line at 1, off the curves
    return fig


def paired_figure(paired: pd.DataFrame):
    """The paired differences of the final fraction of the oracle (:func:`statistics_paired`), with CIs."""
    fig, ax = plt.subplots(figsize=(8, 4))
    sub = paired[paired["metric"] == "frac_oracle"].copy()
    names = ALGORITHM_NAMES
    sub["name"] = [f"{names.get(b, b)} - {names.get(a, a)}" for a, b in zip(sub["a"], sub["b"])]
    hp.plot_paired_differences(sub, ax=ax, label_col="name", xlabel="paired difference of deployed / oracle (final)")
    ax.set_title(f"paired differences over {sub['n_seeds'].max()} swarms, 95 % bootstrap CI", fontsize="medium")
    return fig


def simulator_check(pool: str, *, n_robots: int, n_iter: int, seeds) -> pd.DataFrame:
    """PSO and random search on the same swarms and starts twice, with every trial a full simulation
    (:func:`hexlib.studies.simulator_cell`) and on the atlas; their scores at the last iteration."""
    configs = _algorithm_configs(("pso", "random"), pool, n_robots, n_iter)
    sim_tab = run_sweep(st.simulator_cell, [st.study_config(**c) for c in configs], seeds, n_jobs=1, progress=False)
    atl_tab = st.run_study(configs, seeds, n_jobs=1, progress=False)
    last_it = n_iter - 1
    return pd.concat([t[t["iteration"] == last_it].assign(objective=name) for name, t in
                      (("simulator", sim_tab), ("atlas", atl_tab))])[["objective", "label", "seed", "frac_oracle",
                                                                       "mean_norm_score", "mean_speed_mm_s"]]


def large_paired(large: pd.DataFrame, report_iter: int, rng: np.random.Generator) -> pd.DataFrame:
    """CPSO - PSO on the large swarms: the mean speed at ``report_iter`` and at the end, the final fraction
    of the oracle; a first column names the swarm size."""
    paired = pd.concat([_paired(large, [("pso", "cpso[feature]")], m, rng, it)
                        for m, it in (("mean_speed_mm_s", report_iter), ("mean_speed_mm_s", None),
                                      ("frac_oracle", None))], ignore_index=True)
    paired.insert(0, "n_robots", large["n_robots"].iloc[0])
    return paired


def large_figure(large: pd.DataFrame):
    """PSO and CPSO mean speed per iteration on the large swarms, with 95 % bands."""
    fig, ax = plt.subplots(figsize=(7, 4))
    hp.plot_bands(cmp.bands(large, "mean_speed_mm_s"), ax=ax, names=ALGORITHM_NAMES)
    ax.set_ylabel("mean speed of the current trials (mm/s)")
    ax.set_title(f"{large['n_robots'].iloc[0]}-robot swarms, 95 % CI over {_n_seeds(large)} runs", fontsize="medium")
    return fig


def statistics_headline(table, summary, paired, fid, cmp_sim, paired_large, *, sim_n_iter: int) -> str:
    """Notebook 07's headline numbers: the design (read from the main study ``table``), the atlas's
    fidelity, every label's final scores, every paired difference, the simulator check (``sim_n_iter``
    trials per robot) and the large swarms."""
    S = summary.set_index("label")
    P = paired.set_index(["metric", "a", "b", "iteration"])
    first = table.iloc[0]
    lines = [f"{_n_seeds(table)} swarms of {first['n_robots']} robots from pool {first['pool']}, {first['n_iter']} "
             "trials per robot"]
    fs = fidelity_summary(fid)
    lines.append(f"atlas vs simulator off grid: median |error| {fs['median_abs_error_mm_s']:.2f} mm/s, "
                 f"Spearman {fs['spearman_rho']:.2f}")
    for lab in dict.fromkeys(table["label"]):
        r = S.loc[lab]
        lines.append(f"{lab:>14}: final mean speed {r['mean_speed_mm_s']:.2f} [{r['mean_speed_mm_s_lo']:.2f}, "
                     f"{r['mean_speed_mm_s_hi']:.2f}], deployed/oracle {r['frac_oracle']:.2f} "
                     f"[{r['frac_oracle_lo']:.2f}, {r['frac_oracle_hi']:.2f}], regret {r['mean_regret_mm_s']:.2f} mm/s")
    for (m, a, b, it), r in P.iterrows():
        lines.append(f"{b} - {a} ({m}, iteration {it}): {_interval(r)}, "
                     f"p {r['p_wilcoxon']:.2g}, b ahead on {r['prob_b_better']:.0%} of swarms")
    for _, r in cmp_sim.iterrows():
        lines.append(f"{r['objective']:>9} {r['label']:>6}, {sim_n_iter} trials: deployed/oracle {r['frac_oracle']:.3f}, "
                     f"score {r['mean_norm_score']:.3f}")
    for _, r in paired_large.iterrows():
        lines.append(f"{r['n_robots']} robots, cpso - pso ({r['metric']}, iteration {r['iteration']}): {_interval(r)}, "
                     f"p {r['p_wilcoxon']:.2g}, ahead on {r['prob_b_better']:.0%}")
    return "\n".join(lines)


# ============================================================================ 08 diversity
__all__ += ["DIVERSITY_METRIC", "DIVERSITY_COLUMNS", "pool_table", "diversity_runs", "diversity_summary",
            "diversity_paired", "diversity_figure", "diversity_headline"]

#: notebook 08's score: where the deployed speed lies between the robot's worst and best setting
DIVERSITY_METRIC = "mean_norm_score"
DIVERSITY_COLUMNS = ["label", "algorithm", "pool", "diversity", "seed", "iteration", "mean_speed_mm_s",
                     "mean_deployed_mm_s", "mean_norm_score", "frac_oracle", "mean_regret_mm_s", "mean_oracle_mm_s",
                     "n_groups"]


def pool_table(pools) -> pd.DataFrame:
    """One row per pool: diversity, robots (valid, unable to stand on their slope), the largest tabulated
    speed, the oracle speeds' mean and spread, the mean over all grid nodes and the data digest."""
    rows = []
    for pool in pools:
        a = load_atlas(pool)
        o = a.oracle_speed_mm_s(a.valid_robots)
        rows.append({"pool": pool, "diversity": a.diversity, "robots": a.n_robots, "valid": int(a.valid.sum()),
                     "cannot_stand": int(a.slides_on_slope().sum()),
                     "max_abs_speed_mm_s": float(np.abs(a.speed_mm_s).max()),
                     "oracle_mean_mm_s": o.mean(), "oracle_sd_mm_s": o.std(), "grid_mean_mm_s": a.speed_mm_s[a.valid].mean(),
                     "digest": atlas_digest(a)})
    return pd.DataFrame(rows)


def _diversity_of(pools: pd.DataFrame) -> dict:
    return dict(zip(pools["pool"], pools["diversity"]))


def diversity_runs(pools: pd.DataFrame, algorithms, seeds, *, n_robots, n_iter, n_jobs) -> pd.DataFrame:
    """Every algorithm on swarms of every pool of :func:`pool_table` ``pools`` (labels ``alg@pool``), with
    each run's ``diversity``."""
    configs = [dict(algorithm=alg, pool=p, n_robots=n_robots, n_iter=n_iter, label=f"{alg}@{p}")
               for p in pools["pool"] for alg in algorithms]
    table = st.run_study(configs, seeds, n_jobs=n_jobs)
    table["diversity"] = table["pool"].map(_diversity_of(pools))
    return table


def diversity_summary(table: pd.DataFrame, pools: pd.DataFrame) -> pd.DataFrame:
    """Final score, fraction of the oracle and mean speed per pool and algorithm, with the pool's diversity."""
    summ = cmp.final_summary(table, [DIVERSITY_METRIC, "frac_oracle", "mean_speed_mm_s"], by=["pool", "algorithm"])
    summ.insert(1, "diversity", summ["pool"].map(_diversity_of(pools)))
    return summ


def diversity_paired(table: pd.DataFrame, pools: pd.DataFrame, rng: np.random.Generator) -> pd.DataFrame:
    """Per pool and for the score and the fraction of the oracle: CPSO - PSO and PSO - random search."""
    div_of = _diversity_of(pools)
    prs = []
    for p in pools["pool"]:
        for m in (DIVERSITY_METRIC, "frac_oracle"):
            for a, b in (("pso", "cpso"), ("random", "pso")):
                r = _paired_row(table, m, f"{a}@{p}", f"{b}@{p}", rng=rng)
                prs.append(dict(r, pool=p, diversity=div_of[p]))
    return pd.DataFrame(prs)


def diversity_figure(summ: pd.DataFrame, paired: pd.DataFrame, algorithms, *, n_iter: int):
    """(a) final score against diversity per algorithm; (b) CPSO - PSO against diversity; 95 % CIs."""
    m = DIVERSITY_METRIC
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(13, 4.5))
    for i, alg in enumerate(algorithms):
        s = summ[summ["algorithm"] == alg].sort_values("diversity")
        ax0.errorbar(s["diversity"] + 0.02 * (i - 1), s[m],
                     yerr=[s[m] - s[m + "_lo"], s[m + "_hi"] - s[m]], fmt="o-", capsize=3, label=alg)
    ax0.set_xlabel("diversity (x nominal spread)")
    ax0.set_ylabel("final score: (deployed - worst) / (oracle - worst)")
    ax0.set_title(f"(a) after {n_iter} trials per robot, 95 % CI over {summ['n_seeds'].max()} swarms", fontsize="medium")
    ax0.legend()
    d = paired[(paired["a"].str.startswith("pso")) & (paired["metric"] == m)].sort_values("diversity")
    ax1.errorbar(d["diversity"], d["mean_diff"], yerr=[d["mean_diff"] - d["ci_lo"], d["ci_hi"] - d["mean_diff"]],
                 fmt="o-", color="k", capsize=3)
    ax1.axhline(0, color="0.5", ls="--", lw=0.8)
    ax1.set_xlabel("diversity (x nominal spread)")
    ax1.set_ylabel("CPSO - PSO, final score")
    ax1.set_title("(b) does clustering matter more as robots differ more?", fontsize="medium")
    return fig


def diversity_headline(table, summ, paired, pools) -> str:
    """Notebook 08's headline numbers: the design (read from the study ``table``), every level's final
    scores, the robots that cannot stand, and the paired differences of the score."""
    m = DIVERSITY_METRIC
    first = table.iloc[0]
    lines = [f"{_n_seeds(table)} swarms of {first['n_robots']} per diversity level, {first['n_iter']} trials per robot"]
    for _, r in summ.sort_values(["diversity", "algorithm"]).iterrows():
        lines.append(f"diversity {r['diversity']:.1f} {r['algorithm']:>6}: score {r[m]:.3f} "
                     f"[{r[m + '_lo']:.3f}, {r[m + '_hi']:.3f}], deployed/oracle {r['frac_oracle']:.2f}")
    lines.append(f"robots that cannot stand on their slope: {dict(zip(pools['pool'], pools['cannot_stand']))}")
    for _, r in paired[paired["metric"] == m].iterrows():
        lines.append(f"diversity {r['diversity']:.1f}: {r['b']} - {r['a']} = {_interval(r)}, p {r['p_wilcoxon']:.2g}, "
                     f"ahead on {r['prob_b_better']:.0%}")
    return "\n".join(lines)


# ============================================================================ 09 re-clustering
__all__ += ["RECLUSTERING_COLUMNS", "reclustering_runs", "reclustering_figure", "reclustering_headline"]

RECLUSTERING_COLUMNS = ["label", "recluster_every", "seed", "iteration", "mean_speed_mm_s", "mean_deployed_mm_s",
                        "frac_oracle", "mean_regret_mm_s", "n_groups"]


def reclustering_runs(recluster, seeds, *, pool, n_robots, n_iter, n_jobs) -> pd.DataFrame:
    """PSO, CPSO clustered once (``cpso once``) and CPSO re-clustered every k iterations for each k of
    ``recluster`` (``cpso every k``), on the same swarms and starts."""
    base = dict(pool=pool, n_robots=n_robots, n_iter=n_iter)
    configs = [dict(base, algorithm="pso"), dict(base, algorithm="cpso", label="cpso once")]
    configs += [dict(base, algorithm="cpso", recluster_every=k, label=f"cpso every {k}") for k in recluster]
    return st.run_study(configs, seeds, n_jobs=n_jobs)


def reclustering_figure(table: pd.DataFrame, paired: pd.DataFrame):
    """(a) fraction of the oracle per iteration with 95 % bands; (b) each variant minus clustering once."""
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(14, 4.5))
    hp.plot_bands(cmp.bands(table, "frac_oracle"), ax=ax0, alpha=0.12)
    ax0.set_ylabel("deployed / oracle")
    ax0.set_title(f"(a) fraction of the oracle per iteration, 95 % CI over {_n_seeds(table)} swarms", fontsize="medium")
    sub = paired[(paired["metric"] == "frac_oracle") & (paired["a"] == "cpso once")]
    hp.plot_paired_differences(sub, ax=ax1, label_col="b", xlabel="minus 'cpso once': final deployed / oracle")
    ax1.set_title("(b) paired difference to clustering once (bootstrap 95 % CI)", fontsize="medium")
    return fig


def reclustering_headline(summ: pd.DataFrame, paired: pd.DataFrame) -> str:
    """Notebook 09's headline numbers: every variant's final scores and its paired differences of the
    fraction of the oracle."""
    lines = [f"{r['label']:>14}: deployed/oracle {r['frac_oracle']:.3f} [{r['frac_oracle_lo']:.3f}, "
             f"{r['frac_oracle_hi']:.3f}], mean speed {r['mean_speed_mm_s']:.2f} mm/s" for _, r in summ.iterrows()]
    lines += [_paired_line(r) for _, r in paired[paired["metric"] == "frac_oracle"].iterrows()]
    return "\n".join(lines)


# ============================================================================ 10 sensing richness
__all__ += ["SENSING_COLUMNS", "sensing_runs", "grouping_quality", "quality_summary", "sensing_summary",
            "sensing_figure", "sensing_headline"]

SENSING_COLUMNS = ["label", "sensing", "seed", "iteration", "mean_speed_mm_s", "mean_deployed_mm_s", "frac_oracle",
                   "mean_regret_mm_s", "n_groups"]


def sensing_runs(variants, seeds, *, pool, n_robots, n_iter, n_jobs) -> pd.DataFrame:
    """PSO and CPSO clustered on each sensing variant (:data:`hexlib.studies.SENSING`), same swarms and starts."""
    base = dict(pool=pool, n_robots=n_robots, n_iter=n_iter)
    configs = [dict(base, algorithm="pso")] + [dict(base, algorithm="cpso", sensing=s) for s in variants]
    return st.run_study(configs, seeds, n_jobs=n_jobs)


def grouping_quality(variants, seeds, *, pool, n_robots, n_iter) -> pd.DataFrame:
    """:func:`hexlib.studies.initial_grouping_quality` of every sensing variant on every seed's swarm."""
    base = dict(pool=pool, n_robots=n_robots, n_iter=n_iter)
    return pd.DataFrame([dict(st.initial_grouping_quality(dict(base, algorithm="cpso", sensing=s), seed),
                              sensing=s, seed=seed) for s in variants for seed in seeds])


def quality_summary(quality: pd.DataFrame) -> pd.DataFrame:
    """Per variant: mean landscape correlation within groups and over the swarm, groups, and the gain."""
    qs = quality.groupby("sensing", sort=False)[["within", "overall", "n_groups"]].mean()
    qs["gain"] = qs["within"] - qs["overall"]
    return qs


def sensing_summary(table: pd.DataFrame, quality: pd.DataFrame) -> pd.DataFrame:
    """Final scores per label, with the landscape correlation of robots in the same group at iteration 0
    (``group_landscape_corr``) and over the swarm (``swarm_landscape_corr``) for the CPSO variants."""
    qs = quality_summary(quality)
    summ = cmp.final_summary(table, ["mean_speed_mm_s", "frac_oracle", "mean_regret_mm_s"])
    summ["group_landscape_corr"] = summ["label"].map({f"cpso[{s}]": qs.loc[s, "within"] for s in qs.index})
    summ["swarm_landscape_corr"] = summ["label"].map({f"cpso[{s}]": qs.loc[s, "overall"] for s in qs.index})
    return summ


def sensing_figure(paired: pd.DataFrame, quality: pd.DataFrame):
    """(a) what each sensing variant adds to PSO (paired, with CIs); (b) how alike the robots grouped
    together at iteration 0 are, against the whole swarm."""
    qs = quality_summary(quality)
    variants = list(qs.index)
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(14, 4.5))
    # differences to PSO with their CIs (a bar chart of levels would need a cut axis to show them)
    sub = paired[(paired["metric"] == "frac_oracle") & (paired["a"] == "pso")]
    hp.plot_paired_differences(sub, ax=ax0, label_col="b", xlabel="minus PSO: final deployed / oracle (paired, bootstrap 95 % CI)")
    ax0.set_title("(a) what each sensing variant adds to PSO ([hidden], [landscape]: upper bounds no robot has)",
                  fontsize="medium")
    ax1.bar(np.arange(len(variants)), qs.loc[variants, "within"], color="C0", label="same group")
    ax1.plot(np.arange(len(variants)), qs.loc[variants, "overall"], "k_", ms=30, mew=2, label="whole swarm")
    ax1.set_xticks(np.arange(len(variants)))
    ax1.set_xticklabels([f"cpso[{v}]" for v in variants], rotation=30, ha="right")
    ax1.set_ylabel("mean landscape correlation")
    ax1.set_title("(b) how alike are robots grouped together at iteration 0?", fontsize="medium")
    ax1.legend()
    return fig


def sensing_headline(summ: pd.DataFrame, paired: pd.DataFrame) -> str:
    """Notebook 10's headline numbers: every label's final fraction of the oracle (with the groups'
    landscape correlation) and every paired difference."""
    lines = []
    for _, r in summ.iterrows():
        q = "" if pd.isna(r["group_landscape_corr"]) else (
            f", landscape corr in groups {r['group_landscape_corr']:.2f} vs swarm {r['swarm_landscape_corr']:.2f}")
        lines.append(f"{r['label']:>16}: deployed/oracle {r['frac_oracle']:.3f} [{r['frac_oracle_lo']:.3f}, "
                     f"{r['frac_oracle_hi']:.3f}]{q}")
    lines += [_paired_line(r) for _, r in paired.iterrows()]
    return "\n".join(lines)


# ============================================================================ 11 observation noise
__all__ += ["NOISE_COLUMNS", "noise_runs", "noise_summary", "noise_paired", "noise_figure", "noise_headline"]

NOISE_COLUMNS = ["label", "algorithm", "noise_mm_s", "seed", "iteration", "mean_speed_mm_s", "mean_true_speed_mm_s",
                 "mean_deployed_mm_s", "frac_oracle", "mean_regret_mm_s"]


def noise_runs(noise_mm_s, algorithms, seeds, *, pool, n_robots, n_iter, n_jobs) -> pd.DataFrame:
    """Every algorithm at every observation noise level (labels ``alg noise s``), same swarms, starts and
    noise draws."""
    base = dict(pool=pool, n_robots=n_robots, n_iter=n_iter)
    configs = [dict(base, algorithm=a, noise_mm_s=s, label=f"{a} noise {s:g}") for s in noise_mm_s for a in algorithms]
    return st.run_study(configs, seeds, n_jobs=n_jobs)


def noise_summary(table: pd.DataFrame) -> pd.DataFrame:
    """Final fraction of the oracle, deployed, measured and true speed per algorithm and noise level."""
    return cmp.final_summary(table, ["frac_oracle", "mean_deployed_mm_s", "mean_speed_mm_s", "mean_true_speed_mm_s"],
                              by=["algorithm", "noise_mm_s"])


def noise_paired(table: pd.DataFrame, noise_mm_s, algorithms, rng: np.random.Generator) -> pd.DataFrame:
    """Per noise level, final fraction of the oracle: CPSO - PSO, PSO - random, SA - random, and with noise
    every algorithm against itself without noise."""
    prs = []
    for s in noise_mm_s:
        for a, b in (("pso", "cpso"), ("random", "pso"), ("random", "sa")):
            prs.append(dict(_paired_row(table, "frac_oracle", f"{a} noise {s:g}", f"{b} noise {s:g}",
                                                 rng=rng), noise_mm_s=s))
        if s > 0:
            for a in algorithms:
                prs.append(dict(_paired_row(table, "frac_oracle", f"{a} noise 0", f"{a} noise {s:g}",
                                                     rng=rng), noise_mm_s=s))
    return pd.DataFrame(prs)


def noise_figure(summ: pd.DataFrame, algorithms):
    """(a) final fraction of the oracle against the noise, 95 % CIs; (b) measured - true speed of the
    final trials, swarm means."""
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(13, 4.5))
    for i, a in enumerate(algorithms):
        s = summ[summ["algorithm"] == a].sort_values("noise_mm_s")
        ax0.errorbar(s["noise_mm_s"] + 0.006 * (i - 1.5), s["frac_oracle"],
                     yerr=[s["frac_oracle"] - s["frac_oracle_lo"], s["frac_oracle_hi"] - s["frac_oracle"]],
                     fmt="o-", capsize=3, label=a)
        ax1.plot(s["noise_mm_s"], s["mean_speed_mm_s"] - s["mean_true_speed_mm_s"], "o-", label=a)
    ax0.set_xlabel("observation noise sd (mm/s)")
    ax0.set_ylabel("final deployed / oracle (true speeds)")
    ax0.set_title(f"(a) degradation with noise, 95 % CI over {summ['n_seeds'].max()} swarms", fontsize="medium")
    ax0.legend()
    ax1.axhline(0, color="0.5", lw=0.8, ls="--")
    ax1.set_xlabel("observation noise sd (mm/s)")
    ax1.set_ylabel("measured - true, final trials (mm/s)")
    ax1.set_title("(b) noise on the final trials averages out over the swarm", fontsize="medium")
    ax1.legend()
    return fig


def noise_headline(summ: pd.DataFrame, paired: pd.DataFrame) -> str:
    """Notebook 11's headline numbers: every algorithm's final fraction of the oracle per noise level and
    every paired difference."""
    lines = [f"{r['algorithm']:>6} noise {r['noise_mm_s']:.2f}: deployed/oracle {r['frac_oracle']:.3f} "
             f"[{r['frac_oracle_lo']:.3f}, {r['frac_oracle_hi']:.3f}]"
             for _, r in summ.sort_values(["algorithm", "noise_mm_s"]).iterrows()]
    lines += [_paired_line(r, p_value=False) for _, r in paired.iterrows()]
    return "\n".join(lines)


# ============================================================================ 12 sensitivity
__all__ += ["TABLE_I", "GAIN_SHOWN", "sensitivity_configs", "sensitivity_grid", "best_settings", "cpso_map",
            "pso_grid", "confirm_best", "sensitivity_headline"]

#: the labels of Table I's settings in notebook 12's grids
TABLE_I = {"cpso": "cpso mg=10 wg=0.8", "pso": "pso ws=0.4 wl=0.2 wi=0.1"}
# reindexed: when Table I is itself the best setting (small smoke grids) its row has no paired statistics
GAIN_SHOWN = ["algorithm", "stage", "paper", "best", "mean_a", "mean_b", "mean_diff", "ci_lo", "ci_hi", "prob_b_better"]


def sensitivity_configs(*, max_group, w_group, w_swarm, w_self, w_inertia, pool, n_robots, n_iter) -> list[dict]:
    """The two grids: CPSO over ``max_group`` x ``w_group`` (Table I's other weights), then PSO over
    ``w_swarm`` x ``w_self`` x ``w_inertia``; labels as in :data:`TABLE_I`."""
    base = dict(pool=pool, n_robots=n_robots, n_iter=n_iter)
    cpso_cfg = [dict(base, algorithm="cpso", max_group=m, w_group=w, label=f"cpso mg={m} wg={w:g}")
                for m in max_group for w in w_group]
    pso_cfg = [dict(base, algorithm="pso", w_swarm=a, w_self=b, w_inertia=c, label=f"pso ws={a:g} wl={b:g} wi={c:g}")
               for a in w_swarm for b in w_self for c in w_inertia]
    return cpso_cfg + pso_cfg


def sensitivity_grid(sel: pd.DataFrame, metric: str) -> pd.DataFrame:
    """Mean and SD over the selection swarms of the final ``metric``, one row per setting."""
    last = sel[sel["iteration"] == sel["n_iter"] - 1]
    return last.groupby(["label", "algorithm", "max_group", "w_group", "w_swarm", "w_self", "w_inertia"])[metric] \
        .agg(["mean", "std"]).reset_index()


def best_settings(grid: pd.DataFrame) -> dict:
    """The label of the best setting of each algorithm's grid (highest mean)."""
    return {a: grid[grid["algorithm"] == a].sort_values("mean", ascending=False)["label"].iloc[0] for a in TABLE_I}


def cpso_map(grid: pd.DataFrame) -> pd.DataFrame:
    """The CPSO grid's means as a max_group x w_group table."""
    return grid[grid["algorithm"] == "cpso"].pivot(index="max_group", columns="w_group", values="mean")


def pso_grid(grid: pd.DataFrame) -> pd.DataFrame:
    """The PSO rows of the grid."""
    return grid[grid["algorithm"] == "pso"]


def confirm_best(configs, sel: pd.DataFrame, best: dict, seeds, *, metric: str, rng: np.random.Generator,
                 n_jobs: int) -> pd.DataFrame:
    """The best settings and Table I's rerun on fresh swarms (``seeds``); per algorithm, best - Table I on
    the selection swarms ``sel`` and on the fresh ones (a row of zeros when Table I is the best)."""
    chosen = [c for c in configs if c["label"] in set(best.values()) | set(TABLE_I.values())]
    conf = st.run_study(chosen, seeds, n_jobs=n_jobs)
    rows = []
    for a in ("cpso", "pso"):
        if best[a] == TABLE_I[a]:
            rows.append({"algorithm": a, "best": best[a], "paper": TABLE_I[a], "stage": "confirm", "mean_diff": 0.0,
                         "ci_lo": 0.0, "ci_hi": 0.0, "note": "Table I is the best setting"})
            continue
        for stage, t in (("select", sel), ("confirm", conf)):
            r = _paired_row(t, metric, TABLE_I[a], best[a], rng=rng)
            rows.append(dict(r, algorithm=a, best=best[a], paper=TABLE_I[a], stage=stage, note=""))
    return pd.DataFrame(rows)


def sensitivity_headline(grid: pd.DataFrame, gain: pd.DataFrame, *, n_seeds: int) -> str:
    """Notebook 12's headline numbers: each grid's range, Table I and the best setting on the ``n_seeds``
    selection swarms, and the best setting's gain over Table I at both stages."""
    G = grid.set_index("label")["mean"]
    cg, pg, best = cpso_map(grid), pso_grid(grid), best_settings(grid)
    lines = [f"CPSO grid (selection, {n_seeds} swarms): range {cg.to_numpy().min():.3f} .. {cg.to_numpy().max():.3f}; "
             f"Table I {G[TABLE_I['cpso']]:.3f}; best {best['cpso']} {G[best['cpso']]:.3f}",
             f"PSO grid: range {pg['mean'].min():.3f} .. {pg['mean'].max():.3f}; Table I {G[TABLE_I['pso']]:.3f}; "
             f"best {best['pso']} {G[best['pso']]:.3f}"]
    lines += [f"{r['algorithm']} {r['stage']}: {r['best']} - Table I = {_interval(r)}" for _, r in gain.iterrows()]
    return "\n".join(lines)
