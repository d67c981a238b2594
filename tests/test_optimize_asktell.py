"""Ask/tell (hexlib.optimize.session): the same loop as run(), batches, missing trials, retired robots."""

import functools

import numpy as np
import pandas as pd
import pytest

from hexlib.cells import ALGORITHMS, make_optimizer
from hexlib.optimize import ClusteredParticleSwarm, ParticleSwarm, TwoFamilySwarm

# every optimiser of the registry at its defaults, and the options that change its draw order
OPTIMIZERS = {name: functools.partial(make_optimizer, name) for name in ALGORITHMS}
OPTIMIZERS["cpso-recluster-random"] = functools.partial(make_optimizer, "cpso", recluster_every=3, grouping="random")
OPTIMIZERS["sa-uniform"] = functools.partial(make_optimizer, "sa", proposal="uniform")
N, ITER = 12, 8


def _obj(noise=0.0):
    return TwoFamilySwarm(N, np.random.default_rng(4), noise_mm_s=noise)


def _same(a, b):
    pd.testing.assert_frame_equal(a.history, b.history)
    np.testing.assert_array_equal(a.best_params_, b.best_params_)
    np.testing.assert_array_equal(a.best_speed_mm_s_, b.best_speed_mm_s_)
    assert a.n_trials_ == b.n_trials_ and a.n_iterations == b.n_iterations
    if a.groups_ is not None or b.groups_ is not None:
        np.testing.assert_array_equal(a.groups_, b.groups_)
        pd.testing.assert_frame_equal(a.clustering_, b.clustering_)
    assert set(a.extra) == set(b.extra)
    for k in a.extra:
        np.testing.assert_array_equal(a.extra[k], b.extra[k])


@pytest.mark.parametrize("noise", [0.0, 0.3])
@pytest.mark.parametrize("name", sorted(OPTIMIZERS))
def test_ask_tell_loop_is_run_bit_for_bit(name, noise):
    """Driving the run from outside (ask, measure with the objective, tell) gives run()'s history,
    bests and generator state exactly, with and without observation noise."""
    rng_a = np.random.default_rng(11)
    ref = OPTIMIZERS[name]().run(_obj(noise), ITER, rng=rng_a, progress=False)
    rng_b = np.random.default_rng(11)
    obj = _obj(noise)
    session = OPTIMIZERS[name]().start(N, ITER, rng=rng_b)
    while not session.done:
        trials = session.ask()
        ev = obj.evaluate(trials["frequency_hz"].to_numpy(), trials["duty_cycle"].to_numpy(), rng=rng_b,
                          need_feature=bool(trials["needs_feature"].iloc[0]))
        session.tell(ev.speed_mm_s, feature=ev.feature, robots=trials["robot"])
    _same(ref, session.result())
    assert rng_a.bit_generator.state == rng_b.bit_generator.state


@pytest.mark.parametrize("name", ["cpso", "sa", "individual"])
def test_batches_in_any_order_equal_one_tell(name):
    """Measurements arriving in batches, by robot id and in any order, give the same run."""
    ids = [f"r{i:02d}" for i in range(N)]
    obj = _obj()
    ref = OPTIMIZERS[name]().run(obj, ITER, rng=np.random.default_rng(3), progress=False)
    session = OPTIMIZERS[name]().start(N, ITER, rng=np.random.default_rng(3), robot_ids=ids)
    order = np.random.default_rng(0)
    while not session.done:
        trials = session.ask()
        ev = obj.evaluate(trials["frequency_hz"].to_numpy(), trials["duty_cycle"].to_numpy(),
                          need_feature=bool(trials["needs_feature"].iloc[0]))
        perm = order.permutation(N)
        it = session.iteration
        for part in np.array_split(perm, 3):
            speeds = pd.Series(ev.speed_mm_s[part], index=[ids[i] for i in part])
            session.tell(speeds, feature=None if ev.feature is None else ev.feature[part])
            if session.iteration == it:  # mid-iteration: ask() offers exactly the robots still to measure
                assert list(session.ask()["robot"]) == session.pending and len(session.pending) < N
    _same(ref, session.result())


