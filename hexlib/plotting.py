"""Matplotlib helpers for the swarm-optimisation figure types of the paper.

* :func:`plot_speed_trajectories` - speed of every robot against iteration (Figs. 4, 5);
* :func:`plot_annealing_trace` - one robot's annealing trace with accepted steps
  marked, optionally against a PSO run (Fig. 9);
* :func:`plot_mean_speed` - swarm-mean speed per iteration for several runs (Fig. 10);
* :func:`plot_clusters` - CPSO clustering: normalised speed vs normalised feature,
  coloured by group.

Every function takes an optional ``ax``, returns the Axes and labels axes with units.
matplotlib is imported lazily.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

__all__ = [
    "plot_speed_trajectories",
    "plot_annealing_trace",
    "plot_mean_speed",
    "plot_clusters",
]

_ITER_LABEL = "Iteration (one trial per robot)"
_SPEED_LABEL = "Speed (mm/s)"


def _axes(ax):
    if ax is None:
        import matplotlib.pyplot as plt

        _, ax = plt.subplots()
    return ax


def plot_speed_trajectories(result, ax=None, robots=None, column="speed_mm_s", **line_kwargs):
    """Speed (or ``column``) of each robot against iteration.

    ``robots``: indices to draw (default all).
    """
    ax = _axes(ax)
    mat = result.speed_matrix(column)
    cols = mat.columns if robots is None else list(robots)
    kw = {"lw": 1.0, "marker": "o", "ms": 2.5} | line_kwargs
    for r in cols:
        ax.plot(mat.index, mat[r].to_numpy(), label=f"robot {r}", **kw)
    ax.set_xlabel(_ITER_LABEL)
    ax.set_ylabel(_SPEED_LABEL if column.endswith("mm_s") else column)
    ax.set_title(f"{result.algorithm}: speed per robot")
    if len(cols) <= 10:
        ax.legend(fontsize="small")
    return ax


def plot_annealing_trace(result, ax=None, robot=0, pso_result=None, pso_robot=None):
    """Simulated-annealing trace of one robot (Fig. 9 style).

    Draws the speed of every tried step (thin line), the chain's current speed (steps)
    and marks the accepted steps. With ``pso_result`` the PSO swarm-mean speed (or the
    speed of ``pso_robot``) is overlaid on the same iteration axis.
    """
    ax = _axes(ax)
    h = result.history
    if "current_speed_mm_s" not in h.columns:
        raise ValueError("plot_annealing_trace needs a SimulatedAnnealing result")
    h = h[h["robot"] == robot].sort_values("iteration")
    if h.empty:
        raise ValueError(f"robot {robot} not in the result")
    it = h["iteration"].to_numpy()
    ax.plot(it, h["speed_mm_s"].to_numpy(), color="0.7", lw=0.8, label="SA tried step")
    ax.step(it, h["current_speed_mm_s"].to_numpy(), where="post", color="C1", lw=1.5, label="SA current")
    acc = h["accepted"].fillna(False).to_numpy(dtype=bool)
    n_acc = int(acc[1:].sum())
    ax.plot(it[acc], h["speed_mm_s"].to_numpy()[acc], "o", color="C1", ms=4,
            label=f"SA accepted ({n_acc} of {len(it) - 1} steps)")
    if pso_result is not None:
        if pso_robot is None:
            s = pso_result.mean_speed_per_iteration()
            ax.plot(s.index, s.to_numpy(), "--", color="C0", lw=1.5,
                    label=f"{pso_result.algorithm} swarm mean ({pso_result.n_robots} robots)")
        else:
            s = pso_result.speed_matrix()[pso_robot]
            ax.plot(s.index, s.to_numpy(), "--", color="C0", lw=1.5,
                    label=f"{pso_result.algorithm} robot {pso_robot}")
    ax.set_xlabel("Iteration / trial step")
    ax.set_ylabel(_SPEED_LABEL)
    ax.legend(fontsize="small")
    return ax


def plot_mean_speed(results, ax=None, labels=None, column="speed_mm_s", styles=None):
    """Swarm-mean speed per iteration of one or several results (Fig. 10 style).

    ``results``: a result, a sequence of results or a mapping label -> result.
    """
    ax = _axes(ax)
    if isinstance(results, Mapping):
        labels = list(results.keys()) if labels is None else labels
        results = list(results.values())
    elif hasattr(results, "history"):
        results = [results]
    results = list(results)
    labels = [r.algorithm for r in results] if labels is None else list(labels)
    if len(labels) != len(results):
        raise ValueError("labels must have one entry per result")
    default_styles = ["--", "-", "-.", ":"]
    for i, (res, lab) in enumerate(zip(results, labels)):
        s = res.mean_speed_per_iteration(column)
        style = (styles[i] if styles is not None else default_styles[i % len(default_styles)])
        ax.plot(s.index, s.to_numpy(), style, label=f"{lab} ({res.n_robots} robots)")
    ax.set_xlabel(_ITER_LABEL)
    ax.set_ylabel("Mean " + (_SPEED_LABEL.lower() if column.endswith("mm_s") else column))
    ax.legend(fontsize="small")
    return ax


def plot_clusters(result, ax=None, iteration=None, feature_column="feature_norm"):
    """Normalised speed vs normalised sensing feature, coloured by group.

    ``result``: a CPSO result (uses ``result.clustering_``) or that DataFrame;
    ``iteration``: which clustering (default: the first, iteration 0).
    """
    ax = _axes(ax)
    df = getattr(result, "clustering_", result)
    if df is None:
        raise ValueError("no clustering recorded (only ClusteredParticleSwarm results have one)")
    it = df["iteration"].min() if iteration is None else iteration
    d = df[df["iteration"] == it]
    if d.empty:
        raise ValueError(f"no clustering at iteration {it}")
    if feature_column not in d.columns:
        feature_column = next(c for c in d.columns if c.startswith("feature_norm"))
    groups = d["group"].to_numpy()
    sc = ax.scatter(d[feature_column].to_numpy(), d["speed_norm"].to_numpy(), c=groups,
                    cmap="tab10" if groups.max() < 10 else "tab20", s=25, edgecolors="k", linewidths=0.3)
    for g in np.unique(groups):
        m = groups == g
        ax.annotate(str(g), (np.mean(d[feature_column].to_numpy()[m]), np.mean(d["speed_norm"].to_numpy()[m])),
                    fontsize="small", ha="center", va="center", alpha=0.7)
    ax.set_xlabel("Normalised sensing feature (-)")
    ax.set_ylabel("Normalised speed (-)")
    ax.set_title(f"Clusters at iteration {it}: {len(np.unique(groups))} groups")
    ax.figure.colorbar(sc, ax=ax, label="group")
    return ax
