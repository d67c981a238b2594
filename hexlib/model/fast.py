"""Fast batched integrator: semi-implicit Euler, fixed step, numba, parallel over robots.

Each robot is integrated sequentially by one thread (``prange`` over robots only), so the numbers do
not depend on the thread count.  Contact mode transitions are applied once per step at the start of
the step; the drive voltage of a step is its exact time average, so a switch inside a step is
weighted correctly.  Measurements are taken by linear interpolation between steps at exact drive
phases:

* speed: least-squares slope of x (and y) sampled at the start of every drive cycle in the window;
* phase statistics: sum and sum of squares, over the cycles of the window, of four foot measures of
  every leg at ``n_phase`` equally spaced drive phases (see :data:`MEASURES`), stored per robot as
  ``fsum[phase, leg, measure]`` (only with ``want_phase``).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from .equations import N_FOOT_OUT, N_STATE, P_DT, P_FREQ, P_TON, accelerations, contact_forces, drive_voltages

#: foot measures recorded at each drive phase, all relative to the body (body frame), metres / m/s
MEASURES = ("z", "x", "vz", "vx")
N_MEAS = 4

# per-robot scalar outputs
O_SPEED_X, O_SPEED_Y, O_CONTACT, O_MEAN_Z, O_STATUS, O_T_FAIL, O_N_STROBE, O_MEAN_PITCH, \
    O_MEAN_ROLL, O_X_END = range(10)
N_OUT = 10

STATUS_OK, STATUS_DIVERGED = 0, 1
Q_LIMIT_M = 5e-3  # a foot deflection above 5 mm is far outside the linear beam model: diverged


@njit(cache=True)
def _healthy(y):
    for j in range(N_STATE):
        if not math.isfinite(y[j]):
            return False
    for j in range(10, 22):
        if abs(y[j]) > Q_LIMIT_M:
            return False
    if abs(y[3]) > 1.0 or abs(y[4]) > 1.0 or y[2] < -0.02 or y[2] > 0.2:
        return False
    return True


# error_model="numpy": without it numba tests every float division for a zero divisor (to raise
# ZeroDivisionError), which costs ~40 % of a step.  Every divisor here is positive by construction
# (masses, modal masses, step lengths, a force above the friction limit, a sliding speed above
# v_slip), so the numbers are bit-identical; a non-finite state would still be caught by _healthy.
@njit(cache=True, error_model="numpy")
def run_one(P, LEG, TER, y0, n_steps, m_start, m_end, n_phase, rec_every, want_phase,
            out, fsum, fsq, fcnt, rec_y, rec_foot, rec_mode, rec_u, m_min_end=-1, se_abs=-1.0, se_rel=0.0):
    """Integrate one robot for ``n_steps`` steps; fill its outputs (see module docstring).

    Adaptive window (``se_abs >= 0``): at every cycle start from phase sample ``m_min_end`` on, the
    run stops once the standard error of the fitted slope is at most ``max(se_abs, se_rel * |slope|)``
    (m/s); otherwise the window runs to ``m_end`` as usual.
    """
    dt = P[P_DT]
    freq = P[P_FREQ]
    ton = P[P_TON]
    y = y0.copy()
    acc = np.zeros(17)
    foot = np.zeros((6, N_FOOT_OUT))
    rot = np.zeros(9)
    mode = np.zeros(6, dtype=np.int8)
    anchor = np.zeros((6, 2))
    sdir = np.zeros((6, 2))
    y_prev = y.copy()
    # regression sums for the stroboscopic speed fit (time measured from the window start)
    t_ref = ton + m_start / (freq * n_phase)
    s_n = 0.0
    s_t = 0.0
    s_tt = 0.0
    s_x = 0.0
    s_tx = 0.0
    s_y = 0.0
    s_ty = 0.0
    s_xx = 0.0
    stop = False
    n_win = 0
    contact_acc = 0.0
    z_acc = 0.0
    pitch_acc = 0.0
    roll_acc = 0.0
    c_prev = (0.0 - ton) * freq * n_phase
    status = 0
    t_fail = 0.0
    n_rec = 0
    ye = y.copy()
    acc_prev = np.zeros(17)
    for step in range(n_steps):
        t0 = step * dt
        t1 = (step + 1) * dt
        # Leapfrog reading of semi-implicit Euler: positions live at t0, velocities at t0 - dt/2.
        # Forces are evaluated at t0 with the velocities extrapolated to t0 and the drive averaged
        # over [t0 - dt/2, t0 + dt/2], which removes the half-step lag of the plain scheme.
        ua, ub = drive_voltages(t0 - 0.5 * dt, t0 + 0.5 * dt, P)
        for j in range(5):
            ye[j] = y[j]
            ye[5 + j] = y[5 + j] + 0.5 * dt * acc_prev[j]
        for j in range(12):
            ye[10 + j] = y[10 + j]
            ye[22 + j] = y[22 + j] + 0.5 * dt * acc_prev[5 + j]
        contact_forces(ye, P, LEG, TER, mode, anchor, sdir, True, foot, rot, True)
        if rec_every > 0 and step % rec_every == 0:
            for j in range(N_STATE):
                rec_y[n_rec, j] = y[j]
            for i in range(6):
                for j in range(N_FOOT_OUT):
                    rec_foot[n_rec, i, j] = foot[i, j]
                rec_mode[n_rec, i] = mode[i]
            rec_u[n_rec, 0] = ua
            rec_u[n_rec, 1] = ub
            n_rec += 1
        accelerations(ye, P, LEG, ua, ub, foot, rot, acc)
        for j in range(17):
            acc_prev[j] = acc[j]
        for j in range(5):
            y[5 + j] += acc[j] * dt
        for j in range(12):
            y[22 + j] += acc[5 + j] * dt
        for j in range(5):
            y[j] += y[5 + j] * dt
        for j in range(12):
            y[10 + j] += y[22 + j] * dt
        if step % 128 == 0 or step == n_steps - 1:
            if not _healthy(y):
                status = 1
                t_fail = t1
                break
        # --- measurements at exact drive phases inside this step
        c = (t1 - ton) * freq * n_phase
        m_lo = int(math.floor(c_prev)) + 1
        m_hi = int(math.floor(c))
        if m_hi >= m_start and m_lo <= m_end:
            if m_lo < m_start:
                m_lo = m_start
            if m_hi > m_end:
                m_hi = m_end
            for m in range(m_lo, m_hi + 1):
                b = m % n_phase
                if b != 0 and not want_phase:
                    continue
                w = (m - c_prev) / (c - c_prev)
                if b == 0:
                    tm = ton + m / (freq * n_phase) - t_ref
                    xm = y_prev[0] + w * (y[0] - y_prev[0])
                    ym = y_prev[1] + w * (y[1] - y_prev[1])
                    s_n += 1.0
                    s_t += tm
                    s_tt += tm * tm
                    s_x += xm
                    s_tx += tm * xm
                    s_y += ym
                    s_ty += tm * ym
                    if se_abs >= 0.0:
                        s_xx += xm * xm
                        if m >= m_min_end and s_n >= 4.0:
                            dn = s_n * s_tt - s_t * s_t
                            slope = (s_n * s_tx - s_t * s_x) / dn
                            stt_c = dn / s_n
                            ssr = (s_xx - s_x * s_x / s_n) - slope * slope * stt_c
                            se = math.sqrt(max(ssr, 0.0) / (s_n - 2.0) / stt_c)
                            if se <= max(se_abs, se_rel * abs(slope)):
                                stop = True
                                m_end = m
                                break
                if want_phase and m < m_end:
                    fcnt[b] += 1.0
                    for i in range(6):
                        j = 10 + 2 * i
                        qv = y_prev[j] + w * (y[j] - y_prev[j])
                        qh = y_prev[j + 1] + w * (y[j + 1] - y_prev[j + 1])
                        qdv = y_prev[j + 12] + w * (y[j + 12] - y_prev[j + 12])
                        qdh = y_prev[j + 13] + w * (y[j + 13] - y_prev[j + 13])
                        mz = qv * LEG[i, 8] + qh * LEG[i, 11]
                        mx = qv * LEG[i, 6] + qh * LEG[i, 9]
                        mvz = qdv * LEG[i, 8] + qdh * LEG[i, 11]
                        mvx = qdv * LEG[i, 6] + qdh * LEG[i, 9]
                        fsum[b, i, 0] += mz
                        fsum[b, i, 1] += mx
                        fsum[b, i, 2] += mvz
                        fsum[b, i, 3] += mvx
                        fsq[b, i, 0] += mz * mz
                        fsq[b, i, 1] += mx * mx
                        fsq[b, i, 2] += mvz * mvz
                        fsq[b, i, 3] += mvx * mvx
        if c >= m_start and c_prev < m_end:
            n_win += 1
            nc = 0
            for i in range(6):
                if foot[i, 5] > 0.0:
                    nc += 1
            contact_acc += nc / 6.0
            z_acc += y[2]
            roll_acc += y[3]
            pitch_acc += y[4]
        # only what the measurements interpolate: x, y, and the leg coordinates for phase statistics
        y_prev[0] = y[0]
        y_prev[1] = y[1]
        if want_phase:
            for j in range(10, N_STATE):
                y_prev[j] = y[j]
        c_prev = c
        if stop:
            # the health check runs every 128 steps: an early stop must not skip it
            if not _healthy(y):
                status = 1
                t_fail = t1
            break
    den = s_n * s_tt - s_t * s_t
    if status == 0 and s_n >= 3 and den > 0:
        out[0] = (s_n * s_tx - s_t * s_x) / den
        out[1] = (s_n * s_ty - s_t * s_y) / den
    else:
        out[0] = np.nan
        out[1] = np.nan
    if n_win > 0:
        out[2] = contact_acc / n_win
        out[3] = z_acc / n_win
        out[7] = pitch_acc / n_win
        out[8] = roll_acc / n_win
    out[4] = status
    out[5] = t_fail
    out[6] = s_n
    out[9] = y[0]
    return n_rec


@njit(parallel=True, cache=True, error_model="numpy")
def run_batch(P, LEG, TER, Y0, n_steps, m_start, m_end, n_phase, want_phase, out, fsum, fsq, fcnt,
              m_min_end, se_abs, se_rel):
    """All robots in parallel (one thread per robot at a time), no trajectory recording."""
    n = P.shape[0]
    dummy_y = np.zeros((1, N_STATE))
    dummy_f = np.zeros((1, 6, N_FOOT_OUT))
    dummy_m = np.zeros((1, 6), dtype=np.int8)
    dummy_u = np.zeros((1, 2))
    for r in prange(n):
        run_one(P[r], LEG[r], TER[r], Y0[r], n_steps[r], m_start[r], m_end[r], n_phase, 0, want_phase,
                out[r], fsum[r], fsq[r], fcnt[r], dummy_y, dummy_f, dummy_m, dummy_u,
                m_min_end[r], se_abs, se_rel)
