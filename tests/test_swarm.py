"""Heterogeneous swarms (hexlib.sample_swarm)."""

import dataclasses

import numpy as np
import pytest

import hexlib
from hexlib.model import assemble
from hexlib.params import Robot

SHORT = dict(transient_s=0.05, window_s=0.05)
PHYSICS_TERRAIN_FIELDS = ("normal_stiffness_n_m", "tangential_stiffness_n_m", "restitution", "mu_static",
                          "mu_kinetic", "slope_rad", "roughness_rms_m", "roughness_corr_m")


def _modes_arrays(robot):
    m = assemble.leg_modes(robot)
    return {f.name: getattr(m, f.name) for f in dataclasses.fields(m)}


def test_same_seed_same_swarm():
    a = hexlib.sample_swarm(8, np.random.default_rng(123))
    b = hexlib.sample_swarm(8, np.random.default_rng(123))
    assert len(a) == 8 and all(isinstance(r, Robot) for r in a)
    assert a == b
    assert [r.label for r in a] == [f"robot{k:03d}" for k in range(8)]


def test_different_seeds_differ_and_robots_differ_within_swarm():
    a = hexlib.sample_swarm(5, np.random.default_rng(1))
    b = hexlib.sample_swarm(5, np.random.default_rng(2))
    for ra, rb in zip(a, b):
        assert ra.variation != rb.variation
        assert ra.body.chassis_mass_kg != rb.body.chassis_mass_kg
        assert ra.terrain != rb.terrain
    # robots of one swarm differ from each other
    eis = {r.variation.ei_scale for r in a}
    assert len(eis) == 5


def test_generator_state_advances():
    rng = np.random.default_rng(5)
    a = hexlib.sample_swarm(3, rng)
    b = hexlib.sample_swarm(3, rng)
    assert a[0].variation != b[0].variation


def test_prefix_property():
    """Robot k does not depend on how many robots are drawn after it."""
    a = hexlib.sample_swarm(3, np.random.default_rng(9))
    b = hexlib.sample_swarm(6, np.random.default_rng(9))
    assert a == b[:3]


def test_terrain_flag_keeps_base_terrain_and_fabrication():
    a = hexlib.sample_swarm(4, np.random.default_rng(11), terrain=True)
    b = hexlib.sample_swarm(4, np.random.default_rng(11), terrain=False)
    base = hexlib.nominal_robot()
    for ra, rb in zip(a, b):
        assert rb.terrain == base.terrain
        assert ra.variation == rb.variation and ra.body == rb.body


@pytest.mark.parametrize("seed", [0, 3])
def test_zero_diversity_is_physically_the_base_robot(seed):
    base = hexlib.nominal_robot()
    swarm = hexlib.sample_swarm(4, np.random.default_rng(seed), diversity=0.0)
    ref = _modes_arrays(base)
    for r in swarm:
        got = _modes_arrays(r)
        for k in ref:
            np.testing.assert_array_equal(got[k], ref[k], err_msg=k)
        assert r.body == base.body
        assert np.all(np.asarray(r.variation.alpha_offset_rad) == 0.0)
        assert r.variation == base.variation  # -0.0 == 0.0
        for f in PHYSICS_TERRAIN_FIELDS:
            assert getattr(r.terrain, f) == pytest.approx(getattr(base.terrain, f), rel=1e-14, abs=0.0), f
        assert assemble.total_mass(r) == assemble.total_mass(base)
    v = hexlib.walking_speed([base] + swarm, 500.0, 0.5, **SHORT)
    np.testing.assert_allclose(v[1:], v[0], rtol=1e-5)


def test_zero_diversity_terrain_bit_identical():
    base = hexlib.nominal_robot()
    r = hexlib.sample_swarm(1, np.random.default_rng(0), diversity=0.0)[0]
    for f in PHYSICS_TERRAIN_FIELDS:
        assert getattr(r.terrain, f) == getattr(base.terrain, f), f


