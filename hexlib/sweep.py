"""Parallel, cached, resumable parameter sweeps: (configuration, seed) -> tidy table.

Every study (diversity sweeps, re-clustering intervals, sensing variants, noise levels,
parameter grids) goes through :func:`run_sweep`::

    from hexlib.sweep import run_sweep, seeds_from

    def cell(config, rng):              # module level, so workers can import it
        ...                             # one simulation / optimisation run
        return {"final_mean_speed_mm_s": v}      # or a pandas DataFrame

    configs = [{"algorithm": a, "diversity": d} for a in ("pso", "cpso") for d in (0.5, 1.0)]
    table = run_sweep(cell, configs, seeds_from(20), cache_dir="data/sweeps/diversity",
                      n_jobs=2, version="v1")

A *cell* is one ``(config, seed)`` pair. ``cell_fn(config, rng)`` returns a DataFrame (any
number of rows, e.g. one per iteration or per robot) or a dict of scalars (one row); the
sweep prepends one column per config key plus ``seed`` and concatenates the cells, sorted
by (config index, seed) with a fresh index. The table is identical whichever backend ran
it and whether cells came from the cache.

Random numbers
--------------
``rng`` is ``np.random.default_rng(np.random.SeedSequence([base_seed, seed]))`` (see
:func:`cell_rng`): it depends on ``(base_seed, seed)`` only, never on the config or on
the position of the cell in the sweep, so adding configs or seeds never changes the
numbers of the other cells. Consequently every config sees *the same stream* for a given
seed - which is what makes paired comparisons (common random numbers) free. The pattern
is to split the stream with :meth:`numpy.random.Generator.spawn` in a fixed order that
does not depend on the config, and draw the swarm first::

    def cell(config, rng):
        def make_swarm(swarm_rng):                      # same swarm per seed
            swarm = BumpSwarm(config["n_robots"], rng=swarm_rng)
            return None, swarm
        # hexlib.cells.run_cell splits rng as swarm, start, run for every config: same start too
        res = run_cell(make_swarm, make_optimizer(config["algorithm"]), config["n_iterations"], rng).result
        return {"final_mean_speed_mm_s": float(res.mean_speed_per_iteration().iloc[-1])}

With this, the PSO and CPSO cells of seed 7 optimise the same swarm from the same initial
positions (as :func:`hexlib.book.tables.paired_runs` does inside one process). Anything a
config changes (e.g. ``diversity``) must be applied *after* the spawn, never by drawing a
different number of values before it. Use a different ``base_seed`` for an independent
replication of a whole study.

Cache and resume
----------------
With ``cache_dir`` every finished cell is written by the worker that computed it, as a
pickle, atomically (temporary file + :func:`os.replace`), so a killed or interrupted sweep
keeps its finished cells and a rerun computes only the missing ones. The file name is
the sha256 of ``json.dumps(config, sort_keys=True)``, ``seed``, ``base_seed``, the
identity of ``cell_fn`` (``module:qualname``, or ``cell_id``) and ``version``. Changing
the *code* of ``cell_fn`` does **not** invalidate the cache: bump ``version`` when the
results would change. Unreadable, truncated or mismatching files are ignored (with a
warning) and recomputed. Cache files are pickles: only point ``cache_dir`` at a
directory you trust. :func:`describe_sweep` says how many cells are cached / missing.
An interrupted sweep (Ctrl-C or an exception) kills its loky worker processes before
re-raising, so no worker goes on computing cells.

Running a full-size study on a Dask cluster
-------------------------------------------
The same call runs on a cluster through joblib's Dask backend (``distributed``)::

    from distributed import Client
    client = Client("tcp://scheduler:8786")     # becomes the default client
    table = run_sweep(cell, configs, seeds_from(200), backend="dask",
                      cache_dir="/shared/hexlib-sweeps/diversity", version="v1")

(``backend_params={"client": client}`` selects a client explicitly.) Requirements: the
workers have the same ``hexlib`` (and whatever module defines ``cell_fn``) installed -
functions are sent by reference, so ``cell_fn`` must live in an importable module, not in
a notebook cell or a closure; ``cache_dir`` is made absolute on the submitting machine and
must be on a file system shared with the workers (if a worker cannot write it, the
submitting process writes the cell when its result arrives). ``n_jobs=None`` uses every
worker thread of the cluster. Locally, ``distributed.LocalCluster(n_workers=2,
threads_per_worker=1)`` + ``Client(cluster)`` behaves the same way; ``backend="loky"``
with ``n_jobs=k`` uses ``k`` local processes without Dask.
"""

