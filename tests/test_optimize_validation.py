"""Bad configurations and inputs raise clear ValueErrors; objectives count trials."""

import numpy as np
import pandas as pd
import pytest

from hexlib.optimize import (
    BumpSwarm,
    ClusteredParticleSwarm,
    IndividualAlgorithm,
    ParticleSwarm,
    PopulationAlgorithm,
    SearchSpace,
    SimulatedAnnealing,
    Sphere,
    TwoFamilySwarm,
    as_objective,
    cluster_with_max_group,
)

ALL = [IndividualAlgorithm, PopulationAlgorithm, SimulatedAnnealing, ParticleSwarm, ClusteredParticleSwarm]


@pytest.mark.parametrize(
    "cls, kwargs, name",
    [
        (ParticleSwarm, {"w_swarm": -0.1}, "w_swarm"),
        (ParticleSwarm, {"w_self": -1}, "w_self"),
        (ParticleSwarm, {"w_inertia": -0.5}, "w_inertia"),
        (ParticleSwarm, {"w_swarm": float("nan")}, "w_swarm"),
        (ParticleSwarm, {"v_max": 0.0}, "v_max"),
        (ClusteredParticleSwarm, {"w_group": -0.8}, "w_group"),
        (ClusteredParticleSwarm, {"w_sp": -1}, "w_sp"),
        (ClusteredParticleSwarm, {"w_ss": -1}, "w_ss"),
        (ClusteredParticleSwarm, {"w_sp": 0, "w_ss": 0}, "w_sp and w_ss"),
        (ClusteredParticleSwarm, {"max_group": 0}, "max_group"),
        (ClusteredParticleSwarm, {"max_group": 2.5}, "max_group"),
        (ClusteredParticleSwarm, {"recluster_every": 0}, "recluster_every"),
        (ClusteredParticleSwarm, {"linkage": "centroid"}, "linkage"),
        (ClusteredParticleSwarm, {"n_clusters": 3, "distance_threshold": 0.5}, "distance_threshold"),
        (SimulatedAnnealing, {"t_initial": 0.0}, "t_initial"),
        (SimulatedAnnealing, {"t_final": 2.0}, "t_final"),
        (SimulatedAnnealing, {"cooling": 1.0}, "cooling"),
        (SimulatedAnnealing, {"n_steps": 0}, "n_steps"),
        (SimulatedAnnealing, {"step_size": -0.1}, "step_size"),
        (SimulatedAnnealing, {"schedule": "log"}, "schedule"),
        (IndividualAlgorithm, {"alpha": -10.0}, "alpha"),
        (IndividualAlgorithm, {"noise": (0.1, -0.001)}, "noise"),
        (IndividualAlgorithm, {"first_step": (1.0, 2.0, 3.0)}, "first_step"),
        (PopulationAlgorithm, {"alpha": {"frequency_hz": 1.0}}, "alpha"),
        (PopulationAlgorithm, {"space": "full"}, "space"),
    ],
)
def test_bad_configuration_raises_value_error_naming_parameter(cls, kwargs, name):
    with pytest.raises(ValueError, match=name):
        cls(**kwargs)


def test_error_message_states_the_valid_range():
    with pytest.raises(ValueError, match=r"w_swarm=-1 is invalid: valid range is \[0, inf\)"):
        ParticleSwarm(w_swarm=-1)
    with pytest.raises(ValueError, match=r"max_group must be an integer in \[1, inf\]"):
        ClusteredParticleSwarm(max_group=0)
    with pytest.raises(ValueError, match=r"cooling=1.5 is invalid: valid range is \(0, 1\)"):
        SimulatedAnnealing(cooling=1.5)


