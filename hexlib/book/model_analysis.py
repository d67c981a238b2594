"""Analyses of the dynamic model notebook (00): leg modal data, mode shapes, free-leg response, sweeps.

Everything here is derived from a :class:`hexlib.params.Robot` with the same recipe as
:mod:`hexlib.model.assemble` (composite section -> cantilever with tip mass), so the numbers agree
with what the integrators use.  Functions:

* :func:`leg_mode_table` - modal data (f, M, K, C, G, B, Gamma, static deflection) of one leg, with
  the second bending mode of each plane for reference (it is not part of the simulated model);
* :func:`mode_shapes` - tip-normalised bending mode shapes of one leg on a grid of xi = x / L;
* :func:`free_leg_response` - analytic steady-state response of a lifted leg to a 1 V sine;
* :func:`resonance_peaks` - peak frequency, amplification and half-power Q of each kept leg mode;
* :func:`foot_excursion` - one foot's motion relative to the body from a recorded trajectory;
* :func:`dominant_frequency` - strongest spectral line of a uniformly sampled signal;
* :func:`speed_sweep` - full factorial (robot x frequency x duty) walking-speed table in one batch;
* :func:`time_step_study` - speed of a few gait points vs time step and settle time;
* :func:`time_step_summary` - per gait point: observed order, discretisation error, settle spread;
* :func:`best_gait` - the fastest grid point of every robot of a :func:`speed_sweep` table.

Units are SI unless a column name says otherwise (``_mm_s``, ``_um_per_v``, ``_deg``, ``_g``).
"""

from __future__ import annotations

import math
from itertools import product

import numpy as np
import pandas as pd

from .._validation import grid_axis
from ..landscape import best_per_robot, speed_landscape
from ..model import beam
from ..model.assemble import FREQ_MAX_HZ, FREQ_MIN_HZ, leg_geometry, leg_modes
from ..model.sim import DUTY_MAX, DUTY_MIN, SimSettings, Trajectory, walking_speed
from ..params import LEG_NAMES, N_LEGS, TRIPOD, Robot

__all__ = [
    "swarm_best_lines",
    "window_lines",
    "window_comparison",
    "leg_mode_table",
    "mode_shapes",
    "free_leg_response",
    "resonance_peaks",
    "foot_excursion",
    "dominant_frequency",
    "speed_sweep",
    "time_step_study",
    "time_step_summary",
    "best_gait",
]


# ----------------------------------------------------------------------------- validation helpers
def _check_robot(robot) -> Robot:
    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be a hexlib Robot, got {type(robot).__name__}")
    return robot


def _check_leg(leg) -> int:
    if isinstance(leg, bool) or not isinstance(leg, (int, np.integer)) or not 0 <= leg < N_LEGS:
        raise ValueError(f"leg={leg!r} is invalid: valid range is 0..{N_LEGS - 1} ({', '.join(LEG_NAMES)})")
    return int(leg)


def _close(a, b):
    """Relative equality of time steps / durations (no absolute tolerance: they are ~1e-6 s)."""
    return np.isclose(a, b, rtol=1e-9, atol=0.0)


def _leg_beam(robot: Robot, leg: int):
    """(EI_V, EI_H, m', L, m_tip, bonded length) of one leg, fabrication scatter included (SI)."""
    sec = beam.composite_section(robot.leg, robot.piezo)
    ei = float(robot.variation.ei_scale[leg])
    tip = robot.leg.foot_mass_kg * float(robot.variation.foot_mass_scale[leg])
    return (sec.ei_vertical_n_m2 * ei, sec.ei_horizontal_n_m2 * ei, sec.mass_per_length_kg_m,
            robot.leg.length_m, tip, robot.leg.bonded_length_m)


