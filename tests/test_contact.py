"""The foot-ground contact law and the drive waveform, in isolation.

Calls the numba kernels of hexlib.model.equations directly on hand-built states of the nominal robot
(spec 1.4 and 1.6).  All six feet of the nominal robot are identical, so every assertion holds per foot.
"""

import math

import numpy as np
import pytest

import hexlib
from hexlib.model import assemble
from hexlib.model import equations as eq

GAP = -2e-6  # 2 um penetration -> F_n = 40 mN


@pytest.fixture(scope="module")
def packed():
    r = hexlib.nominal_robot()
    P, LEG, TER, Y0, _ = assemble.pack([r], np.array([500.0]), np.array([0.5]), None, 0.02)
    return P[0].copy(), LEG[0].copy(), TER[0].copy(), Y0[0].copy()


class Foot:
    """Per-foot contact memory plus the output buffers of contact_forces."""

    def __init__(self, mode=eq.AIR):
        self.mode = np.full(6, mode, dtype=np.int8)
        self.anchor = np.zeros((6, 2))
        self.sdir = np.zeros((6, 2))
        self.out = np.zeros((6, eq.N_FOOT_OUT))
        self.rot = np.zeros(9)

    def run(self, y, P, LEG, TER, transitions=True):
        eq.contact_forces(y, P, LEG, TER, self.mode, self.anchor, self.sdir, transitions, self.out, self.rot)
        return self.out

    @property
    def fn(self):
        return self.out[:, eq.F_FZ]

    @property
    def ft(self):
        return self.out[:, [eq.F_FX, eq.F_FY]]

    @property
    def p(self):
        return self.out[:, [eq.F_PX, eq.F_PY]]


def state(Y0, LEG, gap, v=(0.0, 0.0, 0.0), dxy=(0.0, 0.0)):
    """Body level at rest, legs at their static sag, shifted so every foot has ``gap``; body velocity v."""
    y = Y0.copy()
    bz = LEG[0, 2] + y[10] * LEG[0, 8] + y[11] * LEG[0, 11]  # foot height rel. CoM (level body)
    y[2] = gap - bz
    y[0], y[1] = dxy
    y[5:8] = v
    y[22:34] = 0.0
    return y


def params(P):
    return dict(kn=P[eq.P_KN], cn=P[eq.P_CN], kt=P[eq.P_KT], ct=P[eq.P_CT], mus=P[eq.P_MUS], muk=P[eq.P_MUK])


# ---- (a) foot above the ground -----------------------------------------------------------------------

@pytest.mark.parametrize("start", [eq.AIR, eq.STICK, eq.SLIP])
def test_foot_above_ground_no_force_and_air(packed, start):
    P, LEG, TER, Y0 = packed
    f = Foot(start)
    f.anchor[:] = 1.0
    out = f.run(state(Y0, LEG, +1e-6, v=(1e-3, 0.0, -1e-3)), P, LEG, TER)
    np.testing.assert_allclose(out[:, eq.F_GAP], 1e-6, rtol=1e-6)
    assert np.all(out[:, eq.F_FX:eq.F_FZ + 1] == 0.0)
    assert np.all(out[:, eq.F_FBX:eq.F_FBZ + 1] == 0.0)
    assert np.all(f.mode == eq.AIR)


# ---- (b) normal force --------------------------------------------------------------------------------

def test_penetration_at_rest_gives_spring_force_exactly(packed):
    P, LEG, TER, Y0 = packed
    c = params(P)
    f = Foot()
    out = f.run(state(Y0, LEG, GAP), P, LEG, TER)
    gap = out[:, eq.F_GAP]
    np.testing.assert_allclose(gap, GAP, rtol=1e-6)
    assert np.all(f.fn == -c["kn"] * gap)  # exactly, no damping at zero velocity
    assert np.all(f.fn > 0.0)
    assert np.all(f.mode == eq.STICK)
    assert np.all(f.ft == 0.0)  # just touched down: anchor under the foot, foot at rest
    # body-frame force of a level body equals the world force
    np.testing.assert_array_equal(out[:, eq.F_FBZ], f.fn)


