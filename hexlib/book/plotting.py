"""Figures of the notebooks (notebook layer): the paper's figure types and the model notebook's plots.

* :func:`plot_speed_trajectories` - speed of every robot against iteration (Figs. 4, 5);
* :func:`plot_annealing_trace` - one robot's annealing trace with accepted steps
  marked, optionally against a PSO run (Fig. 9);
* :func:`plot_mean_speed` - swarm-mean speed per iteration for several runs (Fig. 10);
* :func:`plot_clusters` - CPSO clustering: normalised speed vs normalised feature,
  coloured by group.

plus the model notebook's plots (modes, free-leg response, foot motion, sweeps, time steps),
landscapes, phase plots, feature scans, study bands and paired differences, and the multi-panel
figures of single notebooks (:func:`plot_run_trajectories`, :func:`plot_sa_vs_pso`,
:func:`plot_atlas_fidelity`, :func:`plot_sensitivity_maps`).

Where a figure lives: a plot that is drawn in more than one place, or that takes more than a handful
of lines, is a function here; a notebook cell keeps only the call, its save and the one-off touches
(titles, reference lines of that notebook). Single-axes functions take an optional ``ax`` and return
the Axes; multi-panel ones return the Figure. Axes are labelled with units; matplotlib is imported
lazily.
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
    # groups are categories: 20 colours x marker shapes keep every group distinct (no colour bar)
    import matplotlib.pyplot as plt

    colors = plt.get_cmap("tab20").colors
    markers = "osD^vP*X"
    x_all, y_all = d[feature_column].to_numpy(), d["speed_norm"].to_numpy()
    for g in np.unique(groups):
        m = groups == g
        ax.scatter(x_all[m], y_all[m], color=colors[int(g) % 20], marker=markers[(int(g) // 20) % len(markers)],
                   s=25, edgecolors="k", linewidths=0.3)
    for g in np.unique(groups):
        m = groups == g
        ax.annotate(str(g), (np.mean(d[feature_column].to_numpy()[m]), np.mean(d["speed_norm"].to_numpy()[m])),
                    fontsize="small", ha="center", va="center", alpha=0.7)
    ax.set_xlabel("Normalised sensing feature (-)")
    ax.set_ylabel("Normalised speed (-)")
    ax.set_title(f"Clusters at iteration {it}: {len(np.unique(groups))} groups (number: group label)")
    return ax


# ============================================================================ dynamic-model figures
# (notebook 00_dynamic_model).  Inputs are the tables of :mod:`hexlib.book.model_analysis`.

__all__ += [
    "plot_mode_shapes",
    "plot_free_leg_response",
    "plot_foot_trajectory",
    "plot_speed_sweep",
    "plot_dt_sensitivity",
    "plot_speed_histogram",
]

_MODE_LABEL = {0: "air", 1: "stick", 2: "slip"}
_MODE_COLOR = {0: "C0", 1: "C3", 2: "C1"}


def plot_mode_shapes(shapes, ax=None, frequencies=None):
    """Tip-normalised leg mode shapes (a :func:`hexlib.book.model_analysis.mode_shapes` table).

    Kept modes V1/H1 solid, second bending modes dashed and labelled "dropped".
    ``frequencies``: optional mapping mode name -> Hz added to the legend labels.
    """
    ax = _axes(ax)
    freq = dict(frequencies or {})

    def lab(m, extra=""):
        return f"{m}{extra}" + (f" ({freq[m]:.0f} Hz)" if m in freq else "")

    x = shapes["x_mm"].to_numpy()
    ax.plot(x, shapes["phi_V1"], "-", color="C0", lw=2.5, label=lab("V1", ", kept"))
    ax.plot(x, shapes["phi_H1"], "-", color="C1", lw=1.2, label=lab("H1", ", kept"))
    ax.plot(x, shapes["phi_V2"], "--", color="C0", lw=2.0, alpha=0.7, label=lab("V2", ", dropped"))
    ax.plot(x, shapes["phi_H2"], "--", color="C1", lw=1.0, alpha=0.7, label=lab("H2", ", dropped"))
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel("Position along the leg x (mm), root (clamp) to foot")
    ax.set_ylabel("Mode shape phi (-), normalised to 1 at the foot")
    ax.legend(fontsize="small")
    return ax


def plot_free_leg_response(resp, ax=None, f_v=None, f_h=None, columns=None):
    """Amplitude (um/V, log-log) of a :func:`hexlib.book.model_analysis.free_leg_response` table.

    ``f_v`` / ``f_h``: leg natural frequencies (Hz), drawn as vertical lines.
    """
    ax = _axes(ax)
    columns = columns or {"qv_m_per_v": ("q_V (mode V)", "C0", "-"), "qh_m_per_v": ("q_H (mode H)", "C1", "-"),
                          "foot_z_m_per_v": ("foot z", "k", "--"), "foot_x_m_per_v": ("foot x", "C2", ":")}
    f = resp["frequency_hz"].to_numpy()
    for col, (label, color, style) in columns.items():
        ax.loglog(f, resp[col].to_numpy() * 1e6, style, color=color, lw=1.5, label=label)
    for fn, name in ((f_v, "f_V"), (f_h, "f_H")):
        if fn is not None:
            ax.axvline(fn, color="0.5", lw=0.8, ls="-.")
            ax.annotate(f"{name} = {fn:.0f} Hz", (fn, 1.0), xycoords=("data", "axes fraction"), rotation=90,
                        ha="right", va="top", fontsize="small", color="0.3")
    ax.set_xlabel("Drive frequency (Hz)")
    ax.set_ylabel("Amplitude per volt (um/V)")
    ax.legend(fontsize="small", loc="lower left")
    return ax


def plot_foot_trajectory(exc, axes=None, traj=None, title=None):
    """Foot motion in stance and flight from a :func:`hexlib.book.model_analysis.foot_excursion` table.

    (a) foot z vs x relative to the body, coloured by contact mode (air / stick / slip); (b) gap vs
    time with stance (contact) shaded and the leg's drive voltage; (c) body x vs time over the whole
    run of ``traj`` (a :class:`hexlib.Trajectory`, optional) with the drive start, the start of the
    measured window and the fitted speed.  ``axes``: three Axes (default: a new 1 x 3 figure).
    Returns the three Axes.
    """
    if axes is None:
        import matplotlib.pyplot as plt

        _, axes = plt.subplots(1, 3, figsize=(15, 4.4))
    ax_p, ax_g, ax_x = axes
    mode = exc["contact_mode"].to_numpy()
    t_ms = (exc["time_s"].to_numpy() - exc["time_s"].iloc[0]) * 1e3
    ax_p.plot(exc["x_um"], exc["z_um"], color="0.75", lw=0.5, zorder=1)
    for m in (0, 1, 2):
        sel = mode == m
        if sel.any():
            ax_p.scatter(exc["x_um"][sel], exc["z_um"][sel], s=4, color=_MODE_COLOR[m], zorder=2,
                         label=f"{_MODE_LABEL[m]} ({100 * sel.mean():.0f} % of samples)")
    ax_p.set_xlabel("Foot x rel. to body, from undeformed (um)")
    ax_p.set_ylabel("Foot z rel. to body, from undeformed (um)")
    ax_p.legend(fontsize="small", title="contact mode", title_fontsize="small")
    ax_p.set_title("Foot path relative to the body")

    gap = exc["gap_um"].to_numpy()
    stance = mode > 0
    ax_g.fill_between(t_ms, 0, 1, where=stance, transform=ax_g.get_xaxis_transform(), color=_MODE_COLOR[1],
                      alpha=0.15, step="mid", label="stance (contact)")
    ax_g.plot(t_ms, gap, color="k", lw=1.0, label="gap")
    ax_g.axhline(0.0, color="0.4", lw=0.6)
    if "voltage_v" in exc.columns:
        ax_v = ax_g.twinx()
        ax_v.plot(t_ms, exc["voltage_v"], color="C4", lw=0.8, alpha=0.7)
        ax_v.set_ylabel("Drive voltage of this leg (V)", color="C4")
        ax_v.tick_params(axis="y", colors="C4")
    ax_g.set_xlabel("Time (ms, from the first plotted sample)")
    ax_g.set_ylabel("Foot gap above ground (um)")
    ax_g.legend(fontsize="small", loc="upper left")
    ax_g.set_title("Gap; stance shaded, flight unshaded")

    if traj is not None:
        t = traj.time_s
        x = traj.body[:, 0] * 1e3
        ax_x.plot(t * 1e3, x, color="C2", lw=1.2, label="body x")
        w = t >= traj.window_start_s
        if w.any():
            x0 = np.interp(traj.window_start_s, t, x)
            ax_x.plot(t[w] * 1e3, x0 + traj.speed_mm_s * (t[w] - traj.window_start_s), "k--", lw=1.0,
                      label=f"fit: {traj.speed_mm_s:.2f} mm/s")
        ax_x.axvline(traj.drive_start_s * 1e3, color="C3", lw=0.8, ls=":", label="drive on")
        ax_x.axvline(traj.window_start_s * 1e3, color="0.4", lw=0.8, ls="-.", label="measured window")
        ax_x.set_xlabel("Time (ms)")
        ax_x.legend(fontsize="small")
    else:
        x = exc["body_x_mm"].to_numpy()
        ax_x.plot(t_ms, x, color="C2", lw=1.2)
        ax_x.set_xlabel("Time (ms, from the first plotted sample)")
    ax_x.set_ylabel("Body x (mm)")
    ax_x.set_title("Body forward motion")
    if title:
        ax_p.figure.suptitle(title)
    return axes


def plot_speed_sweep(sweep, ax=None, reference=None, f_v=None, f_h=None, reference_label="reference"):
    """Speed vs frequency, one line per duty cycle, from a :func:`hexlib.book.model_analysis.speed_sweep` table.

    ``reference``: optional (frequency_hz, speed_mm_s) arrays drawn as open markers with
    ``reference_label``; ``f_v`` / ``f_h``: leg natural frequencies (Hz) as vertical lines.
    """
    ax = _axes(ax)
    for i, (d, g) in enumerate(sweep.groupby("duty_cycle")):
        g = g.sort_values("frequency_hz")
        lw, ms = (2.0, 3.5) if abs(d - 0.5) < 1e-9 else (1.0, 2.5)
        ax.plot(g["frequency_hz"], g["speed_mm_s"], "-o", lw=lw, ms=ms, color=f"C{i}", label=f"hexlib, D = {d:g}")
    if reference is not None:
        fr, sr = reference
        ax.plot(fr, sr, "s", mfc="none", mec="k", ms=6, ls="none", label=reference_label)
    for fn, name in ((f_v, "f_V"), (f_h, "f_H")):
        if fn is not None:
            ax.axvline(fn, color="0.5", lw=0.8, ls="-.")
            ax.annotate(f"{name} = {fn:.0f} Hz", (fn, 1.0), xycoords=("data", "axes fraction"), rotation=90,
                        ha="right", va="top", fontsize="small", color="0.3")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlabel("Drive frequency f (Hz)")
    ax.set_ylabel(_SPEED_LABEL)
    ax.legend(fontsize="small", loc="upper center")
    return ax


def plot_dt_sensitivity(study, ax=None, reference_dt=None, settle_s=None, sensitive=()):
    """|speed(dt) - speed(finest dt)| vs dt (log-log) per gait point, with a first-order guide.

    ``study``: a :func:`hexlib.book.model_analysis.time_step_study` table; ``settle_s``: which settle time
    to use (default: the smallest); ``reference_dt``: the reference step (default: the smallest);
    ``sensitive``: (frequency_hz, duty_cycle) pairs drawn dotted and marked "sensitive".
    """
    from matplotlib.ticker import NullFormatter, ScalarFormatter

    sens = {(float(f), float(d)) for f, d in sensitive}
    ax = _axes(ax)
    st = study["settle_s"].min() if settle_s is None else settle_s
    d = study[np.isclose(study["settle_s"], st, rtol=1e-9, atol=0.0)]
    ref_dt = d["dt_s"].min() if reference_dt is None else reference_dt
    for i, ((f, duty), g) in enumerate(d.groupby(["frequency_hz", "duty_cycle"])):
        g = g.sort_values("dt_s")
        ref = g.loc[np.isclose(g["dt_s"], ref_dt, rtol=1e-9, atol=0.0), "speed_mm_s"].iloc[0]
        g = g[~np.isclose(g["dt_s"], ref_dt, rtol=1e-9, atol=0.0)]
        err = np.maximum(np.abs(g["speed_mm_s"].to_numpy() - ref), 1e-4)
        is_s = (float(f), float(duty)) in sens
        ax.loglog(g["dt_s"] * 1e6, err, ":o" if is_s else "-o", ms=4, color=f"C{i % 10}",
                  label=f"{f:g} Hz, D = {duty:g}" + (" (sensitive)" if is_s else ""))
    dts = np.array(sorted(d["dt_s"].unique()))[1:] * 1e6
    ax.loglog(dts, 0.02 * dts / dts[0], "k--", lw=1.0, label="slope 1 (first order)")
    ax.loglog(dts, 0.01 * (dts / dts[0]) ** 2, "k-.", lw=0.8, label="slope 2 (second order)")
    ax.set_xticks(dts)
    ax.xaxis.set_major_formatter(ScalarFormatter())
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.set_xlabel("Time step dt (us)")
    ax.set_ylabel(f"|speed - speed at dt = {ref_dt * 1e6:g} us| (mm/s)")
    ax.legend(fontsize="x-small", ncol=2)
    return ax


def plot_speed_histogram(speeds, ax=None, slow_mm_s=2.0, fast_mm_s=5.0, bins=None):
    """Histogram of (best) speeds with the slow / fast class thresholds shaded."""
    ax = _axes(ax)
    s = np.asarray(speeds, float)
    if bins is None:
        bins = np.arange(np.floor(min(s.min(), 0.0)), np.ceil(s.max()) + 0.5, 0.5)
    lo, hi = bins[0], bins[-1]
    ax.axvspan(lo, slow_mm_s, color="C3", alpha=0.12, label=f"slow < {slow_mm_s:g} mm/s: {np.mean(s < slow_mm_s):.0%}")
    ax.axvspan(fast_mm_s, hi, color="C2", alpha=0.12, label=f"fast > {fast_mm_s:g} mm/s: {np.mean(s > fast_mm_s):.0%}")
    ax.hist(s, bins=bins, color="0.35", edgecolor="w")
    ax.axvline(s.mean(), color="k", ls="--", lw=1.0, label=f"mean {s.mean():.2f} mm/s")
    ax.set_xlim(lo, hi)
    ax.set_xlabel("Best speed on the grid (mm/s)")
    ax.set_ylabel("Number of robots")
    ax.legend(fontsize="small")
    return ax


# ============================================================================ notebooks 01-02
# (speed landscape, phase plots, sensing-feature scan)

__all__ += [
    "plot_speed_landscape",
    "plot_phase_plot",
    "plot_feature_heatmap",
]


def _mark_modes(ax, f_v=None, f_h=None, color="w"):
    for fn, name, ls in ((f_v, "f_V", "--"), (f_h, "f_H", ":")):
        if fn is not None:
            ax.axvline(fn, color=color, lw=1.2, ls=ls, label=f"{name} = {fn:.0f} Hz")


def plot_speed_landscape(landscape, ax=None, robot=0, f_v=None, f_h=None, vmax=None, cmap="viridis",
                         colorbar=True, mark_best=True):
    """Heat map of one robot's speed over the (frequency x duty cycle) grid of a
    :func:`hexlib.landscape.speed_landscape` table, with the leg modes and the grid optimum marked.
    Returns (ax, image)."""
    ax = _axes(ax)
    sub = landscape[landscape["robot"] == robot]
    if sub.empty:
        raise ValueError(f"robot {robot} not in the landscape")
    piv = sub.pivot(index="duty_cycle", columns="frequency_hz", values="speed_mm_s")
    f = piv.columns.to_numpy(float)
    d = piv.index.to_numpy(float)

    def edges(c):
        mid = (c[1:] + c[:-1]) / 2
        return np.r_[c[0] - (mid[0] - c[0]), mid, c[-1] + (c[-1] - mid[-1])]

    im = ax.pcolormesh(edges(f), edges(d), piv.to_numpy(), cmap=cmap, vmin=min(0.0, float(np.nanmin(piv))),
                       vmax=vmax, shading="flat")
    _mark_modes(ax, f_v, f_h)
    if mark_best:
        b = sub.loc[sub["speed_mm_s"].idxmax()]
        ax.plot(b.frequency_hz, b.duty_cycle, "r*", ms=13, mec="w",
                label=f"grid optimum {b.speed_mm_s:.1f} mm/s ({b.frequency_hz:.0f} Hz, D = {b.duty_cycle:.2f})")
    ax.set_xlim(edges(f)[0], edges(f)[-1])
    ax.set_xlabel("Drive frequency f (Hz)")
    ax.set_ylabel("Duty cycle D (-)")
    if colorbar:
        ax.figure.colorbar(im, ax=ax, label=_SPEED_LABEL)
    ax.legend(fontsize="x-small", loc="upper left", framealpha=0.8)
    return ax, im


def plot_phase_plot(samples, ax=None, legs=range(6), value="z_um", max_cycles=None, alpha=0.15, lw=0.5):
    """Phase plot (Fig. 6 style): foot displacement vs drive phase, every measured cycle overlaid,
    one colour per leg, from a :func:`hexlib.book.tables.foot_phase_samples` table."""
    ax = _axes(ax)
    for leg in legs:
        g = samples[samples["leg"] == leg]
        if g.empty:
            continue
        cycles = np.unique(g["cycle"].to_numpy())
        if max_cycles is not None:
            cycles = cycles[-int(max_cycles):]
            g = g[g["cycle"].isin(cycles)]
        ph = g["phase_deg"].to_numpy()
        y = g[value].to_numpy()
        # break the line where the phase wraps (new cycle)
        br = np.flatnonzero(np.diff(ph) < 0) + 1
        ph = np.insert(ph, br, np.nan)
        y = np.insert(y, br, np.nan)
        ax.plot(ph, y, color=f"C{leg}", lw=lw, alpha=alpha)
        ax.plot([], [], color=f"C{leg}", lw=2, label=str(g["leg_name"].iloc[0]))
    ax.set_xlim(0, 360)
    ax.set_xticks(range(0, 361, 60))
    ax.set_xlabel("Drive phase of tripod A (deg)")
    ax.set_ylabel("Foot z rel. to body (um)" if value == "z_um" else value)
    ax.legend(fontsize="x-small", ncol=3, title="leg", title_fontsize="x-small")
    return ax


def plot_feature_heatmap(scan, ax=None, measure="z", value="abs_rho", leg_names=None, best=None):
    """|Spearman rho| (or ``value``) of every (leg, phase) candidate of one measure of a
    :func:`hexlib.sensing.feature_scan` table; ``best``: (leg, phase_deg) to mark."""
    ax = _axes(ax)
    sub = scan[scan["measure"] == measure]
    piv = sub.pivot(index="leg", columns="phase_deg", values=value).sort_index()
    ph = piv.columns.to_numpy(float)
    step = ph[1] - ph[0] if ph.size > 1 else 360.0
    im = ax.pcolormesh(np.r_[ph - step / 2, ph[-1] + step / 2], np.arange(piv.shape[0] + 1) - 0.5,
                       piv.to_numpy(), cmap="magma", vmin=0.0, shading="flat")
    names = leg_names or sub.drop_duplicates("leg").set_index("leg")["leg_name"].reindex(piv.index).tolist()
    ax.set_yticks(range(piv.shape[0]))
    ax.set_yticklabels(names)
    if best is not None:
        ax.plot(best[1], best[0], "c*", ms=14, mec="k", label=f"selected: {names[best[0]]} at {best[1]:g} deg")
        ax.legend(fontsize="small", loc="upper right")
    ax.set_xlabel("Drive phase (deg)")
    ax.set_ylabel("Leg")
    ax.figure.colorbar(im, ax=ax, label=f"|Spearman rho| with speed ({measure})" if value == "abs_rho" else value)
    return ax


def plot_bands(band, ax=None, labels=None, value="mean", lo="lo", hi="hi", by="label", x="iteration",
               names=None, alpha=0.2):
    """Mean over seeds with its confidence band, one line per ``by`` value (from :func:`hexlib.comparisons.bands`)."""
    ax = _axes(ax)
    labels = list(dict.fromkeys(band[by])) if labels is None else list(labels)
    for i, lab in enumerate(labels):
        b = band[band[by] == lab].sort_values(x)
        if b.empty:
            raise ValueError(f"{by}={lab!r} is not in the band table")
        name = (names or {}).get(lab, lab)
        line, = ax.plot(b[x], b[value], color=f"C{i % 10}", label=name)
        ax.fill_between(b[x], b[lo], b[hi], color=line.get_color(), alpha=alpha, lw=0)
    ax.set_xlabel(x.replace("_", " "))
    ax.legend(fontsize="small")
    return ax


def plot_paired_differences(paired, ax=None, label_col=None, names=None, xlabel="paired difference", title=None):
    """The forest plot of a :func:`hexlib.comparisons.paired_differences` table: one row per pair (the
    table's first row on top), the mean difference with its interval, green when the interval lies above
    0, red when below, grey when it holds 0. Rows are labelled ``b  -  a`` (or by ``label_col``, renamed
    through ``names``); without ``ax`` a figure sized to the rows is made."""
    import matplotlib.pyplot as plt

    own = ax is None
    if own:
        _, ax = plt.subplots(figsize=(7.5, 0.38 * len(paired) + 1.2))
    d = paired.iloc[::-1].reset_index(drop=True)
    y = np.arange(len(d))
    for yi, r in zip(y, d.itertuples()):
        colour = "tab:green" if r.ci_lo > 0 else ("tab:red" if r.ci_hi < 0 else "0.4")
        ax.errorbar([r.mean_diff], [yi], xerr=[[r.mean_diff - r.ci_lo], [r.ci_hi - r.mean_diff]], fmt="o",
                    color=colour, capsize=3)
    ax.axvline(0.0, color="k", lw=0.8)
    text = [f"{b}  -  {a}" for a, b in zip(d["a"], d["b"])] if label_col is None else list(d[label_col])
    ax.set_yticks(y, [(names or {}).get(v, v) for v in text], fontsize=8)
    ax.set_xlabel(xlabel)
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(axis="x", alpha=0.3)
    if own:
        ax.figure.tight_layout()
    return ax


# ---------------------------------------------------------------------------- figures of single notebooks
__all__ += ["plot_bands", "plot_paired_differences", "plot_atlas_fidelity", "plot_sensitivity_maps", "plot_run_trajectories",
            "plot_sa_vs_pso", "plot_window_comparison"]


def plot_atlas_fidelity(fid, ax=None):
    """Atlas (bilinear) vs simulated speed at off-grid trials, a :func:`hexlib.atlas.fidelity_check` table."""
    import matplotlib.pyplot as plt

    if ax is None:
        _, ax = plt.subplots(figsize=(4.5, 4.5))
    v_sim, v_atl = fid["simulated_mm_s"].to_numpy(), fid["atlas_mm_s"].to_numpy()
    ax.scatter(v_sim, v_atl, s=14)
    lim = [min(v_sim.min(), v_atl.min()), max(v_sim.max(), v_atl.max())]
    ax.plot(lim, lim, "k--", lw=0.8)
    ax.set_xlabel("simulated speed (mm/s)")
    ax.set_ylabel("atlas (bilinear) speed (mm/s)")
    ax.set_title("off-grid trials: atlas vs simulator", fontsize="medium")
    return ax


def _grid_image(ax, values, xticklabels, yticklabels, xlabel, ylabel, title, vmin=None, vmax=None):
    """A parameter grid as an image, one tick per grid value."""
    im = ax.imshow(values, origin="lower", cmap="viridis", vmin=vmin, vmax=vmax, aspect="auto")
    ax.set_xticks(range(len(xticklabels)))
    ax.set_xticklabels(xticklabels)
    ax.set_yticks(range(len(yticklabels)))
    ax.set_yticklabels(yticklabels)
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize="medium")
    return im


def plot_sensitivity_maps(cpso_grid, pso_grid, w_group, max_group, w_inertia, w_swarm, w_self):
    """CPSO (w_group x max_group) and PSO (w_swarm x w_self, one panel per w_inertia) maps of the final
    deployed / oracle ratio, with every cell's value; returns the figure."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 1 + len(w_inertia), figsize=(18, 4))
    cg = cpso_grid.to_numpy()
    im = _grid_image(axes[0], cg, [f"{w:g}" for w in w_group], max_group, "w_group", "max_group",
                     "CPSO: final deployed / oracle")
    fig.colorbar(im, ax=axes[0], label="deployed / oracle")
    mid = np.nanmean([np.nanmin(cg), np.nanmax(cg)])
    for (i, j), v in np.ndenumerate(cg):  # dark text on the light (yellow) end of viridis
        axes[0].text(j, i, f"{v:.3f}", ha="center", va="center", color="k" if v > mid else "w", fontsize="small")
    vmin, vmax = pso_grid["mean"].min(), pso_grid["mean"].max()
    for k, c in enumerate(w_inertia):
        m = pso_grid[pso_grid["w_inertia"] == c].pivot(index="w_self", columns="w_swarm", values="mean")
        ax = axes[k + 1]
        imp = _grid_image(ax, m.to_numpy(), [f"{w:g}" for w in w_swarm], [f"{w:g}" for w in w_self], "w_swarm",
                          "w_self", f"PSO, w_inertia = {c:g}", vmin=vmin, vmax=vmax)
        for (i, j), v in np.ndenumerate(m.to_numpy()):
            ax.text(j, i, f"{v:.3f}", ha="center", va="center", color="k" if v > (vmin + vmax) / 2 else "w",
                    fontsize="small")
    fig.colorbar(imp, ax=axes[1:], label="deployed / oracle (PSO panels)")
    return fig


def plot_run_trajectories(res, grid_best, params, title):
    """Speed per robot of one run with each robot's grid best marked at the right edge, plus one panel
    per searched parameter (its tried values); returns the figure."""
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 1 + len(params), figsize=(5.2 * (1 + len(params)), 4.2))
    ax = axes[0]
    plot_speed_trajectories(res, ax=ax)
    for r in range(res.n_robots):  # each robot's grid best as a triangle at the right edge
        ax.plot(res.n_iterations - 0.4, grid_best.loc[r, "best_speed_mm_s"], "<", color=f"C{r}", ms=7,
                label="grid best (right edge)" if r == 0 else None)
    ax.legend(fontsize="x-small", ncol=2)
    ax.set_title("(a) speed per robot")
    units = {"frequency_hz": "Frequency (Hz)", "duty_cycle": "Duty cycle (-)"}
    for ax, p in zip(axes[1:], params):
        plot_speed_trajectories(res, ax=ax, column=p)
        ax.set_ylabel(units[p])
        ax.set_title(f"({'bc'[params.index(p)]}) tried {units[p].split(' (')[0].lower()}")
        ax.get_legend().remove()
    fig.suptitle(title)
    fig.tight_layout()
    return fig


