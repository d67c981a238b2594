"""The one experiment cell (hexlib.cells): stream order, the optimiser registry, one validation."""

from pathlib import Path

import numpy as np
import pytest

import hexlib
from hexlib import studies
from hexlib.cells import ALGORITHMS, OPTIMIZERS, cell_streams, make_optimizer, run_cell
from hexlib.optimize import BumpSwarm, ClusteredParticleSwarm, SearchSpace, initial_positions


def _sphere_maker(n=6):
    def make(swarm_rng):
        ids = swarm_rng.integers(0, 1000, n)
        return ids, BumpSwarm(n, rng=np.random.default_rng(int(ids[0])))
    return make


def test_registry_names_every_optimiser_once():
    assert set(ALGORITHMS) == {"pso", "cpso", "sa", "random", "individual", "population", "bayes"}
    assert len(set(OPTIMIZERS.values())) == len(OPTIMIZERS)
    assert OPTIMIZERS["cpso"] is ClusteredParticleSwarm


def test_make_optimizer_reads_only_the_declared_keys_under_their_own_names():
    flat = {"w_swarm": 0.7, "cluster_method": "join", "proposal": "uniform", "pool": "d1.0", "n_robots": 5}
    pso = make_optimizer("pso", flat)
    assert pso.w_swarm == 0.7
    cpso = make_optimizer("cpso", flat, w_ss=0.0)
    assert (cpso.cluster_method, cpso.w_ss, cpso.w_swarm) == ("join", 0.0, 0.7)
    assert make_optimizer("sa", flat).proposal == "uniform"


def test_make_optimizer_refuses_unknown_parameters_and_algorithms():
    with pytest.raises(ValueError, match=r"ParticleSwarm has no parameter\(s\) \['max_group'\]"):
        make_optimizer("pso", max_group=3)
    with pytest.raises(ValueError, match="algorithm"):
        make_optimizer("ga")
    # the optimiser's own constructor validates the values
    with pytest.raises(ValueError, match="cluster_method"):
        make_optimizer("cpso", {"cluster_method": "average"})


def test_study_config_is_validated_by_the_optimisers_themselves():
    with pytest.raises(ValueError, match="cluster_method"):
        studies.study_config(algorithm="pso", cluster_method="nope")
    with pytest.raises(ValueError, match="proposal"):
        studies.study_config(algorithm="pso", proposal="global")
    with pytest.raises(ValueError, match="max_group"):
        studies.study_config(algorithm="cpso", max_group=0)


def test_streams_are_split_swarm_start_run_in_that_order():
    s = cell_streams(np.random.default_rng(11))
    ref = np.random.default_rng(11).spawn(3)
    for got, want in zip((s.swarm, s.start, s.run), ref):
        assert got.integers(0, 2**62) == want.integers(0, 2**62)
    with pytest.raises(ValueError, match="rng"):
        cell_streams(11)


def test_same_seed_same_robots_and_start_whatever_the_optimiser():
    runs = {a: run_cell(_sphere_maker(), make_optimizer(a), 3, np.random.default_rng(5))
            for a in ("pso", "cpso", "sa", "random")}
    first = runs["pso"]
    expected_init = initial_positions(SearchSpace(), 6, np.random.default_rng(5).spawn(3)[1])
    for r in runs.values():
        assert np.array_equal(r.robots, first.robots)
        assert np.array_equal(r.result.initial_positions(), expected_init)
        h = r.result.history
        assert np.array_equal(h[h["iteration"] == 0][["frequency_hz", "duty_cycle"]].to_numpy(), expected_init)
    # and the run is a plain optimiser run on the run stream
    robots, swarm = _sphere_maker()(np.random.default_rng(5).spawn(3)[0])
    again = make_optimizer("pso").run(swarm, 3, rng=np.random.default_rng(5).spawn(3)[2], init=expected_init,
                                      progress=False)
    assert runs["pso"].result.history.equals(again.history)


def test_run_cell_refuses_what_is_not_an_optimiser():
    with pytest.raises(ValueError, match="optimizer must be a hexlib optimiser"):
        run_cell(_sphere_maker(), object(), 3, np.random.default_rng(0))
    with pytest.raises(ValueError, match="n_iterations"):
        run_cell(_sphere_maker(), make_optimizer("pso"), 0, np.random.default_rng(0))


def test_no_module_splits_a_cell_stream_of_its_own():
    """The swarm/start/run split has one home: hexlib/cells.py (the book's paired_runs has its own
    documented split of several optimisers on one swarm, not a cell)."""
    root = Path(hexlib.__file__).parent
    offenders = [str(p.relative_to(root)) for p in root.rglob("*.py")
                 if p.name != "cells.py" and "spawn(3)" in p.read_text()]
    assert offenders == []