from __future__ import annotations

import contextlib
import dataclasses
import functools
import hashlib
import json
import numbers
import os
import pickle
import tempfile
import warnings
from pathlib import Path

import numpy as np
import pandas as pd

from ._validation import auto_progress_allowed, check_int

__all__ = ["DEFAULT_BASE_SEED", "SweepStatus", "cell_rng", "describe_sweep", "run_sweep", "seeds_from"]

#: ``base_seed`` of :func:`run_sweep` unless given: ``SeedSequence([DEFAULT_BASE_SEED, seed])``.
DEFAULT_BASE_SEED = 20240521
#: ``progress="auto"`` shows a bar once the cells have taken this long (s): ``tqdm(delay=...)``.
AUTO_PROGRESS_SECONDS = 5.0
_CACHE_FORMAT = 1
_RESERVED = ("seed",)


# ============================================================================ helpers


def seeds_from(n: int, start: int = 0) -> list[int]:
    """``n`` consecutive seeds ``[start, start + n)`` (plain ints)."""
    n = check_int(n, "n", low=0)
    start = check_int(start, "start", low=0)
    if n == 0:
        raise ValueError("n must be >= 1; a sweep needs at least one seed")
    return list(range(start, start + n))


def cell_rng(base_seed: int, seed: int) -> np.random.Generator:
    """The generator a cell receives: ``default_rng(SeedSequence([base_seed, seed]))``.

    Use it to reproduce one cell outside a sweep: ``cell_fn(config, cell_rng(base_seed, seed))``.
    """
    base_seed = check_int(base_seed, "base_seed", low=0)
    seed = check_int(seed, "seed", low=0)
    return np.random.default_rng(np.random.SeedSequence([base_seed, seed]))


def _plain(value, where):
    """Recursively turn numpy scalars / tuples into JSON types, rejecting anything else."""
    if value is None or isinstance(value, (bool, str)):
        return value
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, (bool, int, float, str)):
        return value
    if isinstance(value, (list, tuple)):
        return [_plain(v, where) for v in value]
    if isinstance(value, dict):
        if not all(isinstance(k, str) for k in value):
            raise ValueError(f"{where}: nested dict keys must be strings; got {list(value)!r}")
        return {k: _plain(v, where) for k, v in value.items()}
    raise ValueError(f"{where}: value {value!r} of type {type(value).__name__} is not JSON-serialisable "
                     f"(use numbers, strings, booleans, None, lists or dicts)")


def _check_configs(configs):
    if isinstance(configs, dict):
        raise ValueError("configs must be a list of dicts; got a single dict (wrap it in a list)")
    try:
        configs = list(configs)
    except TypeError:
        raise ValueError(f"configs must be a list of dicts; got {type(configs).__name__}") from None
    if not configs:
        raise ValueError("configs is empty; a sweep needs at least one configuration")
    out, canon = [], {}
    for i, c in enumerate(configs):
        if not isinstance(c, dict):
            raise ValueError(f"configs[{i}] must be a dict; got {type(c).__name__}: {c!r}")
        bad = [k for k in c if not isinstance(k, str)]
        if bad:
            raise ValueError(f"configs[{i}] keys must be strings (they become column names); got {bad!r}")
        clash = [k for k in c if k in _RESERVED]
        if clash:
            raise ValueError(f"configs[{i}] uses the reserved key(s) {clash}: the sweep adds the 'seed' column")
        c = {k: _plain(v, f"configs[{i}][{k!r}]") for k, v in c.items()}
        key = json.dumps(c, sort_keys=True)
        if key in canon:
            raise ValueError(f"configs[{i}] duplicates configs[{canon[key]}] ({key}); every cell must be unique")
        canon[key] = i
        out.append(c)
    return out


