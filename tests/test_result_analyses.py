"""Analyses of a run (result methods, the algorithms' own tables, hexlib.statistics, the notebook tables), on cheap
synthetic swarms."""

import numpy as np
import pytest

from hexlib.book.tables import mean_speed_table
from hexlib.optimize import (
    ClusteredParticleSwarm,
    IndividualAlgorithm,
    ParticleSwarm,
    SimulatedAnnealing,
    Sphere,
    TwoFamilySwarm,
)
from hexlib.optimize.annealing import acceptance_table
from hexlib.optimize.cpso import cluster_table
from hexlib.statistics import iterations_to_steady_state, sign_flips


def test_sign_flips_counts_reversals_and_ignores_small_steps():
    assert sign_flips([0, 1, 0, 1, 0]) == 3
    assert sign_flips([0, 1, 2, 3]) == 0
    assert sign_flips([0, 1, 0.99, 2], min_change=0.05) == 0
    assert sign_flips([0, 1, 0.99, 2]) == 2
    assert sign_flips([1.0]) == 0
    with pytest.raises(ValueError):
        sign_flips([0, np.nan, 1])
    with pytest.raises(ValueError):
        sign_flips([0, 1], min_change=-1)


def test_trajectory_summary_matches_history():
    res = IndividualAlgorithm().run(Sphere(n_robots=4), 12, rng=np.random.default_rng(0), progress=False)
    s = res.trajectory_summary(last=5)
    assert list(s["robot"]) == [0, 1, 2, 3]
    mat = res.speed_matrix()
    np.testing.assert_allclose(s["start"], mat.iloc[0])
    np.testing.assert_allclose(s["final"], mat.iloc[-1])
    np.testing.assert_allclose(s["best"], mat.max())
    np.testing.assert_allclose(s["last5_std"], mat.iloc[-5:].std(ddof=0))
    f = res.speed_matrix("frequency_hz")
    np.testing.assert_allclose(s["max_freq_step_hz"], f.diff().abs().max())
    with pytest.raises(ValueError):
        res.trajectory_summary(last=13)
    with pytest.raises(ValueError):
        res.trajectory_summary(last=1)


def test_annealing_acceptance_agrees_with_the_optimizer():
    res = SimulatedAnnealing().run(Sphere(n_robots=5), 30, rng=np.random.default_rng(1), progress=False)
    acc = acceptance_table(res)
    np.testing.assert_array_equal(acc["accepted"], res.extra["n_accepted"])
    assert (acc["accepted_faster"] + acc["accepted_slower"] == acc["accepted"]).all()
    assert (acc["proposals"] == 29).all()
    assert (acc["last_accepted_step"] <= 29).all()
    # a result of another algorithm is refused, naming it
    pso = ParticleSwarm().run(Sphere(n_robots=5), 3, rng=np.random.default_rng(1), progress=False)
    with pytest.raises(ValueError, match="needs a SimulatedAnnealing result, not ParticleSwarm"):
        acceptance_table(pso)
    assert not hasattr(res, "annealing_acceptance")  # SA's table lives in its module, not on the shared result


def test_steady_state_per_robot_and_mean_speed_table():
    sw = Sphere(n_robots=6)
    res = ParticleSwarm().run(sw, 8, rng=np.random.default_rng(2), progress=False)
    st = res.steady_state_per_robot("best_speed_mm_s", 0.05)
    mat = res.speed_matrix("best_speed_mm_s")
    for r in mat.columns:
        assert st[r] == iterations_to_steady_state(mat[r].to_numpy(), 0.05)
    tab = mean_speed_table({"PSO": res, "Other": res})
    assert list(tab.columns) == ["iteration", "pso_mean_speed_mm_s", "pso_mean_best_speed_mm_s",
                                 "other_mean_speed_mm_s", "other_mean_best_speed_mm_s"]
    np.testing.assert_allclose(tab["pso_mean_speed_mm_s"], res.mean_speed_per_iteration())
    assert tab["iteration"].tolist() == list(range(8))


def test_cluster_table_has_one_row_per_robot_and_consistent_sizes():
    sw = TwoFamilySwarm(n_robots=24, rng=np.random.default_rng(3))
    res = ClusteredParticleSwarm(max_group=5).run(sw, 3, rng=np.random.default_rng(4), progress=False)
    ct = cluster_table(res)
    assert len(ct) == 24 and ct["robot"].tolist() == list(range(24))
    np.testing.assert_array_equal(ct["group"], res.groups_)
    sizes = ct.groupby("group")["robot"].transform("size")
    np.testing.assert_array_equal(ct["group_size"], sizes)
    assert ct["group_size"].max() <= 5
    assert {"speed_mm_s", "feature", "speed_norm", "feature_norm"} <= set(ct.columns)
    np.testing.assert_array_equal(cluster_table(res, iteration=0), ct)
    with pytest.raises(ValueError, match="no clustering at iteration 2"):
        cluster_table(res, iteration=2)
    # a result of another algorithm is refused, naming it
    for other in (ParticleSwarm(), SimulatedAnnealing()):
        r = other.run(sw, 2, rng=np.random.default_rng(4), progress=False)
        with pytest.raises(ValueError, match=f"only ClusteredParticleSwarm results have one, not {type(other).__name__}"):
            cluster_table(r)
    assert not hasattr(res, "cluster_table")
