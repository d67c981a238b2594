"""Calibration of the swarm's speed scale and heterogeneity to Sec. V of the paper.

The protocol is pre-registered in ``data/calibration.toml`` (knobs with physical priors, the two
targets, the screen / refine / MAP / confirm procedure and the held-out rules); this module only
executes it. Every run is a :func:`hexlib.sweep.run_sweep` cell, so it is seeded, cached and
resumable, and runs on Dask like any other sweep.

Knobs: ``drive_voltage_v`` (the drive amplitude V0 of every robot) and ``root_height_sigma_m``
(the spread of the per-leg root-height offset); everything else keeps the values of the
parameter files.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd

from .optimize import ParticleSwarm
from .optimize.space import SearchSpace, initial_positions
from .params import DATA_DIR, Drive, nominal_robot, variance_spec
from .swarm import sample_swarm

CALIBRATION_FILE = DATA_DIR / "calibration.toml"
KNOBS = ("drive_voltage_v", "root_height_sigma_m")
#: bump when the numbers of :func:`pso_level_cell` would change (invalidates sweep caches)
CALIBRATION_VERSION = "calib-v1"


def load_protocol(path: Path | str = CALIBRATION_FILE) -> dict:
    """The pre-registered protocol (``data/calibration.toml``) as a dict."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            proto = tomllib.load(fh)
    except FileNotFoundError:
        raise FileNotFoundError(f"calibration protocol {path} not found; it ships with the repository "
                                "(data/calibration.toml) - restore it with `git checkout -- data/calibration.toml`") from None
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"calibration protocol {path} is not valid TOML: {e}") from None
    for key in ("knobs", "targets", "procedure", "held_out"):
        if key not in proto:
            raise ValueError(f"calibration protocol {path} has no [{key}] section")
    return proto


def check_knobs(drive_voltage_v, root_height_sigma_m, protocol: dict | None = None) -> tuple[float, float]:
    """Validate a knob setting against the pre-registered ranges; returns floats."""
    protocol = protocol or load_protocol()
    out = []
    for name, value in zip(KNOBS, (drive_voltage_v, root_height_sigma_m)):
        lo, hi = protocol["knobs"][name]["range"]
        try:
            v = float(value)
        except (TypeError, ValueError):
            raise ValueError(f"{name}={value!r} is not a number; valid range is [{lo}, {hi}]") from None
        if not (math.isfinite(v) and lo <= v <= hi):
            raise ValueError(f"{name}={value!r} is outside the pre-registered range [{lo}, {hi}]")
        out.append(v)
    return out[0], out[1]


def variance_with(root_height_sigma_m: float) -> dict:
    """The sampling distributions of ``data/swarm_variance.toml`` with the root-height sigma replaced."""
    spec = {sec: {k: dict(v) for k, v in entries.items()} for sec, entries in variance_spec().items()}
    spec["per_leg"]["root_height_offset_m"]["sigma"] = float(root_height_sigma_m)
    return spec


def calibration_swarm(n: int, rng: np.random.Generator, drive_voltage_v: float, root_height_sigma_m: float) -> list:
    """``n`` robots drawn at diversity 1 with the given knob setting (same ``rng`` state, same draws)."""
    base = nominal_robot()
    base = base.replace(drive=Drive(voltage_v=float(drive_voltage_v), tripod_shift=base.drive.tripod_shift))
    return sample_swarm(n, rng, diversity=1.0, base=base, spec=variance_with(root_height_sigma_m))


def pso_level_cell(config: dict, rng: np.random.Generator) -> pd.DataFrame:
    """One PSO run (Table I weights, uniform random starts, simulator in the loop) for a knob setting.

    ``config``: ``drive_voltage_v``, ``root_height_sigma_m``, ``n_robots``, ``n_iterations``.
    Returns one row per iteration: swarm means of the current and best speed, and the fractions of
    the current trials below 2 mm/s and above 5 mm/s. A swarm in which a robot diverges gives one
    row with ``diverged = True`` (the setting is then reported, not silently dropped).
    """
    from .model.sim import SimulationDiverged

    v0, sigma = check_knobs(config["drive_voltage_v"], config["root_height_sigma_m"])
    swarm_rng, init_rng, run_rng = rng.spawn(3)
    robots = calibration_swarm(int(config["n_robots"]), swarm_rng, v0, sigma)
    init = initial_positions(SearchSpace(), len(robots), init_rng)
    try:
        res = ParticleSwarm().run(robots, int(config["n_iterations"]), rng=run_rng, init=init, progress=False)
    except SimulationDiverged as e:
        return pd.DataFrame({"iteration": [-1], "mean_speed_mm_s": [np.nan], "mean_best_speed_mm_s": [np.nan],
                             "frac_slow": [np.nan], "frac_fast": [np.nan], "diverged": [True],
                             "message": [str(e)[:200]]})
    h = res.history
    g = h.groupby("iteration")
    out = pd.DataFrame({
        "mean_speed_mm_s": g["speed_mm_s"].mean(),
        "mean_best_speed_mm_s": g["best_speed_mm_s"].mean(),
        "frac_slow": g["speed_mm_s"].apply(lambda s: float(np.mean(s < 2.0))),
        "frac_fast": g["speed_mm_s"].apply(lambda s: float(np.mean(s > 5.0))),
    }).reset_index()
    out["diverged"] = False
    out["message"] = ""
    return out


