"""Behaviour of the full dynamic model through the public API (simulate / walking_speed).

Short simulations only (tens of ms of simulated time); spec section 4 gives the targets.
"""

import dataclasses
import math

import numba
import numpy as np
import pytest

import hexlib
from hexlib import sensing
from hexlib.model import assemble, fast, sim
from hexlib.model.sim import SimSettings, SpeedDetails, Trajectory
from hexlib.params import Drive

SHORT = dict(transient_s=0.05, window_s=0.05)
G = 9.81


@pytest.fixture(scope="module")
def robot():
    return hexlib.nominal_robot()


@pytest.fixture(scope="module")
def swarm():
    return hexlib.sample_swarm(6, np.random.default_rng(31))


def _details_arrays(d: SpeedDetails):
    return {f.name: getattr(d, f.name) for f in dataclasses.fields(d) if isinstance(getattr(d, f.name), np.ndarray)}


def _assert_details_identical(a: SpeedDetails, b: SpeedDetails, rows_b=slice(None)):
    da, db = _details_arrays(a), _details_arrays(b)
    assert da.keys() == db.keys()
    for k in da:
        if k == "phase_deg":
            np.testing.assert_array_equal(da[k], db[k])
        else:
            np.testing.assert_array_equal(da[k], db[k][rows_b], err_msg=k)


# ---- (a) static settle with the drive off ---------------------------------------------------------

@pytest.fixture(scope="module")
def resting(robot):
    r0 = robot.replace(drive=Drive(voltage_v=0.0))
    return r0, hexlib.simulate(r0, 500.0, 0.5, **SHORT)


def test_static_settle_carries_the_weight(resting):
    r0, tr = resting
    m_tot = assemble.total_mass(r0)
    assert m_tot == pytest.approx(6.47e-3, rel=0.01)  # ~6.5 g robot
    W = m_tot * G
    late = tr.time_s > tr.window_start_s
    assert late.sum() > 100
    fz = tr.foot_force[late, :, 2]
    np.testing.assert_allclose(fz.sum(axis=1), W, rtol=0.01)
    per_foot = fz.mean(axis=0)
    np.testing.assert_allclose(per_foot, W / 6, rtol=0.10)
    assert np.all((per_foot > 0.9 * 10.6e-3) & (per_foot < 1.1 * 10.9e-3))  # spec 4.3: 10.6-10.9 mN
    assert np.all(tr.contact_mode[late] == 1)  # all six feet sticking
    assert np.abs(tr.foot_force[late, :, :2]).max() < 1e-2 * W / 6  # negligible friction forces
    # leg sag ~10 um (spec 2.2 / 4.3)
    sag = -tr.q[late, :, 0].mean()
    assert 5e-6 < abs(sag) < 20e-6
    assert np.all(tr.voltage == 0.0)


def test_static_settle_does_not_drift(resting, robot):
    r0, tr = resting
    assert abs(tr.speed_mm_s) < 0.01
    assert abs(tr.extra["lateral_speed_mm_s"]) < 0.01
    assert np.ptp(tr.body[tr.time_s > tr.window_start_s, 0]) < 1e-7  # < 0.1 um of x motion
    assert abs(tr.body[:, 3:5]).max() < 1e-4                          # body stays level
    v = hexlib.walking_speed(r0, 300.0, 0.3, **SHORT)
    assert abs(v[0]) < 0.01


# ---- (b) determinism -----------------------------------------------------------------------------

def test_rerun_bit_identical(swarm):
    f = np.array([120.0, 333.0, 480.0, 650.0, 800.0, 950.0])
    D = np.array([0.2, 0.5, 0.7, 0.4, 0.5, 0.6])
    a = hexlib.walking_speed(swarm, f, D, return_details=True, **SHORT)
    b = hexlib.walking_speed(swarm, f, D, return_details=True, **SHORT)
    _assert_details_identical(a, b)
    v = hexlib.walking_speed(swarm, f, D, **SHORT)
    np.testing.assert_array_equal(v, a.speed_mm_s)


