"""Measure and judge the fast integrator's speed levers by the rules registered in data/reproducibility.toml.

Usage:
  python tools/integrator_levers.py measure OUT.json [--transient]   # with the hexlib on sys.path
  python tools/integrator_levers.py judge OLD.json NEW.json          # [lever_rule] and [transient_rule]

``measure`` records, for the kernel it imports, every node's 8-member phase ensemble (mean, SE):

* accuracy: the 200 random nodes of ``[transient_rule]`` at the default step and at a quarter of it
  (the converged side), timeline 0.25 s + 0.5 s; and the integrator rule against the golden reference
  at the 14 points (tools/reference_golden.py);
* ``--transient``: the same random nodes and the 14 points (nominal robot) at every candidate
  transient and at the steady-state reference ``steady_s``, 0.5 s window;
* the wall time of one plain trial of the nominal robot at 500 Hz, D 0.5 (best of 9, one thread).

Run it once per kernel (e.g. the previous commit in a git worktree and this one) and ``judge`` the pair.
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent
_spec = importlib.util.spec_from_file_location("reference_golden", ROOT / "reference_golden.py")
golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(golden)

FINE_DT_S = 1.875e-6
OLD_TIMELINE = dict(transient_s=0.25, window_s=0.5)


def _rules():
    from hexlib.reproducibility import registration

    reg = registration()
    return reg["integrator_rule"], reg["transient_rule"], reg["lever_rule"]


def random_nodes():
    import hexlib

    _, tr, _ = _rules()
    rng = np.random.default_rng(tr["seed"])
    n = tr["n_random_nodes"]
    robots = hexlib.sample_swarm(n, rng, diversity=1.0)
    return robots, rng.uniform(50.0, 1000.0, n), rng.uniform(0.1, 0.9, n)


def _ensemble(robots, f, d, **settings):
    import hexlib
    from hexlib.model.sim import SimulationDiverged

    try:
        det = hexlib.walking_speed(robots, f, d, ensemble=hexlib.Ensemble.full(8), return_details=True, **settings)
        return det.speed_mm_s.tolist(), det.speed_se_mm_s.tolist()
    except SimulationDiverged:
        if len(robots) == 1:
            return [float("nan")], [float("nan")]
        h = len(robots) // 2
        a = _ensemble(robots[:h], f[:h], d[:h], **settings)
        b = _ensemble(robots[h:], f[h:], d[h:], **settings)
        return a[0] + b[0], a[1] + b[1]


def trial_ms() -> float:
    import numba

    import hexlib

    r = hexlib.nominal_robot()
    numba.set_num_threads(1)
    hexlib.walking_speed([r], 500.0, 0.5)
    best = np.inf
    for _ in range(9):
        t = time.perf_counter()
        hexlib.walking_speed([r], 500.0, 0.5)
        best = min(best, time.perf_counter() - t)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    return best * 1e3


def measure(out: Path, transient: bool) -> None:
    import hexlib

    _, tr, _ = _rules()
    robots, f, d = random_nodes()
    rec = {"hexlib": str(Path(hexlib.__file__).parent), "trial_ms": trial_ms(),
           "nodes": {"frequency_hz": f.tolist(), "duty_cycle": d.tolist()}}
    t0 = time.perf_counter()
    rec["default"] = _ensemble(robots, f, d, **OLD_TIMELINE)
    rec["fine"] = _ensemble(robots, f, d, dt_s=FINE_DT_S, **OLD_TIMELINE)
    rec["golden_passes"] = golden.ensemble_agreement()["passes"].tolist()
    if transient:
        nom = hexlib.nominal_robot()
        pf = np.array([p[0] for p in golden.POINTS], float)
        pd_ = np.array([p[1] for p in golden.POINTS])
        rec["transient"] = {}
        for t in list(tr["candidates_s"]) + [tr["steady_s"]]:
            rec["transient"][repr(float(t))] = {
                "random": _ensemble(robots, f, d, transient_s=t, window_s=0.5),
                "points": _ensemble([nom] * len(pf), pf, pd_, transient_s=t, window_s=0.5)}
    rec["measure_seconds"] = time.perf_counter() - t0
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rec))
    print(f"wrote {out} ({rec['measure_seconds']:.0f} s; trial {rec['trial_ms']:.1f} ms)")


def fails(a, b, rule) -> np.ndarray:
    """The integrator rule between two ensembles [mean list, SE list]; NaN on either side fails."""
    ma, sa = np.asarray(a[0]), np.asarray(a[1])
    mb, sb = np.asarray(b[0]), np.asarray(b[1])
    tol = np.maximum.reduce([rule["rel"] * np.abs(mb), np.full(mb.size, rule["abs_mm_s"]), rule["n_se"] * np.hypot(sa, sb)])
    with np.errstate(invalid="ignore"):
        return ~(np.abs(ma - mb) <= tol)


def judge(old_path: Path, new_path: Path) -> int:
    from scipy.stats import binomtest

    rule, tr, lever = _rules()
    old, new = json.loads(old_path.read_text()), json.loads(new_path.read_text())
    fo, fn = fails(old["default"], old["fine"], rule), fails(new["default"], new["fine"], rule)
    only_new, only_old = int(np.sum(fn & ~fo)), int(np.sum(fo & ~fn))
    p = binomtest(only_new, only_new + only_old, 0.5, alternative="greater").pvalue if only_new + only_old else 1.0
    go, gn = int(np.sum(old["golden_passes"])), int(np.sum(new["golden_passes"]))
    kept = p >= lever["p_max"] and gn >= go - 1
    print(f"[lever_rule] random nodes failing vs the quarter step: old {int(fo.sum())}/{fo.size}, new {int(fn.sum())}/{fn.size}; "
          f"discordant: new only {only_new}, old only {only_old}, one-sided binomial p = {p:.3f} (p_max {lever['p_max']})")
    print(f"[lever_rule] golden points passing: old {go}/14, new {gn}/14; trial old {old['trial_ms']:.1f} ms, "
          f"new {new['trial_ms']:.1f} ms (ratio {old['trial_ms'] / new['trial_ms']:.2f}, one run each) -> "
          f"{'KEPT' if kept else 'REJECTED'}")
    if "transient" in new:
        steady = new["transient"][repr(float(tr["steady_s"]))]
        base = new["transient"][repr(0.25)]
        base_points = int(fails(base["points"], steady["points"], rule).sum())
        rows = []
        for t in sorted(tr["candidates_s"]):
            cur = new["transient"][repr(float(t))]
            fr, fp = fails(cur["random"], steady["random"], rule), fails(cur["points"], steady["points"], rule)
            ok = fr.mean() <= tr["max_fail_fraction"] and fp.sum() <= base_points
            rows.append((t, int(fr.sum()), fr.size, int(fp.sum()), ok))
        chosen = next((t for t, *_, ok in rows if ok), 0.25)
        for t, nf, n, npf, ok in rows:
            print(f"[transient_rule] transient {t:.2f} s: random nodes failing {nf}/{n} ({nf / n:.3f}), "
                  f"points failing {npf}/14 {'qualifies' if ok else ''}")
        print(f"[transient_rule] chosen transient: {chosen} s")
    return 0 if kept else 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("measure")
    m.add_argument("out", type=Path)
    m.add_argument("--transient", action="store_true")
    j = sub.add_parser("judge")
    j.add_argument("old", type=Path)
    j.add_argument("new", type=Path)
    args = ap.parse_args(argv)
    if args.cmd == "measure":
        measure(args.out, args.transient)
        return 0
    return judge(args.old, args.new)


if __name__ == "__main__":
    sys.exit(main())
