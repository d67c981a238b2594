"""hexlib.sweep: (config, seed) -> tidy table, parallel (joblib / Dask), cached and resumable."""

import functools
import json

import numpy as np
import pandas as pd
import pytest

from hexlib.sweep import DEFAULT_BASE_SEED, cell_rng, describe_sweep, run_sweep, seeds_from

# Module-level so loky / Dask workers can import them by reference.
CALLS = []  # (json config, seed) of every cell computed *in this process* (serial runs only)
FAIL_SEEDS = set()  # seeds whose cell raises (simulates an interrupted sweep)


class Interrupted(Exception):
    pass


def tiny_cell(config, rng):
    """Draw a 'swarm' first from a spawned child (pairing pattern), then config-dependent noise."""
    CALLS.append((json.dumps(config, sort_keys=True), None))
    swarm_rng, run_rng = rng.spawn(2)
    robots = swarm_rng.uniform(size=3)  # the same for every config with this seed
    if FAIL_SEEDS and int(robots[0] * 1e9) in FAIL_SEEDS:
        raise Interrupted
    noise = run_rng.normal(size=3) * config.get("noise", 1.0)
    return pd.DataFrame({"robot": np.arange(3), "swarm": robots, "speed": robots + noise,
                         "label": [f"r{i}" for i in range(3)]})


def scalar_cell(config, rng):
    return {"value": float(rng.uniform()) * config["scale"], "n": 3}


CONFIGS = [{"algorithm": "pso", "noise": 0.5}, {"algorithm": "cpso", "noise": 2.0}]
SEEDS = [0, 1, 2]


def _seed_marker(seed, base_seed=DEFAULT_BASE_SEED):
    """Value tiny_cell uses to recognise a seed (first swarm draw) - for FAIL_SEEDS."""
    return int(cell_rng(base_seed, seed).spawn(2)[0].uniform(size=3)[0] * 1e9)


@pytest.fixture(autouse=True)
def _reset_module_state():
    CALLS.clear()
    FAIL_SEEDS.clear()
    yield
    CALLS.clear()
    FAIL_SEEDS.clear()


@pytest.fixture(scope="module")
def serial_table():
    return run_sweep(tiny_cell, CONFIGS, SEEDS, progress=False)


# ------------------------------------------------------------------------- table layout / rng


def test_table_layout(serial_table):
    t = serial_table
    assert list(t.columns) == ["algorithm", "noise", "seed", "robot", "swarm", "speed", "label"]
    assert len(t) == len(CONFIGS) * len(SEEDS) * 3
    assert isinstance(t.index, pd.RangeIndex) and t.index[0] == 0
    assert t["seed"].dtype == np.int64 and t["noise"].dtype == np.float64
    # sorted by (config index, seed), each cell's own rows in their order
    assert list(t["algorithm"].iloc[::3]) == ["pso"] * 3 + ["cpso"] * 3
    assert list(t["seed"].iloc[::3]) == SEEDS * 2
    assert list(t["robot"]) == [0, 1, 2] * 6


def test_seed_order_and_dict_cells():
    t = run_sweep(scalar_cell, [{"scale": 1.0}, {"scale": 10.0, "extra": "x"}], [5, 2], progress=False)
    assert list(t.columns) == ["scale", "extra", "seed", "value", "n"]
    assert list(t["seed"]) == [2, 5, 2, 5]  # seeds ascending within a config
    assert t["extra"].isna().tolist() == [True, True, False, False]
    assert t["n"].tolist() == [3] * 4
    assert t["value"].iloc[0] == pytest.approx(cell_rng(DEFAULT_BASE_SEED, 2).uniform())
    np.testing.assert_allclose(t["value"].iloc[2:], 10 * t["value"].iloc[:2])  # same stream per seed


def test_same_seed_same_swarm_across_configs(serial_table):
    """The pairing pattern: a child drawn first gives every config the same swarm per seed."""
    t = serial_table
    pso, cpso = t[t["algorithm"] == "pso"], t[t["algorithm"] == "cpso"]
    np.testing.assert_array_equal(pso["swarm"].to_numpy(), cpso["swarm"].to_numpy())
    assert not np.allclose(pso["speed"].to_numpy(), cpso["speed"].to_numpy())
    assert pso.groupby("seed")["swarm"].first().nunique() == len(SEEDS)  # seeds differ


def test_adding_configs_and_seeds_keeps_existing_cells(serial_table):
    more = [{"algorithm": "sa", "noise": 1.0}] + CONFIGS  # new config first: shifts indices
    t = run_sweep(tiny_cell, more, [7] + SEEDS, progress=False)
    old = t[t["algorithm"] != "sa"]
    old = old[old["seed"] != 7].reset_index(drop=True)
    pd.testing.assert_frame_equal(old, serial_table)


def test_base_seed_changes_numbers(serial_table):
    t = run_sweep(tiny_cell, CONFIGS, SEEDS, base_seed=1, progress=False)
    assert not np.allclose(t["speed"], serial_table["speed"])


# ------------------------------------------------------------------------- backends


