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
from pathlib import Path

import numpy as np
import pandas as pd

from ._validation import check_int, read_toml
from .cells import make_optimizer, run_cell
from .data import data_rule
from .landscape import FAST_MM_S, SLOW_MM_S
from .optimize import RobotSwarmObjective
from .params import DATA_DIR, knob_setting
from .sensing import chosen_feature, feature_stamp
from .statistics import t_interval
from .swarm import sample_swarm

CALIBRATION_FILE = DATA_DIR / "calibration.toml"
KNOBS = ("drive_voltage_v", "root_height_sigma_m")
#: bump when the numbers of :func:`pso_level_cell` would change (invalidates sweep caches)
CALIBRATION_VERSION = "calib-v1"


def load_protocol(path: Path | str = CALIBRATION_FILE, amendment: int | None = None) -> dict:
    """The pre-registered protocol (``data/calibration.toml``) as a dict.

    With ``amendment=k`` the procedure of the k-th ``[[amendment]]`` table replaces the registered one
    (knobs, targets, loss and held-out rules are never amended); ``protocol["amendment_number"]``
    records which one is active (None: the original registration).
    """
    import copy

    proto = read_protocol(path)
    out = copy.deepcopy(proto)
    out.pop("amendment", None)
    out["amendment_number"] = None
    if amendment is not None:
        amends = proto.get("amendment", [])
        if isinstance(amendment, bool) or not isinstance(amendment, int) or not 1 <= amendment <= len(amends):
            raise ValueError(f"amendment={amendment!r}: the protocol {path} has amendments 1..{len(amends)}")
        a = amends[amendment - 1]
        out["procedure"] = dict(out["procedure"], **{k: v for k, v in a.items() if k not in ("number", "date")})
        out["amendment_number"] = amendment
    return out


def read_protocol(path: Path | str) -> dict:
    path = Path(path)
    restore = "in a checkout restore it with `git checkout -- data/calibration.toml`"
    proto = read_toml(path, what="calibration protocol", fix=restore,
                      missing=f"{data_rule()}; {restore}, elsewhere unpack a data archive (`python -m hexlib.data extract ARCHIVE`)")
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
    """The sampling distributions of ``hexlib/data/swarm_variance.toml`` with the root-height sigma replaced."""
    return knob_setting(0.0, root_height_sigma_m)[1]


def calibration_swarm(n: int, rng: np.random.Generator, drive_voltage_v: float, root_height_sigma_m: float) -> list:
    """``n`` robots drawn at diversity 1 with the given knob setting (same ``rng`` state, same draws)."""
    base, spec = knob_setting(drive_voltage_v, root_height_sigma_m)
    return sample_swarm(n, rng, diversity=1.0, base=base, spec=spec)


def iteration_summary(history: pd.DataFrame, current: str = "speed_mm_s") -> pd.DataFrame:
    """Per iteration: swarm means of the ``current`` and best speed, fractions of trials < 2 and > 5 mm/s."""
    g = history.groupby("iteration")
    return pd.DataFrame({
        "mean_speed_mm_s": g[current].mean(),
        "mean_best_speed_mm_s": g["best_speed_mm_s"].mean(),
        "frac_slow": g["speed_mm_s"].apply(lambda s: float(np.mean(s < SLOW_MM_S))),
        "frac_fast": g["speed_mm_s"].apply(lambda s: float(np.mean(s > FAST_MM_S))),
    }).reset_index()