def test_independent_of_thread_count(swarm):
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has a single thread on this machine")
    f = np.array([150.0, 420.0, 800.0, 260.0, 610.0, 990.0])
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        a = hexlib.walking_speed(swarm, f, 0.5, return_details=True, **SHORT)
        numba.set_num_threads(2)
        b = hexlib.walking_speed(swarm, f, 0.5, return_details=True, **SHORT)
    finally:
        numba.set_num_threads(before)
    assert numba.get_num_threads() == before
    _assert_details_identical(a, b)


def test_independent_of_batch_composition(swarm):
    f = np.array([150.0, 420.0, 800.0, 260.0, 610.0, 990.0])
    D = np.array([0.5, 0.3, 0.5, 0.8, 0.5, 0.45])
    batch = hexlib.walking_speed(swarm, f, D, return_details=True, **SHORT)
    for k in (0, 3):
        alone = hexlib.walking_speed(swarm[k], f[k], D[k], return_details=True, **SHORT)
        _assert_details_identical(alone, batch, rows_b=slice(k, k + 1))
    # also inside a different batch, in another position
    other = hexlib.walking_speed([swarm[4], swarm[2]], [f[4], f[2]], [D[4], D[2]], **SHORT)
    assert other[0] == batch.speed_mm_s[4] and other[1] == batch.speed_mm_s[2]


def test_packed_rows_from_the_cache_equal_fresh_ones(swarm, monkeypatch):
    monkeypatch.setattr(assemble, "_ROWS", type(assemble._ROWS)())
    f, D = np.array([120.0, 480.0, 950.0, 300.0, 700.0, 60.0]), np.full(6, 0.4)
    fresh = assemble.pack(swarm, f, D, None, 0.02)
    assert len(assemble._ROWS) == len(swarm)
    cached = assemble.pack(swarm, f, D, None, 0.02)
    for a, b in zip(fresh, cached):
        np.testing.assert_array_equal(a, b)
    for rob in swarm:
        expected = assemble._compute_rows(rob)
        got = assemble.robot_rows(rob)
        for a, b in zip(expected[:4], got[:4]):
            np.testing.assert_array_equal(a, b)
            assert not b.flags.writeable  # a caller cannot change what later batches are packed from
        assert got[4] == expected[4]
    # the packed batch is the caller's own copy
    assert all(a.flags.writeable for a in cached)


def test_packed_rows_keyed_exactly_signed_zero_and_bounded(robot, monkeypatch):
    monkeypatch.setattr(assemble, "_ROWS", type(assemble._ROWS)())
    plus = robot.replace(terrain=dataclasses.replace(robot.terrain, slope_rad=0.0))
    minus = robot.replace(terrain=dataclasses.replace(robot.terrain, slope_rad=-0.0))
    assert plus == minus and repr(plus) != repr(minus)  # equal dataclasses, different bits
    gx_plus = assemble.robot_rows(plus)[0][assemble.P_GX]
    gx_minus = assemble.robot_rows(minus)[0][assemble.P_GX]
    assert np.signbit(gx_plus) != np.signbit(gx_minus)
    # numpy's legacy print mode shows float32(0.3) as 0.3: the key must still tell the two apart
    t = robot.terrain
    as_float = robot.replace(terrain=dataclasses.replace(t, restitution=0.3))
    as_f32 = robot.replace(terrain=dataclasses.replace(t, restitution=np.float32(0.3)))
    with np.printoptions(legacy="1.25"):
        assert repr(as_float) == repr(as_f32)
        cn_float = assemble.robot_rows(as_float)[0][assemble.P_CN]
        cn_f32 = assemble.robot_rows(as_f32)[0][assemble.P_CN]
    assert cn_f32 == assemble._compute_rows(as_f32)[0][assemble.P_CN] != cn_float
    monkeypatch.setattr(assemble, "_ROWS_MAX", 3)
    for k in range(5):
        assemble.robot_rows(robot.replace(drive=Drive(voltage_v=100.0 + k)))
    assert len(assemble._ROWS) == 3
    with pytest.raises(ValueError, match="Robot"):
        assemble.robot_rows("not a robot")


# ---- (c) input validation ------------------------------------------------------------------------

