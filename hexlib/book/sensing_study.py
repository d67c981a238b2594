"""Analyses of the phase-plot and sensing-feature notebook (02): trial tables, variability, selection checks."""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.stats import spearmanr

from ..landscape import classify_speed
from ..sensing import cycle_variability, relative_cycle_variability
from ..statistics import partial_spearman

__all__ = ["selection_checks", "trial_table", "class_counts", "variability_by_class", "variability_correlations",
           "within_robot_variability", "first_trial_lines", "phase_plot_lines", "variability_lines", "feature_lines",
           "in_short_lines"]


def selection_checks(feat, init, good, null, rho: float, reference_feature) -> dict:
    """How far the selected feature ``feat`` can be trusted, from the initial trial it was selected on
    (``init``), an out-of-sample ``good`` trial of the same robots and the permutation ``null``.

    Keys: ``p_null`` (share of shuffles at least as good), ``rho_reference`` (an unselected
    ``reference_feature``), ``rho_good`` (the feature on the good trial), ``rho_f`` / ``rho_d`` (feature
    vs drive), ``rho_vf`` / ``rho_vd`` (speed vs drive), ``partial_d`` (feature vs speed with duty
    cycle partialled out), ``z_level`` / ``rho_level`` / ``rho_feat_level`` (the leg's cycle-averaged
    z, its rank correlation with speed and with the feature) and ``swing`` (within-cycle peak-to-peak).
    """
    x = feat(init)
    z_level = init.phase_mean[:, 0, feat.leg, :].mean(axis=1)
    return {
        "p_null": float(np.mean(null >= abs(rho))),
        "rho_reference": spearmanr(reference_feature(init), init.speed_mm_s).statistic,
        "rho_good": spearmanr(feat(good), good.speed_mm_s).statistic,
        "rho_f": spearmanr(x, init.frequency_hz).statistic,
        "rho_d": spearmanr(x, init.duty_cycle).statistic,
        "rho_vf": spearmanr(init.speed_mm_s, init.frequency_hz).statistic,
        "rho_vd": spearmanr(init.speed_mm_s, init.duty_cycle).statistic,
        "partial_d": partial_spearman(x, init.speed_mm_s, init.duty_cycle),
        "z_level": z_level,
        "rho_level": spearmanr(z_level, init.speed_mm_s).statistic,
        "rho_feat_level": spearmanr(z_level, x).statistic,
        "swing": np.ptp(init.phase_mean[:, 0, feat.leg, :], axis=1),
    }


VARIABILITY_COLUMNS = ("variability_z_um", "rel_variability_z", "variability_vz_mm_s")


def trial_table(det, swarm, trial: str, slow_mm_s: float, fast_mm_s: float) -> pd.DataFrame:
    """One row per robot of one trial: drive, speed and its class, contact and cycle-to-cycle variability."""
    return pd.DataFrame({
        "robot": np.arange(len(swarm)), "label": [r.label for r in swarm], "trial": trial,
        "frequency_hz": det.frequency_hz, "duty_cycle": det.duty_cycle, "speed_mm_s": det.speed_mm_s,
        "speed_class": classify_speed(det.speed_mm_s, slow_mm_s, fast_mm_s),
        "contact_fraction": det.contact_fraction,
        "variability_z_um": cycle_variability(det, "z") * 1e6,
        "rel_variability_z": relative_cycle_variability(det, "z"),
        "variability_vz_mm_s": cycle_variability(det, "vz") * 1e3,
    })


def class_counts(trials: pd.DataFrame, classes) -> pd.DataFrame:
    """Robots per speed class and mean / median speed, per trial (rows: initial, good)."""
    counts = trials.pivot_table(index="trial", columns="speed_class", values="robot", aggfunc="count",
                                fill_value=0).reindex(index=["initial", "good"], columns=classes, fill_value=0)
    counts["mean speed (mm/s)"] = trials.groupby("trial")["speed_mm_s"].mean()
    counts["median speed (mm/s)"] = trials.groupby("trial")["speed_mm_s"].median()
    return counts


def variability_by_class(trials: pd.DataFrame, classes) -> pd.DataFrame:
    """Median and quartiles of each variability measure per speed class."""
    rows = []
    for col in VARIABILITY_COLUMNS:
        g = trials.groupby("speed_class")[col]
        s = pd.DataFrame({"n": g.size(), "median": g.median(), "q25": g.quantile(0.25),
                          "q75": g.quantile(0.75)}).reindex(classes)
        s.insert(0, "quantity", col)
        rows.append(s.reset_index())
    return pd.concat(rows, ignore_index=True)


