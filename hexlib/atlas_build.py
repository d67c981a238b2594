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

__all__ = ["build_atlas", "atlas_status", "atlas_cell", "atlas_v2_cell", "build_atlas_v2", "main"]


# the grid and pools are read from hexlib.atlas at call time (one home; tests may narrow the grid)
def _simulate_nodes(robots, freqs, duties, member=0):
    """Speed (n_nodes,) and channels (n_nodes, C) of robots[i] at (freqs[i], duties[i]); NaN if diverged.
    ``member``: the drive-phase member of :func:`hexlib.model.sim.walking_speed` (0: the plain trial)."""
    from .model.sim import SimulationDiverged, walking_speed

    try:
        det = walking_speed(robots, freqs, duties, return_details=True, member=member)
    except SimulationDiverged:
        if len(robots) == 1:
            return np.array([np.nan]), np.full((1, len(atlas.CHANNELS)), np.nan)
        h = len(robots) // 2
        s1, c1 = _simulate_nodes(robots[:h], freqs[:h], duties[:h], member)
        s2, c2 = _simulate_nodes(robots[h:], freqs[h:], duties[h:], member)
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


def atlas_v2_cell(config, rng):
    """Sweep cell: member ``config["member"]`` of robots ``start:stop`` of an atlas-v2 pool on the whole
    grid (``rng`` unused: deterministic); channels as float32, the precision the atlas stores."""
    import pandas as pd

    robots = atlas.v2_pool_robots(config["pool"], config["start"], config["stop"])
    nf, nd = atlas.ATLAS_FREQS_HZ.size, atlas.ATLAS_DUTIES.size
    ri, fi, di = np.meshgrid(np.arange(len(robots)), np.arange(nf), np.arange(nd), indexing="ij")
    ri, fi, di = ri.ravel(), fi.ravel(), di.ravel()
    speed, chan = _simulate_nodes([robots[i] for i in ri], atlas.ATLAS_FREQS_HZ[fi], atlas.ATLAS_DUTIES[di],
                                  config["member"])
    out = pd.DataFrame({"robot": (ri + config["start"]).astype(np.int32), "fi": fi.astype(np.int16),
                        "di": di.astype(np.int16), "speed_mm_s": speed})
    for j, name in enumerate(atlas.CHANNEL_NAMES):
        out[name] = chan[:, j].astype(np.float32)
    return out


def _build_v2_part(pool, start, stop, *, directory, cache_dir, robots_per_cell, n_jobs, backend, progress):
    from .sweep import run_sweep

    digest = atlas.v2_part_digest(pool, start, stop)
    k, m = robots_per_cell, atlas.ATLAS_V2_MEMBERS
    configs = [{"pool": pool, "start": a, "stop": min(a + k, stop), "member": j}
               for j in range(m) for a in range(start, stop, k)]
    t0 = time.perf_counter()
    table = run_sweep(atlas_v2_cell, configs, [0], cache_dir=Path(cache_dir) / f"{start:05d}", n_jobs=n_jobs,
                      backend=backend, progress=progress, version=f"{atlas.ATLAS_V2_VERSION}|{digest}",
                      cell_id="hexlib.atlas_build:atlas_v2_cell")
    n, nf, nd, nc = stop - start, atlas.ATLAS_FREQS_HZ.size, atlas.ATLAS_DUTIES.size, len(atlas.CHANNELS)
    speed = np.full((m, n, nf, nd), np.nan)
    chan = np.full((m, n, nf, nd, nc), np.nan)
    mem = table["member"].to_numpy() if "member" in table else None
    if mem is None:
        raise RuntimeError("run_sweep's table lost the member column of the atlas-v2 configurations")
    r, fi, di = table["robot"].to_numpy() - start, table["fi"].to_numpy(), table["di"].to_numpy()
    speed[mem, r, fi, di] = table["speed_mm_s"].to_numpy()
    chan[mem, r, fi, di, :] = table[list(atlas.CHANNEL_NAMES)].to_numpy(np.float64)
    # the mean of the members and its standard error: for two members |m0 - m1| / 2 (ddof 1 SD / sqrt 2)
    mean = speed.mean(axis=0)
    se = speed.std(axis=0, ddof=1) / np.sqrt(m)
    valid = np.all(np.isfinite(speed), axis=(0, 2, 3)) & np.all(np.isfinite(chan), axis=(0, 2, 3, 4))
    hidden, hidden_names = hidden_parameters(atlas.v2_pool_robots(pool, start, stop))
    meta = {
        "pool": pool, "start": start, "stop": stop, "version": atlas.ATLAS_V2_VERSION, "members": m,
        "channels": list(atlas.CHANNEL_NAMES), "hidden_names": list(hidden_names),
        "n_invalid": int((~valid).sum()), "build_seconds_this_call": round(time.perf_counter() - t0, 1),
        "inputs_digest": digest, "environment": environment_fingerprint(),
    }
    arrays = {"speed_mm_s": mean, "speed_se_mm_s": se, "channels": chan.mean(axis=0), "valid": valid,
              "hidden": hidden, "frequency_hz": atlas.ATLAS_FREQS_HZ.copy(), "duty_cycle": atlas.ATLAS_DUTIES.copy()}
    return atlas.save_v2_part(atlas.v2_part_path(pool, start, stop, directory), arrays, meta)


