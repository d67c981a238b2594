"""Particle Swarm Optimisation (eq. 5), search space, result object and plotting."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from hexlib.optimize import (  # noqa: E402
    HISTORY_COLUMNS,
    BumpSwarm,
    ParticleSwarm,
    SearchSpace,
    Sphere,
    initial_positions,
)


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


# --------------------------------------------------------------- textbook check
@pytest.mark.parametrize(
    "weights",
    [
        {},  # Table I
        {"w_inertia": 0.7298, "w_swarm": 1.49618, "w_self": 1.49618},  # Clerc-Kennedy constriction
    ],
)
def test_sphere_2d_reaches_zero(weights):
    sphere = Sphere(20, center=(0.3, 0.6))
    space = SearchSpace()
    for seed in range(3):
        res = ParticleSwarm(**weights).run(sphere, 80, rng=np.random.default_rng(seed))
        best = res.best_speed_mm_s_.max()
        assert best > -1e-6  # squared unit distance to the optimum
        i = int(np.argmax(res.best_speed_mm_s_))
        np.testing.assert_allclose(space.to_unit(res.best_params_[i]), sphere.center, atol=1e-3)


def test_update_equation_matches_eq5_by_hand():
    """Replay the random draws and check one velocity/position update exactly."""
    space = SearchSpace()
    sphere = Sphere(4, center=(0.5, 0.5))
    x0 = space.from_unit(np.array([[0.3, 0.4], [0.6, 0.55], [0.45, 0.7], [0.52, 0.48]]))
    pso = ParticleSwarm(w_swarm=0.4, w_self=0.2, w_inertia=0.1)
    res = pso.run(sphere, 3, rng=np.random.default_rng(42), init=x0)

    rng = np.random.default_rng(42)  # init given: the first draws are r1, r2 of iteration 1
    u0 = space.to_unit(x0)
    v0 = -np.sum((u0 - 0.5) ** 2, axis=1)
    g = u0[np.argmax(v0)]
    r1, r2 = rng.random((4, 2)), rng.random((4, 2))
    vel1 = 0.4 * r1 * (g - u0) + 0.2 * r2 * (u0 - u0)  # personal best = start at iteration 0
    u1 = u0 + vel1
    h1 = res.history[res.history.iteration == 1].sort_values("robot")
    np.testing.assert_allclose(h1[["frequency_hz", "duty_cycle"]].to_numpy(), space.from_unit(u1), rtol=1e-12)

    v1 = -np.sum((u1 - 0.5) ** 2, axis=1)
    better = v1 > v0
    p = np.where(better[:, None], u1, u0)
    pv = np.where(better, v1, v0)
    g = p[np.argmax(pv)]
    r1, r2 = rng.random((4, 2)), rng.random((4, 2))
    u2 = u1 + 0.1 * vel1 + 0.4 * r1 * (g - u1) + 0.2 * r2 * (p - u1)
    h2 = res.history[res.history.iteration == 2].sort_values("robot")
    np.testing.assert_allclose(h2[["frequency_hz", "duty_cycle"]].to_numpy(), space.from_unit(u2), rtol=1e-12)


# --------------------------------------------------------------- heterogeneous swarm
def test_pso_improves_mean_speed_on_bump_swarm():
    for seed in range(3):
        swarm = BumpSwarm(30, np.random.default_rng(seed))
        res = ParticleSwarm().run(swarm, 25, rng=np.random.default_rng(100 + seed))
        mean = res.mean_speed_per_iteration()
        assert mean.iloc[-5:].mean() > mean.iloc[0] + 1.0
        assert np.all(res.best_speed_mm_s_ <= swarm.optimum_speed_ + 1e-12)
        assert res.best_speed_mm_s_.mean() > 0.5 * swarm.optimum_speed_.mean()


def test_same_seed_same_history_different_seed_differs():
    swarm = BumpSwarm(15, np.random.default_rng(0), noise_mm_s=0.2)
    a = ParticleSwarm().run(swarm, 10, rng=np.random.default_rng(7))
    b = ParticleSwarm().run(swarm, 10, rng=np.random.default_rng(7))
    c = ParticleSwarm().run(swarm, 10, rng=np.random.default_rng(8))
    pd.testing.assert_frame_equal(a.history, b.history)
    np.testing.assert_array_equal(a.best_params_, b.best_params_)
    assert not a.history["speed_mm_s"].equals(c.history["speed_mm_s"])


def test_result_object_contents():
    swarm = BumpSwarm(12, np.random.default_rng(1))
    pso = ParticleSwarm(w_swarm=0.5)
    res = pso.run(swarm, 8, rng=np.random.default_rng(2))
    h = res.history
    assert tuple(h.columns) == HISTORY_COLUMNS
    assert len(h) == 8 * 12
    assert res.n_trials_ == 8 * 12 == res.n_iterations * res.n_robots
    assert res.algorithm == "ParticleSwarm"
    assert res.config == pso.get_params() and res.config["w_swarm"] == 0.5
    assert res.groups_ is None and res.clustering_ is None
    assert (h["group"] == -1).all() and h["accepted"].isna().all()
    assert str(h["accepted"].dtype) == "boolean"
    assert res.best_params_.shape == (12, 2) and res.best_speed_mm_s_.shape == (12,)
    # personal best = running maximum of each robot's measured speed
    running = h.groupby("robot")["speed_mm_s"].cummax()
    np.testing.assert_allclose(h["best_speed_mm_s"], running)
    # final best = best row of the history, with its parameters
    for r in range(12):
        hr = h[h.robot == r]
        row = hr.loc[hr["speed_mm_s"].idxmax()]
        assert res.best_speed_mm_s_[r] == row["speed_mm_s"]
        np.testing.assert_array_equal(res.best_params_[r], [row["frequency_hz"], row["duty_cycle"]])
        last = hr[hr.iteration == 7].iloc[0]
        np.testing.assert_array_equal(res.best_params_[r], [last["best_frequency_hz"], last["best_duty_cycle"]])
    m = res.mean_speed_per_iteration()
    assert list(m.index) == list(range(8))
    np.testing.assert_allclose(m.iloc[3], h[h.iteration == 3]["speed_mm_s"].mean())
    assert res.wall_time_s >= 0
    assert "ParticleSwarm" in repr(res)


def test_initial_positions_are_shared_and_within_bounds():
    space = SearchSpace()
    x0 = initial_positions(space, 10, np.random.default_rng(3))
    assert x0.shape == (10, 2)
    assert np.all(x0 >= space.lower) and np.all(x0 <= space.upper)
    swarm = BumpSwarm(10, np.random.default_rng(4))
    res = ParticleSwarm().run(swarm, 3, rng=np.random.default_rng(5), init=x0)
    np.testing.assert_array_equal(res.initial_positions(), x0)
    res2 = ParticleSwarm(w_self=0.9).run(swarm, 3, rng=np.random.default_rng(6), init=res)
    np.testing.assert_array_equal(res2.initial_positions(), x0)


# --------------------------------------------------------------- boundary rule
def test_search_space_reflect_and_clip_rules():
    refl = SearchSpace(boundary="reflect")
    u, v = refl.enforce_unit(np.array([[1.2, -0.3], [2.3, 0.5]]), np.array([[0.5, -0.4], [1.0, 0.1]]))
    np.testing.assert_allclose(u, [[0.8, 0.3], [0.3, 0.5]])
    np.testing.assert_allclose(v, [[-0.5, 0.4], [1.0, 0.1]])  # odd number of reflections flips
    clip = SearchSpace(boundary="clip")
    u, v = clip.enforce_unit(np.array([[1.2, -0.3], [0.4, 0.5]]), np.array([[0.5, -0.4], [0.2, 0.1]]))
    np.testing.assert_allclose(u, [[1.0, 0.0], [0.4, 0.5]])
    np.testing.assert_allclose(v, [[0.0, 0.0], [0.2, 0.1]])
    x = refl.enforce(np.array([[1100.0, 0.95], [10.0, 0.05]]))
    np.testing.assert_allclose(x, [[900.0, 0.85], [90.0, 0.15]])


@pytest.mark.parametrize("boundary", ["reflect", "clip"])
def test_positions_stay_within_bounds_under_divergent_weights(boundary):
    space = SearchSpace(frequency_hz=(100.0, 800.0), duty_cycle=(0.2, 0.8), boundary=boundary)
    swarm = BumpSwarm(20, np.random.default_rng(0), center=(0.0, 1.0))  # optima at the corner
    pso = ParticleSwarm(w_swarm=3.0, w_self=3.0, w_inertia=1.3, space=space)
    h = pso.run(swarm, 30, rng=np.random.default_rng(1)).history
    f, d = h["frequency_hz"].to_numpy(), h["duty_cycle"].to_numpy()
    assert f.min() >= 100.0 and f.max() <= 800.0
    assert d.min() >= 0.2 and d.max() <= 0.8
    on_wall = np.isclose(f, 100.0) | np.isclose(f, 800.0) | np.isclose(d, 0.2) | np.isclose(d, 0.8)
    if boundary == "clip":
        assert on_wall.mean() > 0.1  # clipping parks particles on the walls
    else:
        assert on_wall.mean() < 0.05  # reflection sends them back inside


def test_single_parameter_variant_keeps_duty_fixed():
    space = SearchSpace(parameters=("frequency_hz",), fixed={"duty_cycle": 0.35})
    swarm = BumpSwarm(10, np.random.default_rng(2))
    h = ParticleSwarm(space=space).run(swarm, 10, rng=np.random.default_rng(3)).history
    assert (h["duty_cycle"] == 0.35).all()
    assert h["frequency_hz"].nunique() > 10
    default = SearchSpace(parameters=("duty_cycle",))
    assert default.fixed == {"frequency_hz": 525.0}


# --------------------------------------------------------------- plotting
def test_trajectory_and_mean_plots_return_labelled_axes():
    swarm = BumpSwarm(5, np.random.default_rng(0))
    a = ParticleSwarm().run(swarm, 6, rng=np.random.default_rng(1))
    b = ParticleSwarm(w_self=0.6).run(swarm, 6, rng=np.random.default_rng(1))
    from hexlib.book.plotting import plot_mean_speed, plot_speed_trajectories

    ax = plot_speed_trajectories(a)
    assert len(ax.get_lines()) == 5
    assert "mm/s" in ax.get_ylabel() and "Iteration" in ax.get_xlabel()

    ax = plot_mean_speed({"PSO": a, "PSO w_self=0.6": b})
    assert len(ax.get_lines()) == 2
    np.testing.assert_allclose(ax.get_lines()[0].get_ydata(), a.mean_speed_per_iteration().to_numpy())


def test_scalar_rand_reading_draws_one_factor_per_robot_and_term():
    """rand="scalar": the paper's rand(1) as one draw per robot and term, shared by both dimensions."""
    space = SearchSpace()
    sphere = Sphere(4, center=(0.5, 0.5))
    x0 = space.from_unit(np.array([[0.3, 0.4], [0.6, 0.55], [0.45, 0.7], [0.52, 0.48]]))
    res = ParticleSwarm(rand="scalar").run(sphere, 2, rng=np.random.default_rng(42), init=x0)
    rng = np.random.default_rng(42)
    u0 = space.to_unit(x0)
    g = u0[np.argmax(-np.sum((u0 - 0.5) ** 2, axis=1))]
    r1, _r2 = rng.random((4, 1)), rng.random((4, 1))
    u1 = u0 + 0.4 * r1 * (g - u0)
    h1 = res.history[res.history.iteration == 1].sort_values("robot")
    np.testing.assert_allclose(h1[["frequency_hz", "duty_cycle"]].to_numpy(), space.from_unit(u1), rtol=1e-12)
    with pytest.raises(ValueError, match="rand"):
        ParticleSwarm(rand="vector")
