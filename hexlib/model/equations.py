"""Equations of motion of the hexapod, shared by the fast and the reference integrator.

State vector ``y`` (34 numbers)::

    y[0:5]   x, y, z (m, world), roll phi, pitch theta (rad)       body pose, yaw frozen (5 DOF)
    y[5:10]  their rates
    y[10:22] q[leg, mode]  (leg-major, mode 0 = V, 1 = H), foot deflection in m along d_V / d_H
    y[22:34] qdot

Body: R = Ry(theta) Rx(phi).  Translation m rdd = sum_i F_i + m g_vec.  Rotation is linearised in the
small roll/pitch angles: I_xx phi_dd = tau_x, I_yy theta_dd = tau_y with the torques of the foot forces
taken about the CoM in body axes (yaw torque discarded).  Foot kinematics are exact.

Leg mode k of leg i (one damped oscillator per mode, foot-normalised):

    M qdd + C qd + K q = G u_tripod(t) + d_k . F_B - Gamma d_k . a_root,B

with G = m_p B s_k (gain), s_V = cos beta, s_H = sin beta, F_B the contact force in body axes and
a_root,B the proper acceleration of the leg root in body axes (the gravity part sags the legs).
The leg-momentum back-reaction on the body is neglected (ASSUMPTION, as in the model spec).

Contact, per foot, against terrain height h(x) (a per-side track, see :mod:`hexlib.model.terrain`):
gap g = p_z - h(p_x); normal force F_n = max(0, -k_n g - c_n gdot) while g < 0.
Friction is a hybrid stick/slip law with three modes per foot:

* AIR   no force.
* STICK tangential spring to an anchor a: F_t = -k_t (p_t - a) - c_t v_t.
* SLIP  kinetic Coulomb force F_t = mu_k F_n s with s = -v_t / |v_t|.

Transitions (applied by :func:`contact_forces` with ``apply_transitions``):

* contact starts when g < 0 and -k_n g - c_n gdot > 0 (anchor placed under the foot, mode STICK);
  contact ends (mode AIR) when either fails.
* STICK -> when |F_t| > mu_s F_n the force drops to the kinetic level along s = F_t / |F_t|; the anchor
  moves so the spring alone carries mu_k F_n s (plus, in the fixed-step integrator, the overshoot of
  the step modulo the saw-tooth height (mu_s - mu_k) F_n).  If the sliding speed exceeds
  v_slip = (mu_s - mu_k) F_n / c_t the foot enters SLIP (s = -v_t / |v_t|), otherwise it stays in
  STICK with the moved anchor (a micro-slip).
* SLIP -> STICK once |v_t| <= v_slip, with the anchor placed so the spring carries the last slip force.

This is the continuous-time limit of the anchor friction model of the spec: with the threshold stated
as a speed, the fast path's per-step test does not depend on the time step.
"""

from __future__ import annotations

import math

from numba import njit

# ---- per-robot scalar parameter indices (P[...]) -------------------------------------------------
P_MASS, P_IXX, P_IYY, P_KN, P_CN, P_KT, P_CT, P_MUS, P_MUK, P_GX, P_GZ, P_V0, P_FREQ, P_DUTY, \
    P_DT, P_TON, P_SHIFT, P_TDX, P_ROUGH = range(19)
N_P = 19

# ---- per-leg parameter indices (LEG[leg, ...]) ----------------------------------------------------
L_R0 = 0        # 0..2 undeformed foot position rel. CoM, body frame
L_ROOT = 3      # 3..5 leg root position rel. CoM, body frame
L_DV = 6        # 6..8 direction of mode V (unit, body frame)
L_DH = 9        # 9..11 direction of mode H
L_MV, L_KV, L_CV, L_GV, L_GAV = 12, 13, 14, 15, 16
L_MH, L_KH, L_CH, L_GH, L_GAH = 17, 18, 19, 20, 21
L_TRIPOD, L_SIDE = 22, 23
N_L = 24

AIR, STICK, SLIP = 0, 1, 2
N_STATE = 34

# foot_out columns: world position (3), world force (3), gap, normal trial force, |stick trial|, |v_t|,
# then the lever (body-frame foot position rel. CoM, 3) and the force in body axes (3)
F_PX, F_PY, F_PZ, F_FX, F_FY, F_FZ, F_GAP, F_FNTR, F_FTR, F_VT, F_BX, F_BY, F_BZ, F_FBX, F_FBY, F_FBZ = range(16)
N_FOOT_OUT = 16