def pso_level_cell(config: dict, rng: np.random.Generator, *, member: int = 0) -> pd.DataFrame:
    """One PSO run (Table I weights, uniform random starts, simulator in the loop) for a knob setting.

    ``config``: ``drive_voltage_v``, ``root_height_sigma_m``, ``n_robots``, ``n_iterations``.
    Returns one row per iteration: swarm means of the current and best speed, and the fractions of
    the current trials below 2 mm/s and above 5 mm/s. A swarm in which a robot diverges gives one
    row with ``diverged = True`` (the setting is then reported, not silently dropped).  ``member`` k > 0
    runs every trial as perturbation member k (:class:`hexlib.model.sim.Ensemble`; for re-checks).
    """
    from .model.sim import SimulationDiverged

    v0, sigma = check_knobs(config["drive_voltage_v"], config["root_height_sigma_m"])
    sim_kwargs = {"member": member} if member else None

    def make_swarm(swarm_rng):
        robots = calibration_swarm(int(config["n_robots"]), swarm_rng, v0, sigma)
        return robots, RobotSwarmObjective(robots, sim_kwargs=sim_kwargs)

    try:
        res = run_cell(make_swarm, make_optimizer("pso"), int(config["n_iterations"]), rng).result
    except SimulationDiverged as e:
        return pd.DataFrame({"iteration": [-1], "mean_speed_mm_s": [np.nan], "mean_best_speed_mm_s": [np.nan],
                             "frac_slow": [np.nan], "frac_fast": [np.nan], "diverged": [True],
                             "message": [str(e)[:200]]})
    out = iteration_summary(res.history)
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
    if stage == 1 and "screen_points" in p:
        pairs = [(float(v), float(s)) for v, s in p["screen_points"]]
    elif stage == 1:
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


# ---------------------------------------------------------------------------------- held-out runs
HELD_OUT_ALGORITHMS = ("pso", "cpso", "sa", "individual", "population")


def heldout_cell(config: dict, rng: np.random.Generator) -> pd.DataFrame:
    """One run of ``config["algorithm"]`` (Table I / paper defaults) on a calibration swarm.

    Same stream split as :func:`pso_level_cell` (swarm, start, run), so every algorithm of a seed
    optimises the same robots from the same start. Rows of ``kind == "iteration"``: swarm means per
    iteration of the current speed (for SA the chain's current state), of the best speed seen, and
    the slow / fast fractions of the trials; rows of ``kind == "robot"``: per robot, the accepted SA
    proposals (NaN for the other algorithms) and the final current speed.
    """
    alg = config["algorithm"]
    if alg not in HELD_OUT_ALGORITHMS:
        raise ValueError(f"algorithm={alg!r}: valid values are {HELD_OUT_ALGORITHMS}")
    v0, sigma = check_knobs(config["drive_voltage_v"], config["root_height_sigma_m"])

    def make_swarm(swarm_rng):
        robots = calibration_swarm(int(config["n_robots"]), swarm_rng, v0, sigma)
        return robots, RobotSwarmObjective(robots, feature=chosen_feature() if alg == "cpso" else None)

    cell = run_cell(make_swarm, make_optimizer(alg), int(config["n_iterations"]), rng)
    res, robots = cell.result, cell.robots
    h = res.history
    cur = "current_speed_mm_s" if alg == "sa" else "speed_mm_s"
    it = iteration_summary(h, cur)
    it.insert(0, "kind", "iteration")
    last = h[h["iteration"] == h["iteration"].max()].sort_values("robot")
    acc = (h[h["iteration"] > 0].groupby("robot")["accepted"].sum().astype(float).to_numpy()
           if alg == "sa" else np.full(len(robots), np.nan))
    rob = pd.DataFrame({"kind": "robot", "robot": np.arange(len(robots)), "accepted": acc,
                        "final_speed_mm_s": last[cur].to_numpy(float)})
    if res.groups_ is not None:
        it["n_groups"] = int(np.unique(np.asarray(res.groups_)).size)
    return pd.concat([it, rob], ignore_index=True)


