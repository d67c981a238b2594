"""`make bench`: speed of the simulator and of a simulator-in-the-loop optimiser run, in one run.

Measures (best of ``--repeats`` where cheap; this is a shared 2-core machine, the minimum is the
least noisy):

* ``us_per_robot_step``: fast-path cost per robot-step on ONE thread (16 sampled robots, paper
  settings, random f and D in the optimiser box);
* ``trial_ms``: one trial of one robot at the default settings (the nominal robot at 500 Hz, D 0.5,
  and the mean over the 16 sampled robots), one thread; best of 9, with the slowest as ``trial_ms_max``
  (this shared machine's speed drifts by up to ~2x from one minute to the next); the robot's
  arrays that do not depend on f and D are packed once and cached (``hexlib.model.assemble.robot_rows``), as in
  an optimiser's loop, so a robot never seen before costs ~1 ms more;
* ``batch200_s``: one 200-robot ``walking_speed`` batch on all threads;
* ``cpso200x50_s``: a 200-robot, 50-iteration CPSO run (Table I) with the simulator in the loop;
* ``speedup_vs_reference``: the solve_ivp reference's time for one robot's trial over the fast
  path's (one thread), with both speeds printed;
* ``peak_rss_mb``.

The last line is machine-readable: ``bench: key=value ...``; the same figures go to
``build/bench.csv`` (machine facts: never committed). Targets are printed beside each figure.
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
from hexlib.model.sim import SimSettings, step_counts

TARGETS = {"trial_ms": "<= 8", "trial_ms_max": "", "batch200_s": "<= 1.0", "cpso200x50_s": "<= 60", "speedup_vs_reference": ">= 100",
           "us_per_robot_step": "", "peak_rss_mb": ""}


def steps_of(robots, f, d, s):
    return int(step_counts(robots, f, d, settings=s).sum())


def timings(fn, repeats):
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return np.array(out)


def best_of(fn, repeats):
    return float(timings(fn, repeats).min())


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--seed", type=int, default=2026)
    ap.add_argument("--skip-reference", action="store_true", help="omit the (slow, ~1 min) reference run")
    ap.add_argument("--skip-cpso", action="store_true", help="omit the 200 x 50 CPSO run (~1-5 min)")
    args = ap.parse_args()
    s = SimSettings()
    rng = np.random.default_rng(args.seed)
    swarm = hexlib.sample_swarm(200, rng)
    f = rng.uniform(50.0, 1000.0, 200)
    d = rng.uniform(0.1, 0.9, 200)
    n_threads = numba.config.NUMBA_NUM_THREADS
    print(f"hexlib bench: {n_threads} numba threads available; settings {s}")
    hexlib.walking_speed(swarm[:2], f[:2], d[:2])  # compile / load the cache
    figures = {}

    numba.set_num_threads(1)
    sub = slice(0, 16)
    n_sub = steps_of(swarm[sub], f[sub], d[sub], s)
    t1 = best_of(lambda: hexlib.walking_speed(swarm[sub], f[sub], d[sub]), args.repeats)
    figures["us_per_robot_step"] = t1 / n_sub * 1e6
    nominal = hexlib.nominal_robot()
    # this shared VM's speed drifts by up to ~2x between minutes: the spread of 9 repeats is reported beside the best
    t_all = timings(lambda: hexlib.walking_speed([nominal], 500.0, 0.5), max(args.repeats, 9))
    t_nom = float(t_all.min())
    figures["trial_ms"] = t_nom * 1e3
    figures["trial_ms_max"] = float(t_all.max()) * 1e3
    print(f"1 thread: {n_sub} robot-steps of 16 robots in {t1:.3f} s -> {figures['us_per_robot_step']:.3f} us per "
          f"robot-step, {t1 / 16 * 1e3:.1f} ms per trial on average; nominal robot 500 Hz D 0.5: "
          f"{figures['trial_ms']:.1f} ms per trial (target {TARGETS['trial_ms']}; slowest of {t_all.size} repeats "
          f"{figures['trial_ms_max']:.1f} ms)")

    numba.set_num_threads(n_threads)
    n_all = steps_of(swarm, f, d, s)
    t200 = best_of(lambda: hexlib.walking_speed(swarm, f, d), args.repeats)
    figures["batch200_s"] = t200
    print(f"{n_threads} threads: 200 robots, {n_all} robot-steps in {t200:.3f} s "
          f"(target {TARGETS['batch200_s']} s)")

    if not args.skip_cpso:
        from hexlib.optimize import ClusteredParticleSwarm, RobotSwarmObjective
        from hexlib.sensing import FootHeightFeature

        obj = RobotSwarmObjective(swarm, feature=FootHeightFeature(leg=2, phase_deg=340.0))
        t = time.perf_counter()
        res = ClusteredParticleSwarm().run(obj, 50, rng=np.random.default_rng(args.seed), progress=False)
        figures["cpso200x50_s"] = time.perf_counter() - t
        print(f"CPSO 200 robots x 50 iterations, simulator in the loop: {res.n_trials_} trials in "
              f"{figures['cpso200x50_s']:.1f} s (target {TARGETS['cpso200x50_s']} s)")

    if not args.skip_reference:
        r, fr, dr = swarm[0], float(f[0]), float(d[0])
        numba.set_num_threads(1)
        t_fast1 = best_of(lambda: hexlib.walking_speed([r], fr, dr), args.repeats)
        numba.set_num_threads(n_threads)
        t = time.perf_counter()
        ref = reference_walking_speed(r, fr, dr)
        t_ref = time.perf_counter() - t
        v_fast = float(hexlib.walking_speed([r], fr, dr)[0])
        figures["speedup_vs_reference"] = t_ref / t_fast1
        print(f"reference (solve_ivp DOP853, events): robot 0 at f={fr:.1f} Hz D={dr:.3f}: {t_ref:.1f} s, "
              f"{ref.n_events} mode events; fast path 1 thread {t_fast1 * 1e3:.1f} ms -> speed-up "
              f"{figures['speedup_vs_reference']:.0f}x (target {TARGETS['speedup_vs_reference']}); "
              f"speeds ref {ref.speed_mm_s:.3f} vs fast {v_fast:.3f} mm/s")
    figures["peak_rss_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out = Path(__file__).resolve().parents[1] / "build" / "bench.csv"  # machine facts: not committed
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w") as fh:
        fh.write("quantity,value,target\n")
        for k, v in figures.items():
            fh.write(f"{k},{v:.4g},{TARGETS.get(k, '')}\n")
    print("bench: " + " ".join(f"{k}={v:.4g}" for k, v in figures.items()))


if __name__ == "__main__":
    main()
