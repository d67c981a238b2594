"""Turn :class:`hexlib.params.Robot` objects into the flat arrays the integrators use.

Everything physical is derived here from the dataclasses: the composite leg section, both leg modes
from the cantilever frequency equation, the contact damping from the restitution, the gravity vector
on the slope, the leg layout and the terrain tracks.
"""

from __future__ import annotations

import math
import pickle
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from ..params import N_LEGS, TRIPOD, Robot
from . import beam
from .equations import (
    L_CH,
    L_CV,
    L_DH,
    L_DV,
    L_GAH,
    L_GAV,
    L_GH,
    L_GV,
    L_KH,
    L_KV,
    L_MH,
    L_MV,
    L_R0,
    L_ROOT,
    L_SIDE,
    L_TRIPOD,
    N_L,
    N_P,
    N_STATE,
    P_CN,
    P_CT,
    P_DT,
    P_DUTY,
    P_FREQ,
    P_GX,
    P_GZ,
    P_IXX,
    P_IYY,
    P_KN,
    P_KT,
    P_MASS,
    P_MUK,
    P_MUS,
    P_ROUGH,
    P_SHIFT,
    P_TDX,
    P_TON,
    P_V0,
)
from .terrain import N_TRACK, roughness_tracks, track_spacing

#: supported drive band of the simulator (Hz); the optimisers use a narrower band (50-1000 Hz)
FREQ_MIN_HZ, FREQ_MAX_HZ = 5.0, 2500.0


@dataclass(frozen=True)
class LegModes:
    """Modal data of the six legs of one robot (arrays of shape (6,), SI units)."""

    freq_v_hz: np.ndarray
    freq_h_hz: np.ndarray
    mass_v_kg: np.ndarray
    mass_h_kg: np.ndarray
    stiff_v_n_m: np.ndarray
    stiff_h_n_m: np.ndarray
    damp_v_n_s_m: np.ndarray
    damp_h_n_s_m: np.ndarray
    gain_v_n_per_v: np.ndarray
    gain_h_n_per_v: np.ndarray
    gamma_v_kg: np.ndarray
    gamma_h_kg: np.ndarray
    alpha_rad: np.ndarray
    beta_rad: np.ndarray
    leg_mass_kg: np.ndarray


def leg_modes(robot: Robot) -> LegModes:
    """First bending mode in the vertical (V) and horizontal (H) plane of every leg."""
    leg, pz, var = robot.leg, robot.piezo, robot.variation
    sec = beam.composite_section(leg, pz)
    ei_scale = np.asarray(var.ei_scale)
    tip = leg.foot_mass_kg * np.asarray(var.foot_mass_scale)
    L = leg.length_m
    wv, Mv, Kv, Gav, Bv = beam.first_mode_batch(sec.ei_vertical_n_m2 * ei_scale, sec.mass_per_length_kg_m,
                                                L, tip, leg.bonded_length_m)
    wh, Mh, Kh, Gah, Bh = beam.first_mode_batch(sec.ei_horizontal_n_m2 * ei_scale, sec.mass_per_length_kg_m,
                                                L, tip, leg.bonded_length_m)
    alpha = leg.alpha_rad + np.asarray(var.alpha_offset_rad)
    beta = leg.beta_rad + np.asarray(var.beta_offset_rad)
    zeta = leg.damping_ratio * np.asarray(var.damping_scale)
    mp = pz.blocked_moment_per_volt * np.asarray(var.gain_scale)
    return LegModes(
        freq_v_hz=wv / (2 * np.pi), freq_h_hz=wh / (2 * np.pi),
        mass_v_kg=Mv, mass_h_kg=Mh, stiff_v_n_m=Kv, stiff_h_n_m=Kh,
        damp_v_n_s_m=2 * zeta * wv * Mv, damp_h_n_s_m=2 * zeta * wh * Mh,
        gain_v_n_per_v=mp * Bv * np.cos(beta), gain_h_n_per_v=mp * Bh * np.sin(beta),
        gamma_v_kg=Gav, gamma_h_kg=Gah, alpha_rad=alpha, beta_rad=beta,
        leg_mass_kg=np.full(N_LEGS, sec.mass_per_length_kg_m * L),
    )


def total_mass(robot: Robot, modes: LegModes | None = None) -> float:
    modes = modes or leg_modes(robot)
    tip = robot.leg.foot_mass_kg * np.asarray(robot.variation.foot_mass_scale)
    return float(robot.body.chassis_mass_kg + modes.leg_mass_kg.sum() + tip.sum())