@pytest.mark.parametrize("freq", [0.0, -100.0, float("nan"), float("inf"), 4.9, 2501.0])
def test_bad_frequency(robot, freq):
    with pytest.raises(ValueError, match=r"frequency_hz.*\[5, 2500\]"):
        hexlib.walking_speed(robot, freq, 0.5, **SHORT)
    with pytest.raises(ValueError, match="frequency_hz"):
        hexlib.simulate(robot, freq, 0.5, **SHORT)


@pytest.mark.parametrize("duty", [0.0, 1.0, -0.2, 1.5, float("nan")])
def test_bad_duty(robot, duty):
    with pytest.raises(ValueError, match=r"duty_cycle.*\(0, 1\)"):
        hexlib.walking_speed(robot, 500.0, duty, **SHORT)
    with pytest.raises(ValueError, match="duty_cycle"):
        hexlib.simulate(robot, 500.0, duty, **SHORT)


def test_bad_value_inside_array_is_located(robot):
    with pytest.raises(ValueError, match=r"frequency_hz\[2\]"):
        hexlib.walking_speed([robot] * 3, [100.0, 200.0, 3000.0], 0.5, **SHORT)
    with pytest.raises(ValueError, match=r"duty_cycle\[1\]"):
        hexlib.walking_speed([robot] * 3, 100.0, [0.5, 1.0, 0.5], **SHORT)


@pytest.mark.parametrize("freq, duty, name", [
    ([100.0, 200.0, 300.0], 0.5, "frequency_hz"), (100.0, [0.5], "duty_cycle"),
    ([[100.0, 200.0]], 0.5, "frequency_hz"), (np.zeros((2, 1)) + 100, 0.5, "frequency_hz"),
])
def test_mismatched_shapes(robot, freq, duty, name):
    with pytest.raises(ValueError, match=rf"{name} has shape"):
        hexlib.walking_speed([robot, robot], freq, duty, **SHORT)


def test_bad_robot_lists(robot):
    with pytest.raises(ValueError, match="empty"):
        hexlib.walking_speed([], 500.0, 0.5, **SHORT)
    with pytest.raises(ValueError, match=r"robots\[1\].*str"):
        hexlib.walking_speed([robot, "robot"], 500.0, 0.5, **SHORT)
    with pytest.raises(ValueError, match="robots"):
        hexlib.walking_speed(42, 500.0, 0.5, **SHORT)
    with pytest.raises(ValueError, match="robot"):
        hexlib.simulate([robot], 500.0, 0.5, **SHORT)


@pytest.mark.parametrize("kw, name", [
    (dict(window_s=-1.0), "window_s"), (dict(window_s=0.0), "window_s"), (dict(transient_s=float("nan")), "transient_s"),
    (dict(settle_s=-0.01), "settle_s"), (dict(dt_s=1e-3), "dt_s"), (dict(dt_s=0.0), "dt_s"),
    (dict(steps_per_period=1.0), "steps_per_period"), (dict(dt_max_s=0.0), "dt_max_s"),
    (dict(n_phase=3), "n_phase"), (dict(n_phase=36.5), "n_phase"), (dict(n_phase=1000), "n_phase"),
])
def test_bad_settings(robot, kw, name):
    with pytest.raises(ValueError, match=name):
        hexlib.walking_speed(robot, 500.0, 0.5, **{**SHORT, **kw})
    with pytest.raises(ValueError, match=name):
        SimSettings(**kw)


def test_unknown_setting_is_named(robot):
    # a typo'd keyword is a TypeError from the dataclass constructor, naming the keyword
    with pytest.raises(TypeError, match="windows_s"):
        hexlib.walking_speed(robot, 500.0, 0.5, windows_s=0.1)


def test_bad_recording_options(robot):
    with pytest.raises(ValueError, match="record_dt_s"):
        hexlib.simulate(robot, 500.0, 0.5, record_dt_s=-1.0, **SHORT)
    with pytest.raises(ValueError, match="record_every"):
        hexlib.simulate(robot, 500.0, 0.5, record_every=0, **SHORT)


