"""The paper's claims judged on the calibrated model, by the frozen rules of ``data/claims.toml``.

Every claim has a rule committed before the runs that judge it. This module holds

* the study blocks behind the claims (:func:`block_configs`, seeds in :data:`SEEDS`), run on tabulated
  robots through :func:`hexlib.studies.run_study`;
* the simulator-in-the-loop Fig. 10 swarms (:func:`fresh_simulator_cell`: fresh robots of the model, not
  atlas robots), whose table is committed under ``data/claims/`` with a digest of the model
  (``python -m hexlib.claims simulate``; :func:`load_simulator_table` refuses a stale one);
* per-robot details that the per-iteration tables do not hold (:func:`sa_acceptance`,
  :func:`group_sizes`);
* the statistics of each rule and the verdicts (:func:`judge`), Holm-corrected over the confirmatory
  family (:func:`holm`).

Verdict words: ``reproduced`` (the rule holds), ``not reproduced`` (it does not), ``contradicted``
(the interval lies on the other side of the claim), ``not shown`` (the interval straddles the decision
value); calibration targets and exploratory rows carry ``reported``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from ._validation import check_generator, check_int, read_toml
from .data import data_rule
from .params import DATA_DIR
from .sensing import feature_stamp
from .statistics import paired_difference, t_interval

__all__ = ["CLAIMS_FILE", "SEEDS", "SIZES", "W_GROUPS", "DIVERSITY_POOLS", "load_claims", "block_configs",
           "run_block", "fresh_simulator_cell", "simulator_digest", "load_simulator_table", "sa_acceptance",
           "group_sizes", "settling_iteration", "holm", "best_group_weight", "judge", "StaleClaimsError", "differences",
           "curves", "size_summary", "final_summary", "sa_pso_ratios", "amendment2_verdict"]

CLAIMS_FILE = DATA_DIR / "claims.toml"
CLAIMS_DIR = DATA_DIR / "claims"
CLAIMS_VERSION = "claims-v1"

#: sweep seeds of each block (data/claims.toml [interpretation] seeds); blocks never share seeds
SEEDS = {
    "fig10": range(0, 20), "sa_pso": range(100, 120), "indiv": range(200, 210), "w_group": range(300, 320),
    "size": range(400, 420), "baselines": range(500, 520), "diversity": range(600, 620),
    "simulator": range(1000, 1005),
}
SIZES = (10, 20, 50, 100, 200)
W_GROUPS = (0.2, 0.4, 0.8, 1.2, 1.6, 2.4)
DIVERSITY_POOLS = {0.0: "d0.0", 0.5: "d0.5", 1.0: "d1.0", 2.0: "d2.0"}
FIG10_SIZES = (200, 50)
BAND = 0.05  # settling band (fraction of the reference value)


class StaleClaimsError(ValueError):
    """A committed claims table computed from another model than the current one."""


def load_claims(path: Path | str = CLAIMS_FILE) -> dict:
    """The frozen rules (``claims``), their interpretation and meta data."""
    return read_toml(path, what="claims registration", fix="in a checkout restore it from git",
                     missing=f"it holds the pre-registered claims; {data_rule()}; in a checkout restore it from git, "
                             "elsewhere unpack a data archive (`python -m hexlib.data extract ARCHIVE`)")


# ---------------------------------------------------------------------------------------- the blocks
def _cpso(n, label, **kw):
    return dict(algorithm="cpso", n_robots=n, label=label, **kw)


def block_configs(block: str, *, pool: str = "d1.0", sizes=FIG10_SIZES, w_group: float = 0.8, tag: str = "",
                  n_iter: int = 50, n_robots: int = 50) -> list[dict]:
    """Study configurations of one block (dicts for :func:`hexlib.studies.study_config`).

    Blocks: ``fig10`` (PSO, CPSO), ``controls`` (random groups, one group, speed only, hidden parameters;
    CPSO with the paper feature and PSO are in ``fig10``), ``readings`` (clustering variants), ``sa_pso``,
    ``indiv``, ``w_group``, ``size``, ``baselines``, ``diversity``. ``tag`` is appended to every label
    (e.g. the group weight of a controls block); ``w_group`` sets CPSO's group weight; ``n_robots`` is
    the swarm size of the single-size blocks (sa_pso, indiv, w_group, baselines, diversity).
    """
    m = check_int(n_robots, "n_robots", low=2)
    sizes = tuple(check_int(n, "sizes", low=1) for n in sizes)
    it = check_int(n_iter, "n_iter", low=2)
    out = []
    if block == "fig10":
        for n in sizes:
            out += [dict(algorithm="pso", n_robots=n, label=f"pso@{n}{tag}"),
                    _cpso(n, f"cpso@{n}{tag}", w_group=w_group)]
    elif block == "controls":
        for n in sizes:
            out += [_cpso(n, f"cpso[random]@{n}{tag}", grouping="random", w_group=w_group),
                    _cpso(n, f"cpso[one group]@{n}{tag}", grouping="swarm", w_group=w_group),
                    _cpso(n, f"cpso[speed]@{n}{tag}", sensing="speed", w_group=w_group),
                    _cpso(n, f"cpso[hidden]@{n}{tag}", sensing="hidden", w_group=w_group)]
            if w_group != 0.8:  # at Table I the paper-feature CPSO is the fig10 row
                out.append(_cpso(n, f"cpso@{n}{tag}", w_group=w_group))
    elif block == "readings":
        for n in sizes:
            out += [_cpso(n, f"cpso[split, no packing]@{n}{tag}", pack=False),
                    _cpso(n, f"cpso[join]@{n}{tag}", cluster_method="join"),
                    _cpso(n, f"cpso[zscore]@{n}{tag}", normalize="zscore"),
                    _cpso(n, f"cpso[rank]@{n}{tag}", normalize="rank"),
                    _cpso(n, f"cpso[scalar rand]@{n}{tag}", rand="scalar")]
    elif block == "sa_pso":
        out = [dict(algorithm="pso", n_robots=m, n_iter=20, label=f"pso{tag}"),
               dict(algorithm="pso", n_robots=m, n_iter=20, rand="scalar", label=f"pso[scalar rand]{tag}"),
               dict(algorithm="sa", n_robots=m, n_iter=100, label=f"sa{tag}"),
               dict(algorithm="sa", n_robots=m, n_iter=100, proposal="uniform", label=f"sa[uniform]{tag}")]
    elif block == "indiv":
        out = [dict(algorithm="individual", n_robots=m, n_iter=20, label=f"individual{tag}"),
               dict(algorithm="population", n_robots=m, n_iter=20, label=f"population{tag}")]
    elif block == "w_group":
        out = [_cpso(m, f"cpso@w={w:g}{tag}", w_group=w) for w in W_GROUPS]
    elif block == "size":
        for n in sizes:
            out += [dict(algorithm="pso", n_robots=n, label=f"pso@{n}{tag}"), _cpso(n, f"cpso@{n}{tag}")]
    elif block == "baselines":
        out = [dict(algorithm=a, n_robots=m, label=f"{a}{tag}") for a in ("random", "sa", "bayes", "pso", "cpso")]
    elif block == "diversity":
        out = [dict(algorithm="pso", n_robots=m, pool=p, label=f"pso@d{d:g}{tag}") for d, p in DIVERSITY_POOLS.items()]
    else:
        raise ValueError(f"block={block!r}: valid blocks are fig10, controls, readings, sa_pso, indiv, w_group, "
                         "size, baselines, diversity")
    for c in out:
        c.setdefault("pool", pool)
        c.setdefault("n_iter", it)
    return out


def run_block(block: str, seeds, *, n_jobs: int = 1, cache_dir=None, progress="auto", **kw) -> pd.DataFrame:
    """:func:`hexlib.studies.run_study` of one block over ``seeds``."""
    from .studies import run_study

    return run_study(block_configs(block, **kw), list(seeds), n_jobs=n_jobs, cache_dir=cache_dir, progress=progress)


# ---------------------------------------------------------------------------------- per-robot details
def sa_acceptance(config: dict, seeds) -> pd.DataFrame:
    """Accepted proposals per robot (of ``n_iter - 1``) for an SA configuration: one row per (seed, robot),
    from exactly the swarm, start and random stream of the study cell with that seed."""
    from .studies import run_detail, study_config
    from .sweep import DEFAULT_BASE_SEED, cell_rng

    config = study_config(**config)
    if config["algorithm"] != "sa":
        raise ValueError(f"sa_acceptance needs algorithm='sa'; got {config['algorithm']!r}")
    rows = []
    for seed in seeds:
        res = run_detail(config, cell_rng(DEFAULT_BASE_SEED, int(seed)))[0]
        acc = np.asarray(res.extra["n_accepted"])
        rows.append(pd.DataFrame({"label": config["label"], "seed": int(seed), "robot": np.arange(acc.size),
                                  "n_accepted": acc, "n_proposals": config["n_iter"] - 1}))
    return pd.concat(rows, ignore_index=True)


def group_sizes(config: dict, seeds) -> pd.DataFrame:
    """Sizes of the groups CPSO forms at iteration 0, one row per (seed, group), for the study cell's swarm."""
    from .studies import run_detail, study_config
    from .sweep import DEFAULT_BASE_SEED, cell_rng

    config = study_config(**dict(config, n_iter=1))
    if config["algorithm"] != "cpso":
        raise ValueError(f"group_sizes needs algorithm='cpso'; got {config['algorithm']!r}")
    rows = []
    for seed in seeds:
        res = run_detail(config, cell_rng(DEFAULT_BASE_SEED, int(seed)))[0]
        sizes = np.bincount(res.groups_)
        rows.append(pd.DataFrame({"label": config["label"], "seed": int(seed), "group": np.arange(sizes.size),
                                  "size": sizes}))
    return pd.concat(rows, ignore_index=True)