def test_loky_identical_to_serial(serial_table):
    t = run_sweep(tiny_cell, CONFIGS, SEEDS, n_jobs=2, backend="loky", progress=False)
    pd.testing.assert_frame_equal(t, serial_table)


def _local_cluster(processes):
    distributed = pytest.importorskip("distributed")
    try:
        cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=processes,
                                           dashboard_address=None)
        client = distributed.Client(cluster)
    except Exception as e:  # pragma: no cover - sandbox without sockets etc.
        pytest.skip(f"distributed.LocalCluster could not start here: {e!r}")
    return cluster, client


def test_dask_local_cluster_identical_to_serial(serial_table, tmp_path):
    cluster, client = _local_cluster(processes=False)
    with cluster, client:
        t = run_sweep(tiny_cell, CONFIGS, SEEDS, backend="dask", progress=False)
        pd.testing.assert_frame_equal(t, serial_table)
        # an enclosing joblib.parallel_config(backend="dask") is honoured unchanged
        import joblib

        with joblib.parallel_config(backend="dask"):
            pd.testing.assert_frame_equal(run_sweep(tiny_cell, CONFIGS, SEEDS, progress=False), serial_table)
        # the workers write the cache; a serial rerun reads it back unchanged
        t2 = run_sweep(tiny_cell, CONFIGS, SEEDS, backend="dask", cache_dir=tmp_path, progress=False)
    pd.testing.assert_frame_equal(t2, serial_table)
    assert len(list(tmp_path.glob("*.pkl"))) == 6
    CALLS.clear()
    pd.testing.assert_frame_equal(run_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path), serial_table)
    assert CALLS == []


@pytest.mark.slow
def test_dask_process_workers_identical_to_serial(serial_table, tmp_path):
    cluster, client = _local_cluster(processes=True)
    with cluster, client:
        t = run_sweep(tiny_cell, CONFIGS, SEEDS, backend="dask", cache_dir=tmp_path, progress=False)
    pd.testing.assert_frame_equal(t, serial_table)
    assert describe_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path).n_cached == 6


def test_dask_backend_without_client_is_a_clear_error():
    pytest.importorskip("distributed")
    with pytest.raises(ValueError, match="Client"):
        run_sweep(tiny_cell, CONFIGS, SEEDS, backend="dask", progress=False)


# ------------------------------------------------------------------------- cache / resume


def test_cache_resume_recomputes_only_missing(serial_table, tmp_path):
    t1 = run_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path, progress=False)
    pd.testing.assert_frame_equal(t1, serial_table)
    files = sorted(tmp_path.glob("*.pkl"))
    assert len(files) == 6 and len(CALLS) == 6
    assert not list(tmp_path.glob("*.tmp"))  # atomic writes leave no temporaries

    CALLS.clear()
    t2 = run_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path, progress=False)
    assert CALLS == []
    pd.testing.assert_frame_equal(t2, serial_table)

    files[3].unlink()
    status = describe_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path)
    assert (status.n_cells, status.n_cached, status.n_missing) == (6, 5, 1)
    t3 = run_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path, progress=False)
    assert len(CALLS) == 1
    pd.testing.assert_frame_equal(t3, serial_table)
    assert describe_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path).n_missing == 0


def test_interrupted_sweep_resumes(serial_table, tmp_path):
    FAIL_SEEDS.add(_seed_marker(2))
    with pytest.raises(Interrupted):
        run_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path, progress=False)
    status = describe_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path)
    # dispatch is seed-major: seeds 0 and 1 finished for both configs before seed 2 failed
    assert status.n_cached == 4 and sorted(status.missing) == [(0, 2), (1, 2)]
    FAIL_SEEDS.clear()
    CALLS.clear()
    t = run_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path, progress=False)
    assert len(CALLS) == 2
    pd.testing.assert_frame_equal(t, serial_table)


@pytest.mark.parametrize("damage", ["truncate", "garbage", "wrong_object"])
def test_corrupt_cache_file_is_recomputed(serial_table, tmp_path, damage):
    run_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path, progress=False)
    victim = sorted(tmp_path.glob("*.pkl"))[0]
    if damage == "truncate":
        victim.write_bytes(victim.read_bytes()[:50])
    elif damage == "garbage":
        victim.write_bytes(b"not a pickle")
    else:
        import pickle

        victim.write_bytes(pickle.dumps({"format": 1, "key": {}, "table": pd.DataFrame()}))
    assert describe_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path).n_corrupt == 1
    CALLS.clear()
    with pytest.warns(RuntimeWarning, match="1 unreadable"):
        t = run_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path, progress=False)
    assert len(CALLS) == 1
    pd.testing.assert_frame_equal(t, serial_table)
    assert describe_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path).n_cached == 6


def test_cache_key_includes_version_base_seed_and_cell_fn(tmp_path):
    run_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path, progress=False)
    for kwargs in ({"version": "v2"}, {"base_seed": 3}, {"cell_id": "other"}):
        assert describe_sweep(tiny_cell, CONFIGS, SEEDS, cache_dir=tmp_path, **kwargs).n_cached == 0
    # adding a config reuses the cached cells of the others
    status = describe_sweep(tiny_cell, CONFIGS + [{"algorithm": "sa"}], SEEDS, cache_dir=tmp_path)
    assert (status.n_cached, status.n_missing) == (6, 3)


