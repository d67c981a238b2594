"""Analyses of the phase-plot and sensing-feature notebook (02): trial tables, variability, selection checks."""

from __future__ import annotations

import numpy as np
import pandas as pd
from scipy.stats import spearmanr

from ..landscape import classify_speed
from ..sensing import cycle_variability, relative_cycle_variability
from ..statistics import partial_spearman

__all__ = ["selection_checks", "trial_table", "class_counts", "variability_by_class", "variability_correlations",
           "within_robot_variability"]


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