def test_normal_damping_adds_while_pressing_and_subtracts_while_rising(packed):
    P, LEG, TER, Y0 = packed
    c = params(P)
    for vz in (-5e-3, 5e-3):  # 5 mm/s down / up: damping force 5 mN < 40 mN spring force
        f = Foot()
        f.run(state(Y0, LEG, GAP, v=(0.0, 0.0, vz)), P, LEG, TER)
        gap = f.out[:, eq.F_GAP]
        np.testing.assert_allclose(f.fn, -c["kn"] * gap - c["cn"] * vz, rtol=1e-12)
        assert np.all(f.mode == eq.STICK)


@pytest.mark.parametrize("start", [eq.AIR, eq.STICK, eq.SLIP])
def test_no_pulling_when_rising_fast(packed, start):
    P, LEG, TER, Y0 = packed
    c = params(P)
    vz = 1.5 * (-c["kn"] * GAP) / c["cn"]  # trial force -k g - c gdot < 0
    f = Foot(start)
    out = f.run(state(Y0, LEG, GAP, v=(2e-3, 0.0, vz)), P, LEG, TER)
    assert np.all(out[:, eq.F_GAP] < 0)              # still penetrating ...
    assert np.all(out[:, eq.F_FNTR] < 0)              # ... but the trial force would pull
    assert np.all(out[:, eq.F_FX:eq.F_FZ + 1] == 0.0)  # -> no force at all
    assert np.all(f.mode == eq.AIR)


# ---- (c) touchdown and sticking ------------------------------------------------------------------------

def test_touchdown_places_anchor_and_stick_force(packed):
    P, LEG, TER, Y0 = packed
    c = params(P)
    v = (3e-3, -2e-3, 0.0)
    f = Foot(eq.AIR)
    f.anchor[:] = 123.0
    f.run(state(Y0, LEG, GAP, v=v), P, LEG, TER)
    assert np.all(f.mode == eq.STICK)
    np.testing.assert_array_equal(f.anchor, f.p)  # anchor exactly under the foot
    np.testing.assert_allclose(f.ft, -c["ct"] * np.array(v[:2])[None, :].repeat(6, 0), rtol=1e-12)
    # the foot moves on while sticking: spring + damper, anchor kept
    anchor0 = f.anchor.copy()
    d = np.array([0.3e-6, 0.2e-6])
    f.run(state(Y0, LEG, GAP, v=v, dxy=tuple(d)), P, LEG, TER)
    assert np.all(f.mode == eq.STICK)
    np.testing.assert_array_equal(f.anchor, anchor0)
    expected = -c["kt"] * (f.p - anchor0) - c["ct"] * np.array(v[:2])
    np.testing.assert_allclose(f.ft, expected, rtol=1e-9)
    np.testing.assert_allclose(f.p - anchor0, d[None, :].repeat(6, 0), rtol=1e-6)
    assert np.all(np.hypot(*f.ft.T) <= c["mus"] * f.fn)  # inside the friction cone
    np.testing.assert_allclose(f.out[:, eq.F_FTR], np.hypot(*f.ft.T), rtol=1e-12)


# ---- (d) stick -> slip / micro-slip ------------------------------------------------------------------

def test_stick_breaks_into_slip_above_speed_threshold(packed):
    P, LEG, TER, Y0 = packed
    c = params(P)
    fn = -c["kn"] * GAP
    v_slip = (c["mus"] - c["muk"]) * fn / c["ct"]
    v = np.array([5e-3, 4e-3])
    assert np.hypot(*v) > 1.3 * v_slip
    f = Foot(eq.STICK)
    y = state(Y0, LEG, GAP, v=(v[0], v[1], 0.0))
    f.run(y, P, LEG, TER, transitions=False)  # to learn the foot positions
    f.anchor[:] = f.p - np.array([2e-6, 0.0])  # spring stretched 2 um: k_t * 2 um = 40 mN > mu_s F_n
    f.run(y, P, LEG, TER)
    assert np.all(f.out[:, eq.F_FTR] > c["mus"] * f.fn)
    assert np.all(f.mode == eq.SLIP)
    s = -v / np.hypot(*v)
    np.testing.assert_allclose(f.ft, c["muk"] * f.fn[:, None] * s[None, :], rtol=1e-12)
    np.testing.assert_allclose(np.hypot(*f.ft.T), c["muk"] * f.fn, rtol=1e-12)
    np.testing.assert_allclose(f.sdir, s[None, :].repeat(6, 0), rtol=1e-12)


