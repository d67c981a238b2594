"""Self-convergence of a checkout's fast integrator: the nominal robot at four points, 8 drive-start
members, short timeline, at 15 / 7.5 / 3.75 / 1.875 us minus the same kernel at 0.47 us (mm/s).
Used for the probes of 2026-12-25-transient-reciprocals.md (apply a patch of 2026-12-25-probes/ to a
git worktree at 5e3e6a9 and give its path).  Usage: python docs/levers/2026-12-25-selfconv.py CHECKOUT"""
import importlib.util
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, sys.argv[1])
TOOLS = Path(__file__).resolve().parents[2] / "tools"
spec = importlib.util.spec_from_file_location("rg", TOOLS / "reference_golden.py")
rg = importlib.util.module_from_spec(spec)
spec.loader.exec_module(rg)
import hexlib  # noqa: E402  (from the checkout given)

print(hexlib.__file__)
nom = hexlib.nominal_robot()
pts = [(400.0, 0.7), (1000.0, 0.5), (950.0, 0.4), (300.0, 0.5)]
dts = [15, 7.5, 3.75, 1.875, 0.46875]
f = np.array([p[0] for p in pts])
d = np.array([p[1] for p in pts])
res = {}
for dt in dts:
    det = hexlib.walking_speed([nom] * len(pts), f, d, dt_s=dt * 1e-6, ensemble=rg.ensemble(), return_details=True,
                               **rg.SHORT)
    res[dt] = (np.asarray(det.speed_mm_s), np.asarray(det.speed_se_mm_s))
ref = res[dts[-1]][0]
for k, p in enumerate(pts):
    e = [res[dt][0][k] - ref[k] for dt in dts[:-1]]
    print(f"{p[0]:5.0f}/{p[1]}: v {ref[k]:.3f}  e " + " ".join(f"{x:+.4f}" for x in e) + f"  (SE {res[7.5][1][k]:.4f})",
          flush=True)