@njit(cache=True, inline="always")
def on_fraction(t0, t1, period, duty):
    """Fraction of [t0, t1] during which a square wave (on for duty*period from t=0) is on.

    Zero before t = 0 (drive not yet started).  Exact, so a drive switch inside a step is weighted by
    the part of the step it covers.
    """
    if t1 <= 0.0:
        return 0.0
    a = max(t0, 0.0)
    return (_cum_on(t1, period, duty) - _cum_on(a, period, duty)) / (t1 - t0)


@njit(cache=True, inline="always")
def _cum_on(t, period, duty):
    k = math.floor(t / period)
    r = t - k * period
    return k * duty * period + min(r, duty * period)


@njit(cache=True, inline="always")
def drive_voltages(t0, t1, P):
    """Mean voltages (u_A, u_B) over [t0, t1]; t measured from the simulation start."""
    period = 1.0 / P[P_FREQ]
    duty = P[P_DUTY]
    ton = P[P_TON]
    v0 = P[P_V0]
    ua = v0 * on_fraction(t0 - ton, t1 - ton, period, duty)
    if P[P_SHIFT] == 0.0:
        ub = v0 * on_fraction(t0 - ton - 0.5 * period, t1 - ton - 0.5 * period, period, duty)
    else:
        # complement: B is on whenever A is off, once the drive has started
        started = 0.0
        if t1 > ton:
            started = (t1 - max(t0, ton)) / (t1 - t0)
        ub = v0 * started - ua
    return ua, ub


@njit(cache=True, inline="always")
def terrain_height(TER, side, x, dx, rough):
    """Height and slope of the periodic terrain track ``side`` at x (linear interpolation)."""
    if rough == 0.0:
        return 0.0, 0.0
    n = TER.shape[1]
    u = x / dx
    if not math.isfinite(u):
        # a diverged state (caught by the fast path's health check a few steps later): converting NaN
        # to an index is undefined, so no terrain is read
        return 0.0, 0.0
    k = math.floor(u)
    f = u - k
    i0 = int(k % n)
    i1 = i0 + 1
    if i1 == n:
        i1 = 0
    h0 = TER[side, i0]
    h1 = TER[side, i1]
    return h0 + f * (h1 - h0), (h1 - h0) / dx


@njit(cache=True, inline="always")
def _cos_sin(a):
    """cos and sin; a 12th/13th-order Taylor polynomial below 0.25 rad (error ~1e-16), libm above."""
    if abs(a) < 0.25:
        a2 = a * a
        c = 1.0 + a2 * (-0.5 + a2 * (4.1666666666666664e-02 + a2 * (-1.3888888888888889e-03 + a2 * (
            2.4801587301587302e-05 + a2 * (-2.7557319223985888e-07 + a2 * 2.0876756987868100e-09)))))
        s = a * (1.0 + a2 * (-1.6666666666666666e-01 + a2 * (8.3333333333333332e-03 + a2 * (
            -1.9841269841269841e-04 + a2 * (2.7557319223985893e-06 + a2 * (-2.5052108385441720e-08 + a2 * 1.6059043836821613e-10))))))
        return c, s
    return math.cos(a), math.sin(a)