# --------------------------------------------------------------------------- simulator in the loop
def fresh_simulator_cell(config: dict, rng: np.random.Generator) -> pd.DataFrame:
    """PSO or CPSO (Table I) on ``n_robots`` *fresh* robots of the current model, simulator in the loop.

    ``config``: ``algorithm`` ("pso" or "cpso"), ``n_robots``, ``n_iter``. The random stream is split
    ``swarm, init, run`` as in every study cell, so PSO and CPSO of a seed walk the same robots from the
    same start. CPSO senses the committed feature (mean foot height of L3 at 340 deg). Returns per
    iteration the swarm means of the current and best speed and the speed-class fractions.
    """
    from .calibration import iteration_summary
    from .cells import make_optimizer, run_cell
    from .optimize import RobotSwarmObjective
    from .studies import PAPER_SENSOR
    from .swarm import sample_swarm

    check_generator(rng)
    algorithm = config["algorithm"]
    if algorithm not in ("pso", "cpso"):
        raise ValueError(f"algorithm={algorithm!r}: valid values are 'pso' and 'cpso'")
    n = check_int(config["n_robots"], "n_robots", low=2)
    n_iter = check_int(config["n_iter"], "n_iter", low=1)

    def make_swarm(swarm_rng):
        robots = sample_swarm(n, swarm_rng)
        return robots, RobotSwarmObjective(robots, feature=PAPER_SENSOR if algorithm == "cpso" else None)

    res = run_cell(make_swarm, make_optimizer(algorithm), n_iter, rng).result
    out = iteration_summary(res.history)
    out["n_groups"] = int(np.unique(res.groups_).size) if res.groups_ is not None else 1
    return out