def _check_seeds(seeds):
    if isinstance(seeds, (numbers.Integral, np.integer)):
        raise ValueError(f"seeds must be a list of ints; got a single int {seeds!r} (use seeds_from({seeds}))")
    try:
        seeds = list(seeds)
    except TypeError:
        raise ValueError(f"seeds must be a list of ints; got {type(seeds).__name__}") from None
    if not seeds:
        raise ValueError("seeds is empty; a sweep needs at least one seed")
    out = [check_int(s, f"seeds[{i}]", low=0) for i, s in enumerate(seeds)]
    if len(set(out)) != len(out):
        dup = sorted({s for s in out if out.count(s) > 1})
        raise ValueError(f"seeds contains duplicates {dup}; every (config, seed) cell must be unique")
    return out


def _cell_identity(cell_fn, cell_id):
    """Stable string naming ``cell_fn`` in cache keys."""
    if cell_id is not None:
        if not isinstance(cell_id, str) or not cell_id:
            raise ValueError(f"cell_id must be a non-empty string; got {cell_id!r}")
        return cell_id
    if isinstance(cell_fn, functools.partial):
        inner = _cell_identity(cell_fn.func, None)
        try:
            bound = json.dumps({"args": _plain(list(cell_fn.args), "partial args"),
                                "kwargs": _plain(dict(cell_fn.keywords), "partial kwargs")}, sort_keys=True)
        except ValueError as e:
            raise ValueError(f"cannot build a cache key for functools.partial of {inner}: {e}; "
                             f"pass cell_id='...'") from None
        return f"partial({inner}, {bound})"
    module = getattr(cell_fn, "__module__", None)
    qualname = getattr(cell_fn, "__qualname__", None)
    if module is None or qualname is None:
        raise ValueError(f"cannot name {cell_fn!r} for the cache (no __module__/__qualname__); "
                         f"use a module-level function or pass cell_id='...'")
    if "<lambda>" in qualname or "<locals>" in qualname:
        raise ValueError(f"cell_fn {module}:{qualname} is a lambda or closure, whose captured values "
                         f"the cache key cannot see; use a module-level function or pass cell_id='...'")
    return f"{module}:{qualname}"


@dataclasses.dataclass(frozen=True)
class _Cell:
    order: int  # position in the output table (config index major, seed ascending)
    config_index: int
    config: dict
    seed: int
    key: dict | None = None
    path: str | None = None


def _plan(cell_fn, configs, seeds, cache_dir, base_seed, version, cell_id):
    if not callable(cell_fn):
        raise ValueError(f"cell_fn must be callable as cell_fn(config, rng); got {type(cell_fn).__name__}")
    configs = _check_configs(configs)
    seeds = _check_seeds(seeds)
    base_seed = check_int(base_seed, "base_seed", low=0)
    if not isinstance(version, str):
        raise ValueError(f"version must be a string; got {version!r}")
    if cache_dir is not None:
        if not isinstance(cache_dir, (str, os.PathLike)) or not str(cache_dir):
            raise ValueError(f"cache_dir must be a path or None; got {cache_dir!r}")
        cache_dir = Path(cache_dir).expanduser().resolve()  # absolute: workers may run elsewhere
        # a file in the way would make every cell "unreadable" and every write fail
        existing = next((d for d in (cache_dir, *cache_dir.parents) if d.exists()), None)
        if existing is not None and not existing.is_dir():
            what = "is a file" if existing == cache_dir else f"is inside {str(existing)!r}, which is a file"
            raise ValueError(f"cache_dir={str(cache_dir)!r} {what}, not a directory; "
                             "give a directory (it is created if missing)")
        ident = _cell_identity(cell_fn, cell_id)
    cells = []
    for ci, config in enumerate(configs):
        for seed in sorted(seeds):
            key = path = None
            if cache_dir is not None:
                key = {"config": config, "seed": seed, "base_seed": base_seed, "cell_fn": ident,
                       "version": version}
                digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()
                path = str(cache_dir / f"{digest}.pkl")
            cells.append(_Cell(len(cells), ci, config, seed, key, path))
    return configs, seeds, base_seed, cache_dir, cells