@pytest.mark.parametrize("call", ["walking_speed", "simulate", "record_every"])
def test_integral_floats_accepted_for_integer_settings(robot, call):
    if call == "walking_speed":
        v = hexlib.walking_speed(robot, 500.0, 0.5, n_phase=36.0, return_details=True, **SHORT).speed_mm_s[0]
    elif call == "simulate":
        v = hexlib.simulate(robot, 500.0, 0.5, n_phase=36.0, **SHORT).speed_mm_s
    else:
        v = hexlib.simulate(robot, 500.0, 0.5, record_every=2.0, **SHORT).speed_mm_s
    assert v == hexlib.walking_speed(robot, 500.0, 0.5, **SHORT)[0]


def test_non_numeric_frequency_named(robot):
    with pytest.raises(ValueError, match="frequency_hz"):
        hexlib.walking_speed(robot, "fast", 0.5, **SHORT)


# ---- (d) no NaN; divergence is reported ----------------------------------------------------------

def test_no_nan_for_random_swarm_and_drives():
    rng = np.random.default_rng(2017)
    sw = hexlib.sample_swarm(20, rng)
    f = rng.uniform(50.0, 1000.0, 20)
    D = rng.uniform(0.1, 0.9, 20)
    d = hexlib.walking_speed(sw, f, D, return_details=True, **SHORT)
    for k, a in _details_arrays(d).items():
        assert np.all(np.isfinite(a)), k
    assert np.all(d.phase_std >= 0)
    assert np.all((d.contact_fraction >= 0) & (d.contact_fraction <= 1))
    assert np.all(np.abs(d.speed_mm_s) < 200)
    assert np.all(np.abs(d.mean_pitch_rad) < 0.2) and np.all(np.abs(d.mean_roll_rad) < 0.2)
    np.testing.assert_array_equal(d.frequency_hz, f)
    np.testing.assert_array_equal(d.duty_cycle, D)
    assert np.all(d.n_cycles >= np.ceil(0.05 * f - 1e-9))


@pytest.fixture(scope="module")
def stiff(robot):
    """Valid robot driven at 600 V with 1/20 of the leg damping: at the leg's vertical resonance the
    foot deflection leaves the linear beam model (> 5 mm), which the integrator reports as divergence."""
    from hexlib.params import Drive, LegVariation

    return robot.replace(drive=Drive(voltage_v=600.0), variation=LegVariation(damping_scale=(0.05,) * 6),
                         label="glass-walker")


def test_divergence_raises_with_robot_and_frequency(robot, stiff):
    with pytest.raises(hexlib.SimulationDiverged) as exc:
        hexlib.walking_speed([robot, stiff, robot], [300.0, 250.0, 300.0], 0.5, **SHORT)
    msg = str(exc.value)
    assert "robot 1" in msg and "'glass-walker'" in msg
    assert "frequency_hz=250" in msg and "duty_cycle=0.5" in msg
    assert "1 robot(s) affected: [1]" in msg
    with pytest.raises(hexlib.SimulationDiverged, match=r"simulate.*glass-walker.*frequency_hz=250"):
        hexlib.simulate(stiff, 250.0, 0.5, **SHORT)
    # the other robots of the batch are unaffected
    v = hexlib.walking_speed([robot, robot], [300.0, 300.0], 0.5, **SHORT)
    assert np.all(np.isfinite(v))
    assert issubclass(hexlib.SimulationDiverged, RuntimeError)


def test_check_finite_mechanism(robot):
    robots = [robot, robot.replace(label="nan-bot"), robot.replace(label="blown")]
    out = np.zeros((3, fast.N_OUT))
    out[:, fast.O_SPEED_X] = 1e-3
    sim._check_finite(robots, np.array([100.0, 200.0, 300.0]), np.array([0.5] * 3), out)  # healthy: silent
    out[1, fast.O_SPEED_X] = np.nan
    out[2, fast.O_STATUS] = fast.STATUS_DIVERGED
    out[2, fast.O_T_FAIL] = 0.0123
    with pytest.raises(hexlib.SimulationDiverged) as exc:
        sim._check_finite(robots, np.array([100.0, 200.0, 300.0]), np.array([0.5, 0.25, 0.5]), out)
    msg = str(exc.value)
    assert "robot 1 ('nan-bot')" in msg and "frequency_hz=200" in msg and "duty_cycle=0.25" in msg
    assert "[1, 2]" in msg