@njit(cache=True, inline="always")
def contact_forces(y, P, LEG, TER, mode, anchor, sdir, apply_transitions, foot_out, rot, carry=False):
    """Foot positions and contact forces of the six feet; optionally apply the mode transitions.

    ``mode`` (int8[6]), ``anchor`` (float[6, 2]) and ``sdir`` (float[6, 2]) are the per-foot contact
    memory; with ``apply_transitions`` they are updated in place (fast path, every step, and the
    reference integrator at events).  Without it the given modes are used as they are (reference
    integrator inside a smooth segment).
    """
    x, yy, z, phi, th = y[0], y[1], y[2], y[3], y[4]
    vx, vy, vz, dphi, dth = y[5], y[6], y[7], y[8], y[9]
    cf, sf = _cos_sin(phi)
    ct_, st = _cos_sin(th)
    # R = Ry(th) Rx(phi)
    r00, r01, r02 = ct_, st * sf, st * cf
    r10, r11, r12 = 0.0, cf, -sf
    r20, r21, r22 = -st, ct_ * sf, ct_ * cf
    # world angular velocity of the body
    wx, wy, wz = dphi * ct_, dth, -dphi * st
    kn, cn, kt, ctn = P[P_KN], P[P_CN], P[P_KT], P[P_CT]
    mus, muk = P[P_MUS], P[P_MUK]
    dx_t, rough = P[P_TDX], P[P_ROUGH]
    for i in range(6):
        qv, qh = y[10 + 2 * i], y[11 + 2 * i]
        qdv, qdh = y[22 + 2 * i], y[23 + 2 * i]
        bx = LEG[i, 0] + qv * LEG[i, 6] + qh * LEG[i, 9]
        by = LEG[i, 1]
        bz = LEG[i, 2] + qv * LEG[i, 8] + qh * LEG[i, 11]
        ubx = qdv * LEG[i, 6] + qdh * LEG[i, 9]
        ubz = qdv * LEG[i, 8] + qdh * LEG[i, 11]
        # rotated lever and deflection rate
        wrx = r00 * bx + r01 * by + r02 * bz
        wry = r10 * bx + r11 * by + r12 * bz
        wrz = r20 * bx + r21 * by + r22 * bz
        px, py, pz = x + wrx, yy + wry, z + wrz
        h, hs = terrain_height(TER, int(LEG[i, L_SIDE]), px, dx_t, rough)
        gap = pz - h
        if apply_transitions and gap >= 0.0:
            # fast path, foot in flight: no force and the mode becomes AIR, so the velocity, friction
            # and trial-force work is skipped (the reference, without transitions, keeps the full
            # path: its switching functions read the trial force of airborne feet too)
            mode[i] = AIR
            for k in range(N_FOOT_OUT):  # forces, trial forces and speeds are zero
                foot_out[i, k] = 0.0
            foot_out[i, 0] = px
            foot_out[i, 1] = py
            foot_out[i, 2] = pz
            foot_out[i, 6] = gap
            foot_out[i, 10] = bx
            foot_out[i, 11] = by
            foot_out[i, 12] = bz
            continue
        pvx = vx + (wy * wrz - wz * wry) + r00 * ubx + r02 * ubz
        pvy = vy + (wz * wrx - wx * wrz) + r10 * ubx + r12 * ubz
        pvz = vz + (wx * wry - wy * wrx) + r20 * ubx + r22 * ubz
        gdot = pvz - hs * pvx
        fn_tr = -kn * gap - cn * gdot
        vt = math.sqrt(pvx * pvx + pvy * pvy)
        m = mode[i]
        in_contact = gap < 0.0 and fn_tr > 0.0
        if apply_transitions:
            if not in_contact:
                m = AIR
            elif m == AIR:
                m = STICK
                anchor[i, 0] = px
                anchor[i, 1] = py
        fn = fn_tr if fn_tr > 0.0 else 0.0
        if m == AIR:
            fn = 0.0
        fx = 0.0
        fy = 0.0
        ftr = 0.0
        if m == STICK:
            fx = -kt * (px - anchor[i, 0]) - ctn * pvx
            fy = -kt * (py - anchor[i, 1]) - ctn * pvy
            ftr = math.sqrt(fx * fx + fy * fy)
            if apply_transitions and ftr > mus * fn:
                sx, sy = fx / ftr, fy / ftr
                if ctn * vt > (mus - muk) * fn:
                    m = SLIP
                    sx, sy = -pvx / vt, -pvy / vt
                    sdir[i, 0] = sx
                    sdir[i, 1] = sy
                    fx = muk * fn * sx
                    fy = muk * fn * sy
                else:
                    # micro-slip: the force drops to the kinetic level and builds up again.  A step
                    # may span several such saw-tooth cycles: carry the overshoot past mu_s F_n modulo
                    # the saw-tooth height into the new spring force, which is what the continuous
                    # law gives for a constant foot speed over the step (at an exact event the
                    # overshoot is 0 and this is the plain reset).
                    dfs = (mus - muk) * fn
                    over = 0.0
                    if carry and dfs > 0.0:
                        over = ftr - mus * fn
                        over = over - dfs * math.floor(over / dfs)
                    fs = muk * fn + over
                    anchor[i, 0] = px + fs * sx / kt
                    anchor[i, 1] = py + fs * sy / kt
                    fx = fs * sx - ctn * pvx
                    fy = fs * sy - ctn * pvy
        elif m == SLIP:
            if vt > 0.0:
                sdir[i, 0] = -pvx / vt
                sdir[i, 1] = -pvy / vt
            if apply_transitions and ctn * vt <= (mus - muk) * fn:
                m = STICK
                anchor[i, 0] = px + muk * fn * sdir[i, 0] / kt
                anchor[i, 1] = py + muk * fn * sdir[i, 1] / kt
                fx = -kt * (px - anchor[i, 0]) - ctn * pvx
                fy = -kt * (py - anchor[i, 1]) - ctn * pvy
            else:
                fx = muk * fn * sdir[i, 0]
                fy = muk * fn * sdir[i, 1]
        if apply_transitions:
            mode[i] = m
        foot_out[i, 0] = px
        foot_out[i, 1] = py
        foot_out[i, 2] = pz
        foot_out[i, 3] = fx
        foot_out[i, 4] = fy
        foot_out[i, 5] = fn
        foot_out[i, 6] = gap
        foot_out[i, 7] = fn_tr
        foot_out[i, 8] = ftr
        foot_out[i, 9] = vt
        foot_out[i, 10] = bx
        foot_out[i, 11] = by
        foot_out[i, 12] = bz
        # force in body axes (R^T F)
        foot_out[i, 13] = r00 * fx + r10 * fy + r20 * fn
        foot_out[i, 14] = r01 * fx + r11 * fy + r21 * fn
        foot_out[i, 15] = r02 * fx + r12 * fy + r22 * fn
    rot[0] = r00
    rot[1] = r01
    rot[2] = r02
    rot[3] = r10
    rot[4] = r11
    rot[5] = r12
    rot[6] = r20
    rot[7] = r21
    rot[8] = r22