# ============================================================================ cache files


def _load(cell):
    """The cached table of ``cell``; ``None`` if absent, ``False`` if unreadable or mismatching."""
    try:
        with open(cell.path, "rb") as fh:
            obj = pickle.load(fh)
    except FileNotFoundError:
        return None
    except Exception:  # truncated / corrupt / written by an incompatible library version
        return False
    if (not isinstance(obj, dict) or obj.get("format") != _CACHE_FORMAT or obj.get("key") != cell.key
            or not isinstance(obj.get("table"), pd.DataFrame)):
        return False
    return obj["table"]


def _write_atomic(path, key, table):
    directory = os.path.dirname(path)
    os.makedirs(directory, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=directory, prefix="." + os.path.basename(path) + ".", suffix=".tmp")
    try:
        with os.fdopen(fd, "wb") as fh:
            pickle.dump({"format": _CACHE_FORMAT, "key": key, "table": table}, fh,
                        protocol=pickle.HIGHEST_PROTOCOL)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


# ============================================================================ one cell (runs on a worker)


def _as_table(out, cell):
    where = f"cell_fn(config={cell.config!r}, seed={cell.seed})"
    if isinstance(out, pd.DataFrame):
        table = out.copy()
    elif isinstance(out, dict):
        bad = {k: type(v).__name__ for k, v in out.items()
               if not (v is None or isinstance(v, (str, bytes, numbers.Number, np.generic)))}
        if bad:
            raise ValueError(f"{where} returned a dict with non-scalar values {bad}; return a DataFrame "
                             f"for several rows")
        table = pd.DataFrame([out])
    else:
        raise ValueError(f"{where} must return a pandas DataFrame or a dict of scalars; "
                         f"got {type(out).__name__}")
    clash = [c for c in table.columns if c in cell.config or c in _RESERVED]
    if clash:
        raise ValueError(f"{where} returned column(s) {clash} that clash with the config keys / 'seed' "
                         f"the sweep adds; rename them")
    return table


def _compute_cell(cell_fn, cell, base_seed):
    """Run one cell and (with a cache) write it. Returns ``(order, table, written)``."""
    table = _as_table(cell_fn(dict(cell.config), cell_rng(base_seed, cell.seed)), cell)
    written = False
    if cell.path is not None:
        try:
            _write_atomic(cell.path, cell.key, table)
            written = True
        except OSError:  # e.g. cache_dir not shared with this worker: the caller writes it
            pass
    return cell.order, table, written


# ============================================================================ public API


@dataclasses.dataclass(frozen=True)
class SweepStatus:
    """Cache state of a sweep (see :func:`describe_sweep`)."""

    n_cells: int
    n_cached: int
    n_missing: int  # includes n_corrupt
    n_corrupt: int
    missing: list  # (config_index, seed) of every cell still to compute

    def __str__(self):
        return (f"{self.n_cells} cells: {self.n_cached} cached, {self.n_missing} missing"
                + (f" ({self.n_corrupt} unreadable cache files)" if self.n_corrupt else ""))


def describe_sweep(cell_fn, configs, seeds, *, cache_dir, base_seed=DEFAULT_BASE_SEED, version="",
                   cell_id=None) -> SweepStatus:
    """How many cells of a sweep are in ``cache_dir`` and which are missing (nothing is computed).

    Arguments as for :func:`run_sweep`; ``cache_dir`` is required.
    """
    if cache_dir is None:
        raise ValueError("describe_sweep needs cache_dir")
    *_, cells = _plan(cell_fn, configs, seeds, cache_dir, base_seed, version, cell_id)
    states = [_load(c) for c in cells]
    missing = [(c.config_index, c.seed) for c, s in zip(cells, states) if not isinstance(s, pd.DataFrame)]
    corrupt = sum(s is False for s in states)
    return SweepStatus(len(cells), len(cells) - len(missing), len(missing), corrupt, missing)