# ----------------------------------------------------------------------------- modal data and shapes
def leg_mode_table(robot: Robot, leg: int = 0, n_modes: int = 2) -> pd.DataFrame:
    """Modal data of the first ``n_modes`` bending modes per plane of one leg (tip-normalised).

    Rows ``V1, H1, V2, H2, ...`` (V = vertical plane, H = horizontal plane; only V1 and H1 are in the
    simulated model, the others are ``kept = False``).  Columns: ``frequency_hz``, ``lam`` (-),
    ``modal_mass_g``, ``stiffness_n_m``, ``damping_n_s_m`` (C = 2 zeta omega M), ``piezo_input_per_m``
    (B, 1/m), ``participation_g`` (Gamma), ``gain_n_per_v`` (G = m_p B s_k, N/V with s_V = cos beta,
    s_H = sin beta), ``static_um_per_v`` (G / K, foot deflection per volt in um/V) and ``kept``.
    Damping of the dropped modes uses the same ratio zeta (for reference only).
    """
    robot = _check_robot(robot)
    leg = _check_leg(leg)
    if isinstance(n_modes, bool) or not isinstance(n_modes, (int, np.integer)) or not 1 <= n_modes <= 4:
        raise ValueError(f"n_modes={n_modes!r} is invalid: valid range is 1..4 (modes per bending plane)")
    ei_v, ei_h, mpl, L, tip, x2 = _leg_beam(robot, leg)
    beta = robot.leg.beta_rad + robot.variation.beta_offset_rad[leg]
    zeta = robot.leg.damping_ratio * robot.variation.damping_scale[leg]
    mp = robot.piezo.blocked_moment_per_volt * robot.variation.gain_scale[leg]
    rows = []
    for n in range(1, n_modes + 1):
        for plane, ei, s in (("V", ei_v, math.cos(beta)), ("H", ei_h, math.sin(beta))):
            md = beam.modal_data(ei, mpl, L, tip, 0.0, x2, mode=n)
            gain = mp * md.piezo_input_per_m * s
            rows.append({
                "mode": f"{plane}{n}",
                "frequency_hz": md.frequency_hz,
                "lam": md.lam,
                "modal_mass_g": md.modal_mass_kg * 1e3,
                "stiffness_n_m": md.modal_stiffness_n_m,
                "damping_n_s_m": 2.0 * zeta * md.omega_rad_s * md.modal_mass_kg,
                "piezo_input_per_m": md.piezo_input_per_m,
                "participation_g": md.participation_kg * 1e3,
                "gain_n_per_v": gain,
                "static_um_per_v": gain / md.modal_stiffness_n_m * 1e6,
                "kept": n == 1,
            })
    return pd.DataFrame(rows).set_index("mode")


def mode_shapes(robot: Robot, n_points: int = 101, leg: int = 0) -> pd.DataFrame:
    """Tip-normalised bending mode shapes of one leg (default leg 0 = L1) on ``n_points`` values of xi.

    Columns: ``xi`` = x / L (-, 0 at the clamped root, 1 at the foot), ``x_mm`` (position along the
    leg), ``phi_V1``, ``phi_H1`` (the two simulated modes) and ``phi_V2``, ``phi_H2`` (second bending
    mode of each plane, dropped from the model; shown for reference).  All shapes equal 1 at the foot.
    Both planes share the tip-mass ratio mu = m_tip / (m' L), so their normalised shapes coincide;
    the planes differ in frequency (EI) and in the direction the foot moves.
    """
    robot = _check_robot(robot)
    leg = _check_leg(leg)
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) or not 2 <= n_points <= 100_000:
        raise ValueError(f"n_points={n_points!r} is invalid: valid range is 2..100000")
    _, _, mpl, L, tip, _ = _leg_beam(robot, leg)
    lam = beam.eigenvalues(tip / (mpl * L), 2)
    xi = np.linspace(0.0, 1.0, int(n_points))
    phi1 = beam.mode_shape(lam[0], xi)
    phi2 = beam.mode_shape(lam[1], xi)
    # shapes depend on mu only, not on EI: the same arrays for both planes (copied, not aliased)
    return pd.DataFrame({"xi": xi, "x_mm": xi * L * 1e3, "phi_V1": phi1, "phi_H1": phi1.copy(),
                         "phi_V2": phi2, "phi_H2": phi2.copy()})


# ----------------------------------------------------------------------------- free-leg response
def free_leg_response(robot: Robot, frequency_hz, leg: int = 0) -> pd.DataFrame:
    """Steady-state response of a lifted leg (no contact, body fixed) to a 1 V-amplitude sine.

    Each kept mode is a damped oscillator driven by its piezo gain G_k (N/V):
    q_k = G_k / (K_k - M_k w^2 + i C_k w) in m/V (w = 2 pi f), using the modal data of
    :func:`hexlib.model.assemble.leg_modes` for leg ``leg`` (fabrication scatter included).  The foot
    displacement in body axes is q_V d_V + q_H d_H with d_V = (sin alpha, 0, cos alpha) and
    d_H = (cos alpha, 0, -sin alpha).

    Returns a DataFrame with ``frequency_hz``, amplitudes ``qv_m_per_v``, ``qh_m_per_v``,
    ``foot_x_m_per_v``, ``foot_z_m_per_v`` (m/V) and phases ``*_phase_deg`` (deg, relative to the
    voltage; negative = lagging).  Gravity and the static sag are not included (linear response).
    """
    robot = _check_robot(robot)
    leg = _check_leg(leg)
    f = grid_axis("frequency_hz", frequency_hz, 0.0, math.inf)
    m = leg_modes(robot)
    w = 2.0 * np.pi * f
    qv = m.gain_v_n_per_v[leg] / (m.stiff_v_n_m[leg] - m.mass_v_kg[leg] * w**2 + 1j * m.damp_v_n_s_m[leg] * w)
    qh = m.gain_h_n_per_v[leg] / (m.stiff_h_n_m[leg] - m.mass_h_kg[leg] * w**2 + 1j * m.damp_h_n_s_m[leg] * w)
    a = m.alpha_rad[leg]
    fx = qv * np.sin(a) + qh * np.cos(a)
    fz = qv * np.cos(a) - qh * np.sin(a)
    out = {"frequency_hz": f}
    for name, z in (("qv", qv), ("qh", qh), ("foot_x", fx), ("foot_z", fz)):
        out[f"{name}_m_per_v"] = np.abs(z)
    for name, z in (("qv", qv), ("qh", qh), ("foot_x", fx), ("foot_z", fz)):
        out[f"{name}_phase_deg"] = np.degrees(np.angle(z))
    return pd.DataFrame(out)