# ---- (e) simulate() trajectories -------------------------------------------------------------------

@pytest.fixture(scope="module")
def walking(robot):
    return hexlib.simulate(robot, 450.0, 0.5, **SHORT)


def test_trajectory_shapes_and_ranges(walking, robot):
    tr = walking
    assert isinstance(tr, Trajectory)
    n = tr.time_s.size
    assert n > 100
    shapes = dict(body=(n, 10), q=(n, 6, 2), qdot=(n, 6, 2), foot_world=(n, 6, 3), foot_body=(n, 6, 3),
                  foot_force=(n, 6, 3), gap=(n, 6), contact_mode=(n, 6), voltage=(n, 2), phase=(n,))
    for k, s in shapes.items():
        assert getattr(tr, k).shape == s, k
    assert np.all(np.diff(tr.time_s) > 0)
    np.testing.assert_allclose(np.diff(tr.time_s), np.diff(tr.time_s)[0], rtol=1e-9)
    assert tr.time_s[0] == 0.0
    assert tr.time_s[-1] >= tr.window_start_s + SHORT["window_s"] - 2e-4
    assert tr.drive_start_s == SimSettings().settle_s
    assert tr.drive_start_s < tr.window_start_s <= tr.drive_start_s + SHORT["transient_s"] + 1 / 450.0
    assert set(np.unique(tr.contact_mode)) <= {0, 1, 2}
    assert {0, 1} <= set(np.unique(tr.contact_mode))  # 450 Hz at 100 V: feet leave the ground
    nan = np.isnan(tr.phase)
    assert nan.any() and not nan.all()
    assert np.all(tr.time_s[nan] < tr.drive_start_s + 1e-9)
    assert np.all(tr.time_s[~nan] > tr.drive_start_s - 1e-9)
    ph = tr.phase[~nan]
    assert np.all((ph >= 0) & (ph < 1))
    # phase advances by f * record interval between samples (modulo 1)
    dph = np.diff(ph) % 1.0
    np.testing.assert_allclose(dph, (450.0 * np.diff(tr.time_s[~nan])) % 1.0, atol=1e-9)
    assert np.all((tr.voltage >= 0) & (tr.voltage <= robot.drive.voltage_v + 1e-9))
    assert np.all(tr.voltage[tr.time_s < tr.drive_start_s - tr.dt_s] == 0.0)
    assert tr.voltage[~nan].max() == pytest.approx(robot.drive.voltage_v)
    for a in (tr.body, tr.q, tr.foot_world, tr.foot_force, tr.gap):
        assert np.all(np.isfinite(a))


def test_trajectory_kinematics_consistent(walking):
    tr = walking
    # flat ground: the gap is the foot height
    np.testing.assert_array_equal(tr.gap, tr.foot_world[:, :, 2])
    # force only where in contact; no pulling; airborne feet are above the ground
    air = tr.contact_mode == 0
    assert np.all(tr.foot_force[air] == 0.0)
    assert np.all(tr.foot_force[:, :, 2] >= 0.0)
    assert np.all(tr.gap[~air] < 0.0)
    # world foot = body position + R(roll, pitch) foot_body  (R = Ry(theta) Rx(phi))
    phi, th = tr.body[:, 3], tr.body[:, 4]
    cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(th), np.sin(th)
    R = np.stack([np.stack([ct, st * sf, st * cf], -1), np.stack([0 * ct, cf, -sf], -1),
                  np.stack([-st, ct * sf, ct * cf], -1)], -2)
    world = tr.body[:, None, 0:3] + np.einsum("nij,nkj->nki", R, tr.foot_body)
    np.testing.assert_allclose(world, tr.foot_world, rtol=0, atol=1e-12)
    # feet stay within a few tens of um of the ground and the body near its 8 mm height
    assert np.abs(tr.foot_world[:, :, 2]).max() < 1e-3
    assert np.all(np.abs(tr.body[:, 2] - 8e-3) < 1e-3)
    # the recorded modal velocities integrate to the recorded deflections (first-order check)
    dq = np.diff(tr.q[:, 0, 0])
    dt = np.diff(tr.time_s)
    mid = 0.5 * (tr.qdot[1:, 0, 0] + tr.qdot[:-1, 0, 0])
    assert np.corrcoef(dq / dt, mid)[0, 1] > 0.9