def variability_correlations(trials: pd.DataFrame) -> pd.DataFrame:
    """Spearman rho (and p) of speed with each variability measure, over all trials and per trial."""
    corr = []
    for name, sel in (("all trials", slice(None)), ("initial trial", trials.trial == "initial"),
                      ("good trial", trials.trial == "good")):
        d = trials[sel]
        for col in VARIABILITY_COLUMNS:
            r = spearmanr(d["speed_mm_s"], d[col])
            corr.append({"trials": name, "quantity": col, "n": len(d), "spearman_rho": r.statistic, "p_value": r.pvalue})
    return pd.DataFrame(corr)


def within_robot_variability(trials: pd.DataFrame, min_change_mm_s: float = 1.0) -> tuple[int, float, float]:
    """Within robots whose two trials differ by more than ``min_change_mm_s``: how often the faster
    trial has the lower absolute and the lower relative variability. Returns (robots, share, share)."""
    w = trials.pivot(index="robot", columns="trial", values=["speed_mm_s", "variability_z_um", "rel_variability_z"])
    dv = w["speed_mm_s"]["good"] - w["speed_mm_s"]["initial"]
    big = dv.abs() > min_change_mm_s
    less_abs = (np.sign(dv) == -np.sign(w["variability_z_um"]["good"] - w["variability_z_um"]["initial"]))[big]
    less_rel = (np.sign(dv) == -np.sign(w["rel_variability_z"]["good"] - w["rel_variability_z"]["initial"]))[big]
    return int(big.sum()), less_abs.mean(), less_rel.mean()


# ------------------------------------------------------------------------------------------ readings
# The notebook's prose numbers, generated from the run (the speeds are chaotic observables: another
# machine moves them within their uncertainty, and the sentences follow the numbers, directions included)
def _rises(rho: float) -> str:
    return "rises" if rho > 0 else "falls" if rho < 0 else "does not change"


def _arc(phases_deg) -> str:
    """Phases on the drive circle as the shortest arc that holds them ("300-20 deg" across 0)."""
    p = np.unique(np.mod(np.asarray(phases_deg, float), 360.0))
    if p.size == 1:
        return f"{p[0]:g} deg"
    gaps = np.diff(np.r_[p, p[0] + 360.0])
    k = int(np.argmax(gaps))  # the arc starts after the largest empty gap
    return f"{p[(k + 1) % p.size]:g}-{p[k]:g} deg"


def first_trial_lines(trials: pd.DataFrame, counts: pd.DataFrame, screen_best, good_speed, best_freq,
                      slow_mm_s: float, fast_mm_s: float, paper_pso_mm_s: float, n_settings: int) -> list[str]:
    """Section (a): the classes of the random first trial and of the good trial, and the screening over
    ``n_settings`` drive settings."""
    n = int(counts.loc["initial", ["slow", "medium", "fast"]].sum())
    ci, cg = counts.loc["initial"], counts.loc["good"]
    share = ci["slow"] / n
    most = "most" if share > 0.5 else "a minority" if share < 0.5 else "half"
    rho = spearmanr(screen_best, good_speed).statistic
    wins = pd.Series(best_freq).value_counts()
    good_mean = float(cg["mean speed (mm/s)"])
    return [
        f"What CPSO sees: on its random first trial {most} of the swarm is slow: {int(ci['slow'])} of the {n} robots "
        f"({100 * share:.1f} %) walk slower than {slow_mm_s:g} mm/s, {int(ci['medium'])} are medium and "
        f"{int(ci['fast'])} exceed {fast_mm_s:g} mm/s (mean {ci['mean speed (mm/s)']:.2f}, median "
        f"{ci['median speed (mm/s)']:.2f} mm/s).",
        f"The good trial: mean {good_mean:.2f} mm/s (median {cg['median speed (mm/s)']:.2f}), classes "
        f"{int(cg['slow'])} slow / {int(cg['medium'])} medium / {int(cg['fast'])} fast. The short screening "
        f"ranks the robots like the full measurement with Spearman {rho:.2f}; single speeds differ by a median "
        f"{np.median(np.abs(np.asarray(screen_best) - np.asarray(good_speed))):.2f} mm/s. Winning screening "
        "frequencies: " + ", ".join(f"{f:g} Hz ({k} robots)" for f, k in wins.items()) + ".",
        f"For scale: the paper's PSO-optimised swarm averages {paper_pso_mm_s:g} mm/s; this best-of-"
        f"{n_settings}-settings mean is {'above' if good_mean > paper_pso_mm_s else 'below' if good_mean < paper_pso_mm_s else 'at'} "
        "it. They are different quantities: the calibration (notebook 03) matches the PSO swarm mean after 10 "
        "iterations, not a per-robot best of a few chosen settings.",
    ]


