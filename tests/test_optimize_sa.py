"""Simulated Annealing (Sec. IV-A, eq. 4)."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import pytest  # noqa: E402

from hexlib.optimize import BumpSwarm, ParticleSwarm, SearchSpace, SimulatedAnnealing, Sphere  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def test_sa_finds_single_robot_optimum():
    space = SearchSpace()
    for seed in range(5):
        robot = BumpSwarm(1, np.random.default_rng(seed))
        res = SimulatedAnnealing().run(robot, rng=np.random.default_rng(10 + seed))
        assert res.n_iterations == 100 and res.n_trials_ == 100
        assert res.best_speed_mm_s_[0] >= 0.97 * robot.optimum_speed_[0]
        dist = np.linalg.norm(space.to_unit(res.best_params_[0]) - robot.centers_[0])
        assert dist < 0.06  # within 6 % of the parameter ranges
        # it really moved: the start was far from the optimum in most seeds
        start = space.to_unit(res.initial_positions()[0])
        assert dist < np.linalg.norm(start - robot.centers_[0]) or dist < 0.02


def test_sa_on_one_robot_of_a_swarm_via_subset():
    swarm = BumpSwarm(8, np.random.default_rng(3))
    one = swarm.subset([5])
    assert one.n_robots == 1
    np.testing.assert_allclose(one.optimum_params_, swarm.optimum_params_[[5]])
    res = SimulatedAnnealing().run(one, 100, rng=np.random.default_rng(0))
    assert res.best_speed_mm_s_[0] >= 0.95 * swarm.optimum_speed_[5]


def test_per_step_temperature_schedule():
    sa = SimulatedAnnealing(t_initial=1.0, t_final=0.01, cooling=0.9)
    res = sa.run(BumpSwarm(3, np.random.default_rng(0)), 100, rng=np.random.default_rng(1))
    h = res.history
    temp = h[h.robot == 0].sort_values("iteration")["temperature"].to_numpy()
    # iteration 0 is the start point; step k >= 1 decides at max(Tf, Ti * 0.9**(k - 1))
    expected = np.maximum(0.01, 0.9 ** np.r_[0, np.arange(99)])
    np.testing.assert_allclose(temp, expected)
    np.testing.assert_allclose(temp, sa.temperatures(100))
    assert temp[0] == temp[1] == 1.0
    assert temp[44] > 0.01 and temp[45] == 0.01 and temp[-1] == 0.01  # 0.9**44 < 0.01: clamped
    # all robots share the schedule
    assert (h.groupby("iteration")["temperature"].nunique() == 1).all()


def test_on_accept_temperature_schedule():
    res = SimulatedAnnealing(schedule="on_accept").run(
        BumpSwarm(4, np.random.default_rng(2)), 60, rng=np.random.default_rng(3)
    )
    h = res.history
    for r in range(4):
        hr = h[h.robot == r].sort_values("iteration")
        t, acc = hr["temperature"].to_numpy(), hr["accepted"].to_numpy(dtype=bool)
        for k in range(1, 59):
            expected = max(0.01, 0.9 * t[k]) if acc[k] else t[k]
            assert t[k + 1] == pytest.approx(expected)
        assert t[-1] == pytest.approx(max(0.01, 0.9 ** acc[1:-1].sum()))


def test_metropolis_acceptance_and_chain_bookkeeping():
    swarm = BumpSwarm(6, np.random.default_rng(4))
    res = SimulatedAnnealing().run(swarm, 80, rng=np.random.default_rng(5))
    h = res.history
    assert str(h["accepted"].dtype) == "boolean" and not h["accepted"].isna().any()
    assert h[h.iteration == 0]["accepted"].all()
    for r in range(6):
        hr = h[h.robot == r].sort_values("iteration")
        acc = hr["accepted"].to_numpy(dtype=bool)
        tried = hr["speed_mm_s"].to_numpy()
        cur = hr["current_speed_mm_s"].to_numpy()
        prev = cur[:-1]
        # improvements are always accepted
        assert np.all(acc[1:][tried[1:] > prev])
        # the chain moves exactly to accepted trials and stays otherwise
        np.testing.assert_array_equal(cur[1:], np.where(acc[1:], tried[1:], prev))
        x_cur = hr[["current_frequency_hz", "current_duty_cycle"]].to_numpy()
        x_try = hr[["frequency_hz", "duty_cycle"]].to_numpy()
        np.testing.assert_array_equal(x_cur[1:][acc[1:]], x_try[1:][acc[1:]])
    np.testing.assert_array_equal(res.extra["n_accepted"], h[h.iteration > 0].groupby("robot")["accepted"].sum())


def test_temperature_controls_acceptance_of_worse_steps():
    swarm = BumpSwarm(10, np.random.default_rng(6))
    cold = SimulatedAnnealing(t_initial=1e-9, t_final=1e-9).run(swarm, 40, rng=np.random.default_rng(7)).history
    hot = SimulatedAnnealing(t_initial=1e6, t_final=1e6).run(swarm, 40, rng=np.random.default_rng(7)).history

    def worse_accept_rate(h):
        h = h.sort_values(["robot", "iteration"])
        prev = h.groupby("robot")["current_speed_mm_s"].shift(1)
        worse = h["speed_mm_s"] < prev - 1e-9
        return h.loc[worse, "accepted"].astype(bool).mean()

    assert worse_accept_rate(cold) == 0.0
    assert worse_accept_rate(hot) > 0.95
    # cold chain never goes downhill
    assert (cold.sort_values(["robot", "iteration"]).groupby("robot")["current_speed_mm_s"].diff().dropna() >= 0).all()


def test_sa_deterministic_with_noise():
    swarm = BumpSwarm(5, np.random.default_rng(0), noise_mm_s=0.5)
    a = SimulatedAnnealing().run(swarm, 30, rng=np.random.default_rng(1))
    b = SimulatedAnnealing().run(swarm, 30, rng=np.random.default_rng(1))
    pd.testing.assert_frame_equal(a.history, b.history)
    assert a.n_trials_ == 150


def test_sa_trace_plot_against_pso():
    robot = BumpSwarm(1, np.random.default_rng(0))
    sa = SimulatedAnnealing().run(robot, 100, rng=np.random.default_rng(1))
    pso = ParticleSwarm().run(BumpSwarm(20, np.random.default_rng(2)), 20, rng=np.random.default_rng(3))
    from hexlib.book.plotting import plot_annealing_trace

    ax = plot_annealing_trace(sa, pso_result=pso)
    labels = [ln.get_label() for ln in ax.get_lines()]
    n_acc = int(sa.history["accepted"].iloc[1:].sum())
    assert any(f"({n_acc} of 99 steps)" in lab for lab in labels)
    assert any("swarm mean" in lab for lab in labels)
    assert "mm/s" in ax.get_ylabel()
    with pytest.raises(ValueError, match="SimulatedAnnealing"):
        plot_annealing_trace(pso)


def test_uniform_proposal_ignores_the_current_state():
    """proposal="uniform" (the literal "random within range"): proposals cover the whole box uniformly."""
    from scipy import stats

    sphere = Sphere(50, center=(0.5, 0.5))
    res = SimulatedAnnealing(proposal="uniform").run(sphere, 40, rng=np.random.default_rng(5))
    h = res.history[res.history.iteration > 0]
    u = SearchSpace().to_unit(h[["frequency_hz", "duty_cycle"]].to_numpy())
    for j in range(2):
        assert stats.kstest(u[:, j], "uniform").pvalue > 1e-3
    local = SimulatedAnnealing().run(sphere, 40, rng=np.random.default_rng(5)).history
    step = np.abs(np.diff(SearchSpace().to_unit(local[local.robot == 0][["frequency_hz", "duty_cycle"]].to_numpy()), axis=0))
    assert np.median(step) < 0.1  # the default proposal stays local
    with pytest.raises(ValueError, match="proposal"):
        SimulatedAnnealing(proposal="global")