def heldout_plan(protocol: dict, point: dict) -> list[tuple[list[dict], list[int]]]:
    """The held-out runs of the protocol at the calibrated ``point``: (configs, seeds) pairs."""
    p = protocol["procedure"]
    k = {"drive_voltage_v": float(point["drive_voltage_v"]), "root_height_sigma_m": float(point["root_height_sigma_m"])}
    return [
        ([dict(k, algorithm="sa", n_robots=50, n_iterations=100)], list(p["confirm_seeds_50"][:5])),
        ([dict(k, algorithm=a, n_robots=200, n_iterations=50) for a in ("pso", "cpso")],
         list(p.get("heldout_seeds_fig10", [9500, 9501, 9502, 9503, 9504]))),
        ([dict(k, algorithm=a, n_robots=50, n_iterations=20) for a in ("individual", "population")],
         list(p.get("heldout_seeds_indpop", [9510, 9511, 9512]))),
    ]


def run_heldout(protocol: dict, point: dict, *, cache_dir=None, progress="auto") -> pd.DataFrame:
    from .sweep import run_sweep

    parts = [run_sweep(heldout_cell, configs, seeds, cache_dir=cache_dir, n_jobs=1, progress=progress,
                       version=CALIBRATION_VERSION, cell_id="hexlib.calibration:heldout_cell")
             for configs, seeds in heldout_plan(protocol, point)]
    return pd.concat(parts, ignore_index=True)


def confirm_configs(protocol: dict, point: dict) -> list[tuple[dict, list[int]]]:
    p = protocol["procedure"]
    k = {"drive_voltage_v": float(point["drive_voltage_v"]), "root_height_sigma_m": float(point["root_height_sigma_m"])}
    n_it = int(p["confirm_n_iterations"])
    return [(dict(k, n_robots=200, n_iterations=n_it), list(p["confirm_seeds_200"])),
            (dict(k, n_robots=50, n_iterations=n_it), list(p["confirm_seeds_50"]))]


def run_confirm(protocol: dict, point: dict, *, cache_dir=None, progress="auto") -> pd.DataFrame:
    return pd.concat([run_levels([c], seeds, cache_dir=cache_dir, progress=progress)
                      for c, seeds in confirm_configs(protocol, point)], ignore_index=True)


# ---------------------------------------------------------------------------------- verdicts
def target_verdicts(confirm: pd.DataFrame, protocol: dict) -> pd.DataFrame:
    """Each target's confirmation mean over seeds with its 95 % t interval and the pre-registered verdict."""
    lv = level_at(confirm, 10)
    rows = []
    for name, t in protocol["targets"].items():
        sub = lv[lv["n_robots"] == t["n_robots"]]
        m, lo, hi = t_interval(sub["level_mm_s"])
        band = (t["paper_value_mm_s"] * (1 - t["tolerance_rel"]), t["paper_value_mm_s"] * (1 + t["tolerance_rel"]))
        ok = bool(sub["level_mm_s"].notna().all() and band[0] <= m <= band[1])
        rows.append({"target": name, "n_robots": t["n_robots"], "seeds": len(sub), "paper_mm_s": t["paper_value_mm_s"],
                     "band_lo": band[0], "band_hi": band[1], "mean_mm_s": m, "ci_lo": lo, "ci_hi": hi,
                     "sd_over_seeds": float(sub["level_mm_s"].std()), "verdict": "met" if ok else "not met"})
    return pd.DataFrame(rows)


