"""Step convergence of a checkout's fast integrator against the golden reference ensemble.

Usage: python tools/step_convergence.py CHECKOUT DT_US[,DT_US...] OUT.json

Imports ``hexlib`` from CHECKOUT (e.g. a git worktree holding a candidate kernel), runs the 14 points of
tools/reference_golden.py as the same 8-member drive-start ensemble at each step (short timeline), and
prints and writes each point's ensemble mean minus the committed reference mean with its SE. The
reference file is read from this checkout (a candidate that changes the reference would make it stale).
"""

from __future__ import annotations

import importlib.util
import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 3:
        print(__doc__, file=sys.stderr)
        return 2
    checkout, dts_us, out = argv
    spec = importlib.util.spec_from_file_location("reference_golden", HERE / "reference_golden.py")
    rg = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(rg)
    golden = json.loads(rg.GOLDEN.read_text())["points"]
    ref = np.array([p["reference_mean_mm_s"] for p in golden])
    sys.path.insert(0, str(Path(checkout).resolve()))
    import hexlib

    print(f"hexlib from {Path(hexlib.__file__).parent}", file=sys.stderr)
    robot = hexlib.nominal_robot()
    f = np.array([p[0] for p in rg.POINTS], float)
    d = np.array([p[1] for p in rg.POINTS])
    rows = {}
    for dt_us in (float(x) for x in dts_us.split(",")):
        t0 = time.perf_counter()
        det = hexlib.walking_speed([robot] * len(f), f, d, dt_s=dt_us * 1e-6, ensemble=rg.ensemble(),
                                   return_details=True, **rg.SHORT)
        rows[dt_us] = (np.asarray(det.speed_mm_s) - ref, np.asarray(det.speed_se_mm_s))
        print(f"dt {dt_us:g} us: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    print("point       " + " ".join(f"{dt:>15g}" for dt in rows))
    for i, (ff, dd) in enumerate(rg.POINTS):
        print(f"{ff:4.0f}/{dd:.1f}   " + " ".join(f"{e[i]:+8.3f} ({s[i]:.3f})" for e, s in rows.values()))
    Path(out).write_text(json.dumps({"points": rg.POINTS, "minus_reference_mm_s": {str(k): v[0].tolist() for k, v in rows.items()},
                                     "se_mm_s": {str(k): v[1].tolist() for k, v in rows.items()}}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