def phase_plot_lines(rep_tab: pd.DataFrame, phase_data: dict) -> list[str]:
    """Section (b): the class representatives' swing, repeatability and the legs' static levels."""
    lines = []
    for c, r in rep_tab.iterrows():
        levels = phase_data[c].groupby("leg")["z_um"].mean()
        lines.append(f"{c.capitalize()} ({r['robot']}, {r['speed_table_mm_s']:.2f} mm/s at {r['frequency_hz']:.0f} Hz, "
                     f"D = {r['duty_cycle']:.2f}): legs swing {r['z_range_um (mean over legs)']:.0f} um peak-to-peak "
                     f"(mean over legs), relative cycle-to-cycle variability {r['rel_variability_z']:.2f}; the legs' "
                     f"static levels span {levels.min():.0f} to {levels.max():.0f} um.")
    if len(rep_tab) > 1:
        swing = rep_tab["z_range_um (mean over legs)"]
        rel = rep_tab["rel_variability_z"]
        lines.append(f"Largest swing: {swing.idxmax()}; most repeatable (lowest relative variability): {rel.idxmin()}; "
                     f"least repeatable: {rel.idxmax()}.")
    return lines


def _remark_signs(corr: pd.DataFrame, alpha: float) -> list[str]:
    """Per variability measure (absolute, relative) over all trials: does the run speak against the paper's
    remark (a significantly positive rho), for it (significantly negative) or neither."""
    r = corr.set_index(["trials", "quantity"])
    out = []
    for q in ("variability_z_um", "rel_variability_z"):
        rho, p = r.loc[("all trials", q), "spearman_rho"], r.loc[("all trials", q), "p_value"]
        out.append("against it" if rho > 0 and p < alpha else "for it" if rho < 0 and p < alpha else "inconclusive")
    return out


def variability_lines(var_by_class: pd.DataFrame, corr: pd.DataFrame, n_big: int, less_abs: float,
                      less_rel: float, alpha: float = 0.05) -> list[str]:
    """Sections (b, c): leg-motion variability against speed, across robots and within robots; whether
    it carries the paper's remark (faster robots, more regular legs: a negative correlation)."""
    med = var_by_class.set_index(["quantity", "speed_class"])
    classes = [c for c in ("slow", "medium", "fast") if ("variability_z_um", c) in med.index]
    r = corr.set_index(["trials", "quantity"])
    out = []
    for q, what, fmt in (("variability_z_um", "Absolute", ".2f"), ("rel_variability_z", "Relative (std / swing)", ".2f")):
        rho, p = r.loc[("all trials", q), "spearman_rho"], r.loc[("all trials", q), "p_value"]
        per = [r.loc[(t, q), "spearman_rho"] for t in ("initial trial", "good trial")]
        out.append(f"{what} cycle-to-cycle scatter of the foot height {_rises(rho)} with speed: medians "
                   + " / ".join(f"{med.loc[(q, c), 'median']:{fmt}}" for c in classes) + f" for {' / '.join(classes)}; "
                   f"Spearman rho {rho:+.2f} over all {int(r.loc[('all trials', q), 'n'])} trials (p {p:.2g}); "
                   f"{per[0]:+.2f} on the initial and {per[1]:+.2f} on the good trial.")
    out.append(f"Within robots ({n_big} whose two trials differ by more than 1 mm/s) the faster trial has the lower "
               f"absolute scatter in {100 * less_abs:.0f} % and the lower relative scatter in {100 * less_rel:.0f} % of cases.")
    signs = _remark_signs(corr, alpha)
    word = {("against it", "against it"): "This run contradicts the paper's remark in absolute and in relative terms.",
            ("for it", "for it"): "This run agrees with the paper's remark in absolute and in relative terms."}
    out.append(word.get(tuple(signs), f"On the paper's remark (a negative correlation) this run is {signs[0]} in absolute "
                                      f"and {signs[1]} in relative terms (at p < {alpha:g})."))
    return out