@pytest.mark.parametrize("overshoot", [1e-9, 0.3])
def test_stick_below_speed_threshold_micro_slips(packed, overshoot):
    """Trial force beyond mu_s F_n but slow foot: stays STICK, anchor jumps to the kinetic level.

    With an infinitesimal overshoot the spring then carries exactly mu_k F_n; with a finite one it
    carries a force between mu_k F_n and mu_s F_n, along the trial force.
    """
    P, LEG, TER, Y0 = packed
    c = params(P)
    fn = -c["kn"] * GAP
    v_slip = (c["mus"] - c["muk"]) * fn / c["ct"]
    for v in (np.zeros(2), np.array([0.4, -0.3]) * v_slip):
        f = Foot(eq.STICK)
        y = state(Y0, LEG, GAP, v=(v[0], v[1], 0.0))
        f.run(y, P, LEG, TER, transitions=False)
        p = f.p.copy()
        # spring direction chosen so the trial force (spring + damper) has magnitude mu_s F_n (1 + overshoot)
        target = c["mus"] * fn * (1.0 + overshoot)
        damp = -c["ct"] * v
        u = np.array([0.6, 0.8])
        # |a u + damp| = target -> a
        b = u @ damp
        a = -b + math.sqrt(b * b - damp @ damp + target**2)
        f.anchor[:] = p + a * u / c["kt"]  # -k_t (p - anchor) = a u
        trial = a * u + damp
        f.run(y, P, LEG, TER)
        np.testing.assert_allclose(f.out[:, eq.F_FTR], target, rtol=1e-9)
        assert np.all(f.mode == eq.STICK)
        spring = -c["kt"] * (f.p - f.anchor)
        mag = np.hypot(*spring.T)
        s = trial / np.hypot(*trial)
        np.testing.assert_allclose(spring / mag[:, None], s[None, :].repeat(6, 0), rtol=1e-9, atol=1e-12)
        if overshoot < 1e-6:
            np.testing.assert_allclose(mag, c["muk"] * fn, rtol=1e-6)
        else:
            assert np.all(mag >= c["muk"] * fn * (1 - 1e-12)) and np.all(mag < c["mus"] * fn)
        # the returned force is the moved spring plus the damper
        np.testing.assert_allclose(f.ft, spring - c["ct"] * v[None, :], rtol=1e-9, atol=1e-15)


# ---- (e) slip -> stick ---------------------------------------------------------------------------------

def test_slip_resticks_below_threshold_and_keeps_slipping_above(packed):
    P, LEG, TER, Y0 = packed
    c = params(P)
    fn = -c["kn"] * GAP
    v_slip = (c["mus"] - c["muk"]) * fn / c["ct"]
    sd = np.array([-0.8, 0.6])
    # slow: re-stick with the anchor placed so the spring carries the last slip force
    v = -0.5 * v_slip * sd
    f = Foot(eq.SLIP)
    f.sdir[:] = sd
    f.run(state(Y0, LEG, GAP, v=(v[0], v[1], 0.0)), P, LEG, TER)
    assert np.all(f.mode == eq.STICK)
    spring = -c["kt"] * (f.p - f.anchor)
    np.testing.assert_allclose(spring, c["muk"] * fn * sd[None, :].repeat(6, 0), rtol=1e-9)
    np.testing.assert_allclose(f.ft, spring - c["ct"] * v[None, :], rtol=1e-9)
    # fast: stays in SLIP, kinetic force against the current velocity
    v = np.array([0.0, 2.0]) * v_slip
    f = Foot(eq.SLIP)
    f.sdir[:] = sd
    f.run(state(Y0, LEG, GAP, v=(v[0], v[1], 0.0)), P, LEG, TER)
    assert np.all(f.mode == eq.SLIP)
    np.testing.assert_allclose(f.ft, np.array([0.0, -c["muk"]])[None, :] * f.fn[:, None], atol=1e-15)
    np.testing.assert_allclose(f.sdir, np.array([[0.0, -1.0]] * 6), atol=1e-15)


def test_contact_ends_clears_to_air_from_slip(packed):
    P, LEG, TER, Y0 = packed
    f = Foot(eq.SLIP)
    f.sdir[:] = (1.0, 0.0)
    f.run(state(Y0, LEG, 5e-7, v=(1e-2, 0.0, 0.0)), P, LEG, TER)
    assert np.all(f.mode == eq.AIR) and np.all(f.ft == 0.0)