def heldout_verdicts(confirm: pd.DataFrame, heldout: pd.DataFrame, protocol: dict) -> pd.DataFrame:
    """Every held-out check of the protocol, evaluated by its pre-registered rule."""
    from .statistics import iterations_to_steady_state

    it = heldout[heldout["kind"] == "iteration"]
    rob = heldout[heldout["kind"] == "robot"]
    H = protocol["held_out"]
    rows = []

    def add(name, value, text, ok, ci=(np.nan, np.nan)):
        rows.append({"check": name, "paper": H[name]["paper"], "rule": H[name]["rule"], "value": value,
                     "ci_lo": ci[0], "ci_hi": ci[1], "ours": text, "verdict": "reproduced" if ok else "not reproduced"})

    # PSO / SA ratio on the same 50-robot swarms
    sa = rob[(rob["algorithm"] == "sa")].groupby("seed")["final_speed_mm_s"].mean()
    c50 = confirm[(confirm["n_robots"] == 50)]
    pso19 = c50[c50["iteration"] == c50["iteration"].max()].set_index("seed")["mean_speed_mm_s"]
    ratio = (pso19.reindex(sa.index) / sa).dropna()
    m, lo, hi = t_interval(ratio)
    add("pso_vs_sa_ratio", m, f"{m:.2f} [{lo:.2f}, {hi:.2f}] over {ratio.size} swarms "
        f"(PSO {pso19.reindex(sa.index).mean():.2f} vs SA {sa.mean():.2f} mm/s)", 0.65 <= m <= 1.00, (lo, hi))
    acc = rob[rob["algorithm"] == "sa"]["accepted"]
    med = float(acc.median())
    n_prop = int(it[it["algorithm"] == "sa"]["iteration"].max())
    add("sa_acceptance", med, f"median {med:.0f} of {n_prop} (range {acc.min():.0f}-{acc.max():.0f}, {acc.size} robots)",
        10 <= med <= 30)
    curve = c50.groupby("iteration")["mean_speed_mm_s"].mean().to_numpy()
    k50 = iterations_to_steady_state(curve, 0.05)
    add("pso_settling_50", k50, f"iteration {k50} ({c50['seed'].nunique()} swarms of 50)", 3 <= k50 <= 9)
    f10 = it[it["algorithm"].isin(["pso", "cpso"])]
    add("fig10_flat_by_10", *_flat_by_10(f10))
    c200 = confirm[(confirm["n_robots"] == 200) & (confirm["iteration"] == 0)]
    fs, ff = float(c200["frac_slow"].mean()), float(c200["frac_fast"].mean())
    add("speed_classes", min(fs, ff), f"< 2 mm/s: {fs:.2f}, > 5 mm/s: {ff:.2f} of initial trials", fs >= 0.05 and ff >= 0.05)
    ind = it[it["algorithm"] == "individual"]
    last = ind["iteration"].max()
    r_ind = (ind[ind["iteration"] == last].set_index("seed")["mean_speed_mm_s"]
             / ind[ind["iteration"] == last].set_index("seed")["mean_best_speed_mm_s"])
    m, lo, hi = t_interval(r_ind)
    add("individual_unstable_2param", m, f"final / best seen {m:.2f} [{lo:.2f}, {hi:.2f}] ({r_ind.size} swarms)",
        m <= 0.70, (lo, hi))
    pop = it[it["algorithm"] == "population"]
    last = pop["iteration"].max()
    s0 = pop[pop["iteration"] == 0].set_index("seed")["mean_speed_mm_s"]
    sl = pop[pop["iteration"] == last].set_index("seed")["mean_speed_mm_s"]
    rel = (sl / s0 - 1.0)
    m, lo, hi = t_interval(rel)
    add("population_slight_gain", m, f"{100 * m:+.0f} % [{100 * lo:+.0f}, {100 * hi:+.0f}] ({rel.size} swarms)",
        0 < m <= 0.5, (lo, hi))
    add("cpso_minus_pso_sign", *_cpso_minus_pso(f10))
    return pd.DataFrame(rows)


def _flat_by_10(f10):
    """fig10_flat_by_10 on the held-out Fig. 10 rows: (value, text, passes)."""
    from .statistics import iterations_to_steady_state

    ks = {a: iterations_to_steady_state(f10[f10["algorithm"] == a].groupby("iteration")["mean_speed_mm_s"].mean()
                                        .to_numpy(), 0.05) for a in ("pso", "cpso")}
    return (max(ks.values()), f"PSO {ks['pso']}, CPSO {ks['cpso']} ({f10['seed'].nunique()} swarms of 200)",
            max(ks.values()) <= 15)