def build_atlas_v2(pool: str, *, directory=None, cache_dir=None, robots_per_cell: int = 4, n_jobs: int = 1,
                   backend=None, progress: bool = True, max_parts: int | None = None) -> list[Path]:
    """Build the missing, stale or unreadable part files of an atlas-v2 pool (:data:`hexlib.atlas.POOLS_V2`),
    in robot order; ``max_parts`` stops after that many. Within a part, cells of ``robots_per_cell``
    robots x member go through :func:`hexlib.sweep.run_sweep` with a cache under ``cache_dir``
    (default ``<ATLAS_DIR>/cache/v2/<pool>``), so a killed build resumes. Returns the paths written."""
    k = check_int(robots_per_cell, "robots_per_cell", low=1)
    limit = None if max_parts is None else check_int(max_parts, "max_parts", low=1)
    status = atlas.v2_status(pool, directory)
    cache_dir = Path(cache_dir or Path(directory or atlas.ATLAS_DIR) / "cache" / "v2" / pool)
    written = []
    for (a, b), st in status.items():
        if st == "ok":
            continue
        if limit is not None and len(written) >= limit:
            break
        written.append(_build_v2_part(pool, a, b, directory=directory, cache_dir=cache_dir, robots_per_cell=k,
                                      n_jobs=n_jobs, backend=backend, progress=progress))
    return written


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
    b2 = sub.add_parser("build-v2", help="build the missing part files of an atlas-v2 pool (resumable)")
    b2.add_argument("--pool", action="append", choices=sorted(atlas.POOLS_V2), help="pool(s); default: all")
    b2.add_argument("--robots-per-cell", type=int, default=4)
    b2.add_argument("--n-jobs", type=int, default=1)
    b2.add_argument("--backend", default=None)
    b2.add_argument("--max-parts", type=int, default=None, help="stop after building this many parts")
    sub.add_parser("status-v2", help="the state of every part of the atlas-v2 pools")
    rs = sub.add_parser("restamp", help="stamp atlas files written before the canonical digest and content hash "
                                        "(only if their inputs are today's)")
    rs.add_argument("--pool", action="append", choices=sorted(atlas.POOLS), help="pool(s); default: all")
    sub.add_parser("info", help="describe the stored atlases")
    c = sub.add_parser("check", help="exit 1 if any atlas is missing or stale")
    c.add_argument("--pool", action="append", choices=sorted(atlas.POOLS), help="pool(s); default: all")
    args = p.parse_args(argv)
    if args.cmd == "check":
        status = {pool: atlas_status(pool) for pool in args.pool or list(atlas.POOLS)}
        for pool, st in status.items():
            print(f"{pool}: {st}")
        return 1 if any(st != "ok" for st in status.values()) else 0
    if args.cmd == "build-v2":
        for pool in args.pool or list(atlas.POOLS_V2):
            for path in build_atlas_v2(pool, robots_per_cell=args.robots_per_cell, n_jobs=args.n_jobs,
                                       backend=args.backend, max_parts=args.max_parts):
                print(f"wrote {path}")
        return 0
    if args.cmd == "restamp":
        for pool in args.pool or list(atlas.POOLS):
            print(f"{pool}: {atlas.restamp_atlas(pool)}")
        return 0
    if args.cmd == "status-v2":
        for pool in atlas.POOLS_V2:
            st = atlas.v2_status(pool)
            counts = {s: sum(v == s for v in st.values()) for s in ("ok", "missing", "stale", "unreadable")}
            print(f"{pool}: {len(st)} parts of {atlas.ATLAS_V2_PART} robots: "
                  + ", ".join(f"{v} {s}" for s, v in counts.items() if v))
        return 0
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