def test_simulate_speed_equals_walking_speed(robot, walking):
    v = hexlib.walking_speed(robot, 450.0, 0.5, **SHORT)
    assert walking.speed_mm_s == v[0]  # bit-identical
    d = hexlib.walking_speed(robot, 450.0, 0.5, return_details=True, **SHORT)
    assert walking.extra["contact_fraction"] == d.contact_fraction[0]
    assert walking.dt_s == d.dt_s[0]
    # the speed is the slope of x over the measured window
    w = walking.time_s >= walking.window_start_s
    slope = np.polyfit(walking.time_s[w], walking.body[w, 0], 1)[0] * 1e3
    assert slope == pytest.approx(v[0], rel=0.1, abs=0.2)


def test_simulate_speed_equals_walking_speed_for_sampled_robot(swarm):
    r = swarm[1]
    tr = hexlib.simulate(r, 777.0, 0.35, **SHORT)
    assert tr.speed_mm_s == hexlib.walking_speed(r, 777.0, 0.35, **SHORT)[0]


# ---- (f) lift-off threshold (spec 4.4) ----------------------------------------------------------

def test_below_lift_off_threshold_creeps(robot):
    heavy = robot.replace(
        drive=Drive(voltage_v=60.0),
        body=dataclasses.replace(robot.body, chassis_mass_kg=4e-3),
        leg=dataclasses.replace(robot.leg, alpha_rad=math.radians(15.0), beta_rad=math.radians(15.0)))
    fs = np.array([50.0, 100.0, 300.0, 350.0])
    d = hexlib.walking_speed([heavy] * fs.size, fs, 0.5, return_details=True, **SHORT)
    assert np.all(np.abs(d.speed_mm_s) < 0.5), d.speed_mm_s
    assert np.all(d.contact_fraction > 0.999), d.contact_fraction  # feet never leave the ground


def test_nominal_drive_lifts_feet(robot):
    fs = np.array([200.0, 450.0, 650.0, 800.0, 900.0])
    d = hexlib.walking_speed([robot] * fs.size, fs, 0.5, return_details=True, **SHORT)
    assert d.contact_fraction.min() < 0.9
    assert np.all(d.contact_fraction < 0.95)
    assert np.abs(d.speed_mm_s).max() > 1.0  # mm/s speeds once the feet leave the ground


# ---- (g) time-step convergence -------------------------------------------------------------------

# At the calibrated drive (115 V, since 2026-12-16) the 1000 Hz point is no longer monotone: errors at
# dt 2e-5 / 1e-5 of +0.038 / -0.048 mm/s around 3.31 mm/s (both within the 2 % and 5 % bounds). The rule
# is kept unchanged as a strict expected failure there (see tests/test_reference.py for the same finding).
@pytest.mark.parametrize("freq", [900.0, pytest.param(1000.0, marks=pytest.mark.xfail(
    strict=True, reason="not monotone in dt at the calibrated 115 V drive: +0.038 / -0.048 mm/s at 2e-5 / 1e-5"))])
def test_time_step_convergence(robot, freq):
    """Regular gait points: dt = 1e-5 within 2 % of dt = 2.5e-6, and dt = 2e-5 is further off.

    Uses the spec's measurement definition (discard 0.25 s, fit over 0.5 s, spec 1.7).  With a
    0.15 s / 0.2 s window the 1000 Hz point is not monotone (errors at 2e-5 / 1e-5 of +0.018 / -0.026
    mm/s around 3.15 mm/s): the window is then too short for the ~0.3 % dt-noise of the contact events.
    """
    kw = dict(transient_s=0.25, window_s=0.5)
    v = {dt: hexlib.walking_speed(robot, freq, 0.5, dt_s=dt, **kw)[0] for dt in (2e-5, 1e-5, 2.5e-6)}
    ref = v[2.5e-6]
    assert abs(ref) > 1.0
    assert abs(v[1e-5] - ref) < 0.02 * abs(ref)
    assert abs(v[2e-5] - ref) > abs(v[1e-5] - ref)
    assert abs(v[2e-5] - ref) < 0.05 * abs(ref)  # spec 1.7 / 4.10: < 5 % spread


