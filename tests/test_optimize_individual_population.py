"""Individual (eq. 1) and Population (eq. 2) algorithms."""

import numpy as np
import pandas as pd
import pytest

from hexlib.optimize import BumpSwarm, IndividualAlgorithm, PopulationAlgorithm, SearchSpace, SwarmObjective


class LinearSwarm(SwarmObjective):
    """speed_i = a_i + c_f * f + c_d * D (physical units), a user-defined objective."""

    def __init__(self, offsets, c_f=0.01, c_d=5.0):
        super().__init__()
        self.offsets = np.asarray(offsets, float)
        self.c_f, self.c_d = c_f, c_d

    @property
    def n_robots(self):
        return len(self.offsets)

    def _speed(self, f, d, need_feature):
        return self.offsets + self.c_f * f + self.c_d * d, None


X0 = np.array([[300.0, 0.4], [500.0, 0.5], [650.0, 0.35]])


def _positions(res, k):
    h = res.history
    return h[h.iteration == k].sort_values("robot")[["frequency_hz", "duty_cycle"]].to_numpy()


def _speeds(res, k):
    h = res.history
    return h[h.iteration == k].sort_values("robot")["speed_mm_s"].to_numpy()


def test_paper_defaults():
    ind = IndividualAlgorithm()
    assert ind.alpha == (10.0, 0.01) and ind.noise == (0.1, 0.001)
    pop = PopulationAlgorithm()
    assert pop.alpha == (10.0, 0.01) and pop.noise == (0.1, 0.001)


# --------------------------------------------------------------- eq. (1)
def test_individual_follows_eq1_exactly():
    obj = LinearSwarm([0.0, 1.0, 2.0])
    alg = IndividualAlgorithm(alpha=(10.0, 0.01), noise=(0.1, 0.001), first_step=(20.0, 0.05))
    res = alg.run(obj, 5, rng=np.random.default_rng(0), init=X0)
    rng = np.random.default_rng(0)
    x1 = X0 + rng.uniform(-1, 1, (3, 2)) * [20.0, 0.05]  # documented first step
    np.testing.assert_allclose(_positions(res, 1), x1)
    x_prev, x = X0, x1
    for k in (2, 3, 4):
        v, v_prev = _speeds(res, k - 1), _speeds(res, k - 2)
        noise = rng.uniform(-1, 1, (3, 2)) * [0.1, 0.001]
        assert np.all(np.abs(noise) <= [0.1, 0.001])
        raw = x + np.array([10.0, 0.01]) * (v - v_prev)[:, None] / (x - x_prev) + noise
        expected = SearchSpace().enforce(raw)
        np.testing.assert_allclose(_positions(res, k), expected, rtol=1e-12)
        x_prev, x = x, expected


def test_individual_single_parameter_climbs_linear_slope():
    space = SearchSpace(parameters=("frequency_hz",), fixed={"duty_cycle": 0.5})
    obj = LinearSwarm([0.0, 0.5, 1.0], c_f=0.02)
    res = IndividualAlgorithm(noise=0.0, space=space).run(obj, 8, rng=np.random.default_rng(1), init=X0)
    f = res.speed_matrix("frequency_hz").to_numpy()
    # slope is exactly c_f, so every eq.-(1) step adds alpha * c_f = 0.2 Hz
    np.testing.assert_allclose(np.diff(f[1:], axis=0), 0.2, rtol=1e-6)
    assert (res.history["duty_cycle"] == 0.5).all()
    assert res.mean_speed_per_iteration().iloc[1:].is_monotonic_increasing  # after the random first step


def test_individual_division_guard_when_parameter_does_not_change():
    obj = LinearSwarm([0.0, 1.0, 2.0])
    res = IndividualAlgorithm(noise=0.0, first_step=0.0).run(obj, 6, rng=np.random.default_rng(2), init=X0)
    h = res.history
    assert np.all(np.isfinite(h[["frequency_hz", "duty_cycle", "speed_mm_s"]].to_numpy()))
    for k in range(6):
        np.testing.assert_array_equal(_positions(res, k), X0)
    # only duty frozen (single-parameter run): frequency still moves, no NaN
    space = SearchSpace(parameters=("frequency_hz",))
    res = IndividualAlgorithm(space=space).run(obj, 6, rng=np.random.default_rng(2), init=X0)
    assert np.all(np.isfinite(res.history["frequency_hz"])) and res.history["frequency_hz"].nunique() > 3