def simulator_configs(n_robots: int = 200, n_iter: int = 50) -> list[dict]:
    return [dict(algorithm=a, n_robots=n_robots, n_iter=n_iter, label=f"{a}@{n_robots} simulator")
            for a in ("pso", "cpso")]


def simulator_digest(configs=None, seeds=None) -> str:
    """sha256 of what the simulator table depends on: the default model (robot and variance files),
    MODEL_VERSION, the simulation settings, the configurations and seeds."""
    from .model import MODEL_VERSION
    from .model.sim import SimSettings
    from .params import nominal_robot, variance_spec

    spec = {sec: {k: {kk: vv for kk, vv in v.items() if kk != "source"} for k, v in ent.items()}
            for sec, ent in variance_spec().items() if isinstance(ent, dict)}
    h = hashlib.sha256()
    for part in (CLAIMS_VERSION, repr(nominal_robot()), json.dumps(spec, sort_keys=True, default=str), MODEL_VERSION,
                 repr(SimSettings()), json.dumps(configs or simulator_configs(), sort_keys=True),
                 json.dumps(list(seeds or SEEDS["simulator"]))):
        h.update(part.encode())
    return h.hexdigest()


def run_simulator(seeds=None, configs=None, *, cache_dir=None, progress="auto") -> pd.DataFrame:
    from .sweep import run_sweep

    configs = configs or simulator_configs()
    return run_sweep(fresh_simulator_cell, configs, list(seeds or SEEDS["simulator"]), cache_dir=cache_dir, n_jobs=1,
                     progress=progress, version=f"{CLAIMS_VERSION}|{simulator_digest(configs, seeds)[:16]}|{feature_stamp()}",
                     cell_id="hexlib.claims:fresh_simulator_cell")


def load_simulator_table(directory: Path | str | None = None) -> pd.DataFrame:
    """The committed simulator-in-the-loop Fig. 10 table; refused when the model has changed since."""
    d = Path(directory) if directory is not None else CLAIMS_DIR
    path, stamp = d / "fig10_simulator.csv", d / "fig10_simulator_digest.txt"
    for p in (path, stamp):
        if not p.exists():
            raise FileNotFoundError(f"{p} is missing ({data_rule()}): unpack a data archive "
                                    "(`python -m hexlib.data extract ARCHIVE`) or run `python -m hexlib.claims simulate` (make claims)")
    from .sensing import stamp_is_current

    ok, why = stamp_is_current(stamp.read_text(), simulator_digest())
    if not ok:
        raise StaleClaimsError(f"{path} was computed with another {why} than the current one; "
                               "recompute it with `python -m hexlib.claims simulate` (make claims)")
    return pd.read_csv(path)