def test_relative_cache_dir_is_made_absolute(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    run_sweep(scalar_cell, [{"scale": 1.0}], [0], cache_dir="rel/cache", progress=False)
    assert len(list((tmp_path / "rel" / "cache").glob("*.pkl"))) == 1


def test_closures_need_cell_id_for_caching(tmp_path):
    fn = lambda config, rng: {"v": rng.uniform()}  # noqa: E731
    with pytest.raises(ValueError, match="cell_id"):
        run_sweep(fn, [{}], [0], cache_dir=tmp_path)
    run_sweep(fn, [{}], [0])  # fine without a cache
    t = run_sweep(fn, [{}], [0], cache_dir=tmp_path, cell_id="demo-lambda", progress=False)
    assert list(t.columns) == ["seed", "v"]
    part = functools.partial(scalar_cell)
    run_sweep(part, [{"scale": 1.0}], [0], cache_dir=tmp_path, progress=False)


# ------------------------------------------------------------------------- progress / validation


def test_progress_bar(capsys):
    run_sweep(scalar_cell, [{"scale": 1.0}], [0, 1], progress=True)
    assert "2/2" in capsys.readouterr().err
    run_sweep(scalar_cell, [{"scale": 1.0}], [0, 1], progress="auto")  # few cells: no bar
    assert capsys.readouterr().err == ""


def test_seeds_from():
    assert seeds_from(3) == [0, 1, 2] and seeds_from(2, start=10) == [10, 11]
    for bad in (0, -1, 2.5):
        with pytest.raises(ValueError):
            seeds_from(bad)


def _bad_return(config, rng):
    return {"list": [1, 2], "none": None, "nested": {"x": [1, 2]},
            "clash_config": pd.DataFrame({"kind": [1]}), "clash_seed": pd.DataFrame({"seed": [1]}),
            "returns_other": {"other": 1.0}, "ok": {"x": 1.0}}[config["kind"]]


@pytest.mark.parametrize(
    "configs, seeds, match",
    [
        ([], [0], "configs is empty"),
        ([{"a": 1}], [], "seeds is empty"),
        ({"a": 1}, [0], "single dict"),
        ([{"a": 1}, "b"], [0], r"configs\[1\] must be a dict"),
        ([{"a": object()}], [0], "JSON-serialisable"),
        ([{1: 2}], [0], "keys must be strings"),
        ([{"seed": 1}], [0], "reserved"),
        ([{"a": 1}, {"a": 1}], [0], "duplicates configs"),
        ([{"a": 1}], [0, 1, 0], "duplicates"),
        ([{"a": 1}], [0, 1.5], r"seeds\[1\]"),
        ([{"a": 1}], ["3"], r"seeds\[0\]"),
        ([{"a": 1}], [True], r"seeds\[0\]"),
        ([{"a": 1}], [-1], r"seeds\[0\] must be an integer in \[0, inf\]"),
        ([{"a": 1}], 5, "single int"),
    ],
)
def test_validation_errors(configs, seeds, match):
    with pytest.raises(ValueError, match=match):
        run_sweep(scalar_cell, configs, seeds)


@pytest.mark.parametrize(
    "kind, match",
    [("list", "DataFrame or a dict"), ("none", "DataFrame or a dict"), ("nested", "non-scalar"),
     ("clash_config", "clash"), ("clash_seed", "clash")],
)
def test_bad_cell_output(kind, match):
    with pytest.raises(ValueError, match=match):
        run_sweep(_bad_return, [{"kind": kind}], [0])


def test_result_column_clashing_with_another_configs_key():
    with pytest.raises(ValueError, match="config keys of other configs"):
        run_sweep(_bad_return, [{"kind": "returns_other"}, {"kind": "ok", "other": 5}], [0])


def test_other_argument_errors():
    with pytest.raises(ValueError, match="callable"):
        run_sweep("nope", [{"a": 1}], [0])
    with pytest.raises(ValueError, match="progress"):
        run_sweep(scalar_cell, [{"scale": 1}], [0], progress="yes")
    with pytest.raises(ValueError, match="n_jobs"):
        run_sweep(scalar_cell, [{"scale": 1}], [0], n_jobs=0)
    with pytest.raises(ValueError, match="version"):
        run_sweep(scalar_cell, [{"scale": 1}], [0], version=2)
    with pytest.raises(ValueError, match="cache_dir"):
        describe_sweep(scalar_cell, [{"scale": 1}], [0], cache_dir=None)


def test_numpy_scalars_in_configs_and_seeds():
    t = run_sweep(scalar_cell, [{"scale": np.float64(2.0), "k": np.int64(3)}], np.arange(2), progress=False)
    assert t["k"].tolist() == [3, 3] and t["seed"].tolist() == [0, 1]