def _cpso_minus_pso(f10):
    """cpso_minus_pso_sign on the held-out Fig. 10 rows: (value, text, passes, (ci_lo, ci_hi))."""
    last = f10["iteration"].max()
    e = f10[f10["iteration"] == last].pivot(index="seed", columns="algorithm", values="mean_speed_mm_s")
    dif = e["cpso"] - e["pso"]
    m, lo, hi = t_interval(dif)
    return m, f"{m:+.3f} [{lo:+.3f}, {hi:+.3f}] mm/s ({dif.size} paired swarms of 200)", m > 0 and lo > 0, (lo, hi)


def run_heldout_rerun(protocol: dict, point: dict, *, cache_dir=None, progress="auto") -> pd.DataFrame:
    """[amendment_2.simulated] heldout_rerun of data/claims.toml: the held-out Fig. 10 swarms (PSO and
    CPSO, 200 robots, simulator in the loop) run again with today's code (CPSO's clustering with the
    packing fix), on the held-out seeds."""
    from .sweep import run_sweep

    (configs, seeds), = [(c, s) for c, s in heldout_plan(protocol, point) if c[0]["algorithm"] == "pso"]
    # its own cache key: cells of the original held-out run (old clustering) must never be served here
    return run_sweep(heldout_cell, configs, seeds, cache_dir=cache_dir, n_jobs=1, progress=progress,
                     version=f"{CALIBRATION_VERSION}|heldout-rerun",
                     cell_id="hexlib.calibration:heldout_cell")


def heldout_rerun_stamp(amendment: int | None = 1) -> str:
    """The stamp of the held-out re-run's tables: its amendment's protocol digest and the committed feature
    (the form of ``inputs_digest.txt``; :func:`hexlib.sensing.stamp_is_current` reads it)."""
    return protocol_digest(amendment=amendment) + "\n" + feature_stamp() + "\n"


def load_heldout_rerun(amendment: int | None = 1) -> pd.DataFrame | None:
    """``heldout_rerun.csv`` of an amendment; None before it is run; refused when its stamp is not today's."""
    from .sensing import stamp_is_current

    d = tables_dir(amendment)
    path, stamp = d / "heldout_rerun.csv", d / "heldout_rerun_digest.txt"
    if not path.exists():
        return None
    if not stamp.exists():
        raise StaleCalibrationError(f"{path} has no stamp ({stamp.name}); rerun it with `python -m hexlib.calibration run "
                                    f"rerun-heldout --amendment {amendment}`")
    ok, why = stamp_is_current(stamp.read_text(), protocol_digest(amendment=amendment))
    if not ok:
        raise StaleCalibrationError(f"{path} was computed with another {why}; rerun it with `python -m "
                                    f"hexlib.calibration run rerun-heldout --amendment {amendment}`")
    return pd.read_csv(path)


def heldout_rerun_verdicts(original: pd.DataFrame, rerun_runs: pd.DataFrame, protocol: dict) -> pd.DataFrame:
    """The two checks of the held-out Fig. 10 swarms (fig10_flat_by_10, cpso_minus_pso_sign) on the re-run,
    beside the original rows of ``heldout.csv``; ``changed``: the verdict differs."""
    it = rerun_runs[rerun_runs["kind"] == "iteration"]
    f10 = it[it["algorithm"].isin(["pso", "cpso"])]
    rows = []
    for name, res in (("fig10_flat_by_10", _flat_by_10(f10)), ("cpso_minus_pso_sign", _cpso_minus_pso(f10))):
        value, text, ok = res[:3]
        lo, hi = res[3] if len(res) > 3 else (np.nan, np.nan)
        old = original.set_index("check").loc[name]
        verdict = "reproduced" if ok else "not reproduced"
        rows.append({"check": name, "rule": protocol["held_out"][name]["rule"], "original_value": old["value"],
                     "original": old["ours"], "original_verdict": old["verdict"], "rerun_value": value, "ci_lo": lo,
                     "ci_hi": hi, "rerun": text, "rerun_verdict": verdict, "changed": verdict != old["verdict"]})
    return pd.DataFrame(rows)