# ---- (f) contact damping from restitution ----------------------------------------------------------

def test_contact_damping_nominal_value(packed):
    P, _, _, _ = packed
    m = 0.294e-3
    c = assemble.contact_damping(0.5, 2e4, m)
    assert c == pytest.approx(1.0, rel=0.05)
    assert c / (2 * math.sqrt(2e4 * m)) == pytest.approx(0.21, rel=0.05)  # zeta_c of spec 1.6
    # the model uses the mean V modal mass of the legs and c_t = c_n
    modes = assemble.leg_modes(hexlib.nominal_robot())
    assert P[eq.P_CN] == pytest.approx(assemble.contact_damping(0.5, 2e4, modes.mass_v_kg.mean()), rel=1e-14)
    assert P[eq.P_CT] == P[eq.P_CN]
    # monotone: more restitution, less damping; e -> 1 gives no damping
    cs = [assemble.contact_damping(e, 2e4, m) for e in (0.1, 0.3, 0.5, 0.7, 0.9, 0.999999)]
    assert np.all(np.diff(cs) < 0) and cs[-1] < 1e-5


def _drop(m, k, c, v0=0.1, no_pull=False, dt=5e-9):
    """Semi-implicit Euler drop of a point mass onto a spring-damper at x = 0; rebound speed ratio."""
    x, v = 0.0, -v0
    for _ in range(10_000_000):
        f = -k * x - c * v
        if no_pull and f < 0.0:
            f = 0.0
        v += f / m * dt
        x += v * dt
        if x > 0.0:
            return v / v0
    raise AssertionError("no rebound")


@pytest.mark.parametrize("e", [0.2, 0.5, 0.8])
def test_restitution_of_kelvin_voigt_drop(e):
    m, k = 0.294e-3, 2e4
    c = assemble.contact_damping(e, k, m)
    ratio = _drop(m, k, c, dt=2e-8)
    assert ratio == pytest.approx(e, rel=0.05)


def test_restitution_with_the_models_no_pull_law_is_higher():
    """Documented behaviour: with F_n = max(0, -k g - c gdot) (the model's law) the force vanishes
    before the spring is relaxed, so the effective restitution exceeds the nominal e (spec 1.6's
    mapping is the Kelvin-Voigt one): e = 0.5 -> ~0.55, e = 0.2 -> ~0.32."""
    m, k = 0.294e-3, 2e4
    r = {e: _drop(m, k, assemble.contact_damping(e, k, m), no_pull=True, dt=2e-8) for e in (0.2, 0.5, 0.8)}
    assert r[0.5] == pytest.approx(0.55, abs=0.02)
    assert r[0.2] == pytest.approx(0.325, abs=0.02)
    assert r[0.8] == pytest.approx(0.808, abs=0.02)
    assert r[0.2] < r[0.5] < r[0.8]


# ---- (g) drive waveform ----------------------------------------------------------------------------

def test_on_fraction_exact_duty():
    T = 1.0 / 437.0
    for D in (0.1, 0.37, 0.5, 0.9):
        assert eq.on_fraction(0.0, T, T, D) == pytest.approx(D, abs=1e-12)
        assert eq.on_fraction(1000 * T, 1001 * T, T, D) == pytest.approx(D, abs=1e-9)
        assert eq.on_fraction(0.0, 7 * T, T, D) == pytest.approx(D, abs=1e-12)
        assert eq.on_fraction(0.0, D * T, T, D) == pytest.approx(1.0, abs=1e-12)
        assert eq.on_fraction(0.1 * D * T, 0.9 * D * T, T, D) == pytest.approx(1.0, abs=1e-12)
        assert eq.on_fraction(D * T, T, T, D) == pytest.approx(0.0, abs=1e-12)
        # a step straddling the switch-off is weighted by the part it covers
        assert eq.on_fraction(D * T - 1e-6, D * T + 3e-6, T, D) == pytest.approx(0.25, abs=1e-9)


def test_on_fraction_zero_before_start_and_partial_first_step():
    T, D = 1 / 500.0, 0.5
    assert eq.on_fraction(-T, 0.0, T, D) == 0.0
    assert eq.on_fraction(-3 * T, -T, T, D) == 0.0
    assert eq.on_fraction(-1e-5, 1e-5, T, D) == pytest.approx(0.5, abs=1e-12)
    assert eq.on_fraction(-3e-5, 1e-5, T, D) == pytest.approx(0.25, abs=1e-12)


