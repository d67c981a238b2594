"""Analyses of the speed-landscape notebook (01): the tiny-step test and the per-robot grid summary."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .. import walking_speed
from ..landscape import best_on_grid, count_local_maxima, neighbour_changes

__all__ = ["PerturbationTest", "perturbation_test", "perturbation_summary", "grid_summary", "cross_evaluation",
           "members_lines"]


@dataclass
class PerturbationTest:
    """The two grid cuts (``row``: speed vs frequency at the slice duty; ``col``: speed vs duty at the
    optimum's frequency), the tiny-step table ``sens`` and the fine frequency slice ``fine``."""

    row: pd.DataFrame
    col: pd.DataFrame
    sens: pd.DataFrame
    fine: pd.DataFrame
    n_simulations: int


def perturbation_test(robot, land: pd.DataFrame, *, f_best: float, slice_duty: float, delta_f_hz: float,
                      delta_d: float, fine_freqs_hz, grid_steps: tuple[float, float]) -> PerturbationTest:
    """Simulate ``robot`` a tiny step away from every point of two grid cuts, plus a fine frequency slice.

    ``land``: the robot's :func:`hexlib.landscape.speed_landscape`; ``grid_steps``: its (frequency,
    duty) spacing. ``sens`` compares each change with what a locally linear landscape would give
    (grid-neighbour slope, central where possible, times the step: ``linear_expectation_mm_s``), and
    says whether the tiny step moves the speed the same way as the step to the next grid point.
    """
    row = land[np.isclose(land.duty_cycle, slice_duty)].sort_values("frequency_hz")
    col = land[np.isclose(land.frequency_hz, f_best)].sort_values("duty_cycle")
    fine_f = np.asarray(fine_freqs_hz, float)
    n_row, n_col = len(row), len(col)
    f_all = np.r_[row.frequency_hz + delta_f_hz, np.full(n_col, f_best), fine_f]
    d_all = np.r_[np.full(n_row, slice_duty), col.duty_cycle + delta_d, np.full(fine_f.size, slice_duty)]
    det = walking_speed([robot] * f_all.size, f_all, d_all, return_details=True)  # one batch: all runs
    v_all, c_all = det.speed_mm_s, det.contact_fraction
    sens_f = pd.DataFrame({"cut": "frequency", "frequency_hz": row.frequency_hz.to_numpy(), "duty_cycle": slice_duty,
                           "speed_mm_s": row.speed_mm_s.to_numpy(), "speed_perturbed_mm_s": v_all[:n_row],
                           "contact_fraction": row.contact_fraction.to_numpy(),
                           "contact_fraction_perturbed": c_all[:n_row], "step": delta_f_hz})
    sens_d = pd.DataFrame({"cut": "duty", "frequency_hz": f_best, "duty_cycle": col.duty_cycle.to_numpy(),
                           "speed_mm_s": col.speed_mm_s.to_numpy(), "speed_perturbed_mm_s": v_all[n_row:n_row + n_col],
                           "contact_fraction": col.contact_fraction.to_numpy(),
                           "contact_fraction_perturbed": c_all[n_row:n_row + n_col], "step": delta_d})
    sens = pd.concat([sens_f, sens_d], ignore_index=True)
    sens["abs_change_mm_s"] = (sens.speed_perturbed_mm_s - sens.speed_mm_s).abs()
    for cut, g, key, grid_step in (("frequency", row, "frequency_hz", grid_steps[0]),
                                   ("duty", col, "duty_cycle", grid_steps[1])):
        slope = np.gradient(g.speed_mm_s.to_numpy(), g[key].to_numpy())
        m = sens.cut == cut
        sens.loc[m, "linear_expectation_mm_s"] = np.abs(slope) * sens.loc[m, "step"].to_numpy()
        sens.loc[m, "grid_step"] = grid_step
        fwd = np.r_[np.diff(g.speed_mm_s.to_numpy()), np.nan]  # change to the next grid point
        sens.loc[m, "sign_agrees_with_grid_step"] = np.where(
            np.isnan(fwd), np.nan, np.sign(sens.loc[m, "speed_perturbed_mm_s"] - sens.loc[m, "speed_mm_s"]) == np.sign(fwd))
    sens["ratio_to_linear"] = sens.abs_change_mm_s / np.maximum(sens.linear_expectation_mm_s, 1e-3)
    fine = pd.DataFrame({"frequency_hz": fine_f, "duty_cycle": slice_duty, "speed_mm_s": v_all[n_row + n_col:]})
    return PerturbationTest(row, col, sens, fine, int(f_all.size))


def perturbation_summary(sens: pd.DataFrame) -> pd.DataFrame:
    """Per cut of a :func:`perturbation_test`: size of the tiny-step changes and their ratio to linear."""
    return sens.groupby("cut").agg(
        points=("abs_change_mm_s", "size"), median_change_mm_s=("abs_change_mm_s", "median"),
        max_change_mm_s=("abs_change_mm_s", "max"),
        n_change_over_0p5_mm_s=("abs_change_mm_s", lambda s: int((s > 0.5).sum())),
        median_ratio_to_linear=("ratio_to_linear", "median"),
        n_ratio_over_10=("ratio_to_linear", lambda s: int((s > 10).sum())),
        sign_agreement=("sign_agrees_with_grid_step", lambda s: float(s.dropna().mean())))


def cross_evaluation(coarse: pd.DataFrame, labels) -> tuple[pd.DataFrame, pd.DataFrame]:
    """``(best, cross)``: every robot's grid optimum (indexed by robot) and the speed of robot i (rows)
    at robot j's optimum (columns)."""
    best = best_on_grid(coarse).set_index("robot")
    n = len(labels)
    piv = {k: coarse[coarse.robot == k].set_index(["frequency_hz", "duty_cycle"])["speed_mm_s"] for k in range(n)}
    cross = pd.DataFrame(
        [[piv[i].loc[(best.loc[j, "best_frequency_hz"], best.loc[j, "best_duty_cycle"])] for j in range(n)]
         for i in range(n)], index=[f"{lab} runs at" for lab in labels], columns=[f"opt. of {lab}" for lab in labels])
    return best, cross


def grid_summary(land: pd.DataFrame, robot: int, *, label: str, grid: str, modes_hz: tuple[float, float],
                 speed_floor_mm_s: float, rel_change: float, min_prominence_mm_s: float,
                 cross: pd.DataFrame | None = None) -> dict:
    """One row of the landscape summary: optimum, median speed, local maxima, share of large neighbour
    changes (pairs with a speed >= ``speed_floor_mm_s``, change above ``rel_change`` of the larger
    speed) and, given the ``cross`` evaluation, the mean share of its best speed the robot keeps at
    the other robots' optima."""
    best = best_on_grid(land[land.robot == robot]).iloc[0]
    nbk = neighbour_changes(land, robot=robot)
    nbk = nbk[np.maximum(nbk.speed_1_mm_s.abs(), nbk.speed_2_mm_s.abs()) >= speed_floor_mm_s]
    share = np.nan
    if cross is not None:
        others = [j for j in range(cross.shape[1]) if j != robot]
        share = float(np.mean([cross.iloc[robot, j] for j in others]) / best.best_speed_mm_s)
    return {
        "robot": label, "grid": grid, "f_V_hz": modes_hz[0], "f_H_hz": modes_hz[1],
        "best_frequency_hz": best.best_frequency_hz, "best_duty_cycle": best.best_duty_cycle,
        "best_speed_mm_s": best.best_speed_mm_s,
        "median_speed_mm_s": land.loc[land.robot == robot, "speed_mm_s"].median(),
        "local_maxima": count_local_maxima(land, robot=robot, min_prominence_mm_s=min_prominence_mm_s),
        "frac_freq_steps_over_rel_change": float((nbk.loc[nbk.direction == "frequency", "rel_change"] > rel_change).mean()),
        "frac_duty_steps_over_rel_change": float((nbk.loc[nbk.direction == "duty", "rel_change"] > rel_change).mean()),
        "mean_share_at_others_optima": share,
    }


def members_lines(summary: pd.DataFrame, cross: pd.DataFrame, nominal_modes_hz: tuple[float, float],
                  rel_change: float = 0.5) -> list[str]:
    """Section (c)'s reading, generated from the run: where each robot of the coarse grid peaks, how far
    apart the optima and the resonances are, and what a shared setting costs (``summary`` rows of the
    coarse grid first, as notebook 01 builds them; ``cross`` from :func:`cross_evaluation`)."""
    rows = summary[summary["grid"] == summary["grid"].iloc[0]].reset_index(drop=True)
    members = rows.iloc[1:]
    fv0, fh0 = nominal_modes_hz
    span_f = rows["best_frequency_hz"].max() - rows["best_frequency_hz"].min()
    span_d = rows["best_duty_cycle"].max() - rows["best_duty_cycle"].min()
    rel = np.r_[members["f_V_hz"] / fv0 - 1, members["f_H_hz"] / fh0 - 1] * 100
    lines = [
        "Coarse-grid optima: " + "; ".join(f"{r.robot} {r.best_frequency_hz:.0f} Hz / D = {r.best_duty_cycle:.1f} "
                                           f"({r.best_speed_mm_s:.2f} mm/s)" for r in rows.itertuples())
        + f". They span {span_f:.0f} Hz and {span_d:.1f} in duty cycle, from {rows['best_frequency_hz'].min():.0f} to "
        f"{rows['best_frequency_hz'].max():.0f} Hz.",
        f"The members' mean leg resonances lie within {rel.min():+.1f} % to {rel.max():+.1f} % of nominal (f_V "
        f"{members['f_V_hz'].min():.0f}-{members['f_V_hz'].max():.0f} Hz, f_H {members['f_H_hz'].min():.0f}-"
        f"{members['f_H_hz'].max():.0f} Hz); their best speeds are {members['best_speed_mm_s'].min():.1f}-"
        f"{members['best_speed_mm_s'].max():.1f} mm/s (median speeds {members['median_speed_mm_s'].min():.1f}-"
        f"{members['median_speed_mm_s'].max():.1f}) against the nominal robot's {rows['best_speed_mm_s'].iloc[0]:.2f}.",
    ]
    n = cross.shape[0]
    keep = cross.to_numpy() / np.diag(cross.to_numpy())[:, None]
    off = ~np.eye(n, dtype=bool)
    i, j = np.unravel_index(np.where(off, keep, np.inf).argmin(), keep.shape)
    lines.append("Run at another robot's optimum, a robot keeps on average "
                 + ", ".join(f"{100 * r.mean_share_at_others_optima:.0f} % ({r.robot})" for r in rows.itertuples())
                 + f" of its own best speed; the worst pair: {rows['robot'].iloc[i]} at {rows['robot'].iloc[j]}'s optimum "
                 f"keeps {cross.iloc[i, j]:.2f} of {cross.iloc[i, i]:.2f} mm/s ({100 * keep[i, j]:.0f} %).")
    lines.append(f"Local maxima of the members' coarse landscapes: {members['local_maxima'].min()}-"
                 f"{members['local_maxima'].max()}; frequency steps changing the speed by more than {100 * rel_change:g} %: "
                 f"{100 * members['frac_freq_steps_over_rel_change'].min():.0f}-"
                 f"{100 * members['frac_freq_steps_over_rel_change'].max():.0f} %.")
    return lines