# ---------------------------------------------------------------------------------------- statistics
def settling_iteration(curve, reference: int | None = None, band: float = BAND) -> int:
    """First iteration from which every later value stays within ``band`` of the value at ``reference``
    (default: the last iteration); values after ``reference`` are ignored."""
    from .statistics import iterations_to_steady_state

    y = np.asarray(curve, dtype=float)
    if y.ndim != 1 or y.size == 0 or not np.all(np.isfinite(y)):
        raise ValueError(f"curve must be a finite 1-D sequence; got shape {y.shape}")
    ref = y.size - 1 if reference is None else check_int(reference, "reference", low=0, high=y.size - 1)
    return iterations_to_steady_state(y[: ref + 1], rel_tol=band)


def holm(pvalues) -> np.ndarray:
    """Holm step-down adjusted p-values (NaN entries stay NaN and do not count)."""
    p = np.asarray(pvalues, dtype=float)
    out = np.full_like(p, np.nan)
    idx = np.flatnonzero(np.isfinite(p))
    m = idx.size
    order = idx[np.argsort(p[idx], kind="stable")]
    running = 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * p[i]))
        out[i] = running
    return out


def _t(x):
    return t_interval(x)


def _bootstrap(n_units: int, statistic, rng):
    """Percentile bootstrap CI (scipy.stats.bootstrap) of ``statistic(indices)`` over ``n_units``
    resampled units (swarms or robots); the statistic indexes its own data, so it may be any function
    of a whole resample (a settling iteration of a mean curve, a median)."""
    if n_units < 3:
        return np.nan, np.nan
    import warnings

    with warnings.catch_warnings():
        # a statistic that takes one value on every resample (e.g. a settling iteration that never moves)
        # has a zero-width interval; scipy warns and returns NaN, we return that value
        warnings.simplefilter("ignore", stats.DegenerateDataWarning)
        res = stats.bootstrap((np.arange(n_units),), lambda idx: float(statistic(np.asarray(idx, dtype=np.int64))),
                              vectorized=False, n_resamples=2000, method="percentile", random_state=rng)
    lo, hi = float(res.confidence_interval.low), float(res.confidence_interval.high)
    dist = np.asarray(res.bootstrap_distribution, float)
    if (np.isnan(lo) or np.isnan(hi)) and np.all(dist == dist[0]):
        return float(dist[0]), float(dist[0])
    return lo, hi


def _at(table, label, iteration, metric="mean_speed_mm_s"):
    sel = table[(table["label"] == label) & (table["iteration"] == iteration)].sort_values("seed")
    if sel.empty:
        raise ValueError(f"label {label!r} at iteration {iteration} is not in the table")
    return sel.set_index("seed")[metric]


def _paired(table, a, b, iteration, metric="mean_speed_mm_s"):
    """b - a per seed (paired), mean with t CI and one-sided p for mean > 0."""
    xa, xb = _at(table, a, iteration, metric), _at(table, b, iteration, metric)
    r = paired_difference((xb - xa).dropna().to_numpy())
    return dict(estimate=r.mean, ci_lo=r.ci_lo, ci_hi=r.ci_hi, p_raw=r.p_greater, n=r.n, mean_a=float(xa.mean()),
                mean_b=float(xb.mean()))


def _curve(table, label, metric="mean_speed_mm_s"):
    return table[table["label"] == label].pivot(index="iteration", columns="seed", values=metric).sort_index()


def best_group_weight(table: pd.DataFrame) -> float:
    """The group weight of the ``w_group`` block with the highest mean final swarm-mean speed."""
    last = table["iteration"].max()
    sel = table[(table["iteration"] == last) & table["label"].str.startswith("cpso@w=")]
    if sel.empty:
        raise ValueError("the table holds no w_group block (labels 'cpso@w=...')")
    means = sel.groupby("label")["mean_speed_mm_s"].mean()
    return float(means.idxmax().split("=")[1])


def differences(table: pd.DataFrame, pairs, iteration: int | None = None, metric: str = "mean_speed_mm_s"
                ) -> pd.DataFrame:
    """Paired ``b - a`` per pair ``(a, b)`` of labels at ``iteration`` (default: the last): mean, 95 % t CI,
    one-sided p for ``b > a`` (exploratory rows: no correction), relative difference, seeds."""
    it = int(table["iteration"].max()) if iteration is None else int(iteration)
    rows = []
    for a, b in pairs:
        r = _paired(table, a, b, it, metric)
        rows.append(dict(a=a, b=b, iteration=it, metric=metric, mean_a=r["mean_a"], mean_b=r["mean_b"],
                         diff=r["estimate"], ci_lo=r["ci_lo"], ci_hi=r["ci_hi"], p_one_sided=r["p_raw"],
                         rel_diff=r["estimate"] / r["mean_a"] if r["mean_a"] else np.nan, seeds=r["n"]))
    return pd.DataFrame(rows)