def run_sweep(cell_fn, configs, seeds, *, cache_dir=None, n_jobs=None, backend=None, backend_params=None,
              progress="auto", base_seed=DEFAULT_BASE_SEED, version="", cell_id=None) -> pd.DataFrame:
    """Run ``cell_fn`` on every (config, seed) cell, in parallel, cached; return one tidy table.

    Parameters
    ----------
    cell_fn : callable ``cell_fn(config, rng) -> DataFrame | dict``
        One cell. ``config`` is a copy of the config dict, ``rng`` the generator
        :func:`cell_rng` ``(base_seed, seed)`` - identical for every config with that seed
        (see the module docstring for the pairing pattern). Must be a module-level
        function for process / Dask workers. A dict return is one row of scalars.
    configs : list of dict
        JSON-serialisable configurations (str keys; numbers, strings, bools, None, lists,
        dicts; numpy scalars become Python scalars and tuples lists, also in the config
        ``cell_fn`` receives). ``"seed"`` is reserved. Configs may have
        different keys (absent keys are NaN in the table).
    seeds : list of int
        Non-negative, distinct; see :func:`seeds_from`.
    cache_dir : path, optional
        Directory of per-cell cache files (created; made absolute). Cached cells are
        loaded, only missing ones computed, so an interrupted sweep resumes.
    n_jobs : int, optional
        joblib ``n_jobs``. ``None`` (default): joblib's default - serial, or the active
        :func:`joblib.parallel_config`'s, or every worker thread for ``backend="dask"``.
    backend : str, optional
        joblib backend (``"loky"``, ``"threading"``, ``"multiprocessing"``, ``"dask"``),
        set with :func:`joblib.parallel_config`. ``None`` keeps joblib's default (or an
        enclosing ``parallel_config``). ``"dask"`` needs a ``distributed.Client`` (the
        default client, or ``backend_params={"client": client}``).
    backend_params : dict, optional
        Extra keyword arguments of :func:`joblib.parallel_config` (e.g. ``client``,
        ``scatter`` for Dask, ``inner_max_num_threads``).
    progress : bool or "auto"
        tqdm bar over cells; ``"auto"`` shows it once the cells have taken
        ``AUTO_PROGRESS_SECONDS`` (never under ``HEXLIB_PROGRESS=0``).
    base_seed : int
        Root of every cell's seed sequence; change it for an independent replication.
    version : str
        Part of the cache key: bump it when ``cell_fn``'s results change.
    cell_id : str, optional
        Name of ``cell_fn`` in the cache key instead of ``module:qualname`` (needed for
        lambdas, closures and callable objects).

    Returns
    -------
    pandas.DataFrame
        Columns: the config keys (first-appearance order), ``seed``, then ``cell_fn``'s
        columns; rows: cells ordered by (config index, seed), each cell's rows in its own
        order; fresh RangeIndex. Identical for every backend and cache state.

    Raises
    ------
    ValueError
        Empty / non-list ``configs`` or ``seeds``, non-dict or non-JSON configs, non-int or
        negative seeds, duplicate cells, ``cell_fn`` returning something other than a
        DataFrame or a dict of scalars, columns clashing with config keys / ``seed``, or
        a ``cache_dir`` that is (inside) a file.
    """
    if backend_params is not None and not isinstance(backend_params, dict):
        raise ValueError(f"backend_params must be a dict or None; got {type(backend_params).__name__}")
    if not (isinstance(progress, (bool, np.bool_)) or progress == "auto"):
        raise ValueError(f"progress must be True, False or 'auto'; got {progress!r}")
    if n_jobs is not None and (isinstance(n_jobs, (bool, np.bool_)) or not isinstance(n_jobs, numbers.Integral)
                               or n_jobs == 0):
        raise ValueError(f"n_jobs must be None or a non-zero integer (joblib convention); got {n_jobs!r}")
    configs, seeds, base_seed, cache_dir, cells = _plan(cell_fn, configs, seeds, cache_dir, base_seed,
                                                        version, cell_id)

    tables: dict[int, pd.DataFrame] = {}
    n_corrupt = 0
    if cache_dir is not None:
        for c in cells:
            got = _load(c)
            if isinstance(got, pd.DataFrame):
                tables[c.order] = got
            n_corrupt += got is False
        if n_corrupt:
            warnings.warn(f"run_sweep: {n_corrupt} unreadable or mismatching cache file(s) in {cache_dir} "
                          f"are ignored and recomputed", RuntimeWarning, stacklevel=2)

    # dispatch seed-major, so a partial sweep holds complete (paired) sets of configs
    todo = sorted((c for c in cells if c.order not in tables), key=lambda c: (c.seed, c.config_index))
    if todo:
        _compute_missing(cell_fn, todo, base_seed, tables, n_jobs, backend, backend_params or {},
                         progress, len(cells))
    return _assemble(cells, configs, tables)