def contact_damping(restitution: float, stiffness: float, mass: float) -> float:
    """Linear contact damping c giving restitution e for a mass on a spring k (Kelvin-Voigt)."""
    le = math.log(restitution)
    zeta = -le / math.sqrt(math.pi**2 + le**2)
    return 2.0 * zeta * math.sqrt(stiffness * mass)


def leg_geometry(robot: Robot):
    """Undeformed foot positions and leg roots relative to the CoM, body frame, (6, 3) each."""
    b, L = robot.body, robot.leg.length_m
    xs = (b.leg_spacing_x_m, 0.0, -b.leg_spacing_x_m) * 2
    sides = (1.0, 1.0, 1.0, -1.0, -1.0, -1.0)  # L1 L2 L3 R1 R2 R3
    off = np.array([b.com_offset_x_m, b.com_offset_y_m, 0.0])
    root = np.array([[xs[i], sides[i] * b.root_offset_y_m, robot.variation.root_height_offset_m[i]]
                     for i in range(N_LEGS)]) - off
    foot = root + np.array([[0.0, sides[i] * L, -b.foot_post_height_m] for i in range(N_LEGS)])
    return foot, root, np.array([0 if s > 0 else 1 for s in sides])


def max_model_frequency_hz(robot: Robot, modes: LegModes | None = None) -> float:
    """Highest frequency the integrator must resolve: leg modes and the foot-on-ground contact mode."""
    modes = modes or leg_modes(robot)
    kn = robot.terrain.normal_stiffness_n_m
    f_contact = math.sqrt((kn + modes.stiff_v_n_m.max()) / modes.mass_v_kg.min()) / (2 * math.pi)
    return float(max(modes.freq_h_hz.max(), modes.freq_v_hz.max(), f_contact))


def auto_time_step(robot: Robot, frequency_hz: float, steps_per_period: float = 40.0,
                   dt_max_s: float = 7.5e-6, modes: LegModes | None = None) -> float:
    """dt = min(dt_max, 1 / (steps_per_period * f_max)), f_max over model and drive frequencies."""
    return _time_step(max_model_frequency_hz(robot, modes), frequency_hz, steps_per_period, dt_max_s)


def _time_step(f_model_hz, frequency_hz, steps_per_period, dt_max_s):
    f_max = max(f_model_hz, frequency_hz)
    return min(dt_max_s, 1.0 / (steps_per_period * f_max))


def pack(robots, frequency_hz, duty_cycle, dt_s, settle_s, steps_per_period=40.0, dt_max_s=7.5e-6):
    """Arrays (P, LEG, TER, Y0, dt) for a batch of robots (frequency/duty per robot).

    ``dt_s`` is an array of time steps, or None for :func:`auto_time_step` per robot.
    """
    auto = dt_s is None
    dt_s = np.zeros(len(robots)) if auto else np.asarray(dt_s, float)
    n = len(robots)
    P = np.zeros((n, N_P))
    LEG = np.zeros((n, N_LEGS, N_L))
    TER = np.zeros((n, 2, N_TRACK))
    Y0 = np.zeros((n, N_STATE))
    for r, rob in enumerate(robots):
        p, leg, ter, y0, f_model = robot_rows(rob)
        P[r] = p
        LEG[r] = leg
        TER[r] = ter
        Y0[r] = y0
        if auto:
            dt_s[r] = _time_step(f_model, float(frequency_hz[r]), steps_per_period, dt_max_s)
        P[r, P_FREQ] = frequency_hz[r]
        P[r, P_DUTY] = duty_cycle[r]
        P[r, P_DT] = dt_s[r]
        P[r, P_TON] = settle_s
    return P, LEG, TER, Y0, dt_s


# A robot's rows do not depend on the drive frequency and duty cycle, and an optimiser packs the same
# robots at every iteration (the beam modes and terrain tracks are ~1 ms a robot, ~7 % of a trial):
# keep the last ones.  The key is the robot's pickle: every field, the drive amplitude included, with
# its type and exact bits (0.0 and -0.0, float32(0.3) and 0.3 differ; repr is not exact for every
# number type under numpy's legacy print modes).
_ROWS_MAX = 2048
_ROWS: OrderedDict = OrderedDict()
_ROWS_LOCK = threading.Lock()


def robot_rows(rob: Robot):
    """Read-only rows of one robot (P without frequency, duty cycle, dt and settle time; LEG; TER; Y0;
    highest model frequency), computed once per distinct robot."""
    if not isinstance(rob, Robot):
        raise ValueError(f"robots must be hexlib Robot objects, got {type(rob).__name__}")
    key = pickle.dumps(rob, protocol=5)
    with _ROWS_LOCK:
        got = _ROWS.get(key)
        if got is not None:
            _ROWS.move_to_end(key)
            return got
    got = _compute_rows(rob)
    with _ROWS_LOCK:
        _ROWS[key] = got
        while len(_ROWS) > _ROWS_MAX:
            _ROWS.popitem(last=False)
    return got


