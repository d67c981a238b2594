"""Notebook 05 (one robot alone with SA, or inside a PSO swarm): its readings, generated from the run's
summary table, so the text says what this run shows on any machine, and notebook 13's verdicts on
the same statements over 20 swarms."""

from __future__ import annotations

import pandas as pd

from .claims import notebook13_verdict_lines

__all__ = ["swarm_reading", "followed_reading", "paper_reading"]

#: notebook 13's claims about SA and PSO of Sec. V-A, judged on 20 swarms
MULTI_SWARM_CLAIMS = ("sa_acceptance", "pso_settling_50", "pso_vs_sa")


def _q(summary: pd.DataFrame) -> dict:
    return dict(zip(summary["quantity"], summary["ours"]))


def swarm_reading(summary: pd.DataFrame, per_robot: pd.DataFrame, n_iter: int, sa_steps: int) -> list[str]:
    """The whole swarm, alone (SA) and together (PSO): acceptance, time to the 5 % band, speed."""
    q = _q(summary)
    ratio = per_robot["pso_vs_sa_ratio"]
    acc = per_robot["sa_accepted"]
    return [
        f"Acceptance: SA accepts a median of {acc.median():.0f} of its {sa_steps - 1} proposals per robot "
        f"(range {acc.min():.0f}-{acc.max():.0f}).",
        f"Time to the 5 % band of the final value: SA's best so far a median of "
        f"{q['swarm_sa_trials_to_steady_best_median']:.0f} trials; the PSO personal bests a median of "
        f"{q['swarm_pso_iterations_to_steady_median']:.0f} iterations, the swarm mean of the tried speed after "
        f"{q['pso_iterations_to_steady_mean']:.0f}.",
        f"Speed: SA alone averages {q['swarm_sa_final_mean_mm_s']:.2f} mm/s, PSO in the swarm "
        f"{q['swarm_pso_final_mean_best_mm_s']:.2f} mm/s (ratio {q['swarm_pso_vs_sa_mean_ratio']:.2f}); "
        f"{q['swarm_frac_robots_lower_with_pso']:.0%} of the robots end lower under PSO; the per-robot ratio "
        f"PSO / SA has a median of {ratio.median():.2f} (IQR {ratio.quantile(0.25):.2f}-{ratio.quantile(0.75):.2f}).",
        f"After {n_iter} iterations the swarm's mean tried speed is {q['pso_final_mean_mm_s']:.2f} mm/s against a "
        f"mean personal best of {q['swarm_pso_final_mean_best_mm_s']:.2f} mm/s: the particles are still moving.",
    ]


def followed_reading(summary: pd.DataFrame, per_robot: pd.DataFrame, sa_steps: int) -> list[str]:
    """The robot Fig. 9 follows (chosen by a rule on SA alone): SA, PSO and its grid best."""
    q = _q(summary)
    k = int(q["followed_robot"])
    ratio = per_robot["pso_vs_sa_ratio"]
    return [
        f"The rule picked robot {k}: SA result {q['sa_final_speed_mm_s']:.2f} mm/s (swarm median "
        f"{per_robot['sa_final_mm_s'].median():.2f}), {q['sa_accepted_steps']:.0f} of {sa_steps - 1} steps accepted "
        f"({q['sa_accepted_faster_steps']:.0f} of them faster), best so far within 5 % of its final value from trial "
        f"{q['sa_trials_to_steady_best']:.0f}.",
        f"In the swarm: best trial {q['pso_final_speed_robot_mm_s']:.2f} mm/s, personal best steady from iteration "
        f"{q['pso_iterations_to_steady_robot']:.0f}; PSO / SA {q['pso_vs_sa_ratio']:.2f}.",
        f"Its grid best is {q['robot_grid_best_mm_s']:.2f} mm/s: SA reached {q['sa_vs_grid_ratio']:.2f} of it, PSO "
        f"{q['pso_vs_grid_ratio']:.2f}.",
        f"Over the swarm the per-robot ratio PSO / SA spans an IQR of {ratio.quantile(0.25):.2f}-"
        f"{ratio.quantile(0.75):.2f}: one robot, the paper's Fig. 9 included, says little on its own.",
    ]


def paper_reading(summary: pd.DataFrame, per_robot: pd.DataFrame, results_dir) -> list[str]:
    """The paper's statements of Sec. V-A beside this run, worded from its numbers against the bands of
    notebook 13's rules, then notebook 13's verdicts on 20 swarms (``13_claims.csv`` in ``results_dir``)."""
    from ..paper import value

    q = _q(summary)
    med_acc = per_robot["sa_accepted"].median()
    settle = q["swarm_pso_iterations_to_steady_median"]
    r = q["swarm_pso_vs_sa_mean_ratio"]

    def within(x, lo, hi):
        return "inside" if lo <= x <= hi else "outside"

    lines = [
        f"SA accepts ~{value('fig9.sa_accepted_steps'):g} of {value('fig9.sa_trials'):g} steps: this swarm's median "
        f"{med_acc:.0f} lies {within(med_acc, 10, 30)} 10-30 (the band of notebook 13's rule).",
        f"PSO settles in ~{value('fig9.pso_iterations_to_steady'):g} iterations: the personal bests after a median of "
        f"{settle:.0f}, {within(settle, 3, 9)} 3-9; the swarm mean of the tried speed after "
        f"{q['pso_iterations_to_steady_mean']:.0f}.",
        f"Swarm optimisation needs far fewer trials: {settle:.0f} PSO iterations against "
        f"{q['swarm_sa_trials_to_steady_best_median']:.0f} SA trials to the 5 % band, on a budget of "
        f"{q['pso_trials_per_robot']:.0f} against {q['sa_trials_per_robot']:.0f} trials per robot.",
        f"The swarm ends up to ~30 % below SA: the ratio of the swarm means is {r:.2f}, "
        f"{'inside' if 0.65 <= r <= 1.0 else 'below' if r < 0.65 else 'above'} 0.65-1.00 (notebook 13's band).",
    ]
    return lines + notebook13_verdict_lines(results_dir, MULTI_SWARM_CLAIMS, "on 20 swarms")