def test_on_fraction_matches_sampled_square_wave():
    rng = np.random.default_rng(0)
    T, D = 1 / 313.0, 0.27
    for _ in range(20):
        t0 = rng.uniform(-0.5 * T, 5 * T)
        t1 = t0 + rng.uniform(1e-6, 2 * T)
        ts = np.linspace(t0, t1, 200_001)
        on = ((ts >= 0) & ((ts / T) % 1.0 < D)).astype(float)
        num = np.trapezoid(on, ts) / (t1 - t0)
        assert eq.on_fraction(t0, t1, T, D) == pytest.approx(num, abs=2e-4)


def _P(freq, duty, v0=100.0, ton=0.02, shift=0.0):
    P = np.zeros(eq.N_P)
    P[eq.P_FREQ], P[eq.P_DUTY], P[eq.P_V0], P[eq.P_TON], P[eq.P_SHIFT] = freq, duty, v0, ton, shift
    return P


@pytest.mark.parametrize("duty", [0.2, 0.5, 0.8])
def test_drive_voltages_half_period_shift(duty):
    f, ton, v0 = 400.0, 0.02, 100.0
    T = 1 / f
    P = _P(f, duty, v0, ton, 0.0)
    dt = T / 100
    ts = ton + np.arange(-50, 1000) * dt
    ua = np.array([eq.drive_voltages(t, t + dt, P)[0] for t in ts])
    ub = np.array([eq.drive_voltages(t, t + dt, P)[1] for t in ts])
    assert np.all(ua[:50] == 0.0) and np.all(ub[:50] == 0.0)        # nothing before the drive starts
    np.testing.assert_allclose(ub[50:100], 0.0, atol=1e-9)          # B starts half a period later
    assert ub[100] == pytest.approx(v0)
    assert ua[50] == pytest.approx(v0)                               # A starts on at t = t_on
    # B(t) = A(t - T/2): 50 steps of T/100 = T/2
    np.testing.assert_allclose(ub[100:], ua[50:-50], atol=1e-9)
    # exact duty over whole periods
    assert ua[50:50 + 500].mean() == pytest.approx(v0 * duty, rel=1e-9)
    assert ub[100:100 + 500].mean() == pytest.approx(v0 * duty, rel=1e-9)
    assert set(np.round(np.unique(ua), 6)) <= {0.0, v0}             # switches fall on step edges here


def test_drive_voltages_complement():
    f, ton, v0, duty = 300.0, 0.01, 80.0, 0.3
    P = _P(f, duty, v0, ton, 1.0)
    dt = 1e-5
    for t in ton + np.array([-5e-3, -dt, 0.0, 1e-3, 2.345e-3, 0.1]):
        ua, ub = eq.drive_voltages(t, t + dt, P)
        if t + dt <= ton:
            assert ua == 0.0 and ub == 0.0
        else:
            assert ua + ub == pytest.approx(v0, rel=1e-12)
            assert 0.0 <= ua <= v0 and 0.0 <= ub <= v0
    # a step straddling the start: only the part after t_on is driven
    ua, ub = eq.drive_voltages(ton - 0.25 * dt, ton + 0.75 * dt, P)
    assert ua + ub == pytest.approx(0.75 * v0, rel=1e-9)
    # duty: A on for D of the period, B for 1 - D
    T = 1 / f
    ts = ton + np.arange(1000) * T / 1000
    ab = np.array([eq.drive_voltages(t, t + T / 1000, P) for t in ts])
    assert ab[:, 0].mean() == pytest.approx(v0 * duty, rel=1e-9)
    assert ab[:, 1].mean() == pytest.approx(v0 * (1 - duty), rel=1e-9)


def test_drive_shift_setting_reaches_the_kernel():
    r = hexlib.nominal_robot()
    rc = r.replace(drive=r.drive.__class__(voltage_v=100.0, tripod_shift="complement"))
    P, *_ = assemble.pack([r, rc], np.array([500.0, 500.0]), np.array([0.5, 0.5]), None, 0.02)
    assert P[0, eq.P_SHIFT] == 0.0 and P[1, eq.P_SHIFT] == 1.0
    assert P[0, eq.P_TON] == 0.02 and P[0, eq.P_V0] == 115.0  # the calibrated drive amplitude
