"""Per-robot Bayesian optimisation baseline (optuna TPE, ask/tell)."""

import numpy as np
import pytest

from hexlib.optimize import BayesianSearch, RandomSearch, SearchSpace, Sphere, initial_positions

pytest.importorskip("optuna")


def test_seeded_starts_at_init_and_beats_random_search():
    sphere = Sphere(12, center=(0.3, 0.7))
    init = initial_positions(SearchSpace(), 12, np.random.default_rng(0))
    a = BayesianSearch().run(sphere, 30, rng=np.random.default_rng(1), init=init, progress=False)
    b = BayesianSearch().run(sphere, 30, rng=np.random.default_rng(1), init=init, progress=False)
    assert a.history.equals(b.history)
    h0 = a.history[a.history.iteration == 0].sort_values("robot")
    np.testing.assert_allclose(h0[["frequency_hz", "duty_cycle"]].to_numpy(), init)
    r = RandomSearch().run(sphere, 30, rng=np.random.default_rng(1), init=init, progress=False)
    assert a.best_speed_mm_s_.mean() > r.best_speed_mm_s_.mean()
    c = BayesianSearch().run(sphere, 30, rng=np.random.default_rng(2), init=init, progress=False)
    assert not a.history.equals(c.history)
    with pytest.raises(ValueError, match="sampler"):
        BayesianSearch(sampler="gp")