def resonance_peaks(robot: Robot, leg: int = 0, n_points: int = 20001) -> pd.DataFrame:
    """Resonance of each kept mode of a lifted leg, read off :func:`free_leg_response`.

    For mode V (column ``qv``) and H (``qh``): ``natural_hz`` (undamped f_n), ``peak_hz`` (frequency
    of the largest modal amplitude, f_n sqrt(1 - 2 zeta^2)), ``amplification`` = |q(peak)| / |q(0)|
    (-), ``q_half_power`` = f_peak / (half-power bandwidth) (-), and ``q_theory`` = 1 / (2 zeta).
    The response is evaluated on ``n_points`` log-spaced frequencies within +/-40 % of f_n.
    """
    robot = _check_robot(robot)
    leg = _check_leg(leg)
    if isinstance(n_points, bool) or not isinstance(n_points, (int, np.integer)) or not 101 <= n_points <= 10**6:
        raise ValueError(f"n_points={n_points!r} is invalid: valid range is 101..1000000")
    m = leg_modes(robot)
    rows = []
    for name, col, fn, c, M in (("V", "qv_m_per_v", m.freq_v_hz[leg], m.damp_v_n_s_m[leg], m.mass_v_kg[leg]),
                                ("H", "qh_m_per_v", m.freq_h_hz[leg], m.damp_h_n_s_m[leg], m.mass_h_kg[leg])):
        zeta = c / (2.0 * M * 2.0 * np.pi * fn)
        f = np.geomspace(0.6 * fn, 1.4 * fn, int(n_points))
        amp = free_leg_response(robot, f, leg)[col].to_numpy()
        static = free_leg_response(robot, 1e-6, leg)[col].iloc[0]
        k = int(np.argmax(amp))
        above = np.flatnonzero(amp >= amp[k] / np.sqrt(2.0))
        bw = f[above[-1]] - f[above[0]]
        rows.append({"mode": name, "natural_hz": fn, "peak_hz": f[k], "peak_m_per_v": amp[k],
                     "static_m_per_v": static, "amplification": amp[k] / static,
                     "q_half_power": f[k] / bw, "q_theory": 1.0 / (2.0 * zeta)})
    return pd.DataFrame(rows).set_index("mode")


def foot_excursion(traj: Trajectory, robot: Robot, leg: int = 0, last_cycles: float | None = None) -> pd.DataFrame:
    """One foot's motion relative to the body, from a :func:`hexlib.simulate` trajectory.

    ``robot`` must be the robot that was simulated (its undeformed foot position is the origin);
    ``last_cycles``: keep only the last that many drive cycles (None = the whole run).  Columns:
    ``time_s``, ``x_um`` / ``z_um`` (foot position minus the undeformed foot position, body axes,
    um; includes the static sag), ``gap_um`` (foot height above the terrain, um; < 0 = penetration),
    ``normal_force_mn`` (world z contact force, mN), ``contact_mode`` (0 air, 1 stick, 2 slip),
    ``body_x_mm`` (CoM x, mm), ``voltage_v`` (step-averaged drive voltage of the leg's tripod, V)
    and ``drive_phase`` (phase of tripod A, 0..1, NaN before the drive starts).
    """
    if not isinstance(traj, Trajectory):
        raise ValueError(f"traj must be a hexlib Trajectory, got {type(traj).__name__}")
    robot = _check_robot(robot)
    leg = _check_leg(leg)
    foot0, _, _ = leg_geometry(robot)
    sel = slice(None)
    if last_cycles is not None:
        if not (np.isfinite(last_cycles) and last_cycles > 0):
            raise ValueError(f"last_cycles={last_cycles!r} is invalid: must be > 0 (or None)")
        t_start = traj.time_s[-1] - float(last_cycles) / traj.frequency_hz
        if t_start < traj.drive_start_s:
            raise ValueError(f"last_cycles={last_cycles!r} reaches back before the drive started")
        sel = traj.time_s >= t_start
    rel = (traj.foot_body[:, leg, :] - foot0[leg][None, :])[sel]
    return pd.DataFrame({
        "time_s": traj.time_s[sel],
        "x_um": rel[:, 0] * 1e6,
        "z_um": rel[:, 2] * 1e6,
        "gap_um": traj.gap[sel, leg] * 1e6,
        "normal_force_mn": traj.foot_force[sel, leg, 2] * 1e3,
        "contact_mode": traj.contact_mode[sel, leg].astype(int),
        "body_x_mm": traj.body[sel, 0] * 1e3,
        "voltage_v": traj.voltage[sel, TRIPOD[leg]],
        "drive_phase": traj.phase[sel],
    })