def run_levels(configs, seeds, *, cache_dir=None, progress="auto") -> pd.DataFrame:
    """:func:`pso_level_cell` over configs x seeds through :func:`hexlib.sweep.run_sweep`."""
    from .sweep import run_sweep

    return run_sweep(pso_level_cell, list(configs), list(seeds), cache_dir=cache_dir, n_jobs=1,
                     progress=progress, version=CALIBRATION_VERSION, cell_id="hexlib.calibration:pso_level_cell")


def level_at(table: pd.DataFrame, iteration: int = 10) -> pd.DataFrame:
    """Seed-level metric of the targets: swarm-mean current speed at ``iteration`` (NaN if diverged)."""
    keys = [c for c in ("drive_voltage_v", "root_height_sigma_m", "n_robots") if c in table]
    div = table.groupby(keys + ["seed"])["diverged"].any().rename("diverged")
    lev = table[table["iteration"] == iteration].set_index(keys + ["seed"])["mean_speed_mm_s"].rename("level_mm_s")
    return pd.concat([div, lev], axis=1).reset_index()


def map_loss(points: pd.DataFrame, protocol: dict | None = None) -> pd.DataFrame:
    """The pre-registered MAP loss of each knob setting.

    ``points``: one row per (drive_voltage_v, root_height_sigma_m) with columns ``m_<target>`` (the
    mean level for each target). Adds ``loss`` (inf where a level is missing: a diverged swarm).
    """
    protocol = protocol or load_protocol()
    out = points.copy()
    loss = np.zeros(len(out))
    for name, t in protocol["targets"].items():
        m = out[f"m_{name}"].to_numpy(float)
        z = (m - t["paper_value_mm_s"]) / (t["tolerance_rel"] * t["paper_value_mm_s"])
        loss += np.where(np.isfinite(z), z**2, np.inf)
    for k in KNOBS:
        kn = protocol["knobs"][k]
        loss += ((out[k].to_numpy(float) - kn["prior_centre"]) / kn["prior_sd"]) ** 2
    out["loss"] = loss
    return out


def screen_points(table: pd.DataFrame, protocol: dict | None = None, iteration: int = 10) -> pd.DataFrame:
    """Per knob setting: the mean level for each target and the MAP loss."""
    protocol = protocol or load_protocol()
    lv = level_at(table, iteration)
    rows = []
    for (v0, sig), grp in lv.groupby(["drive_voltage_v", "root_height_sigma_m"]):
        row = {"drive_voltage_v": v0, "root_height_sigma_m": sig}
        for name, t in protocol["targets"].items():
            sub = grp[grp["n_robots"] == t["n_robots"]]
            ok = sub["level_mm_s"].notna().all() and not sub["diverged"].any() and len(sub) > 0
            row[f"m_{name}"] = float(sub["level_mm_s"].mean()) if ok else np.nan
            row[f"n_{name}"] = int(len(sub))
        rows.append(row)
    return map_loss(pd.DataFrame(rows), protocol).sort_values(["loss", "drive_voltage_v"]).reset_index(drop=True)


def screen_configs(protocol: dict | None = None, stage: int = 1, around: dict | None = None) -> list[dict]:
    """Configurations of stage 1 (the grid) or stage 2 (the V0 line around ``around``)."""
    protocol = protocol or load_protocol()
    p = protocol["procedure"]
    if stage == 1:
        pairs = [(v, s) for v in p["screen_voltage_v"] for s in p["screen_root_sigma_m"]]
    elif stage == 2:
        if around is None:
            raise ValueError("stage 2 needs around={'drive_voltage_v': ..., 'root_height_sigma_m': ...}")
        lo, hi = protocol["knobs"]["drive_voltage_v"]["range"]
        c, w, st = float(around["drive_voltage_v"]), p["refine_half_width_v"], p["refine_step_v"]
        vs = [v for v in np.arange(c - w, c + w + 0.5 * st, st) if lo <= v <= hi]
        pairs = [(float(v), float(around["root_height_sigma_m"])) for v in vs]
    else:
        raise ValueError(f"stage={stage!r}: valid values are 1, 2")
    out = []
    for v, s in pairs:
        for n in sorted({t["n_robots"] for t in protocol["targets"].values()}):
            out.append({"drive_voltage_v": float(v), "root_height_sigma_m": float(s), "n_robots": int(n),
                        "n_iterations": 11})
    return out


def screen_seeds(protocol: dict, n_robots: int) -> list[int]:
    p = protocol["procedure"]
    return list(p["screen_seeds_200"] if n_robots == 200 else p["screen_seeds_50"])


def run_screen(configs, protocol: dict | None = None, *, cache_dir=None, progress="auto") -> pd.DataFrame:
    """Run screen configs, each with the pre-registered screening seeds of its swarm size."""
    protocol = protocol or load_protocol()
    parts = []
    for n in sorted({c["n_robots"] for c in configs}):
        sub = [c for c in configs if c["n_robots"] == n]
        parts.append(run_levels(sub, screen_seeds(protocol, n), cache_dir=cache_dir, progress=progress))
    return pd.concat(parts, ignore_index=True)
