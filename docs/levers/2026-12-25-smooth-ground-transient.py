"""The [transient_rule] failure rate at 0.25 s for the 200 random nodes of data/reproducibility.toml
with each robot's terrain made smooth (roughness 0): does the rough track explain the failures? (As drawn:
tools/integrator_levers.py measure --transient.)
Run from the repository root: python docs/levers/2026-12-25-smooth-ground-transient.py"""
import dataclasses
import importlib.util

import numpy as np

spec = importlib.util.spec_from_file_location("levers", "tools/integrator_levers.py")
L = importlib.util.module_from_spec(spec)
spec.loader.exec_module(L)

rule, tr, _ = L._rules()
robots, f, d = L.random_nodes()
smooth = [dataclasses.replace(r, terrain=dataclasses.replace(r.terrain, roughness_rms_m=0.0)) for r in robots]
a = L._ensemble(smooth, f, d, transient_s=0.25, window_s=0.5)
b = L._ensemble(smooth, f, d, transient_s=float(tr["steady_s"]), window_s=0.5)
bad = L.fails(a, b, rule)
diff = np.abs(np.asarray(a[0]) - np.asarray(b[0]))
print(f"smooth ground: {int(bad.sum())}/{bad.size} nodes fail the steady-state rule at 0.25 s; "
      f"median |difference| {np.nanmedian(diff):.3f} mm/s, p90 {np.nanpercentile(diff, 90):.3f}")