# ---------------------------------------------------------------------------------- the committed tables
def protocol_digest(protocol_path: Path | str = CALIBRATION_FILE, amendment: int | None = None) -> str:
    """sha256 of what the calibration tables depend on: the protocol file, the nominal robot, the
    variance file, MODEL_VERSION and the simulation settings."""
    import hashlib
    import json

    from .model import MODEL_VERSION
    from .model.sim import SimSettings

    # the two knobs are set explicitly by every calibration run, so their values in the parameter
    # files (today's defaults) are left out: writing the calibrated values there keeps the tables valid
    base, spec = knob_setting(0.0, 0.0)
    spec = {sec: {k: {kk: vv for kk, vv in v.items() if kk != "source"} for k, v in ent.items()}
            for sec, ent in spec.items()}
    h = hashlib.sha256()
    # the sections that govern these tables (a later amendment does not touch earlier tables)
    h.update(json.dumps(load_protocol(protocol_path, amendment), sort_keys=True).encode())
    h.update(repr(base).encode())
    h.update(json.dumps(spec, sort_keys=True).encode())
    h.update(MODEL_VERSION.encode())
    h.update(repr(SimSettings()).encode())
    return h.hexdigest()


CALIBRATION_DIR = DATA_DIR / "calibration"
_STAGE_OF = {"stage1_runs": "screen", "screen_points": "refine", "chosen_point": "refine",
             "confirm_runs": "confirm", "targets": "confirm", "heldout_runs": "heldout", "heldout": "heldout"}


class StaleCalibrationError(ValueError):
    """Calibration tables computed from other inputs than the current model and protocol."""


def tables_dir(amendment: int | None = None) -> Path:
    """Where the tables of the registration (None) or of amendment k live."""
    return CALIBRATION_DIR if amendment is None else CALIBRATION_DIR / f"amendment{amendment}"


def load_tables(directory: Path | str | None = None, amendment: int | None = None, *, required=None) -> dict:
    """The committed calibration tables; refused (naming the folder and the command) when stale.

    ``required``: the table names that must exist (default: all of a complete run).
    """
    import json

    d = Path(directory) if directory is not None else tables_dir(amendment)
    flag = "" if amendment is None else f" --amendment {amendment}"
    stamp = d / "inputs_digest.txt"
    if not stamp.exists():
        raise FileNotFoundError(f"{stamp} is missing ({data_rule()}): unpack a data archive "
                                "(`python -m hexlib.data extract ARCHIVE`) or run `make calibration` "
                                "(python -m hexlib.calibration run screen|refine|confirm|heldout)")
    from .sensing import stamp_is_current

    ok, why = stamp_is_current(stamp.read_text(), protocol_digest(amendment=amendment))
    if not ok:
        raise StaleCalibrationError(
            f"the calibration tables in {d} were computed with another {why} than the current one; "
            "recompute them with `make calibration`")
    out = {}
    for name, stage in _STAGE_OF.items():
        path = d / (f"{name}.json" if name == "chosen_point" else f"{name}.csv")
        if not path.exists():
            if required is not None and name not in required:
                continue
            raise FileNotFoundError(f"{path} is missing ({data_rule()}): unpack a data archive "
                                    f"(`python -m hexlib.data extract ARCHIVE`) or run `python -m hexlib.calibration run {stage}{flag}`")
        out[name] = json.loads(path.read_text()) if path.suffix == ".json" else pd.read_csv(path)
    return out


