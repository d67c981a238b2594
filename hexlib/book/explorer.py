"""Interactive landscape explorer for the landscape notebook (notebook layer).

Pick a robot, a frequency and a duty cycle: the figure shows the robot's tabulated landscape with the
chosen setting marked, the vertical foot trajectory of its six legs over the last drive cycles at that
setting, and the simulated speed. With ipywidgets and a live front end the three choices are widgets;
run headlessly (``HEXLIB_HEADLESS=1``, set by make for papermill and nbval, or without ipywidgets) the
same figure is drawn once, statically, for the default choice.
"""

from __future__ import annotations

import os

__all__ = ["draw_explorer", "landscape_explorer", "interactive_available"]

#: a short timeline keeps one redraw under a second
EXPLORER_SETTINGS = dict(transient_s=0.1, window_s=0.1)


def interactive_available() -> bool:
    """True when widgets can be shown: ipywidgets importable and not a headless run."""
    if os.environ.get("HEXLIB_HEADLESS", "") == "1":
        return False
    try:
        import ipywidgets  # noqa: F401
    except ImportError:
        return False
    return True


def draw_explorer(robots, landscape, labels, robot: int = 0, frequency_hz: float = 800.0, duty_cycle: float = 0.5,
                  n_cycles: int = 4):
    """Draw the explorer figure for one choice; returns the figure."""
    import matplotlib.pyplot as plt

    from .. import simulate
    from .plotting import plot_speed_landscape

    if not 0 <= int(robot) < len(robots):
        raise ValueError(f"robot={robot!r}: valid range is 0..{len(robots) - 1}")
    fig, (ax0, ax1) = plt.subplots(1, 2, figsize=(13, 4.2), gridspec_kw={"width_ratios": [1.2, 1]})
    plot_speed_landscape(landscape, ax=ax0, robot=int(robot))
    ax0.plot([frequency_hz], [duty_cycle], "o", ms=12, mfc="none", mec="r", mew=2, label="chosen setting")
    ax0.legend(loc="upper left", fontsize="small")
    ax0.set_title(f"{labels[int(robot)]}: speed landscape", fontsize="medium")
    traj = simulate(robots[int(robot)], float(frequency_hz), float(duty_cycle), record_dt_s=2e-5, **EXPLORER_SETTINGS)
    keep = traj.time_s >= traj.time_s[-1] - n_cycles / float(frequency_hz)
    t_ms = (traj.time_s[keep] - traj.time_s[keep][0]) * 1e3
    for i, leg in enumerate(traj.legs):
        z = traj.foot_body[keep, i, 2]
        ax1.plot(t_ms, (z - z.mean()) * 1e6, lw=1, label=leg)
    ax1.set_xlabel(f"time over the last {n_cycles} drive cycles (ms)")
    ax1.set_ylabel("foot height rel. to the body, minus its mean (um)")
    ax1.set_title(f"{frequency_hz:.0f} Hz, D = {duty_cycle:.2f}: speed {traj.speed_mm_s:.2f} mm/s "
                  "(0.1 s window)", fontsize="medium")
    ax1.legend(ncol=3, fontsize="x-small", loc="upper right")
    fig.tight_layout()
    return fig


def landscape_explorer(robots, landscape, labels, robot: int = 0, frequency_hz: float = 800.0, duty_cycle: float = 0.5):
    """Widgets (robot, frequency, duty cycle) when interactive; else draws one static figure for the
    defaults (shown by the inline backend) and returns None."""
    if not interactive_available():
        draw_explorer(robots, landscape, labels, robot, frequency_hz, duty_cycle)
        return None
    import ipywidgets as w
    import matplotlib.pyplot as plt

    def show(robot, frequency_hz, duty_cycle):
        draw_explorer(robots, landscape, labels, robot, frequency_hz, duty_cycle)
        plt.show()

    return w.interactive(
        show,
        robot=w.Dropdown(options=[(lab, k) for k, lab in enumerate(labels)], value=int(robot), description="robot"),
        frequency_hz=w.FloatSlider(value=float(frequency_hz), min=50.0, max=1000.0, step=5.0, description="f (Hz)",
                                   continuous_update=False),
        duty_cycle=w.FloatSlider(value=float(duty_cycle), min=0.1, max=0.9, step=0.01, description="D",
                                 continuous_update=False),
    )