def sa_pso_ratios(table: pd.DataFrame, pairs) -> pd.DataFrame:
    """Per pair ``(pso_label, sa_label)``: per swarm, PSO's swarm-mean current speed at its last iteration
    over SA's swarm-mean current-state speed at its last; mean ratio with a 95 % t CI."""
    rows = []
    for p, s in pairs:
        lp = int(table.loc[table["label"] == p, "iteration"].max())
        ls = int(table.loc[table["label"] == s, "iteration"].max())
        r = (_at(table, p, lp) / _at(table, s, ls, "mean_current_speed_mm_s")).dropna()
        m, lo, hi = _t(r)
        rows.append(dict(pso=p, sa=s, pso_trials=lp + 1, sa_trials=ls + 1, ratio=m, ci_lo=lo, ci_hi=hi, seeds=len(r)))
    return pd.DataFrame(rows)


def curves(table: pd.DataFrame, metric: str = "mean_speed_mm_s") -> pd.DataFrame:
    """Seed-mean curve of every label with its 95 % t band (label, iteration, mean, lo, hi, seeds)."""
    rows = []
    for (label, it), g in table.groupby(["label", "iteration"], sort=False):
        m, lo, hi = _t(g[metric].to_numpy())
        rows.append(dict(label=label, iteration=int(it), mean=m, lo=lo, hi=hi, seeds=int(g["seed"].nunique())))
    return pd.DataFrame(rows)


def size_summary(table: pd.DataFrame, algorithms=("pso", "cpso")) -> pd.DataFrame:
    """Per swarm size and algorithm: settling iteration of each swarm's own curve (median, mean, 95 % CI)
    and the final swarm-mean speed (mean, 95 % CI)."""
    rows = []
    for alg in algorithms:
        for label in [lab for lab in table["label"].unique() if lab.startswith(f"{alg}@")]:
            n = int(label.split("@")[1])
            cur = _curve(table, label)
            settle = np.array([settling_iteration(cur[s].to_numpy()) for s in cur.columns], float)
            final = cur.iloc[-1].to_numpy()
            sm, slo, shi = _t(settle)
            fm, flo, fhi = _t(final)
            rows.append(dict(algorithm=alg, n_robots=n, seeds=cur.shape[1], settling_median=float(np.median(settle)),
                             settling_mean=sm, settling_lo=slo, settling_hi=shi, final_mm_s=fm, final_lo=flo,
                             final_hi=fhi))
    return pd.DataFrame(rows).sort_values(["algorithm", "n_robots"]).reset_index(drop=True)


def final_summary(table: pd.DataFrame, metrics=("mean_speed_mm_s", "mean_deployed_mm_s", "frac_oracle")) -> pd.DataFrame:
    """Mean and 95 % t CI over seeds of each metric at each label's last iteration."""
    rows = []
    for label, g in table.groupby("label", sort=False):
        last = g[g["iteration"] == g["iteration"].max()]
        row = dict(label=label, seeds=int(last["seed"].nunique()), trials_per_robot=int(last["iteration"].max()) + 1)
        for m in metrics:
            if m in last:
                row[m], row[f"{m}_lo"], row[f"{m}_hi"] = _t(last[m].to_numpy())
        rows.append(row)
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------------------- verdicts
def judge(tables: dict, *, rng: np.random.Generator, claims: dict | None = None, sizes=None) -> pd.DataFrame:
    """One row per claim (and per size where a claim is judged at two), by the frozen rules.

    ``tables``: ``fig10``, ``controls``, ``sa_pso``, ``sa_accept`` (per robot, :func:`sa_acceptance`),
    ``indiv``, ``size``, ``diversity`` (study tables); ``simulator`` (optional, :func:`load_simulator_table`);
    ``overlap``: {block: mean overlap} (optional). ``rng`` drives the bootstrap intervals. A claim whose
    table is absent gets no row (a sensitivity run may hold a subset); ``sizes``: the Fig. 10 swarm sizes
    present (default :data:`FIG10_SIZES`).
    """
    check_generator(rng)
    claims = (claims or load_claims())["claims"]
    overlap = tables.get("overlap", {})
    rows = []

    def add(claim, size, ours, estimate, lo, hi, p_raw, decide, data_key, note=""):
        c = claims[claim]
        rows.append(dict(claim=claim, size=size, where=c["where"], paper=c["paper"], role=c["role"],
                         rule=c["rule"], ours=ours, estimate=estimate, ci_lo=lo, ci_hi=hi, p_raw=p_raw,
                         decide=decide, overlap=overlap.get(data_key, np.nan), note=note))

    sizes = tuple(FIG10_SIZES if sizes is None else sizes)
    fig, ctl, sim = tables.get("fig10"), tables.get("controls"), tables.get("simulator")
    if fig is not None:
        _judge_fig10(add, fig, ctl, sim, sizes, rng)
    if "sa_pso" in tables and "sa_accept" in tables:
        _judge_sa_pso(add, tables["sa_pso"], tables["sa_accept"], rng)
    if "size" in tables:
        _judge_size(add, tables["size"])
    if "indiv" in tables:
        _judge_indiv(add, tables["indiv"])
    if "diversity" in tables:
        _judge_diversity(add, tables["diversity"])

    out = pd.DataFrame(rows)
    confirm = out["role"].eq("confirmatory") & out["p_raw"].notna()
    out["p_holm"] = np.nan
    out.loc[confirm, "p_holm"] = holm(out.loc[confirm, "p_raw"].to_numpy())
    out["verdict"] = [_verdict(r) for r in out.itertuples()]
    # a claim judged on several tests is reproduced only if every one of its confirmatory rows is
    helps = out["claim"] == "cpso_sensing_helps"
    out["claim_verdict"] = out["verdict"]
    if helps.any():
        all_ok = bool((out.loc[helps, "verdict"] == "reproduced").all())
        out.loc[helps, "claim_verdict"] = "reproduced" if all_ok else "not reproduced"
    return out