def _compute_rows(rob: Robot):
    modes = leg_modes(rob)
    m_tot = total_mass(rob, modes)
    t = rob.terrain
    g = rob.gravity_m_s2
    p = np.zeros(N_P)
    p[P_MASS] = m_tot
    p[P_IXX] = rob.body.inertia_roll_kg_m2
    p[P_IYY] = rob.body.inertia_pitch_kg_m2
    p[P_KN] = t.normal_stiffness_n_m
    p[P_KT] = t.tangential_stiffness_n_m
    # foot-referred effective mass = mean V-mode modal mass of the legs
    cn = contact_damping(t.restitution, t.normal_stiffness_n_m, float(modes.mass_v_kg.mean()))
    p[P_CN] = cn
    p[P_CT] = cn  # ASSUMPTION tangential damping equal to normal damping
    p[P_MUS] = t.mu_static
    p[P_MUK] = t.mu_kinetic
    p[P_GX] = -g * math.sin(t.slope_rad)  # uphill along +x for a positive slope
    p[P_GZ] = -g * math.cos(t.slope_rad)
    p[P_V0] = rob.drive.voltage_v
    p[P_SHIFT] = 0.0 if rob.drive.tripod_shift == "half_period" else 1.0
    p[P_TDX] = track_spacing(t.roughness_corr_m)
    p[P_ROUGH] = 1.0 if t.roughness_rms_m > 0 else 0.0
    ter = roughness_tracks(t.roughness_rms_m, t.roughness_corr_m, t.roughness_seed)
    foot, root, side = leg_geometry(rob)
    a = modes.alpha_rad
    leg = np.zeros((N_LEGS, N_L))
    leg[:, L_R0:L_R0 + 3] = foot
    leg[:, L_ROOT:L_ROOT + 3] = root
    leg[:, L_DV] = np.sin(a)
    leg[:, L_DV + 2] = np.cos(a)
    leg[:, L_DH] = np.cos(a)
    leg[:, L_DH + 2] = -np.sin(a)
    leg[:, L_MV] = modes.mass_v_kg
    leg[:, L_KV] = modes.stiff_v_n_m
    leg[:, L_CV] = modes.damp_v_n_s_m
    leg[:, L_GV] = modes.gain_v_n_per_v
    leg[:, L_GAV] = modes.gamma_v_kg
    leg[:, L_MH] = modes.mass_h_kg
    leg[:, L_KH] = modes.stiff_h_n_m
    leg[:, L_CH] = modes.damp_h_n_s_m
    leg[:, L_GH] = modes.gain_h_n_per_v
    leg[:, L_GAH] = modes.gamma_h_kg
    leg[:, L_TRIPOD] = TRIPOD
    leg[:, L_SIDE] = side
    y0 = static_initial_state(leg, m_tot, g, t.normal_stiffness_n_m, ter, p)
    f_model = max_model_frequency_hz(rob, modes)
    for arr in (p, leg, ter, y0):
        arr.setflags(write=False)
    return p, leg, ter, y0, f_model


def static_initial_state(leg_arr, m_tot, g, kn, ter, p):
    """Body level and at rest, legs at the static sag of an equal m g / 6 share, lowest foot loaded.

    The body height puts the lowest foot (root-height scatter and roughness included) at the contact
    penetration of its share; higher feet start slightly above the ground, so the robot drops onto
    its lowest tripod during the settle phase instead of being launched by a deep penetration.
    """
    y = np.zeros(N_STATE)
    f = m_tot * g / 6.0
    zs = []
    for i in range(N_LEGS):
        dv = leg_arr[i, L_DV:L_DV + 3]
        dh = leg_arr[i, L_DH:L_DH + 3]
        qv = (dv[2] * f - leg_arr[i, L_GAV] * dv[2] * g) / leg_arr[i, L_KV]
        qh = (dh[2] * f - leg_arr[i, L_GAH] * dh[2] * g) / leg_arr[i, L_KH]
        y[10 + 2 * i] = qv
        y[11 + 2 * i] = qh
        foot_z = leg_arr[i, L_R0 + 2] + qv * dv[2] + qh * dh[2]
        h = 0.0
        if p[P_ROUGH] > 0:
            k = int(np.floor(leg_arr[i, L_R0] / p[P_TDX])) % ter.shape[1]
            h = ter[int(leg_arr[i, L_SIDE]), k]
        zs.append(h - foot_z - f / kn)
    y[2] = float(np.max(zs))
    return y
