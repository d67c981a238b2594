"""Slow reference integrator: scipy ``solve_ivp`` with event location for every mode change.

It integrates the very equations of :mod:`hexlib.model.equations` (same right-hand side functions),
but as a hybrid system in continuous time: the drive is piecewise constant, so the run is split at
every drive switch; inside a piece, each foot's contact mode (air / stick / slip) is frozen and a
terminal event per foot fires when the mode stops being valid (touchdown, lift-off, friction limit,
re-stick speed).  At an event the state is advanced by ``nudge_s`` past the root, the transition
rules are applied, and integration restarts.  Tight tolerances make its speeds the yardstick the fast
fixed-step integrator is tested against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from scipy.integrate import solve_ivp

from .._validation import param_array
from ..params import Robot
from .assemble import FREQ_MAX_HZ, FREQ_MIN_HZ, max_model_frequency_hz, pack
from .equations import (
    AIR,
    N_FOOT_OUT,
    N_STATE,
    P_CT,
    P_KN,
    P_MUK,
    P_MUS,
    STICK,
    accelerations,
    contact_forces,
    drive_voltages,
)
from .sim import SimSettings, as_robots, resolve_settings, timeline


@njit(cache=True)
def _derivative(y, P, LEG, TER, mode, anchor, sdir, ua, ub, foot, acc, dy):
    rot = np.empty(9)
    contact_forces(y, P, LEG, TER, mode, anchor, sdir, False, foot, rot)
    accelerations(y, P, LEG, ua, ub, foot, rot, acc)
    for j in range(5):
        dy[j] = y[5 + j]
        dy[5 + j] = acc[j]
    for j in range(12):
        dy[10 + j] = y[22 + j]
        dy[22 + j] = acc[5 + j]


@njit(cache=True)
def _guards(y, P, LEG, TER, mode, anchor, sdir, foot, g):
    """Per-foot switching functions: > 0 means the foot's current mode is no longer valid."""
    sd = sdir.copy()  # keep the caller's slip directions untouched
    rot = np.empty(9)
    contact_forces(y, P, LEG, TER, mode, anchor, sd, False, foot, rot)
    kn, mus, muk, ct = P[P_KN], P[P_MUS], P[P_MUK], P[P_CT]
    for i in range(6):
        gap, fntr, ftr, vt = foot[i, 6], foot[i, 7], foot[i, 8], foot[i, 9]
        fn = fntr if fntr > 0.0 else 0.0
        if mode[i] == AIR:
            g[i] = min(-gap * kn, fntr)
        elif mode[i] == STICK:
            g[i] = max(gap * kn, -fntr, ftr - mus * fn)
        else:
            g[i] = max(gap * kn, -fntr, (mus - muk) * fn - ct * vt)


@dataclass
class ReferenceResult:
    speed_mm_s: float
    lateral_speed_mm_s: float
    strobe_time_s: np.ndarray
    strobe_x_m: np.ndarray
    n_events: int
    n_rhs: int
    final_state: np.ndarray


class _Hybrid:
    def __init__(self, P, LEG, TER):
        self.P, self.LEG, self.TER = P, LEG, TER
        self.mode = np.zeros(6, dtype=np.int8)
        self.anchor = np.zeros((6, 2))
        self.sdir = np.zeros((6, 2))
        self.foot = np.zeros((6, N_FOOT_OUT))
        self.acc = np.zeros(17)
        self.g = np.zeros(6)
        self.ua = 0.0
        self.ub = 0.0
        self.n_rhs = 0
        self._gkey = None

    def rhs(self, t, y):
        dy = np.empty(N_STATE)
        _derivative(y, self.P, self.LEG, self.TER, self.mode, self.anchor, self.sdir, self.ua, self.ub,
                    self.foot, self.acc, dy)
        self.n_rhs += 1
        return dy

    def guards(self, y):
        key = y.tobytes()
        if key != self._gkey:
            _guards(y, self.P, self.LEG, self.TER, self.mode, self.anchor, self.sdir, self.foot, self.g)
            self._gkey = key
        return self.g

    def transition(self, y):
        contact_forces(y, self.P, self.LEG, self.TER, self.mode, self.anchor, self.sdir, True, self.foot,
                       np.empty(9))
        self._gkey = None

    def events(self):
        evs = []
        for i in range(6):
            def ev(t, y, i=i):
                return self.guards(y)[i]
            ev.terminal = True
            ev.direction = 1.0
            evs.append(ev)
        return evs


def _switch_times(freq, duty, ton, t_end, complement):
    T = 1.0 / freq
    k = np.arange(0, int(math.ceil((t_end - ton) * freq)) + 2)
    ts = [ton + k * T, ton + (k + duty) * T]
    if not complement:
        ts += [ton + (k + 0.5) * T, ton + (k + 0.5 + duty) * T]
    t = np.unique(np.concatenate(ts + [np.array([0.0, ton, t_end])]))
    return t[(t >= 0.0) & (t <= t_end)]


