"""`make bench`: speed of the fast integrator against the scipy reference, measured in one run.

Prints
  * fast-path cost per robot-step on ONE thread (sampled robots, paper settings),
  * wall time of one 200-robot ``walking_speed`` batch on all cores (random f, D in the optimiser box),
  * the reference integrator's time for the same evaluation of one robot, the fast path's time for
    that robot on one thread, and their ratio,
and a machine-readable last line ``bench: us_per_robot_step=... batch200_s=... speedup_vs_reference=...``.
Timings are the best of a few repeats (this is a shared 2-core VM; the minimum is the least noisy).
"""

from __future__ import annotations

import argparse
import resource
import time
from pathlib import Path

import numba
import numpy as np

import hexlib
from hexlib.model.reference import reference_walking_speed
from hexlib.model.sim import SimSettings, _prepare, timeline


def steps_of(robots, f, d, s):
    *_, dt, _P, _L, _T, _Y = _prepare(robots, f, d, s)
    return int(timeline(np.asarray(f, float) * np.ones(len(robots)), dt, s).n_steps.sum())


def best_of(fn, repeats):
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--skip-reference", action="store_true", help="omit the (slow, ~1 min) reference run")
    args = ap.parse_args()
    s = SimSettings()
    rng = np.random.default_rng(args.seed)
    swarm = hexlib.sample_swarm(200, rng)
    f = rng.uniform(50.0, 1000.0, 200)
    d = rng.uniform(0.1, 0.9, 200)
    n_threads = numba.config.NUMBA_NUM_THREADS
    print(f"hexlib bench: {n_threads} numba threads available; settings {s}")
    hexlib.walking_speed(swarm[:2], f[:2], d[:2])  # compile / load the cache

    numba.set_num_threads(1)
    sub = slice(0, 16)
    n_sub = steps_of(swarm[sub], f[sub], d[sub], s)
    t1 = best_of(lambda: hexlib.walking_speed(swarm[sub], f[sub], d[sub]), args.repeats)
    us_step = t1 / n_sub * 1e6
    print(f"fast path, 1 thread : {len(swarm[sub])} robots, {n_sub} robot-steps in {t1:.3f} s "
          f"-> {us_step:.3f} us per robot-step (target <= 1)")

    numba.set_num_threads(n_threads)
    n_all = steps_of(swarm, f, d, s)
    t200 = best_of(lambda: hexlib.walking_speed(swarm, f, d), args.repeats)
    print(f"fast path, {n_threads} threads: 200 robots, {n_all} robot-steps in {t200:.3f} s "
          f"({t200 / n_all * 1e6:.3f} us per robot-step wall; target batch <= 2 s)")

    speedup = float("nan")
    if not args.skip_reference:
        r, fr, dr = swarm[0], float(f[0]), float(d[0])
        numba.set_num_threads(1)
        t_fast1 = best_of(lambda: hexlib.walking_speed([r], fr, dr), args.repeats)
        numba.set_num_threads(n_threads)
        t = time.perf_counter()
        ref = reference_walking_speed(r, fr, dr)
        t_ref = time.perf_counter() - t
        v_fast = float(hexlib.walking_speed([r], fr, dr)[0])
        speedup = t_ref / t_fast1
        print(f"reference (solve_ivp DOP853, events): robot 0 at f={fr:.1f} Hz D={dr:.3f}: {t_ref:.1f} s, "
              f"{ref.n_events} mode events, {ref.n_rhs} RHS calls; fast path 1 thread {t_fast1 * 1e3:.1f} ms "
              f"-> speed-up {speedup:.0f}x (target >= 100x); speeds ref {ref.speed_mm_s:.3f} vs fast {v_fast:.3f} mm/s")
    rss_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"peak RSS {rss_mb:.0f} MB")
    out = Path(__file__).resolve().parents[1] / "data" / "results" / "bench.csv"
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w") as fh:
        fh.write("quantity,value,target\n")
        fh.write(f"us_per_robot_step_1thread,{us_step:.4f},<= 1\n")
        fh.write(f"batch200_s_{n_threads}threads,{t200:.3f},<= 2\n")
        fh.write(f"speedup_vs_reference,{speedup:.1f},>= 100\n")
        fh.write(f"robot_steps_batch200,{n_all},\n")
    print(f"bench: us_per_robot_step={us_step:.3f} batch200_s={t200:.2f} speedup_vs_reference={speedup:.0f}")


if __name__ == "__main__":
    main()
