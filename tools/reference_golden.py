"""The committed reference speeds that the fast integrator is held to (tests/data/reference_speeds.json).

Usage: python tools/reference_golden.py [--check]   (`make golden`)

Runs the event-driven solve_ivp reference (slow, ~8 min on 2 cores) at the agreement points of
tests/test_reference.py as an ensemble of drive-start shifts (member k starts the drive k x 50 us later),
and writes every member with a digest of what determines them (the nominal robot, MODEL_VERSION, the
timeline, the ensemble and the reference tolerances) and the environment that computed them. Several
points are chaotic on this short timeline: a 0.05-0.3 ms later drive start moves their speed by up to
~10 %, so a point-wise comparison of two single runs says little there; the means of the ensembles can
be compared within their standard errors. The default test compares the fast integrator's ensemble with
this file and refuses the file when the digest is stale; the slow test (`pytest -m reference`)
recomputes member 0 of the reference. ``--check`` recomputes every member and compares them by the
project's re-simulation rule.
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
#: drive-start-shift ensemble of every point, for the reference and the fast integrator alike
N_MEMBERS, DRIVE_SHIFT_S = 8, 5e-5


def ensemble():
    import hexlib

    return hexlib.Ensemble.full(N_MEMBERS, kind="drive_start", drive_shift_s=DRIVE_SHIFT_S)


def inputs_digest() -> str:
    import hexlib
    from hexlib.model import MODEL_VERSION, reference

    blob = json.dumps({"robot": repr(hexlib.nominal_robot()), "model_version": MODEL_VERSION,
                       "timeline": SHORT, "points": POINTS, "ensemble": [N_MEMBERS, DRIVE_SHIFT_S, "drive_start"],
                       "reference_source": hashlib.sha256(Path(reference.__file__).read_bytes()).hexdigest()},
                      sort_keys=True)
    return hashlib.sha256(blob.encode()).hexdigest()


def _one(f, d, k):
    import hexlib
    from hexlib.model.reference import reference_walking_speed

    settle = hexlib.SimSettings().settle_s + k * DRIVE_SHIFT_S
    return reference_walking_speed(hexlib.nominal_robot(), f, d, settle_s=settle, **SHORT).speed_mm_s


def compute(n_jobs: int = 2, members=None) -> list[list[float]]:
    """Reference speeds [point][member] (``members``: the member indices, default all)."""
    from joblib import Parallel, delayed

    ks = list(range(N_MEMBERS)) if members is None else list(members)
    flat = Parallel(n_jobs=n_jobs)(delayed(_one)(f, d, k) for f, d in POINTS for k in ks)
    return [[float(v) for v in flat[i * len(ks):(i + 1) * len(ks)]] for i in range(len(POINTS))]


def load() -> dict:
    """The golden file; raises with the regeneration command if it is missing or stale."""
    try:
        data = json.loads(GOLDEN.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"{GOLDEN} is missing: regenerate it with `make golden`") from None
    except json.JSONDecodeError as e:
        raise ValueError(f"{GOLDEN} is not valid JSON ({e}): regenerate it with `make golden`") from None
    if data.get("inputs_digest") != inputs_digest():
        raise ValueError(f"{GOLDEN} is stale (the nominal robot, MODEL_VERSION, the timeline, the ensemble or the "
                         "reference integrator changed since it was written): regenerate it with `make golden`")
    return data


def members(data: dict | None = None):
    """Stored reference members as an array [point, member]."""
    import numpy as np

    data = load() if data is None else data
    return np.array([p["reference_members_mm_s"] for p in data["points"]])


def check_against(fresh, data: dict | None = None, member_ids=None):
    """Stored reference members against fresh ones ([point][member] for ``member_ids``), by the one
    re-simulation rule: bit-identical in the environment that wrote the file, else within
    max(0.01 mm/s, 4 SE), each side a single realisation carrying the stored ensemble's spread."""
    import numpy as np

    from hexlib.reproducibility import compare_simulated

    data = load() if data is None else data
    m = members(data)
    ids = list(range(N_MEMBERS)) if member_ids is None else list(member_ids)
    sd = np.repeat(m.std(axis=1, ddof=1)[:, None], len(ids), axis=1)
    labels = [f"{f} Hz, D {d}, member {k}" for f, d in POINTS for k in ids]
    return compare_simulated(m[:, ids], np.asarray(fresh, float), stored_se=sd, fresh_se=sd,
                             stored_fingerprint=data.get("environment"), what="golden reference speeds", labels=labels)


def ensemble_agreement(**settings):
    """Fast vs reference at the 14 points, each side the mean of the same 8 drive-start shifts, by the
    registered integrator rule |diff| <= max(2 %, 0.05 mm/s, 3 combined SE) (``settings``: extra
    SimSettings fields for the fast side, e.g. ``dt_s``)."""
    import numpy as np
    import pandas as pd

    import hexlib
    from hexlib.reproducibility import registration

    rule = registration()["integrator_rule"]
    ref = members()
    r = hexlib.nominal_robot()
    f = np.array([p[0] for p in POINTS], float)
    d = np.array([p[1] for p in POINTS])
    fast = hexlib.walking_speed([r] * len(POINTS), f, d, ensemble=ensemble(), return_details=True,
                                **{**SHORT, **settings})
    k = ref.shape[1]
    ref_mean, ref_sd = ref.mean(axis=1), ref.std(axis=1, ddof=1)
    se = np.sqrt(ref_sd**2 / k + fast.speed_se_mm_s**2)
    tol = np.maximum.reduce([rule["rel"] * np.abs(ref_mean), np.full(len(f), rule["abs_mm_s"]), rule["n_se"] * se])
    out = pd.DataFrame({"frequency_hz": f, "duty_cycle": d, "reference_mean_mm_s": ref_mean, "reference_sd_mm_s": ref_sd,
                        "fast_mean_mm_s": fast.speed_mm_s, "fast_sd_mm_s": fast.speed_sd_mm_s,
                        "difference_mm_s": fast.speed_mm_s - ref_mean, "tolerance_mm_s": tol})
    out["chaotic"] = ref_sd > np.maximum(rule["rel"] * np.abs(ref_mean), rule["abs_mm_s"])
    out["passes"] = np.abs(out["difference_mm_s"]) <= tol
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--check", action="store_true", help="recompute and compare with the committed file")
    args = ap.parse_args(argv)
    import numpy as np

    from hexlib.reproducibility import environment_fingerprint

    speeds = compute()
    data = {"inputs_digest": inputs_digest(), "timeline": SHORT, "environment": environment_fingerprint(),
            "ensemble": {"kind": "drive_start", "n_members": N_MEMBERS, "drive_shift_s": DRIVE_SHIFT_S},
            "points": [{"frequency_hz": f, "duty_cycle": d, "reference_members_mm_s": v,
                        "reference_mean_mm_s": float(np.mean(v)),
                        "reference_se_mm_s": float(np.std(v, ddof=1) / np.sqrt(len(v)))}
                       for (f, d), v in zip(POINTS, speeds)]}
    if args.check:
        agreement = check_against(speeds)
        print(agreement)
        return 0 if agreement.passed else 1
    GOLDEN.parent.mkdir(parents=True, exist_ok=True)
    GOLDEN.write_text(json.dumps(data, indent=1) + "\n")
    print(f"wrote {GOLDEN}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