def plot_sa_vs_pso(sa, pso, land, robot, start, pso_mean, grid_best, grid_label):
    """Fig. 9 of one robot: (a) its SA trace against its PSO trace and the PSO swarm mean, with the grid
    best; (b) its speed on the grid with both search paths. Returns the figure."""
    import matplotlib.pyplot as plt

    hs = sa.history[sa.history["robot"] == robot].sort_values("iteration")
    hp_ = pso.history[pso.history["robot"] == robot].sort_values("iteration")
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(14, 5), gridspec_kw={"width_ratios": [1.25, 1]})
    plot_annealing_trace(sa, ax=ax0, robot=robot, pso_result=pso, pso_robot=robot)
    ax0.plot(hs["iteration"], hs["best_speed_mm_s"].to_numpy(), ":", color="C1", lw=2, label="SA best so far")
    ax0.plot(hp_["iteration"], hp_["best_speed_mm_s"].to_numpy(), ":", color="C0", lw=2,
             label=f"PSO robot {robot} personal best")
    ax0.plot(np.arange(len(pso_mean)), pso_mean, "-.", color="C2", lw=1.2, label=f"PSO swarm mean ({pso.n_robots} robots)")
    ax0.axhline(grid_best.best_speed_mm_s, color="k", lw=0.8, ls="--", label=f"grid best {grid_best.best_speed_mm_s:.2f} mm/s")
    ax0.set_xlabel("Trial of the robot (SA step / PSO iteration)")
    ax0.legend(fontsize="x-small", loc="best")
    ax0.set_title(f"(a) robot {robot}: SA alone vs PSO in a swarm of {pso.n_robots}")
    piv = land.pivot(index="duty_cycle", columns="frequency_hz", values="speed_mm_s")
    mesh = ax1.pcolormesh(piv.columns, piv.index, piv.to_numpy(), shading="nearest", cmap="viridis")
    fig.colorbar(mesh, ax=ax1, label="Speed (mm/s)")
    ax1.plot(hs["current_frequency_hz"], hs["current_duty_cycle"], "-o", color="C1", ms=3, lw=1.2, label="SA state")
    ax1.plot(hp_["frequency_hz"], hp_["duty_cycle"], "-s", color="w", mec="C0", ms=4, lw=1.0, label=f"PSO robot {robot} tried")
    ax1.plot(*start, "k*", ms=12, label="common start")
    ax1.plot(grid_best.best_frequency_hz, grid_best.best_duty_cycle, "rX", ms=10, label="grid best")
    ax1.set_xlabel("Frequency (Hz)")
    ax1.set_ylabel("Duty cycle (-)")
    ax1.set_title(f"(b) the robot's speed on the {grid_label} grid, and both paths")
    ax1.legend(fontsize="x-small", loc="best")
    fig.tight_layout()
    return fig