def _compute_missing(cell_fn, todo, base_seed, tables, n_jobs, backend, backend_params, progress, n_cells):
    import joblib

    by_order = {c.order: c for c in todo}
    show = progress is True or (progress == "auto" and auto_progress_allowed())
    bar = None
    if show:
        from tqdm.auto import tqdm

        bar = tqdm(total=n_cells, initial=n_cells - len(todo), desc="sweep", unit="cell",
                   delay=AUTO_PROGRESS_SECONDS if progress == "auto" else 0.0)
    ctx = (joblib.parallel_config(backend=backend, **backend_params) if backend is not None
           or backend_params else contextlib.nullcontext())
    uses_loky = False
    try:
        with ctx:
            uses_loky = _uses_loky(n_jobs)
            try:
                parallel = joblib.Parallel(n_jobs=n_jobs, return_as="generator_unordered")
            except ValueError as e:  # backend without generator support (multiprocessing)
                if "return_as" not in str(e):
                    raise
                parallel = joblib.Parallel(n_jobs=n_jobs, return_as="list")
            jobs = (joblib.delayed(_compute_cell)(cell_fn, c, base_seed) for c in todo)
            for order, table, written in parallel(jobs):
                cell = by_order[order]
                if cell.path is not None and not written and not os.path.exists(cell.path):
                    _write_atomic(cell.path, cell.key, table)
                tables[order] = table
                if bar is not None:
                    bar.update(1)
    except BaseException:  # KeyboardInterrupt included: no worker may go on computing cells nobody reads
        if uses_loky:
            _shutdown_loky_workers()
        raise
    finally:
        if bar is not None:
            bar.close()


def _uses_loky(n_jobs) -> bool:
    """Whether joblib will run the cells in loky worker processes (called inside the backend context)."""
    import joblib
    from joblib._parallel_backends import LokyBackend
    from joblib.parallel import get_active_backend

    return isinstance(get_active_backend()[0], LokyBackend) and joblib.effective_n_jobs(n_jobs) != 1


def _shutdown_loky_workers():
    """Kill loky's reusable workers now: whether joblib aborts them itself on an interruption depends
    on its version and on where the interruption lands, and idle workers linger for minutes."""
    from joblib.externals.loky import get_reusable_executor

    get_reusable_executor(kill_workers=True).shutdown(wait=False, kill_workers=True)


def _scalar(v):
    return v is None or isinstance(v, (bool, int, float, str))


def _assemble(cells, configs, tables):
    config_cols = list(dict.fromkeys(k for c in configs for k in c))
    pieces, result_cols = [], {}
    for cell in cells:  # already in (config index, seed) order
        t = tables[cell.order].copy()
        result_cols.update(dict.fromkeys(t.columns))
        t.insert(0, "seed", np.full(len(t), cell.seed, dtype=np.int64))
        for pos, (k, v) in enumerate(cell.config.items()):
            t.insert(pos, k, v if _scalar(v) else pd.Series([v] * len(t), index=t.index, dtype=object))
        pieces.append(t)
    clash = [c for c in result_cols if c in config_cols]
    if clash:
        raise ValueError(f"cell_fn returned column(s) {clash} that are config keys of other configs; rename them")
    nonempty = [p for p in pieces if len(p)] or pieces
    table = pd.concat(nonempty, ignore_index=True, sort=False)
    return table.reindex(columns=config_cols + ["seed"] + list(result_cols))