def dominant_frequency(time_s, values) -> float:
    """Frequency (Hz) of the largest Hann-windowed FFT line of a uniformly sampled signal (mean removed).

    ``time_s``: sample times (s), uniform spacing; ``values``: the signal (any unit), same length.
    The resolution is 1 / (duration) Hz.
    """
    t = grid_axis("time_s", time_s, -math.inf, math.inf)
    try:
        v = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("values must be a 1-d sequence of numbers") from None
    if v.shape != t.shape or t.size < 8:
        raise ValueError(f"values must have the shape of time_s (>= 8 samples), got {v.shape} vs {t.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError("values must be finite")
    dt = np.diff(t)
    if not (dt.min() > 0 and np.allclose(dt, dt.mean(), rtol=1e-6, atol=0)):
        raise ValueError("time_s must be uniformly spaced and increasing")
    spec = np.abs(np.fft.rfft((v - v.mean()) * np.hanning(v.size)))
    f = np.fft.rfftfreq(v.size, dt.mean())
    return float(f[1:][np.argmax(spec[1:])])


# ----------------------------------------------------------------------------- walking-speed sweeps
def speed_sweep(robots, frequency_hz, duty_cycle, *, settings: SimSettings | None = None,
                **settings_kwargs) -> pd.DataFrame:
    """Walking speed of every combination robot x frequency x duty cycle, in ONE simulator batch.

    ``robots``: a Robot or a sequence of them; ``frequency_hz`` (Hz) and ``duty_cycle`` (-, open
    interval (0, 1)): scalars or 1-d sequences forming a full factorial grid.  ``settings`` /
    keyword settings (``transient_s``, ``window_s``, ``dt_s``, ``settle_s``, ...) are passed to
    :func:`hexlib.walking_speed`.

    Returns a tidy DataFrame, one row per simulation, with columns ``robot`` (the robot's label),
    ``robot_index`` (position in ``robots``), ``frequency_hz``, ``duty_cycle``, ``speed_mm_s``
    (forward speed, mm/s), ``lateral_speed_mm_s``, ``contact_fraction`` (mean fraction of the six
    feet carrying a normal force during the measured window, -) and ``dt_s`` (time step used, s).
    Row order: robot-major, then frequency, then duty cycle.
    """
    tab = speed_landscape(robots, frequency_hz, duty_cycle, settings=settings,
                          details=("lateral_speed_mm_s", "contact_fraction", "dt_s"), **settings_kwargs)
    tab = tab.rename(columns={"robot": "robot_index", "label": "robot"})
    return tab[["robot", "robot_index", "frequency_hz", "duty_cycle", "speed_mm_s", "lateral_speed_mm_s",
                "contact_fraction", "dt_s"]]


def time_step_study(robot: Robot, points, dt_s=(2e-5, 1e-5, 5e-6, 2.5e-6), settle_s=(0.02,), *,
                    settings: SimSettings | None = None, **settings_kwargs) -> pd.DataFrame:
    """Speed of a few gait points vs the (fixed) time step and the settle time.

    ``points``: sequence of (frequency_hz, duty_cycle) pairs; ``dt_s``: time steps (s) in
    [1e-8, 1e-4]; ``settle_s``: settle durations (s) before the drive starts.  Every combination
    dt x settle is one :func:`hexlib.walking_speed` batch over all points (the time step is one
    value per batch).  A small change of ``settle_s`` only shifts the drive's start relative to the
    settling transient, so it separates sensitive (multi-stable / chaotic) gaits from
    discretisation error.

    Returns a tidy DataFrame with ``frequency_hz``, ``duty_cycle``, ``dt_s``, ``settle_s``,
    ``speed_mm_s`` and ``contact_fraction``.
    """
    robot = _check_robot(robot)
    try:
        pts = np.asarray(points, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("points must be a sequence of (frequency_hz, duty_cycle) pairs") from None
    if pts.ndim != 2 or pts.shape[1] != 2 or pts.shape[0] == 0:
        raise ValueError(f"points must be a non-empty sequence of (frequency_hz, duty_cycle) pairs, got shape {pts.shape}")
    f = grid_axis("points[:, 0] (frequency_hz)", pts[:, 0], FREQ_MIN_HZ, FREQ_MAX_HZ)
    d = grid_axis("points[:, 1] (duty_cycle)", pts[:, 1], DUTY_MIN, DUTY_MAX, lo_open=True, hi_open=True)
    dts = grid_axis("dt_s", dt_s, 1e-8, 1e-4)
    settles = grid_axis("settle_s", settle_s, 0.0, 10.0)
    frames = []
    for dt, st in product(dts, settles):
        det = walking_speed([robot] * f.size, f, d, settings=settings, return_details=True,
                            **(settings_kwargs | {"dt_s": float(dt), "settle_s": float(st)}))
        frames.append(pd.DataFrame({"frequency_hz": f, "duty_cycle": d, "dt_s": float(dt), "settle_s": float(st),
                                    "speed_mm_s": det.speed_mm_s, "contact_fraction": det.contact_fraction}))
    return pd.concat(frames, ignore_index=True)


def time_step_summary(study: pd.DataFrame, default_dt_s: float | None = None, settle_s: float | None = None,
                      rel_tol: float = 0.02) -> pd.DataFrame:
    """Condense a :func:`time_step_study` table into one row per gait point (frequency, duty).

    With speeds v(dt) at the base settle time ``settle_s`` (default: the smallest in the table) and
    the finest step dt_min (``default_dt_s``: the step whose error is reported, default
    ``SimSettings().dt_max_s``, the cap used by ``walking_speed``):

    * ``speed_dt_<dt in us>us``: v at every time step (mm/s);
    * ``observed_order``: log2(|v(4h) - v(2h)| / |v(2h) - v(h)|) with h = dt_min, if 2h and 4h are
      in the study (NaN otherwise) - about 1 for a first-order, 2 for a second-order scheme;
    * ``disc_error_mm_s``: |v(default_dt_s) - v(dt_min)| (discretisation error of the default step),
      ``disc_error_pct`` the same in % of |v(dt_min)|;
    * ``settle_spread_mm_s``: max - min of v over the settle times at dt_min (NaN if only one);
    * ``monotonic_in_dt``: v(dt) changes in one direction only as dt shrinks, ignoring reversals
      smaller than the tolerance tol = max(``rel_tol`` x |v(dt_min)|, 0.05 mm/s);
    * ``sensitive``: the settle spread exceeds tol, or v(dt) reverses direction by more than tol -
      i.e. a perturbation far below the discretisation level changes the gait (multi-stable or
      chaotic), so the dt scatter is not discretisation error.
    """
    if not isinstance(study, pd.DataFrame):
        raise ValueError(f"study must be a DataFrame from time_step_study, got {type(study).__name__}")
    need = {"frequency_hz", "duty_cycle", "dt_s", "settle_s", "speed_mm_s"}
    if not need <= set(study.columns):
        raise ValueError(f"study lacks columns {sorted(need - set(study.columns))} (expected a time_step_study table)")
    if not (np.isfinite(rel_tol) and rel_tol > 0):
        raise ValueError(f"rel_tol={rel_tol!r} is invalid: must be > 0")
    if default_dt_s is None:
        default_dt_s = SimSettings().dt_max_s
    elif not (np.isfinite(default_dt_s) and default_dt_s > 0):
        raise ValueError(f"default_dt_s={default_dt_s!r} is invalid: must be > 0 s (or None)")
    st = float(study["settle_s"].min()) if settle_s is None else float(settle_s)
    if not _close(study["settle_s"], st).any():
        raise ValueError(f"settle_s={settle_s!r} does not occur in the study")
    rows = []
    for (f, d), g in study.groupby(["frequency_hz", "duty_cycle"], sort=False):
        base = g[_close(g["settle_s"], st)].sort_values("dt_s")
        dts = base["dt_s"].to_numpy()
        v = base["speed_mm_s"].to_numpy()
        if dts.size == 0:
            raise ValueError(f"no run at settle_s={st} for frequency_hz={f}, duty_cycle={d}")
        row = {"frequency_hz": f, "duty_cycle": d}
        for dt, sp in zip(dts[::-1], v[::-1]):
            row[f"speed_dt_{dt * 1e6:g}us"] = sp
        order = np.nan
        i2 = np.flatnonzero(_close(dts, 2.0 * dts[0]))
        i4 = np.flatnonzero(_close(dts, 4.0 * dts[0]))
        if i2.size and i4.size:
            e1, e2 = abs(v[i4[0]] - v[i2[0]]), abs(v[i2[0]] - v[0])
            if e1 > 0 and e2 > 0:
                order = math.log2(e1 / e2)
        row["observed_order"] = order
        k = np.flatnonzero(_close(dts, default_dt_s))
        row["disc_error_mm_s"] = abs(v[k[0]] - v[0]) if k.size else np.nan
        row["disc_error_pct"] = 100.0 * row["disc_error_mm_s"] / abs(v[0]) if v[0] != 0 else np.nan
        fine = g[_close(g["dt_s"], dts[0])]["speed_mm_s"]
        spread = float(fine.max() - fine.min()) if fine.size > 1 else np.nan
        row["settle_spread_mm_s"] = spread
        tol = max(rel_tol * abs(v[0]), 0.05)
        steps = np.diff(v[::-1])  # coarse -> fine
        big = steps[np.abs(steps) > tol]
        monotonic = bool(np.all(big > 0) or np.all(big < 0))
        row["monotonic_in_dt"] = monotonic
        row["sensitive"] = bool((np.isfinite(spread) and spread > tol) or not monotonic)
        rows.append(row)
    return pd.DataFrame(rows)


def best_gait(sweep: pd.DataFrame, column: str = "speed_mm_s") -> pd.DataFrame:
    """The row of the largest ``column`` for every robot of a :func:`speed_sweep` table
    (:func:`hexlib.landscape.best_per_robot` by ``robot_index``; ties go to the first row)."""
    return best_per_robot(sweep, column=column, robot="robot_index")


# ----------------------------------------------------------------------------- measurement window
def window_comparison(robots, frequency_hz, duty_cycle, *, adaptive: SimSettings | None = None):
    """Full vs adaptive measurement window on every robot's (frequency x duty cycle) grid.

    Returns ``(table, seconds)``: per trial robot, label, frequency_hz, duty_cycle, the two speeds,
    ``difference_mm_s`` (adaptive - full), ``relative_difference`` (to max(|full|, 0.05 mm/s)) and the
    measured cycles of each; ``seconds`` holds the wall time of each grid (machine facts: not for CSVs).
    ``adaptive`` defaults to ``SimSettings(window_mode="adaptive")`` with the library's tolerances.
    """
    import time

    adaptive = adaptive or SimSettings(window_mode="adaptive")
    if adaptive.window_mode != "adaptive":
        raise ValueError(f"adaptive.window_mode={adaptive.window_mode!r}: expected 'adaptive'")
    t0 = time.perf_counter()
    full = speed_landscape(robots, frequency_hz, duty_cycle, details=("n_cycles",))
    t_full = time.perf_counter() - t0
    t0 = time.perf_counter()
    short = speed_landscape(robots, frequency_hz, duty_cycle, details=("n_cycles",), settings=adaptive)
    t_short = time.perf_counter() - t0
    out = full[["robot", "label", "frequency_hz", "duty_cycle"]].copy()
    out["full_mm_s"] = full["speed_mm_s"].to_numpy()
    out["adaptive_mm_s"] = short["speed_mm_s"].to_numpy()
    out["difference_mm_s"] = out["adaptive_mm_s"] - out["full_mm_s"]
    out["relative_difference"] = out["difference_mm_s"] / np.maximum(out["full_mm_s"].abs(), 0.05)
    out["full_cycles"] = full["n_cycles"].to_numpy()
    out["adaptive_cycles"] = short["n_cycles"].to_numpy()
    return out, {"full_s": t_full, "adaptive_s": t_short}


# ---------------------------------------------------------------------------- trial uncertainty
def _registered_choice() -> dict:
    from ..reproducibility import registration

    return registration()["ensemble_choice"]


def coverage_nodes(pools, n_random: int, n_best: int, rng: np.random.Generator) -> pd.DataFrame:
    """The study's nodes: ``n_random`` random valid atlas nodes of every pool, and the atlas-best node
    of ``n_best`` random robots of every pool (where the optimisers end)."""
    from ..atlas import load_atlas

    rows = []
    for pool in pools:
        a = load_atlas(pool)
        r = rng.choice(a.valid_robots, n_random)
        fi = rng.integers(0, a.frequency_hz.size, n_random)
        di = rng.integers(0, a.duty_cycle.size, n_random)
        rows += [dict(pool=pool, node="random", robot=int(i), fi=int(f), di=int(d)) for i, f, d in zip(r, fi, di)]
        for i in rng.choice(a.valid_robots, n_best, replace=False):
            fi, di = np.unravel_index(int(np.argmax(a.speed_mm_s[i])), a.speed_mm_s[i].shape)
            rows.append(dict(pool=pool, node="atlas best", robot=int(i), fi=int(fi), di=int(di)))
    out = pd.DataFrame(rows)
    atl = {p: load_atlas(p) for p in pools}
    out["frequency_hz"] = [atl[p].frequency_hz[f] for p, f in zip(out["pool"], out["fi"])]
    out["duty_cycle"] = [atl[p].duty_cycle[d] for p, d in zip(out["pool"], out["di"])]
    out["atlas_mm_s"] = [atl[p].speed_mm_s[i, f, d] for p, i, f, d in zip(out["pool"], out["robot"], out["fi"], out["di"])]
    return out


def _adaptive(members: np.ndarray, first: int, size: int, agree_mm_s: float):
    """The library's adaptive rule (:meth:`hexlib.Ensemble.needs_all`) applied to fully computed members
    [node, k]: mean, SD, SE and members used."""
    from ..model.sim import Ensemble

    m = members[:, :size]
    wide = Ensemble(size=size, first=first, agree_mm_s=agree_mm_s).needs_all(m[:, :first])
    used = np.where(wide, size, first)
    mask = np.arange(size)[None, :] < used[:, None]
    x = np.where(mask, m, np.nan)
    mean = np.nanmean(x, axis=1)
    sd = np.nanstd(x, axis=1, ddof=1)
    return mean, sd, sd / np.sqrt(used), used


def ensemble_coverage(pools=("d0.5", "d1.0", "d2.0", "d1.0-uncal"), n_random: int = 80, n_best: int = 15, *,
                      rng: np.random.Generator, n_members: int = 16, reference_offset: int = 1000):
    """How well an adaptive perturbation ensemble measures a trial's uncertainty (notebook 00).

    At every node of :func:`coverage_nodes`, ``n_members`` members of the default kind (offset 0) and an
    independent set of ``n_members`` (offset ``reference_offset``) are simulated; every candidate rule
    of ``data/reproducibility.toml`` is applied to both sets.  Per candidate: mean members per trial
    (the cost), member coverage (independent members within +-2 predicted single-trial SD
    sqrt(SD^2 + SE^2) of the estimate), the re-simulation rule's false-alarm rate between the two
    independent estimates (max(0.01 mm/s, 4 combined SE)), and the same rule for the committed atlas
    value (one realisation from the machine that built the atlases) against the estimate.  Returns
    (nodes with members, summary per candidate and node kind, the chosen candidate by the registered rule).
    """
    from ..atlas import pool_robots
    from ..model.sim import Ensemble
    from ..reproducibility import ABS_FLOOR_MM_S, N_SE

    spec = _registered_choice()
    nodes = coverage_nodes(pools, n_random, n_best, rng)
    robots = {p: pool_robots(p) for p in pools}
    rob = [robots[p][i] for p, i in zip(nodes["pool"], nodes["robot"])]
    f, d = nodes["frequency_hz"].to_numpy(), nodes["duty_cycle"].to_numpy()
    a = walking_speed(rob, f, d, ensemble=Ensemble.full(n_members), return_details=True).member_speed_mm_s
    b = walking_speed(rob, f, d, ensemble=Ensemble.full(n_members, offset=reference_offset),
                      return_details=True).member_speed_mm_s
    sd_all = np.concatenate([a, b], axis=1).std(axis=1, ddof=1)
    nodes["member_sd_mm_s"] = sd_all
    nodes["reference_sd_mm_s"] = b.std(axis=1, ddof=1)
    rows = []
    atlas_v = nodes["atlas_mm_s"].to_numpy()
    for first, size in spec["candidates"]:
        if size > n_members:
            continue
        m1, sd1, se1, used = _adaptive(a, first, size, spec["agree_mm_s"])
        m2, sd2, se2, _ = _adaptive(b, first, size, spec["agree_mm_s"])
        pred = np.sqrt(sd1**2 + se1**2)
        within = np.abs(b - m1[:, None]) <= 2.0 * pred[:, None]
        alarm = np.abs(m1 - m2) > np.maximum(ABS_FLOOR_MM_S, N_SE * np.sqrt(se1**2 + se2**2))
        atlas_out = np.abs(atlas_v - m1) > np.maximum(ABS_FLOOR_MM_S, N_SE * pred)
        tag = f"first {first}, size {size}"
        nodes[f"speed_mm_s [{tag}]"], nodes[f"se_mm_s [{tag}]"], nodes[f"members [{tag}]"] = m1, se1, used
        for kind, sel in (("all", np.ones(len(nodes), bool)), ("random", nodes["node"].eq("random").to_numpy()),
                          ("atlas best", nodes["node"].eq("atlas best").to_numpy())):
            rows.append(dict(candidate=tag, first=first, size=size, nodes=kind, n_nodes=int(sel.sum()),
                             members_per_trial=float(used[sel].mean()),
                             median_sd_mm_s=float(np.median(sd1[sel])), frac_sd_above_0_05=float(np.mean(sd1[sel] > 0.05)),
                             member_coverage=float(within[sel].mean()), rule_false_alarm=float(alarm[sel].mean()),
                             atlas_outside_rule=float(atlas_out[sel].mean()),
                             # the chaos of the nodes themselves, from all members of both sets
                             median_sd_all_members_mm_s=float(np.median(sd_all[sel])),
                             frac_sd_all_above_0_05=float(np.mean(sd_all[sel] > 0.05)),
                             frac_sd_all_above_0_1=float(np.mean(sd_all[sel] > 0.1)),
                             max_sd_all_members_mm_s=float(np.max(sd_all[sel]))))
    summary = pd.DataFrame(rows)
    allnodes = summary[summary["nodes"] == "all"]
    ok = allnodes[(allnodes["member_coverage"] >= spec["min_member_coverage"])
                  & (allnodes["rule_false_alarm"] <= spec["max_rule_false_alarm"])]
    if len(ok):
        pick = ok.sort_values(["members_per_trial", "size"]).iloc[0]
        verdict = "meets both registered bounds"
    else:
        pick = allnodes.sort_values("member_coverage", ascending=False).iloc[0]
        verdict = "misses the registered bounds (best member coverage shown)"
    chosen = dict(first=int(pick["first"]), size=int(pick["size"]), members_per_trial=float(pick["members_per_trial"]),
                  member_coverage=float(pick["member_coverage"]), rule_false_alarm=float(pick["rule_false_alarm"]),
                  verdict=verdict)
    return nodes, summary, chosen


def prototype_reference() -> dict:
    """The prototype simulator's reference numbers (``hexlib/data/prototype_reference.toml``): the leg
    modes, the D = 0.5 speed sweep and the duty-cycle check notebook 00 compares hexlib against."""
    from importlib.resources import files

    from .._validation import read_toml

    path = files("hexlib") / "data" / "prototype_reference.toml"
    restore = "restore it with `git checkout -- hexlib/data/prototype_reference.toml`"
    ref = read_toml(path, what="prototype reference", missing=restore, fix=restore)
    sweep = ref["speed_sweep"]
    if len(sweep["frequency_hz"]) != len(sweep["speed_mm_s"]):
        raise ValueError(f"{path}: [speed_sweep] frequency_hz and speed_mm_s differ in length")
    return ref


# ------------------------------------------------------------------------------------------ readings
# notebook 00's prose on simulated swarms, generated from the run: the speeds are chaotic observables,
# so on another machine these numbers move within their uncertainty, and the sentences follow them
def swarm_best_lines(best: pd.DataFrame, slow_mm_s: float, fast_mm_s: float, paper_pso_mm_s: float) -> list[str]:
    """Section (g): the spread of the sampled robots' best grid speeds, their classes and where the best
    points lie (``best`` from :func:`best_gait`: one row per robot)."""
    s = best["speed_mm_s"].to_numpy()
    n = s.size
    count = {"slow": int(np.sum(s < slow_mm_s)), "fast": int(np.sum(s > fast_mm_s))}
    count["medium"] = n - count["slow"] - count["fast"]
    top = max(count.values())
    largest = [c for c in ("slow", "medium", "fast") if count[c] == top]
    where = "above" if s.mean() > np.median(s) else "below" if s.mean() < np.median(s) else "at"
    freq = best["frequency_hz"].value_counts()
    duty = best["duty_cycle"].value_counts()
    return [
        f"The best grid speeds of the {n} robots range from {s.min():.2f} to {s.max():.2f} mm/s (mean {s.mean():.2f}, "
        f"median {np.median(s):.2f} mm/s): {count['slow']} slow (< {slow_mm_s:g} mm/s, {100 * count['slow'] / n:.0f} %), "
        f"{count['medium']} medium ({100 * count['medium'] / n:.0f} %) and {count['fast']} fast (> {fast_mm_s:g} mm/s, "
        f"{100 * count['fast'] / n:.0f} %); the largest class: {' and '.join(largest)}; the mean lies {where} the median.",
        f"The grid mean is {s.mean() / paper_pso_mm_s:.1f}x the {paper_pso_mm_s:g} mm/s swarm average the paper reports "
        "after PSO; they are different quantities (the calibration in notebook 03 matches the PSO swarm mean after 10 "
        "iterations, not each robot's best grid point).",
        "Best frequency: " + ", ".join(f"{f:g} Hz for {k}" for f, k in freq.items()) + "; best duty cycle: "
        + ", ".join(f"D = {d:g} for {k}" for d, k in duty.items()) + ".",
    ]


def window_lines(win: pd.DataFrame, seconds: dict, moved: int, n_robots: int, tol_mm_s: float = 0.05,
                 tol_rel: float = 0.02) -> list[str]:
    """Section (h): the adaptive window against the full one (``win`` from :func:`window_comparison`)."""
    d = win["difference_mm_s"].abs()
    ok = (d <= tol_mm_s) | (win["relative_difference"].abs() <= tol_rel)
    ratio = seconds["full_s"] / seconds["adaptive_s"]
    pace = f"{ratio:.1f}x faster" if ratio > 1 else f"{1 / ratio:.1f}x slower" if ratio < 1 else "as fast"
    return [
        f"Over the {len(win)} trials the adaptive window measures {win['adaptive_cycles'].sum():.0f} drive cycles "
        f"instead of {win['full_cycles'].sum():.0f}, and the grids run {pace} ({seconds['full_s']:.1f} s against "
        f"{seconds['adaptive_s']:.1f} s here; the settle and the transient are paid either way).",
        f"|adaptive - full|: median {d.median():.3f} mm/s, 90th percentile {d.quantile(0.9):.2f}, largest {d.max():.2f}; "
        f"{100 * ok.mean():.0f} % of the trials agree within the fast integrator's tolerance ({100 * tol_rel:g} % or "
        f"{tol_mm_s:g} mm/s), {100 * (1 - ok.mean()):.0f} % miss it. The grid optimum moves to another (f, D) for "
        f"{moved} of the {n_robots} robots.",
    ]