def plot_window_comparison(win):
    """Adaptive vs full measurement window: (a) the two speeds of every trial, (b) their differences.
    ``win``: a :func:`hexlib.book.model_analysis.window_comparison` table. Returns the figure."""
    import matplotlib.pyplot as plt

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(12, 4.6))
    lim = [min(0.0, win["full_mm_s"].min()), 1.05 * max(win["full_mm_s"].max(), win["adaptive_mm_s"].max())]
    ax0.plot(lim, lim, "--", color="0.5", lw=0.8, label="equal")
    ax0.scatter(win["full_mm_s"], win["adaptive_mm_s"], s=12, c=win["robot"], cmap="tab10", vmin=0, vmax=9)
    ax0.set_xlabel("full window (0.5 s) speed (mm/s)")
    ax0.set_ylabel("adaptive window speed (mm/s)")
    ax0.set_title("(a) every trial of the grids, coloured by robot", fontsize="medium")
    ax0.legend(fontsize="small", loc="upper left")
    d = win["difference_mm_s"].to_numpy()
    ax1.hist(d, bins=40, color="0.4", edgecolor="w")
    ax1.axvspan(-0.05, 0.05, color="C2", alpha=0.15, label="within 0.05 mm/s")
    ax1.set_xlabel("adaptive - full (mm/s)")
    ax1.set_ylabel("trials")
    ax1.set_title("(b) differences", fontsize="medium")
    ax1.legend(fontsize="small")
    fig.tight_layout()
    return fig


