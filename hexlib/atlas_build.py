"""Building the landscape atlases (:mod:`hexlib.atlas`): simulate every robot of a pool on the grid, and
the command line ``python -m hexlib.atlas_build build|check|info``.

Builds are resumable: cells of a few robots go through :func:`hexlib.sweep.run_sweep` with a disk
cache under ``data/atlas/cache/<pool>`` (joblib workers, or a Dask cluster with ``--scheduler``).
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from . import atlas
from ._validation import check_int
from .atlas import (
    AtlasError,
    StaleAtlasError,
    atlas_digest,
    atlas_path,
    hidden_parameters,
    load_atlas,
    pool_digest,
    pool_robots,
    save_atlas,
)
from .reproducibility import environment_fingerprint

__all__ = ["build_atlas", "atlas_status", "atlas_cell", "main"]


# the grid and pools are read from hexlib.atlas at call time (one home; tests may narrow the grid)
def _simulate_nodes(robots, freqs, duties):
    """Speed (n_nodes,) and channels (n_nodes, C) of robots[i] at (freqs[i], duties[i]); NaN if diverged."""
    from .model.sim import SimulationDiverged, walking_speed

    try:
        det = walking_speed(robots, freqs, duties, return_details=True)
    except SimulationDiverged:
        if len(robots) == 1:
            return np.array([np.nan]), np.full((1, len(atlas.CHANNELS)), np.nan)
        h = len(robots) // 2
        s1, c1 = _simulate_nodes(robots[:h], freqs[:h], duties[:h])
        s2, c2 = _simulate_nodes(robots[h:], freqs[h:], duties[h:])
        return np.concatenate([s1, s2]), np.concatenate([c1, c2])
    return det.speed_mm_s, np.column_stack([c(det) for c in atlas.CHANNELS])


def atlas_cell(config, rng):
    """Sweep cell: robots ``start:stop`` of a pool on the whole grid (``rng`` unused: deterministic)."""
    import pandas as pd

    robots = pool_robots(config["pool"])[config["start"]:config["stop"]]
    nf, nd = atlas.ATLAS_FREQS_HZ.size, atlas.ATLAS_DUTIES.size
    ri, fi, di = np.meshgrid(np.arange(len(robots)), np.arange(nf), np.arange(nd), indexing="ij")
    ri, fi, di = ri.ravel(), fi.ravel(), di.ravel()
    speed, chan = _simulate_nodes([robots[i] for i in ri], atlas.ATLAS_FREQS_HZ[fi], atlas.ATLAS_DUTIES[di])
    out = pd.DataFrame({"robot": ri + config["start"], "fi": fi, "di": di, "speed_mm_s": speed})
    for j, name in enumerate(atlas.CHANNEL_NAMES):
        out[name] = chan[:, j]
    return out


def build_atlas(pool: str, *, directory=None, cache_dir=None, robots_per_cell: int = 4, n_jobs: int = 1,
                backend=None, progress: bool = True, stop: int | None = None) -> Path:
    """Simulate ``pool`` on the grid and write ``<directory>/<pool>.npz``; resumable via ``cache_dir``.

    Cells of ``robots_per_cell`` robots go through :func:`hexlib.sweep.run_sweep` (``n_jobs``,
    ``backend`` as there, e.g. ``backend="dask"`` on a cluster). ``stop`` limits the build to the
    first robots (for tests). Returns the path written.
    """
    from .sweep import run_sweep

    if pool not in atlas.POOLS:
        raise ValueError(f"pool={pool!r}: valid pools are {sorted(atlas.POOLS)}")
    diversity, n, seed = atlas.POOLS[pool]
    n = n if stop is None else min(n, check_int(stop, "stop", low=1))
    k = check_int(robots_per_cell, "robots_per_cell", low=1)
    configs = [{"pool": pool, "start": a, "stop": min(a + k, n)} for a in range(0, n, k)]
    cache_dir = cache_dir or (Path(directory or atlas.ATLAS_DIR) / "cache" / pool)
    t0 = time.perf_counter()
    table = run_sweep(atlas_cell, configs, [0], cache_dir=cache_dir, n_jobs=n_jobs, backend=backend,
                      progress=progress, version=f"{atlas.ATLAS_VERSION}|{pool_digest(pool)}",
                      cell_id="hexlib.atlas_build:atlas_cell")
    nf, nd = atlas.ATLAS_FREQS_HZ.size, atlas.ATLAS_DUTIES.size
    speed = np.full((n, nf, nd), np.nan)
    chan = np.full((n, nf, nd, len(atlas.CHANNELS)), np.nan)
    r, fi, di = table["robot"].to_numpy(), table["fi"].to_numpy(), table["di"].to_numpy()
    speed[r, fi, di] = table["speed_mm_s"].to_numpy()
    chan[r, fi, di, :] = table[list(atlas.CHANNEL_NAMES)].to_numpy()
    valid = np.all(np.isfinite(speed), axis=(1, 2)) & np.all(np.isfinite(chan), axis=(1, 2, 3))
    hidden, hidden_names = hidden_parameters(pool_robots(pool)[:n])
    meta = {
        "pool": pool, "diversity": diversity, "seed": seed, "n_robots": n, "version": atlas.ATLAS_VERSION,
        "channels": list(atlas.CHANNEL_NAMES), "hidden_names": list(hidden_names),
        "n_invalid": int((~valid).sum()), "build_seconds_this_call": round(time.perf_counter() - t0, 1),
        "settings": "hexlib.model.sim.SimSettings() defaults (paper timeline)",
        "inputs_digest": pool_digest(pool) if n == atlas.POOLS[pool][1] else f"partial build ({n} robots)",
        "environment": environment_fingerprint(),
    }
    built = atlas.Atlas(pool=pool, diversity=diversity, frequency_hz=atlas.ATLAS_FREQS_HZ.copy(),
                        duty_cycle=atlas.ATLAS_DUTIES.copy(), speed_mm_s=speed, channels=chan,
                        channel_names=atlas.CHANNEL_NAMES, valid=valid, hidden=hidden, hidden_names=hidden_names,
                        meta=meta)
    return save_atlas(built, atlas_path(pool, directory))


def atlas_status(pool: str, directory=None) -> str:
    """``"ok"``, ``"missing"``, ``"stale"`` or ``"unreadable"`` for the atlas file of ``pool``."""
    try:
        load_atlas(pool, directory)
    except FileNotFoundError:
        return "missing"
    except StaleAtlasError:
        return "stale"
    except AtlasError:
        return "unreadable"
    return "ok"


# ---------------------------------------------------------------------------- CLI
def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m hexlib.atlas_build", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("build", help="simulate a pool on the grid (resumable)")
    b.add_argument("--pool", action="append", choices=sorted(atlas.POOLS), help="pool(s); default: all")
    b.add_argument("--robots-per-cell", type=int, default=4)
    b.add_argument("--n-jobs", type=int, default=1, help="joblib workers (each uses numba threads)")
    b.add_argument("--backend", default=None, help="joblib backend, e.g. 'loky' (default: serial cells)")
    b.add_argument("--scheduler", default=None, help="Dask scheduler address (tcp://host:8786): run on that cluster")
    b.add_argument("--if-stale", action="store_true",
                   help="only pools whose file is missing, unreadable or built from other inputs")
    sub.add_parser("info", help="describe the stored atlases")
    c = sub.add_parser("check", help="exit 1 if any atlas is missing or stale")
    c.add_argument("--pool", action="append", choices=sorted(atlas.POOLS), help="pool(s); default: all")
    args = p.parse_args(argv)
    if args.cmd == "check":
        status = {pool: atlas_status(pool) for pool in args.pool or list(atlas.POOLS)}
        for pool, st in status.items():
            print(f"{pool}: {st}")
        return 1 if any(st != "ok" for st in status.values()) else 0
    if args.cmd == "build":
        if args.if_stale:
            args.pool = [pool for pool in (args.pool or list(atlas.POOLS)) if atlas_status(pool) != "ok"]
            if not args.pool:
                print("atlases up to date")
                return 0
        client = None
        if args.scheduler:
            from distributed import Client

            client = Client(args.scheduler)  # becomes the default client of joblib's Dask backend
            args.backend = "dask"
        for pool in args.pool or list(atlas.POOLS):
            path = build_atlas(pool, robots_per_cell=args.robots_per_cell, n_jobs=args.n_jobs,
                               backend=args.backend)
            print(f"wrote {path}")
        if client is not None:
            client.close()
    else:
        for pool in atlas.POOLS:
            try:
                a = load_atlas(pool)
            except FileNotFoundError as e:
                print(e)
                continue
            print(f"{pool}: {a.n_robots} robots ({a.valid.sum()} valid), diversity {a.diversity}, "
                  f"grid {a.frequency_hz.size} x {a.duty_cycle.size}, digest {atlas_digest(a)}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
