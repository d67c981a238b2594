"""Notebook 04 (the Individual and Population algorithms on one swarm): its reading, generated from the
run, so the text says what this run shows on any machine, and the 20-swarm verdicts it points to."""

from __future__ import annotations

import pandas as pd

from .claims import notebook13_verdict_lines

__all__ = ["run_aggregates", "reading_lines"]

#: the claims of notebook 13 that judge the paper's statements of Sec. III-A on 20 swarms
MULTI_SWARM_CLAIMS = ("individual_unstable", "population_slight_gain")


def run_aggregates(summary: pd.DataFrame, last: int) -> pd.DataFrame:
    """Per run (``algorithm``): mean start, final, best tried and grid-best speed, robots ending above
    their start, and over the last ``last`` iterations the speed, frequency and duty spread, the sign
    flips, and the largest single frequency and duty step of the run (from ``trajectory_summary`` rows)."""
    L = f"last{last}"
    agg = summary.groupby("algorithm", sort=False).agg(
        mean_start=("start", "mean"), mean_final=("final", "mean"), mean_best=("best", "mean"),
        mean_grid_best=("grid_best", "mean"), mean_last_std=(f"{L}_std", "mean"), max_last_std=(f"{L}_std", "max"),
        total_sign_flips=(f"{L}_sign_flips", "sum"), mean_freq_std_hz=(f"{L}_freq_std_hz", "mean"),
        mean_duty_std=(f"{L}_duty_std", "mean"), max_freq_step_hz=("max_freq_step_hz", "max"),
        max_duty_step=("max_duty_step", "max"))
    agg.insert(4, "robots_final_above_start",
               (summary["final"] > summary["start"]).groupby(summary["algorithm"], sort=False).sum())
    return agg


def _direction(a: float, b: float) -> str:
    return "higher" if b > a else "lower" if b < a else "the same"


def reading_lines(agg: pd.DataFrame, n_robots: int, n_iter: int, last: int, results_dir) -> list[str]:
    """The paper's three statements of Sec. III-A read on this run, each sentence built from its numbers,
    then notebook 13's verdicts on 20 swarms (``13_claims.csv`` in ``results_dir``) when they exist."""
    one, two, pop = (agg.loc[k] for k in ("individual_1param", "individual_2param", "population"))
    grid_lo = min(a.mean_grid_best for _, a in agg.iterrows())
    grid_hi = max(a.mean_grid_best for _, a in agg.iterrows())
    ratio = two.mean_duty_std / pop.mean_duty_std if pop.mean_duty_std > 0 else float("inf")
    lines = [
        f"Two parameters, Individual: over the last {last} iterations the duty cycle spreads by {two.mean_duty_std:.2f} "
        f"(std), {ratio:.0f}x the Population algorithm's {pop.mean_duty_std:.3f}; its largest single duty step is "
        f"{two.max_duty_step:.2f}. The speed reverses direction {int(two.total_sign_flips)} times over the swarm "
        f"(frequency only: {int(one.total_sign_flips)}), with a mean last-{last} speed std of {two.mean_last_std:.2f} "
        f"mm/s (frequency only: {one.mean_last_std:.2f}).",
        f"Where the speed settles: mean final speeds {one.mean_final:.2f} (frequency only), {two.mean_final:.2f} "
        f"(Individual) and {pop.mean_final:.2f} mm/s (Population), against a mean grid best of "
        f"{grid_lo:.1f}-{grid_hi:.1f} mm/s; the best speeds tried average {one.mean_best:.2f}, {two.mean_best:.2f} "
        f"and {pop.mean_best:.2f} mm/s.",
        f"Population: the swarm-mean speed goes from {pop.mean_start:.2f} to {pop.mean_final:.2f} mm/s "
        f"({_direction(pop.mean_start, pop.mean_final)} after {n_iter} trials per robot); "
        f"{int(pop.robots_final_above_start)} of {n_robots} robots end above their start; its largest frequency "
        f"step is {pop.max_freq_step_hz:.2f} Hz.",
    ]
    return lines + notebook13_verdict_lines(results_dir, MULTI_SWARM_CLAIMS, "on 20 swarms of 50 robots")