def _judge_fig10(add, fig, ctl, sim, sizes, rng):
    both = fig if ctl is None else pd.concat([fig, ctl], ignore_index=True)
    for n in sizes:
        m, lo, hi = _t(_at(fig, f"pso@{n}", 10))
        add("pso_level_200", n, f"{m:.2f} [{lo:.2f}, {hi:.2f}] mm/s (tabulated)", m, lo, hi, np.nan, "report",
            f"fig10@{n}")
    if sim is not None:
        m, lo, hi = _t(_at(sim, "pso@200 simulator", 10))
        add("pso_level_200", "200 simulator", f"{m:.2f} [{lo:.2f}, {hi:.2f}] mm/s (simulator, fresh robots)", m, lo,
            hi, np.nan, "report", "simulator")

    last = int(fig["iteration"].max())
    for n in sizes:
        r = _paired(fig, f"pso@{n}", f"cpso@{n}", last)
        add("cpso_gain_fig10", n, f"CPSO - PSO {r['estimate']:+.3f} [{r['ci_lo']:+.3f}, {r['ci_hi']:+.3f}] mm/s "
            f"({r['mean_b']:.2f} vs {r['mean_a']:.2f}; {100 * r['estimate'] / r['mean_a']:+.1f} %)",
            r["estimate"], r["ci_lo"], r["ci_hi"], r["p_raw"], "test>0", f"fig10@{n}")
    if sim is not None:
        r = _paired(sim, "pso@200 simulator", "cpso@200 simulator", int(sim["iteration"].max()))
        add("cpso_gain_fig10", "200 simulator", f"CPSO - PSO {r['estimate']:+.3f} [{r['ci_lo']:+.3f}, {r['ci_hi']:+.3f}]"
            f" mm/s on {r['n']} simulator swarms (exploratory check)", r["estimate"], r["ci_lo"], r["ci_hi"], np.nan,
            "report", "simulator")

    for n in sizes if ctl is not None else ():
        for ctrl in ("random", "one group"):
            r = _paired(both, f"cpso[{ctrl}]@{n}", f"cpso@{n}", last)
            add("cpso_sensing_helps", f"{n} vs {ctrl}", f"CPSO - CPSO[{ctrl}] {r['estimate']:+.3f} "
                f"[{r['ci_lo']:+.3f}, {r['ci_hi']:+.3f}] mm/s", r["estimate"], r["ci_lo"], r["ci_hi"], r["p_raw"],
                "test>0", f"fig10@{n}")
    flat = {}
    for n in sizes:
        for alg in ("pso", "cpso"):
            cur = _curve(fig, f"{alg}@{n}").to_numpy().T
            s = settling_iteration(cur.mean(axis=0), last)
            b = _bootstrap(cur.shape[0], lambda i, cur=cur: settling_iteration(cur[i].mean(axis=0), last), rng)
            flat[(n, alg)] = (s, b)
    for n in sizes:
        (sp_, bp), (sc, bc) = flat[(n, "pso")], flat[(n, "cpso")]
        add("flat_by_10", n, f"PSO {sp_} [{bp[0]:.0f}, {bp[1]:.0f}], CPSO {sc} [{bc[0]:.0f}, {bc[1]:.0f}]",
            max(sp_, sc), np.nan, np.nan, np.nan, "max<=15" if n == sizes[0] else "report", f"fig10@{n}")

    frac = fig[(fig["label"] == f"pso@{sizes[0]}") & (fig["iteration"] == 0)]
    slow, fast = float(frac["frac_slow"].mean()), float(frac["frac_fast"].mean())
    add("speed_classes", sizes[0], f"slow (< 2 mm/s) {slow:.2f}, fast (> 5 mm/s) {fast:.2f}", min(slow, fast), np.nan,
        np.nan, np.nan, "min>=0.05", f"fig10@{sizes[0]}")