def feature_lines(feat_name: str, rho: float, null, chk: dict, scan: pd.DataFrame, reference_name: str,
                  top_n: int) -> list[str]:
    """Section (d): the selected feature, the checks of how far it can be trusted, and the best candidates."""
    null = np.asarray(null)
    z = scan[scan["measure"] == "z"].head(10)
    same = np.sign(chk["rho_good"]) == np.sign(rho)
    best = scan.iloc[0]
    top = scan.head(top_n)["measure"].value_counts()
    vz = scan[scan["measure"] == "vz"].iloc[0] if (scan["measure"] == "vz").any() else None
    out = [
        f"Selected: {feat_name}, Spearman rho {rho:+.2f} (rho^2 {rho * rho:.2f}). Against the scan's own "
        f"multiple-comparison null, {100 * chk['p_null']:.1f} % of {null.size} shuffles reached |rho| = {abs(rho):.2f} "
        f"(null max {null.max():.3f}, 95th percentile {np.quantile(null, 0.95):.2f}).",
        f"Out of sample (the good trial, other drive settings): rho {chk['rho_good']:+.2f}, "
        f"{'the same sign' if same else 'the opposite sign'}. The leg's whole-cycle level correlates with speed at "
        f"{chk['rho_level']:+.2f}; across robots that level spreads by {chk['z_level'].std() * 1e6:.1f} um against a "
        f"median within-cycle swing of {np.median(chk['swing']) * 1e6:.1f} um.",
        f"The ten strongest height candidates are on legs {', '.join(f'{k} ({v})' for k, v in z['leg_name'].value_counts().items())} "
        f"at phases {_arc(z['phase_deg'])}.",
        f"The drive's share: the feature vs duty cycle rho {chk['rho_d']:+.2f}, vs frequency {chk['rho_f']:+.2f}; speed vs "
        f"duty cycle {chk['rho_vd']:+.2f}. With the duty cycle partialled out, feature vs speed is {chk['partial_d']:+.2f}. "
        f"An unselected reference ({reference_name}) gives {chk['rho_reference']:+.2f}.",
        f"Over all measures the best candidate is {best['stat']} {best['measure']} of {best['leg_name']} at "
        f"{best['phase_deg']:g} deg (rho {best['spearman_rho']:+.2f}); the top {top_n}: "
        + ", ".join(f"{k} {v}" for k, v in top.items())
        + ("" if vz is None else f"; the best vz candidate: {vz['leg_name']} at {vz['phase_deg']:g} deg "
           f"(rho {vz['spearman_rho']:+.2f})") + ".",
    ]
    return out


def in_short_lines(counts: pd.DataFrame, corr: pd.DataFrame, feat_name: str, rho: float, p_null: float,
                   rho_good: float, scan: pd.DataFrame, alpha: float = 0.05) -> list[str]:
    """The notebook's closing summary, from the same numbers as the section readings."""
    ci = counts.loc["initial"]
    n = int(ci[["slow", "medium", "fast"]].sum())
    r = corr.set_index(["trials", "quantity"])
    ra = r.loc[("all trials", "variability_z_um"), "spearman_rho"]
    rr = r.loc[("all trials", "rel_variability_z"), "spearman_rho"]
    signs = _remark_signs(corr, alpha)
    best = scan.iloc[0]
    return [
        f"(a) At the first CPSO trial {100 * ci['slow'] / n:.1f} % of the robots are slow ({int(ci['fast'])} of {n} fast).",
        f"(b, c) Leg-motion scatter vs speed: absolute rho {ra:+.2f}, relative rho {rr:+.2f}; "
        + {("against it", "against it"): "both grow with speed, against the paper's remark that faster robots move "
                                          "their legs more regularly.",
           ("for it", "for it"): "both fall with speed, as the paper's remark says."}.get(
            tuple(signs), f"on the paper's remark this run is {signs[0]} in absolute and {signs[1]} in relative terms."),
        f"(d) The feature picked by the stated rule, {feat_name} (rho {rho:+.2f}), "
        f"{'beats' if p_null < alpha else 'does not beat'} the scan's chance level ({100 * p_null:.1f} % of shuffles "
        "as strong) and "
        f"{'keeps' if np.sign(rho_good) == np.sign(rho) else 'loses'} its sign out of sample; the best candidate "
        f"of any measure is {best['measure']} of {best['leg_name']} at {best['phase_deg']:g} deg (rho {best['spearman_rho']:+.2f}).",
    ]