def reference_walking_speed(robot: Robot, frequency_hz: float, duty_cycle: float, *,
                            settings: SimSettings | None = None, rtol: float = 1e-8, atol: float = 1e-11,
                            method: str = "DOP853", nudge_s: float = 1e-9, **settings_kwargs) -> ReferenceResult:
    """Steady-state speed of one robot by event-driven adaptive integration (slow; for validation).

    The timeline (settle, transient, measured whole cycles) is the same as
    :func:`hexlib.walking_speed` with the same settings, so the two numbers are directly comparable.
    """
    s = resolve_settings(settings, settings_kwargs)
    robots = as_robots([robot])
    if len(robots) != 1:
        raise ValueError("reference_walking_speed takes a single Robot")
    freq = param_array(frequency_hz, "frequency_hz", 1, FREQ_MIN_HZ, FREQ_MAX_HZ, lo_open=False)
    duty = param_array(duty_cycle, "duty_cycle", 1, 0.0, 1.0, lo_open=True, hi_open=True)
    if not (0 < rtol < 1e-3) or not (0 < atol < 1e-3):
        raise ValueError(f"rtol={rtol!r}, atol={atol!r}: valid range is (0, 1e-3)")
    P, LEG, TER, Y0, _ = pack(robots, freq, duty, np.array([1e-5]), s.settle_s)
    P, LEG, TER, y = P[0], LEG[0], TER[0], Y0[0].copy()
    f, D = float(freq[0]), float(duty[0])
    tl = timeline(freq, np.array([1e-5]), s)
    k0 = int(tl.m_start[0] // s.n_phase)
    k1 = int(tl.m_end[0] // s.n_phase)
    T = 1.0 / f
    t_end = s.settle_s + k1 * T
    strobe_t = s.settle_s + np.arange(k0, k1 + 1) * T
    strobe_x = np.full(strobe_t.size, np.nan)
    strobe_y = np.full(strobe_t.size, np.nan)
    sw = _switch_times(f, D, s.settle_s, t_end, P[16] != 0.0)
    # make sure every strobe time is a segment boundary (they are A switch-on times, up to rounding)
    sw = np.unique(np.concatenate([sw, strobe_t]))
    sw = sw[np.concatenate([[True], np.diff(sw) > 1e-12])]
    hy = _Hybrid(P, LEG, TER)
    max_step = 0.1 / max(max_model_frequency_hz(robot), f)
    events = hy.events()
    hy.transition(y)
    n_events = 0
    strobe_idx = {round(tt * f * 1e6): j for j, tt in enumerate(strobe_t)}
    for a, b in zip(sw[:-1], sw[1:]):
        mid = 0.5 * (a + b)
        eps = 1e-6 * (b - a)
        hy.ua, hy.ub = drive_voltages(mid - eps, mid + eps, P)
        t = a
        stall = 0
        while t < b:
            sol = solve_ivp(hy.rhs, (t, b), y, method=method, rtol=rtol, atol=atol, events=events,
                            max_step=max_step)
            if sol.status == -1:
                raise RuntimeError(f"reference integration failed at t={t:.6g}: {sol.message}")
            if sol.status == 1:
                te = None
                for i in range(6):
                    if sol.t_events[i].size:
                        if te is None or sol.t_events[i][0] < te:
                            te, ye = sol.t_events[i][0], sol.y_events[i][0]
                # step just past the switching point with the old modes, then switch
                tn = min(te + nudge_s, b)
                if tn > te:  # one classical RK4 step of nudge_s (~1e-9 s): error far below the tolerances
                    h = tn - te
                    k1 = hy.rhs(te, ye)
                    k2 = hy.rhs(te + h / 2, ye + h / 2 * k1)
                    k3 = hy.rhs(te + h / 2, ye + h / 2 * k2)
                    k4 = hy.rhs(tn, ye + h * k3)
                    ye = ye + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
                hy.transition(ye)
                for _ in range(3):  # cascades (e.g. touchdown straight into slip) settle in one or two passes
                    if np.all(hy.guards(ye) <= 0):
                        break
                    hy.transition(ye)
                y, t = ye, tn
                n_events += 1
                stall = stall + 1 if (tn - te) <= nudge_s * 1.0001 and sol.t.size <= 2 else 0
                if stall > 10000:
                    raise RuntimeError(f"reference integration stalled at t={t:.9g} (Zeno-like event chain)")
            else:
                y, t = sol.y[:, -1], b
        key = round(b * f * 1e6)
        if key in strobe_idx:
            j = strobe_idx[key]
            strobe_x[j], strobe_y[j] = y[0], y[1]
        if not np.all(np.isfinite(y)):
            raise RuntimeError(f"reference integration produced non-finite state at t={t:.6g}")
    if np.isnan(strobe_x).any():
        raise RuntimeError("reference: a stroboscopic sample was missed (internal error)")
    tt = strobe_t - strobe_t[0]
    vx = np.polyfit(tt, strobe_x, 1)[0]
    vy = np.polyfit(tt, strobe_y, 1)[0]
    return ReferenceResult(float(vx * 1e3), float(vy * 1e3), strobe_t, strobe_x, n_events, hy.n_rhs, y)