def _judge_sa_pso(add, sp, acc, rng):
    ratio = (_at(sp, "pso", 19) / _at(sp, "sa", 99, "mean_current_speed_mm_s")).dropna()
    m, lo, hi = _t(ratio)
    p = float(stats.ttest_1samp(ratio, 1.0, alternative="less").pvalue)
    add("pso_vs_sa", 50, f"PSO / SA {m:.2f} [{lo:.2f}, {hi:.2f}]", m, lo, hi, p, "ratio", "sa_pso")

    acc = acc[acc["label"] == "sa"]
    counts = acc["n_accepted"].to_numpy()
    med = float(np.median(counts))
    lo, hi = _bootstrap(counts.size, lambda i: np.median(counts[i]), rng)
    add("sa_acceptance", 50, f"median {med:g} of {int(acc['n_proposals'].iloc[0])} (range {acc['n_accepted'].min()}-"
        f"{acc['n_accepted'].max()}, {len(acc)} robots)", med, lo, hi, np.nan, "interval[10,30]", "sa_pso")

    pso_curves = _curve(sp, "pso").to_numpy().T  # seeds x iterations
    st = settling_iteration(pso_curves.mean(axis=0), 19)
    lo, hi = _bootstrap(pso_curves.shape[0], lambda i: settling_iteration(pso_curves[i].mean(axis=0), 19), rng)
    add("pso_settling_50", 50, f"iteration {st} [{lo:.0f}, {hi:.0f}]", st, lo, hi, np.nan, "interval[3,9]", "sa_pso")


def _judge_size(add, size):
    present = sorted({int(lab.split("@")[1]) for lab in size["label"].unique() if lab.startswith("pso@")})
    srows = []
    for n in present:
        cur = _curve(size, f"pso@{n}")
        for seed in cur.columns:
            srows.append((n, seed, settling_iteration(cur[seed].to_numpy()), cur[seed].iloc[-1]))
    sdf = pd.DataFrame(srows, columns=["n", "seed", "settling", "final"])
    rho, p_rho = stats.spearmanr(sdf["n"], sdf["settling"], alternative="less")
    # the rule compares 50 and 200 robots; a smaller sweep (tests) compares its two largest sizes
    small, large = (50, 200) if {50, 200} <= set(present) else tuple(present[-2:])
    f_s, f_l = sdf[sdf.n == small]["final"].mean(), sdf[sdf.n == large]["final"].mean()
    med_settle = sdf.groupby("n")["settling"].median()
    add("more_robots_fewer_iterations", f"{present[0]}-{present[-1]}",
        f"Spearman(n, settling) {rho:+.2f} (p {p_rho:.2g}); median settling " +
        ", ".join(f"{n}: {med_settle[n]:g}" for n in present) + f"; final {small} vs {large}: {f_s:.2f} vs {f_l:.2f} "
        f"mm/s ({100 * (f_s - f_l) / f_l:+.1f} %)", float(rho), np.nan, np.nan, float(p_rho),
        f"spearman<0&final_close:{abs(f_s - f_l) / abs(f_l):.4f}", f"size@{large}")


def _judge_indiv(add, ind):
    li = int(ind["iteration"].max())
    ratio = (_at(ind, "individual", li, "mean_true_speed_mm_s") / _at(ind, "individual", li, "mean_deployed_mm_s"))
    m, lo, hi = _t(ratio)
    add("individual_unstable", 50, f"final / best seen {m:.2f} [{lo:.2f}, {hi:.2f}]", m, lo, hi, np.nan, "max<=0.70",
        "indiv")
    rel = (_at(ind, "population", li, "mean_true_speed_mm_s") / _at(ind, "population", 0, "mean_true_speed_mm_s") - 1)
    m, lo, hi = _t(rel)
    p = float(stats.ttest_1samp(rel, 0.0, alternative="greater").pvalue)
    add("population_slight_gain", 50, f"relative change {100 * m:+.0f} % [{100 * lo:+.0f}, {100 * hi:+.0f}]", m, lo, hi,
        p, "interval(0,0.5]&test>0", "indiv")