@pytest.mark.parametrize("cls", ALL)
@pytest.mark.parametrize("n_iterations", [0, -3, 2.5, "10", None])
def test_bad_n_iterations(cls, n_iterations):
    swarm = TwoFamilySwarm(4, np.random.default_rng(0))
    if cls is SimulatedAnnealing and n_iterations is None:
        assert cls().run(swarm, None, rng=np.random.default_rng(0)).n_iterations == 100
        return
    with pytest.raises(ValueError, match="n_iterations"):
        cls().run(swarm, n_iterations, rng=np.random.default_rng(0))


@pytest.mark.parametrize("cls", ALL)
@pytest.mark.parametrize("rng", [None, 0, np.random.RandomState(0)])
def test_rng_must_be_a_generator(cls, rng):
    with pytest.raises(ValueError, match="numpy.random.Generator"):
        cls().run(TwoFamilySwarm(4, np.random.default_rng(0)), 3, rng=rng)


def test_as_objective_rejects_wrong_types():
    with pytest.raises(ValueError, match="int"):
        as_objective([1, 2, 3])
    with pytest.raises(ValueError, match="str"):
        as_objective("robots")
    with pytest.raises(ValueError, match="empty"):
        as_objective([])
    with pytest.raises(ValueError, match="dict"):
        as_objective({"robot": 1})
    sphere = Sphere(3)
    assert as_objective(sphere) is sphere
    with pytest.raises(ValueError, match="feature"):
        as_objective(sphere, feature=object())


@pytest.mark.parametrize("cls", ALL)
def test_run_rejects_robots_of_the_wrong_type(cls):
    with pytest.raises(ValueError, match="float"):
        cls().run([1.0, 2.0], 3, rng=np.random.default_rng(0))


def test_evaluate_validates_inputs():
    obj = BumpSwarm(3, np.random.default_rng(0))
    with pytest.raises(ValueError, match=r"frequency_hz has shape \(4,\); it must be a scalar or have shape \(3,\)"):
        obj.evaluate(np.ones(4) * 100, 0.5)
    with pytest.raises(ValueError, match=r"duty_cycle\[1\]=nan is invalid"):
        obj.evaluate(100.0, [0.5, np.nan, 0.5])
    with pytest.raises(ValueError, match=r"frequency_hz\[\d+\]=.* must be finite and within \[50, 1000\]"):
        obj.evaluate([100.0, 2000.0, 100.0], 0.5)
    with pytest.raises(ValueError, match=r"duty_cycle\[0\]=0.95 is invalid: duty_cycle must be finite and within \[0.1, 0.9\]"):
        obj.evaluate(100.0, 0.95)
    with pytest.raises(ValueError, match="no sensing feature"):
        Sphere(3).evaluate(100.0, 0.5, need_feature=True)
    noisy = BumpSwarm(3, np.random.default_rng(0), noise_mm_s=0.1)
    with pytest.raises(ValueError, match="rng"):
        noisy.evaluate(100.0, 0.5)
    with pytest.raises(ValueError, match="noise_mm_s"):
        BumpSwarm(3, np.random.default_rng(0), noise_mm_s=-1.0)


def test_evaluate_counts_trials_and_noise_uses_the_given_rng():
    obj = BumpSwarm(5, np.random.default_rng(1), noise_mm_s=0.3)
    assert obj.count == 0
    a = obj.evaluate(np.full(5, 300.0), 0.5, rng=np.random.default_rng(2))
    b = obj.evaluate(300.0, np.full(5, 0.5), rng=np.random.default_rng(2))
    assert obj.count == 10
    np.testing.assert_array_equal(a.speed_mm_s, b.speed_mm_s)
    clean = BumpSwarm(5, np.random.default_rng(1)).evaluate(300.0, 0.5).speed_mm_s
    assert 0 < np.abs(a.speed_mm_s - clean).max() < 2.0
    res = ParticleSwarm().run(obj, 7, rng=np.random.default_rng(3))
    assert res.n_trials_ == 35 and obj.count == 45


