"""The committed reference speeds that the fast integrator is held to (tests/data/reference_speeds.json).

Usage: python tools/reference_golden.py [--check]   (`make golden`)

Runs the event-driven solve_ivp reference (slow, ~2.5 min on 2 cores) at the agreement points of
tests/test_reference.py and writes them with a digest of what determines them (the nominal robot,
MODEL_VERSION, the timeline and the reference tolerances). The default test compares the fast
integrator with this file and refuses it when the digest is stale; the slow test (`pytest -m
reference`) recomputes the reference itself. ``--check`` recomputes and exits 1 on any difference.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
GOLDEN = ROOT / "tests" / "data" / "reference_speeds.json"

SHORT = dict(transient_s=0.1, window_s=0.1)
POINTS = [(100, 0.5), (200, 0.5), (250, 0.5), (300, 0.5), (350, 0.3), (400, 0.7), (500, 0.3),
          (600, 0.5), (650, 0.5), (800, 0.5), (800, 0.7), (900, 0.5), (950, 0.4), (1000, 0.5)]


def inputs_digest() -> str:
    import hexlib
    from hexlib.model import MODEL_VERSION, reference

    blob = json.dumps({"robot": repr(hexlib.nominal_robot()), "model_version": MODEL_VERSION,
                       "timeline": SHORT, "points": POINTS,
                       "reference_source": hashlib.sha256(Path(reference.__file__).read_bytes()).hexdigest()},
                      sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def _one(f, d):
    import hexlib
    from hexlib.model.reference import reference_walking_speed

    return reference_walking_speed(hexlib.nominal_robot(), f, d, **SHORT).speed_mm_s


def compute(n_jobs: int = 2) -> list[float]:
    from joblib import Parallel, delayed

    return [float(v) for v in Parallel(n_jobs=n_jobs)(delayed(_one)(f, d) for f, d in POINTS)]


def load() -> dict:
    """The golden file; raises with the regeneration command if it is missing or stale."""
    try:
        data = json.loads(GOLDEN.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"{GOLDEN} is missing: regenerate it with `make golden`") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{GOLDEN} is not valid JSON ({e}): regenerate it with `make golden`") from None
    if data.get("inputs_digest") != inputs_digest():
        raise ValueError(f"{GOLDEN} is stale (the nominal robot, MODEL_VERSION, the timeline or the reference "
                         "integrator changed since it was written): regenerate it with `make golden`")
    return data


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="recompute and compare with the committed file")
    args = ap.parse_args(argv)
    speeds = compute()
    data = {"inputs_digest": inputs_digest(), "timeline": SHORT,
            "points": [{"frequency_hz": f, "duty_cycle": d, "reference_speed_mm_s": v}
                       for (f, d), v in zip(POINTS, speeds)]}
    if args.check:
        old = json.loads(GOLDEN.read_text())
        same = old == data
        print("golden file up to date" if same else f"{GOLDEN} differs from a fresh reference run")
        return 0 if same else 1
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    GOLDEN.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {GOLDEN}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