def _judge_diversity(add, div):
    ld = int(div["iteration"].max())
    drows = [(d, v) for d in DIVERSITY_POOLS for v in _at(div, f"pso@d{d:g}", ld, "frac_oracle").to_numpy()]
    dd = pd.DataFrame(drows, columns=["diversity", "score"])
    rho, p_rho = stats.spearmanr(dd["diversity"], dd["score"], alternative="less")
    means = dd.groupby("diversity")["score"].mean()
    add("diversity_hurts_pso", "50", f"Spearman(diversity, deployed / oracle) {rho:+.2f}; means " +
        ", ".join(f"d{d:g}: {means[d]:.2f}" for d in DIVERSITY_POOLS), float(rho), np.nan, np.nan, float(p_rho),
        "spearman<0", "diversity")


def _verdict(r) -> str:
    alpha = 0.05
    d = r.decide
    if r.role != "confirmatory" or d == "report":
        return "reported"
    if d == "test>0":
        if r.p_holm < alpha:
            return "reproduced"
        return "contradicted" if r.ci_hi < 0 else "not shown"
    if d == "ratio":
        return "reproduced" if (0.65 <= r.estimate <= 1.0 and r.p_holm < alpha) else (
            "contradicted" if r.ci_lo > 1.0 else "not reproduced")
    if d == "interval[10,30]":
        return "reproduced" if 10 <= r.estimate <= 30 else "not reproduced"
    if d == "interval[3,9]":
        return "reproduced" if 3 <= r.estimate <= 9 else "not reproduced"
    if d == "max<=15":
        return "reproduced" if r.estimate <= 15 else "not reproduced"
    if d.startswith("spearman<0&final_close:"):
        close = float(d.split(":")[1]) < 0.10
        return "reproduced" if (r.p_holm < alpha and close) else "not reproduced"
    if d == "spearman<0":
        return "reproduced" if r.p_holm < alpha else ("contradicted" if r.estimate > 0 else "not shown")
    if d == "min>=0.05":
        return "reproduced" if r.estimate >= 0.05 else "not reproduced"
    if d == "max<=0.70":
        return "reproduced" if r.estimate <= 0.70 else "not reproduced"
    if d == "interval(0,0.5]&test>0":
        if 0 < r.estimate <= 0.5 and r.p_holm < alpha:
            return "reproduced"
        return "contradicted" if r.ci_hi < 0 else "not reproduced"
    raise ValueError(f"unknown decision rule {d!r}")


def amendment2_verdict(diff, p_holm: float, *, margin: float, alpha: float = 0.05) -> str:
    """Amendment 2's rule (data/claims.toml ``[amendment_2] rule`` and ``precedence``) for one swarm size.

    ``diff``: the :class:`hexlib.statistics.PairedDifference` of CPSO - PSO over the registered swarms
    (its 95 % t interval); ``p_holm``: its one-sided p-value (mean > 0) after Holm over the family;
    ``margin``: the TOST equivalence margin. The first outcome that holds, in this order: "reproduced"
    (p_holm < alpha), "contradicted" (the 95 % CI lies below 0), "equivalent" (TOST at alpha against
    +-margin), "inconclusive".
    """
    if diff.margin != margin:
        raise ValueError(f"the paired difference was computed with margin {diff.margin}, the rule's is {margin}: "
                         "recompute it with paired_difference(d, margin=...)")
    if not np.isfinite(p_holm) or not 0.0 <= p_holm <= 1.0:
        raise ValueError(f"p_holm={p_holm!r}: expected a p-value in [0, 1]")
    if p_holm < alpha:
        return "reproduced"
    if diff.ci_hi < 0.0:
        return "contradicted"
    if diff.equivalent(alpha):
        return "equivalent"
    return "inconclusive"


# ------------------------------------------------------------------------------------------------ CLI
def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m hexlib.claims", description=__doc__.split("\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("simulate", help="the simulator-in-the-loop Fig. 10 swarms -> data/claims/")
    s.add_argument("--out", default=str(CLAIMS_DIR))
    s.add_argument("--cache-dir", default=str(CLAIMS_DIR / "cache"))
    sub.add_parser("check", help="is the committed simulator table current?")
    args = p.parse_args(argv)
    if args.cmd == "check":
        try:
            load_simulator_table()
        except (FileNotFoundError, StaleClaimsError) as e:
            print(e)
            return 1
        print("claims simulator table: ok")
        return 0
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    table = run_simulator(cache_dir=args.cache_dir)
    table.to_csv(out / "fig10_simulator.csv", index=False, float_format="%.10g")
    (out / "fig10_simulator_digest.txt").write_text(simulator_digest() + "\n" + feature_stamp() + "\n")
    from .reproducibility import write_fingerprint

    write_fingerprint(out / "fig10_simulator.env.json")
    print(f"wrote {out / 'fig10_simulator.csv'} ({len(table)} rows)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