def test_auto_time_step_rule(robot):
    f_max = assemble.max_model_frequency_hz(robot)
    assert 1000.0 < f_max < 1500.0  # contact mode sqrt((k_n + K_V) / M_V) / 2 pi ~ 1.33 kHz
    assert assemble.auto_time_step(robot, 500.0, dt_max_s=1e-5) == 1e-5  # capped by dt_max_s
    assert assemble.auto_time_step(robot, 500.0, dt_max_s=1e-4) == pytest.approx(1 / (40 * f_max))
    assert assemble.auto_time_step(robot, 2500.0, dt_max_s=1e-4) == pytest.approx(1 / (40 * 2500.0))
    # walking_speed uses the rule with the settings' dt_max_s; an explicit dt_s overrides it
    s = SimSettings()
    d = hexlib.walking_speed(robot, 500.0, 0.5, return_details=True, **SHORT)
    assert d.dt_s[0] == min(s.dt_max_s, 1 / (s.steps_per_period * f_max))
    d = hexlib.walking_speed(robot, 500.0, 0.5, return_details=True, dt_s=3e-6, **SHORT)
    assert d.dt_s[0] == 3e-6
    # a stiffer floor needs a smaller step
    hard = robot.replace(terrain=dataclasses.replace(robot.terrain, normal_stiffness_n_m=1e5))
    assert assemble.auto_time_step(hard, 500.0) < assemble.auto_time_step(robot, 500.0, dt_max_s=1e-4)


# ---- (h) sensing features -----------------------------------------------------------------------

def test_foot_height_feature_and_cycle_variability(robot):
    still = robot.replace(drive=Drive(voltage_v=0.0), label="still")
    d = hexlib.walking_speed([robot, robot, still], [450.0, 800.0, 450.0], 0.5, return_details=True, **SHORT)
    assert d.phase_mean.shape == (3, 4, 6, 36) and d.phase_deg.shape == (36,)
    for leg in (0, 3, 5):
        for phase in (0.0, 90.0, 270.0):
            z = sensing.FootHeightFeature(leg, phase)(d)
            assert z.shape == (3,)
            assert np.all(np.isfinite(z))
            assert np.all((np.abs(z) > 1e-7) & (np.abs(z) < 1e-4))  # micrometres (leg deflection)
    # the resting robot's feet sit at the static sag (~ +10 um: contact pushes the foot up vs. the
    # unloaded leg) at every phase; driven robots move their feet through the cycle
    zs = d.phase_mean[2, 0]
    assert np.ptp(zs) < 1e-8 and 5e-6 < zs.mean() < 20e-6
    assert np.ptp(d.phase_mean[0, 0, 0]) > 1e-6
    cv = sensing.cycle_variability(d)
    assert cv.shape == (3,)
    assert np.all(np.isfinite(cv)) and np.all(cv >= 0)
    assert cv[2] < 1e-3 * cv[0]  # no drive, no cycle-to-cycle variation
    # feature == the SpeedDetails accessor at the nearest phase bin
    np.testing.assert_array_equal(sensing.FootHeightFeature(2, 101.0)(d), d.phase_mean[:, 0, 2, 10])


def test_feature_validation():
    with pytest.raises(ValueError, match="leg"):
        sensing.FootHeightFeature(6, 90.0)
    with pytest.raises(ValueError, match="phase_deg"):
        sensing.FootHeightFeature(0, 360.0)
    with pytest.raises(ValueError, match="measure"):
        sensing.FootPhaseFeature(measure="y", leg=0, phase_deg=90.0)