def test_individual_noise_only_steps_are_bounded():
    obj = LinearSwarm(np.zeros(20))
    x0 = np.column_stack([np.linspace(200, 800, 20), np.linspace(0.3, 0.7, 20)])
    res = IndividualAlgorithm(alpha=0.0, noise=(0.1, 0.001)).run(obj, 10, rng=np.random.default_rng(3), init=x0)
    steps = np.abs(np.diff(res.history.pivot(index="iteration", columns="robot", values="frequency_hz").to_numpy()[1:], axis=0))
    dsteps = np.abs(np.diff(res.history.pivot(index="iteration", columns="robot", values="duty_cycle").to_numpy()[1:], axis=0))
    assert steps.max() <= 0.1 and steps.max() > 0.05
    assert dsteps.max() <= 0.001 + 1e-15 and dsteps.max() > 0.0005


def test_individual_stays_in_bounds_and_is_deterministic():
    swarm = BumpSwarm(10, np.random.default_rng(4), noise_mm_s=0.1)
    alg = IndividualAlgorithm(alpha=(1e5, 10.0))  # violent steps to hit the walls
    a = alg.run(swarm, 15, rng=np.random.default_rng(5))
    b = alg.run(swarm, 15, rng=np.random.default_rng(5))
    pd.testing.assert_frame_equal(a.history, b.history)
    h = a.history
    assert h["frequency_hz"].between(50, 1000).all() and h["duty_cycle"].between(0.1, 0.9).all()
    assert a.n_trials_ == 150


# --------------------------------------------------------------- eq. (2)
def test_population_follows_eq2_exactly():
    obj = LinearSwarm([0.0, 3.0, -1.0])
    res = PopulationAlgorithm().run(obj, 4, rng=np.random.default_rng(6), init=X0)
    rng = np.random.default_rng(6)
    x = X0
    for k in (1, 2, 3):
        v = _speeds(res, k - 1)
        noise = rng.uniform(-1, 1, (3, 2)) * [0.1, 0.001]
        raw = x + np.array([10.0, 0.01]) * (v.mean() - v)[:, None] / (x.mean(axis=0) - x) + noise
        expected = SearchSpace().enforce(raw)  # documented boundary rule (reflect)
        np.testing.assert_allclose(_positions(res, k), expected, rtol=1e-12)
        x = expected


def test_population_guard_for_robot_at_swarm_mean():
    obj = LinearSwarm([0.0, 1.0, 2.0])
    x0 = np.array([[300.0, 0.3], [500.0, 0.5], [700.0, 0.7]])  # robot 1 sits at the mean
    res = PopulationAlgorithm(noise=0.0).run(obj, 2, rng=np.random.default_rng(7), init=x0)
    x1 = _positions(res, 1)
    np.testing.assert_array_equal(x1[1], x0[1])  # slope term skipped, no noise
    assert np.all(np.isfinite(x1)) and not np.allclose(x1[0], x0[0])
    one = PopulationAlgorithm(noise=0.0).run(LinearSwarm([1.0]), 5, rng=np.random.default_rng(7), init=x0[:1])
    assert (one.history["frequency_hz"] == 300.0).all()


def test_population_deterministic_and_result_contents():
    swarm = BumpSwarm(8, np.random.default_rng(8))
    a = PopulationAlgorithm().run(swarm, 12, rng=np.random.default_rng(9))
    b = PopulationAlgorithm().run(swarm, 12, rng=np.random.default_rng(9))
    pd.testing.assert_frame_equal(a.history, b.history)
    assert a.algorithm == "PopulationAlgorithm" and a.n_trials_ == 96
    np.testing.assert_allclose(a.best_speed_mm_s_, a.history.groupby("robot")["speed_mm_s"].max())


@pytest.mark.parametrize("cls", [IndividualAlgorithm, PopulationAlgorithm])
def test_max_step_caps_slope_term(cls):
    obj = LinearSwarm([0.0, 4.0, 9.0], c_f=1.0)
    res = cls(noise=0.0, max_step=(5.0, 0.01)).run(obj, 6, rng=np.random.default_rng(10), init=X0)
    f = res.speed_matrix("frequency_hz").to_numpy()
    start = 2 if cls is IndividualAlgorithm else 1  # eq. (1) slope steps start at iteration 2
    assert np.abs(np.diff(f[start - 1:], axis=0)).max() <= 5.0 + 1e-9