@pytest.mark.parametrize("name", sorted(OPTIMIZERS))
def test_missing_trials_never_crash_never_become_bests(name):
    """NaN = not measured: recorded as NaN, never a personal best, the run carries on with finite
    proposals; a robot never measured keeps NaN as its best speed."""
    obj = _obj()
    session = OPTIMIZERS[name]().start(N, ITER, rng=np.random.default_rng(5))
    lost = np.random.default_rng(9)
    while not session.done:
        trials = session.ask()
        x = trials[["frequency_hz", "duty_cycle"]].to_numpy()
        assert np.all(np.isfinite(x))
        ev = obj.evaluate(x[:, 0], x[:, 1], need_feature=bool(trials["needs_feature"].iloc[0]))
        speed = ev.speed_mm_s.copy()
        speed[lost.random(N) < 0.3] = np.nan
        speed[0] = np.nan  # robot 0 is never measured
        session.tell(speed, feature=ev.feature)
    res = session.result()
    h = res.history
    assert h["speed_mm_s"].isna().sum() >= ITER
    assert np.isnan(res.best_speed_mm_s_[0])
    measured = h.dropna(subset=["speed_mm_s"])
    best = measured.groupby("robot")["speed_mm_s"].max()
    np.testing.assert_array_equal(res.best_speed_mm_s_[best.index.to_numpy()], best.to_numpy())
    assert not np.isinf(h.select_dtypes("number").to_numpy(dtype=float)).any()


def test_retired_robot_is_not_asked_and_the_rest_carry_on():
    obj = _obj()
    session = ClusteredParticleSwarm().start(N, ITER, rng=np.random.default_rng(2))
    while not session.done:
        if session.iteration == 3:
            session.retire(4)
        trials = session.ask()
        if session.iteration >= 3:
            assert 4 not in set(trials["robot"])
        x = session.positions()
        ev = obj.evaluate(x[:, 0], x[:, 1], need_feature=bool(trials["needs_feature"].iloc[0]))
        ids = trials["robot"].to_numpy()
        session.tell(ev.speed_mm_s[ids], feature=None if ev.feature is None else ev.feature[ids], robots=ids)
    h = session.result().history
    assert h.loc[(h["robot"] == 4) & (h["iteration"] >= 3), "speed_mm_s"].isna().all()
    assert h.loc[h["robot"] != 4, "speed_mm_s"].notna().all()
    assert session.result().n_trials_ == N * ITER - (ITER - 3)


def test_retiring_every_robot_ends_the_run():
    session = ParticleSwarm().start(2, 5, rng=np.random.default_rng(0))
    session.ask()
    session.retire(0)
    session.retire(1)
    assert session.done
    with pytest.raises(ValueError, match="every robot is retired"):
        session.ask()


def test_bad_measurements_are_named():
    pso = ParticleSwarm().start(2, 3, rng=np.random.default_rng(0))
    pso.tell([1.0, 2.0])  # iteration 0 tries the start, known from the beginning
    with pytest.raises(ValueError, match="before ask"):
        pso.tell([1.0, 2.0])
    session = ClusteredParticleSwarm().start(3, 4, rng=np.random.default_rng(0), robot_ids=["a", "b", "c"])
    session.ask()
    with pytest.raises(ValueError, match="needs the sensing feature"):
        session.tell([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="robot 'z' is not in this swarm"):
        session.tell([1.0], feature=[0.1], robots=["z"])
    with pytest.raises(ValueError, match="infinite"):
        session.tell([np.inf], feature=[0.1], robots=["a"])
    with pytest.raises(ValueError, match="3 values for 2 robots"):
        session.tell([1.0, 2.0, 3.0], feature=[0.1, 0.2], robots=["a", "b"])
    session.tell([1.0], feature=[0.1], robots=["a"])
    with pytest.raises(ValueError, match="'a' was already told"):
        session.tell([1.0], feature=[0.1], robots=["a"])
    with pytest.raises(ValueError, match="duplicate"):
        session.tell([1.0, 1.0], feature=[0.1, 0.1], robots=["b", "b"])
    with pytest.raises(ValueError, match="repeat"):
        ParticleSwarm().start(2, 3, rng=np.random.default_rng(0), robot_ids=["a", "a"])
    with pytest.raises(ValueError, match="no iteration has been completed"):
        session.result()