__all__ += ["plot_ensemble_coverage"]


def plot_ensemble_coverage(nodes, summary):
    """Trial uncertainty (notebook 00 i): (a) member SD of every node against its speed, by node kind;
    (b) member coverage and cost of every candidate ensemble rule. Returns the figure."""
    import matplotlib.pyplot as plt

    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(12, 4.6))
    for (kind, g), marker in zip(nodes.groupby("node"), ("o", "^")):
        ax0.scatter(g["atlas_mm_s"], np.maximum(g["member_sd_mm_s"], 1e-6), s=12, marker=marker, alpha=0.7,
                    label=f"{kind} ({len(g)})")
    ax0.axhline(0.01, color="0.4", ls="--", lw=0.8, label="0.01 mm/s floor of the rule")
    ax0.set_yscale("log")
    lo, hi = np.percentile(nodes["atlas_mm_s"], [1, 99])
    pad = 0.05 * (hi - lo)
    ax0.set_xlim(lo - pad, hi + pad)
    n_out = int(((nodes["atlas_mm_s"] < lo - pad) | (nodes["atlas_mm_s"] > hi + pad)).sum())
    ax0.set_xlabel("committed atlas speed (mm/s)" + (f"; {n_out} nodes beyond the axis" if n_out else ""))
    ax0.set_ylabel("member SD of one trial (mm/s)")
    ax0.set_title("(a) spread of one trial over drive-phase members", fontsize="medium")
    ax0.legend(fontsize="small")
    allrows = summary[summary["nodes"] == "all"]
    x = np.arange(len(allrows))
    ax1.bar(x - 0.2, allrows["member_coverage"], 0.4, label="member coverage (target 0.95)", color="C0")
    ax1.bar(x + 0.2, 1 - allrows["rule_false_alarm"], 0.4, label="1 - rule false alarm", color="C2")
    ax1.axhline(0.90, color="C0", ls=":", lw=1, label="registered minimum coverage 0.90")
    ax1.set_xticks(x, [f"{c}\n{m:.1f} members/trial" for c, m in zip(allrows["candidate"], allrows["members_per_trial"])],
                   fontsize="small")
    ax1.set_ylim(0.5, 1.02)
    ax1.set_title("(b) candidate adaptive ensembles, all nodes", fontsize="medium")
    ax1.legend(fontsize="small", loc="lower right")
    fig.tight_layout()
    return fig