@njit(cache=True, inline="always")
def accelerations(y, P, LEG, ua, ub, foot_out, rot, acc):
    """Body and modal accelerations from the contact forces and rotation left by :func:`contact_forces`.

    ``acc[0:5]`` body (xdd, ydd, zdd, phidd, thetadd), ``acc[5:17]`` modal qdd (leg-major).
    """
    dphi, dth = y[8], y[9]
    # only R's first and last columns are needed: forces come in world axes, mode directions have no y part
    r00, r02 = rot[0], rot[2]
    r10, r12 = rot[3], rot[5]
    r20, r22 = rot[6], rot[8]
    sfx = 0.0
    sfy = 0.0
    sfz = 0.0
    tx = 0.0
    ty = 0.0
    for i in range(6):
        if foot_out[i, 5] != 0.0 or foot_out[i, 3] != 0.0 or foot_out[i, 4] != 0.0:
            sfx += foot_out[i, 3]
            sfy += foot_out[i, 4]
            sfz += foot_out[i, 5]
            bx, by, bz = foot_out[i, 10], foot_out[i, 11], foot_out[i, 12]
            fbx, fby, fbz = foot_out[i, 13], foot_out[i, 14], foot_out[i, 15]
            tx += by * fbz - bz * fby
            ty += bz * fbx - bx * fbz
    gx, gz = P[P_GX], P[P_GZ]
    inv_m = 1.0 / P[P_MASS]
    ax = sfx * inv_m + gx
    ay = sfy * inv_m
    az = sfz * inv_m + gz
    aphi = tx / P[P_IXX]
    ath = ty / P[P_IYY]
    acc[0] = ax
    acc[1] = ay
    acc[2] = az
    acc[3] = aphi
    acc[4] = ath
    # proper acceleration of the CoM in body axes: R^T (a - g)
    px_ = sfx * inv_m
    py_ = ay
    pz_ = sfz * inv_m
    abx = r00 * px_ + r10 * py_ + r20 * pz_
    abz = r02 * px_ + r12 * py_ + r22 * pz_
    for i in range(6):
        rx, ry, rz = LEG[i, 3], LEG[i, 4], LEG[i, 5]
        # root acceleration a_CoM + wdot x r + w x (w x r) with body rates (dphi, dth, 0); only the
        # x and z components enter because the mode directions lie in the body x-z plane
        wrx = dth * rz
        wry = -dphi * rz
        wrz = dphi * ry - dth * rx
        arx = abx + ath * rz + dth * wrz
        arz = abz + (aphi * ry - ath * rx) + (dphi * wry - dth * wrx)
        fbx = foot_out[i, 13]
        fbz = foot_out[i, 15]
        u = ua if LEG[i, L_TRIPOD] == 0.0 else ub
        dvx, dvz = LEG[i, 6], LEG[i, 8]
        dhx, dhz = LEG[i, 9], LEG[i, 11]
        qv, qh = y[10 + 2 * i], y[11 + 2 * i]
        qdv, qdh = y[22 + 2 * i], y[23 + 2 * i]
        genv = LEG[i, L_GV] * u + (dvx * fbx + dvz * fbz) - LEG[i, L_GAV] * (dvx * arx + dvz * arz)
        genh = LEG[i, L_GH] * u + (dhx * fbx + dhz * fbz) - LEG[i, L_GAH] * (dhx * arx + dhz * arz)
        acc[5 + 2 * i] = (genv - LEG[i, L_CV] * qdv - LEG[i, L_KV] * qv) / LEG[i, L_MV]
        acc[6 + 2 * i] = (genh - LEG[i, L_CH] * qdh - LEG[i, L_KH] * qh) / LEG[i, L_MH]