def recheck_run(runs: pd.DataFrame, *, drive_voltage_v, root_height_sigma_m, n_robots, n_iterations, seed,
                n_members: int = 8, stored_fingerprint="tables", amendment: int | None = None):
    """Re-simulate one stored :func:`pso_level_cell` run by the one re-simulation rule
    (:func:`hexlib.reproducibility.compare_simulated`); returns the agreements, raises AssertionError if
    any value is outside them.

    In the environment that made the table (``stored_fingerprint``: a fingerprint dict, ``{}`` or None for
    an unknown one, or ``"tables"`` (default) for the one recorded beside the tables of ``amendment``):
    the run must be bit-identical.  Elsewhere the whole run is repeated as
    ``n_members`` perturbation members (every trial of member k starts its drive frac(k * 0.618) drive
    periods later, :class:`hexlib.model.sim.Ensemble`); the stored
    iteration means must lie within max(floor, 4 SE) of the members' mean, the stored run carrying the
    member spread as its SE (floor 0.01 mm/s for speeds, one robot for the fractions).
    """
    from .reproducibility import compare_simulated, environment_fingerprint, same_environment
    from .sweep import DEFAULT_BASE_SEED, cell_rng

    cfg = dict(drive_voltage_v=float(drive_voltage_v), root_height_sigma_m=float(root_height_sigma_m),
               n_robots=int(n_robots), n_iterations=int(n_iterations))
    sel = runs
    for k, v in dict(cfg, seed=int(seed)).items():
        sel = sel[np.isclose(sel[k].astype(float), float(v), rtol=0, atol=1e-15)]
    if sel.empty:
        raise ValueError(f"no stored run with {cfg}, seed {seed}")
    n_members = check_int(n_members, "n_members", low=2, high=64)
    if isinstance(stored_fingerprint, str):
        if stored_fingerprint != "tables":
            raise ValueError(f"stored_fingerprint={stored_fingerprint!r}: give a fingerprint dict, None, or 'tables'")
        stored_fingerprint = tables_fingerprint(amendment)
    current = environment_fingerprint()
    same = same_environment(stored_fingerprint, current)
    members = [0] if same else range(n_members)
    fresh = [pso_level_cell(cfg, cell_rng(DEFAULT_BASE_SEED, int(seed)), member=k) for k in members]
    cols = ["mean_speed_mm_s", "mean_best_speed_mm_s", "frac_slow", "frac_fast"]
    a = sel.sort_values("iteration")
    m = np.stack([f.sort_values("iteration")[cols].to_numpy(float) for f in fresh])
    if not np.array_equal(a["iteration"].to_numpy(), fresh[0].sort_values("iteration")["iteration"].to_numpy()):
        raise AssertionError(f"the re-run of {cfg}, seed {seed} has other iterations than the stored one")
    out = []
    for j, c in enumerate(cols):
        floor = 0.01 if c.endswith("mm_s") else 1.0 / cfg["n_robots"]
        labels = [f"iteration {i}" for i in a["iteration"]]
        if same:
            agr = compare_simulated(a[c], m[0, :, j], stored_fingerprint=stored_fingerprint, current_fingerprint=current,
                                    what=f"calibration run {c}", labels=labels)
        else:
            sd = m[:, :, j].std(axis=0, ddof=1)
            agr = compare_simulated(a[c], m[:, :, j].mean(axis=0), stored_se=sd, fresh_se=sd / np.sqrt(len(members)),
                                    stored_fingerprint=stored_fingerprint, current_fingerprint=current,
                                    what=f"calibration run {c}", labels=labels, abs_floor=floor,
                                    unit=None if c.endswith("mm_s") else "(fraction)")
        out.append(agr)
    for agr in out:
        agr.check()
    return out


def tables_fingerprint(amendment: int | None = None) -> dict | None:
    """The environment recorded beside the calibration tables (None: written before fingerprints existed)."""
    from .reproducibility import read_fingerprint

    return read_fingerprint(tables_dir(amendment) / "environment.json")