def test_init_is_validated():
    swarm = Sphere(4)
    pso = ParticleSwarm()
    good = np.tile([500.0, 0.5], (4, 1))
    with pytest.raises(ValueError, match=r"init must have shape \(4, 2\)"):
        pso.run(swarm, 3, rng=np.random.default_rng(0), init=good[:3])
    bad = good.copy()
    bad[1, 0] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        pso.run(swarm, 3, rng=np.random.default_rng(0), init=bad)
    bad = good.copy()
    bad[2, 1] = 0.95
    with pytest.raises(ValueError, match=r"duty_cycle\) must be within \[0.1, 0.9\]"):
        pso.run(swarm, 3, rng=np.random.default_rng(0), init=bad)


@pytest.mark.parametrize(
    "kwargs, name",
    [
        ({"frequency_hz": (1000.0, 50.0)}, "frequency_hz"),
        ({"duty_cycle": (0.1, 1.2)}, "duty_cycle"),
        ({"duty_cycle": (0.1,)}, "duty_cycle"),
        ({"boundary": "wrap"}, "boundary"),
        ({"parameters": ()}, "parameters"),
        ({"parameters": ("frequency_hz", "voltage")}, "parameters"),
        ({"parameters": ("frequency_hz",), "fixed": {"duty_cycle": 0.95}}, "fixed"),
        ({"fixed": {"duty_cycle": 0.5}}, "fixed"),
    ],
)
def test_search_space_validation(kwargs, name):
    with pytest.raises(ValueError, match=name):
        SearchSpace(**kwargs)


def test_search_space_wider_than_objective_domain_is_rejected_at_evaluation():
    space = SearchSpace(frequency_hz=(10.0, 1000.0))
    with pytest.raises(ValueError, match=r"frequency_hz\[\d+\]=.* must be finite and within \[50, 1000\]"):
        ParticleSwarm(space=space).run(Sphere(30), 3, rng=np.random.default_rng(0))


def test_clustering_input_validation():
    speed = np.arange(5.0)
    with pytest.raises(ValueError, match="max_group"):
        cluster_with_max_group(speed, max_group=0)
    with pytest.raises(ValueError, match="w_speed"):
        cluster_with_max_group(speed, w_speed=-1.0)
    with pytest.raises(ValueError, match="finite"):
        cluster_with_max_group((speed, [0, 1, np.nan, 2, 3]))
    with pytest.raises(ValueError, match="feature must have shape"):
        cluster_with_max_group((speed, np.ones(4)))
    with pytest.raises(ValueError, match="normalize"):
        cluster_with_max_group(speed, normalize="robust")


def test_progress_flag():
    swarm = Sphere(5)
    with pytest.raises(ValueError, match="progress"):
        ParticleSwarm().run(swarm, 3, rng=np.random.default_rng(0), progress="yes")
    quiet = ParticleSwarm().run(swarm, 4, rng=np.random.default_rng(0), progress=False)
    shown = ParticleSwarm().run(swarm, 4, rng=np.random.default_rng(0), progress=True)
    auto = ParticleSwarm().run(swarm, 4, rng=np.random.default_rng(0), progress="auto")
    pd.testing.assert_frame_equal(quiet.history, shown.history)  # the bar never touches the rng
    pd.testing.assert_frame_equal(quiet.history, auto.history)


def test_progress_auto_shows_bar_only_for_long_runs(monkeypatch, capsys):
    import hexlib.optimize.base as base

    swarm = Sphere(5)
    ParticleSwarm().run(swarm, 4, rng=np.random.default_rng(0))  # default "auto", fast run
    assert "ParticleSwarm" not in capsys.readouterr().err
    monkeypatch.setattr(base, "AUTO_PROGRESS_SECONDS", 0.0)  # every run now counts as long
    ParticleSwarm().run(swarm, 4, rng=np.random.default_rng(0))
    assert "ParticleSwarm" in capsys.readouterr().err
    ParticleSwarm().run(swarm, 4, rng=np.random.default_rng(0), progress=False)
    assert "ParticleSwarm" not in capsys.readouterr().err