def test_diversity_scales_spreads():
    def spreads(d, seed):
        sw = hexlib.sample_swarm(200, np.random.default_rng(seed), diversity=d)
        ei = np.array([r.variation.ei_scale for r in sw])
        al = np.array([r.variation.alpha_offset_rad for r in sw])
        mass = np.array([r.body.chassis_mass_kg for r in sw])
        mus = np.array([r.terrain.mu_static for r in sw])
        return ei.std(), al.std(), mass.std(), np.abs(mus - 0.5).mean()

    s1 = spreads(1.0, 42)
    # nominal spread: ei_scale ~ N(1, 0.10) clipped at 3 sigma; alpha offset ~ N(0, 4 deg)
    assert s1[0] == pytest.approx(0.10, rel=0.1)
    assert s1[1] == pytest.approx(np.radians(4.0), rel=0.1)
    for d in (0.5, 2.0):
        # same seed: the same normal draws, so spreads scale exactly (clip limits scale too)
        sd = spreads(d, 42)
        for a, b in zip(sd[:3], s1[:3]):
            assert a == pytest.approx(d * b, rel=1e-9)
        # different seed: still roughly proportional
        sx = spreads(d, 7)
        for a, b in zip(sx[:3], s1[:3]):
            assert a == pytest.approx(d * b, rel=0.15)
    # terrain ranges widen with diversity too (distance of mu_s from nominal)
    assert spreads(0.5, 42)[3] < s1[3] < spreads(2.0, 42)[3]


def test_diversity_respects_clip_limits():
    sw = hexlib.sample_swarm(200, np.random.default_rng(4), diversity=1.0)
    ei = np.array([r.variation.ei_scale for r in sw])
    assert ei.min() >= 0.7 and ei.max() <= 1.3
    sw2 = hexlib.sample_swarm(200, np.random.default_rng(4), diversity=0.5)
    ei2 = np.array([r.variation.ei_scale for r in sw2])
    assert ei2.min() >= 0.85 and ei2.max() <= 1.15


@pytest.mark.parametrize("rng", [None, 42, np.random.RandomState(0), np.random.default_rng])
def test_rejects_non_generator_rng(rng):
    with pytest.raises(ValueError, match="rng"):
        hexlib.sample_swarm(3, rng)


@pytest.mark.parametrize("n", [0, -1, 2.5, True, "3"])
def test_rejects_bad_n_valueerror(n):
    with pytest.raises(ValueError, match=r"n=.*integer >= 1"):
        hexlib.sample_swarm(n, np.random.default_rng(0))


@pytest.mark.parametrize("d", [-0.1, float("nan"), float("inf"), 6.0])
def test_rejects_bad_diversity(d):
    with pytest.raises(ValueError, match="diversity"):
        hexlib.sample_swarm(3, np.random.default_rng(0), diversity=d)


def test_rejects_bad_base():
    with pytest.raises(ValueError, match="base"):
        hexlib.sample_swarm(3, np.random.default_rng(0), base="nominal")


def test_sampled_robots_are_valid_and_varied():
    sw = hexlib.sample_swarm(30, np.random.default_rng(2024))
    fv = np.array([assemble.leg_modes(r).freq_v_hz for r in sw])
    assert np.all(np.isfinite(fv))
    assert 0.02 < fv.std() / fv.mean() < 0.3  # fabrication scatter moves the resonances
    ks = np.array([r.terrain.normal_stiffness_n_m for r in sw])
    assert ks.min() >= 10**3.3 and ks.max() <= 10**5.3
    assert all(r.terrain.mu_kinetic < r.terrain.mu_static for r in sw)


@pytest.mark.parametrize("freq, duty", [(150.0, 0.3), (450.0, 0.5), (800.0, 0.7)])
def test_sampled_swarm_gives_finite_speeds(freq, duty):
    sw = hexlib.sample_swarm(30, np.random.default_rng(77))
    d = hexlib.walking_speed(sw, freq, duty, return_details=True, **SHORT)
    assert d.speed_mm_s.shape == (30,)
    assert np.all(np.isfinite(d.speed_mm_s))
    assert np.all(np.abs(d.speed_mm_s) < 200.0)
    assert np.all((d.contact_fraction >= 0) & (d.contact_fraction <= 1))
    assert np.unique(np.round(d.speed_mm_s, 6)).size > 20  # the robots really are different