def main(argv=None) -> int:
    """``python -m hexlib.calibration run STAGE``: screen, refine, confirm, heldout (resumable)."""
    import argparse
    import json

    ap = argparse.ArgumentParser(prog="python -m hexlib.calibration", description=main.__doc__)
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run")
    r.add_argument("stage", choices=["screen", "refine", "confirm", "heldout", "rerun-heldout"])
    r.add_argument("--amendment", type=int, default=None, help="run the procedure of amendment N")
    args = ap.parse_args(argv)
    proto = load_protocol(amendment=args.amendment)
    out, cache = tables_dir(args.amendment), CALIBRATION_DIR / "cache"
    out.mkdir(parents=True, exist_ok=True)
    if args.stage == "screen":
        tab = run_screen(screen_configs(proto, 1), proto, cache_dir=cache)
        tab.to_csv(out / "stage1_runs.csv", index=False)
        screen_points(tab, proto).to_csv(out / "stage1_points.csv", index=False)
    elif args.stage == "refine":
        best = pd.read_csv(out / "stage1_points.csv").iloc[0]
        both = pd.read_csv(out / "stage1_runs.csv")
        if proto["procedure"].get("refine", True):
            tab = run_screen(screen_configs(proto, 2, around=best), proto, cache_dir=cache)
            tab.to_csv(out / "stage2_runs.csv", index=False)
            both = pd.concat([both, tab], ignore_index=True).drop_duplicates(
                ["drive_voltage_v", "root_height_sigma_m", "n_robots", "seed", "iteration"])
        pts = screen_points(both, proto)
        pts.to_csv(out / "screen_points.csv", index=False)
        chosen = pts.iloc[0]
        (out / "chosen_point.json").write_text(json.dumps(
            {"drive_voltage_v": float(chosen["drive_voltage_v"]),
             "root_height_sigma_m": float(chosen["root_height_sigma_m"]), "loss": float(chosen["loss"]),
             "rule": "minimum pre-registered MAP loss over the screened settings"
                     + (" and the stage-2 line" if proto["procedure"].get("refine", True) else ""),
             "amendment": args.amendment}, indent=1) + "\n")
    else:
        point = json.loads((out / "chosen_point.json").read_text())
        if args.stage == "rerun-heldout":
            from .reproducibility import write_fingerprint

            tab = run_heldout_rerun(proto, point, cache_dir=cache / "heldout_rerun")
            tab.to_csv(out / "heldout_rerun_runs.csv", index=False)
            heldout_rerun_verdicts(pd.read_csv(out / "heldout.csv"), tab, proto).to_csv(out / "heldout_rerun.csv",
                                                                                        index=False)
            # the original tables keep their own stamp; the re-run records its inputs and environment beside them
            (out / "heldout_rerun_digest.txt").write_text(heldout_rerun_stamp(args.amendment))
            write_fingerprint(out / "heldout_rerun_environment.json")
            print(f"stage rerun-heldout: {out / 'heldout_rerun.csv'}")
            return 0
        if args.stage == "confirm":
            tab = run_confirm(proto, point, cache_dir=cache)
            tab.to_csv(out / "confirm_runs.csv", index=False)
            target_verdicts(tab, proto).to_csv(out / "targets.csv", index=False)
        else:
            verdicts = pd.read_csv(out / "targets.csv")["verdict"]
            if not (verdicts == "met").all():
                # the protocol judges the held-out claims only at a confirmed calibration
                print("held-out checks not run: the targets were not met at the chosen point")
                return 0
            tab = run_heldout(proto, point, cache_dir=cache)
            tab.to_csv(out / "heldout_runs.csv", index=False)
            heldout_verdicts(pd.read_csv(out / "confirm_runs.csv"), tab, proto).to_csv(out / "heldout.csv", index=False)
    (out / "inputs_digest.txt").write_text(protocol_digest(amendment=args.amendment) + "\n" + feature_stamp() + "\n")
    from .reproducibility import write_fingerprint

    write_fingerprint(out / "environment.json")
    print(f"stage {args.stage}: tables written to {out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
