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
from .claimspec import ARMS, ClaimSpec, amendment2_rule, arm_label, claim_specs
from .data import data_rule
from .params import DATA_DIR
from .sensing import feature_stamp
from .statistics import paired_difference, t_interval

__all__ = ["CLAIMS_FILE", "SEEDS", "SIZES", "W_GROUPS", "DIVERSITY_POOLS", "BLOCKS", "CONTROL_ARMS", "READING_ARMS",
           "GROUPING_READINGS", "load_claims", "specs", "block_configs", "comparison_pairs", "reading_group_sizes",
           "run_block", "fresh_simulator_cell", "simulator_digest", "load_simulator_table", "sa_acceptance",
           "group_sizes", "settling_iteration", "holm", "best_group_weight", "judge", "StaleClaimsError",
           "size_summary", "sa_pso_ratios", "amendment2_verdict", "arm_config", "seed_curves"]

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
#: the study blocks, in the order their claims appear in the verdict table
BLOCKS = ("fig10", "controls", "readings", "w_group", "sa_pso", "size", "indiv", "baselines", "diversity")
CONTROL_ARMS = ("cpso[random]", "cpso[one group]", "cpso[speed]", "cpso[hidden]")
READING_ARMS = ("cpso[split, no packing]", "cpso[join]", "cpso[zscore]", "cpso[rank]", "cpso[scalar rand]")


def arm_config(arm: str, n: int, label: str, **kw) -> dict:
    """The study configuration of ``arm`` (:data:`hexlib.claimspec.ARMS`) with ``n`` robots and ``label``."""
    a = ARMS[arm]
    return dict(algorithm=a.algorithm, n_robots=n, label=label, **a.config, **kw)


def block_configs(block: str, *, pool: str = "d1.0", sizes=FIG10_SIZES, w_group: float = 0.8, tag: str = "",
                  n_iter: int = 50, n_robots: int = 50) -> list[dict]:
    """Study configurations of one block (dicts for :func:`hexlib.studies.study_config`).

    Blocks (:data:`BLOCKS`): ``fig10`` (PSO, CPSO), ``controls`` (random groups, one group, speed only,
    hidden parameters; CPSO with the paper feature and PSO are in ``fig10``), ``readings`` (clustering
    variants), ``sa_pso``, ``indiv``, ``w_group``, ``size``, ``baselines``, ``diversity``. ``tag`` is
    appended to every label (e.g. the group weight of a controls block); ``w_group`` sets CPSO's group
    weight; ``n_robots`` is the swarm size of the single-size blocks (sa_pso, indiv, w_group, baselines,
    diversity). Labels come from :func:`hexlib.claimspec.arm_label`.
    """
    m = check_int(n_robots, "n_robots", low=2)
    sizes = tuple(check_int(n, "sizes", low=1) for n in sizes)
    it = check_int(n_iter, "n_iter", low=2)
    out = []
    if block == "fig10":
        for n in sizes:
            out += [arm_config("pso", n, arm_label("pso", n, tag)), arm_config("cpso", n, arm_label("cpso", n, tag), w_group=w_group)]
    elif block == "controls":
        for n in sizes:
            out += [arm_config(a, n, arm_label(a, n, tag), w_group=w_group) for a in CONTROL_ARMS]
            if w_group != 0.8:  # at Table I the paper-feature CPSO is the fig10 row
                out.append(arm_config("cpso", n, arm_label("cpso", n, tag), w_group=w_group))
    elif block == "readings":
        for n in sizes:
            out += [arm_config(a, n, arm_label(a, n, tag)) for a in READING_ARMS]
    elif block == "sa_pso":
        out = [arm_config("pso", m, arm_label("pso", tag=tag), n_iter=20),
               arm_config("pso[scalar rand]", m, arm_label("pso[scalar rand]", tag=tag), n_iter=20),
               arm_config("sa", m, arm_label("sa", tag=tag), n_iter=100),
               arm_config("sa[uniform]", m, arm_label("sa[uniform]", tag=tag), n_iter=100)]
    elif block == "indiv":
        out = [arm_config(a, m, arm_label(a, tag=tag), n_iter=20) for a in ("individual", "population")]
    elif block == "w_group":
        out = [arm_config("cpso", m, arm_label("cpso", f"w={w:g}", tag), w_group=w) for w in W_GROUPS]
    elif block == "size":
        for n in sizes:
            out += [arm_config("pso", n, arm_label("pso", n, tag)), arm_config("cpso", n, arm_label("cpso", n, tag))]
    elif block == "baselines":
        out = [arm_config(a, m, arm_label(a, tag=tag)) for a in ("random", "sa", "bayes", "pso", "cpso")]
    elif block == "diversity":
        out = [arm_config("pso", m, arm_label("pso", f"d{d:g}", tag), pool=p) for d, p in DIVERSITY_POOLS.items()]
    else:
        raise ValueError(f"block={block!r}: valid blocks are {', '.join(BLOCKS)}")
    for c in out:
        c.setdefault("pool", pool)
        c.setdefault("n_iter", it)
    return out


def comparison_pairs(block: str, sizes=FIG10_SIZES, tag: str = "") -> list[tuple[str, str]]:
    """The (a, b) label pairs notebook 13 reports for a block (b - a, or PSO / SA for ``sa_pso``).

    ``fig10``: CPSO against PSO per size; ``controls``: every CPSO variant (``tag`` appended) against
    PSO and against random groups; ``readings``: CPSO and each reading against PSO; ``simulator``: the
    simulator swarms' CPSO against PSO; ``baselines``: every algorithm against the Bayesian baseline;
    ``sa_pso``: PSO and its scalar-rand reading over SA and SA[uniform].
    """
    if block == "fig10":
        return [(arm_label("pso", n), arm_label("cpso", n)) for n in sizes]
    if block == "controls":
        out = []
        for n in sizes:
            variants = [arm_label(a, n, tag) for a in ("cpso",) + CONTROL_ARMS]
            out += [(arm_label("pso", n), v) for v in variants]
            out += [(arm_label("cpso[random]", n, tag), v) for v in variants if v != arm_label("cpso[random]", n, tag)]
        return out
    if block == "readings":
        return [(arm_label("pso", n), arm_label(a, n)) for n in sizes for a in ("cpso",) + READING_ARMS]
    if block == "simulator":
        pso, cpso = (c["label"] for c in simulator_configs())
        return [(pso, cpso)]
    if block == "baselines":
        return [(arm_label("bayes"), arm_label(a)) for a in ("random", "sa", "pso", "cpso")]
    if block == "sa_pso":
        return [(arm_label("pso"), arm_label("sa")), (arm_label("pso"), arm_label("sa[uniform]")),
                (arm_label("pso[scalar rand]"), arm_label("sa"))]
    raise ValueError(f"block={block!r}: valid blocks are fig10, controls, readings, simulator, baselines, sa_pso")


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


#: the clustering readings whose group sizes notebook 13 shows, by the name its table gives them
GROUPING_READINGS = {"tree split + packing (default)": "cpso", "tree split, no packing": "cpso[split, no packing]",
                     "join closest pair (literal)": "cpso[join]", "z-score": "cpso[zscore]", "rank": "cpso[rank]"}


def reading_group_sizes(seeds, *, pool: str = "d1.0", n_robots: int = 200) -> pd.DataFrame:
    """:func:`group_sizes` of every clustering reading of :data:`GROUPING_READINGS` (label: its name)."""
    return pd.concat([group_sizes(arm_config(arm, n_robots, name, pool=pool), seeds) for name, arm in GROUPING_READINGS.items()],
                     ignore_index=True)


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
    return [dict(algorithm=a, n_robots=n_robots, n_iter=n_iter, label=arm_label(a, n_robots, " simulator"))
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


def seed_curves(table, label, metric="mean_speed_mm_s"):
    """``metric`` of the rows labelled ``label`` as a table iteration x seed."""
    return table[table["label"] == label].pivot(index="iteration", columns="seed", values=metric).sort_index()


def best_group_weight(table: pd.DataFrame) -> float:
    """The group weight of the ``w_group`` block (CPSO rows, column ``w_group``) with the highest mean
    final swarm-mean speed."""
    last = table["iteration"].max()
    sel = table[(table["iteration"] == last) & (table["algorithm"] == "cpso")] if "algorithm" in table else table[:0]
    if sel.empty or "w_group" not in sel or sel["w_group"].nunique() < 2:
        raise ValueError("the table holds no w_group block (CPSO rows at two or more group weights, column 'w_group')")
    means = sel.groupby("w_group")["mean_speed_mm_s"].mean()
    return float(means.idxmax())


def sa_pso_ratios(table: pd.DataFrame, pairs) -> pd.DataFrame:
    """Per pair ``(pso_label, sa_label)``: per swarm, PSO's swarm-mean current speed at its last iteration
    over SA's swarm-mean current-state speed at its last; mean ratio with a 95 % t CI."""
    rows = []
    for p, s in pairs:
        lp = int(table.loc[table["label"] == p, "iteration"].max())
        ls = int(table.loc[table["label"] == s, "iteration"].max())
        r = (_at(table, p, lp) / _at(table, s, ls, "mean_current_speed_mm_s")).dropna()
        m, lo, hi = _t(r)
        rows.append(dict(pso=p, sa=s, pso_trials=lp + 1, sa_trials=ls + 1, ratio=m, ci_lo=lo, ci_hi=hi, n_seeds=len(r)))
    return pd.DataFrame(rows)


def size_summary(table: pd.DataFrame, algorithms=("pso", "cpso")) -> pd.DataFrame:
    """Per swarm size and algorithm (columns ``algorithm``, ``n_robots``): settling iteration of each
    swarm's own curve (median, mean, 95 % CI) and the final swarm-mean speed (mean, 95 % CI)."""
    rows = []
    for alg in algorithms:
        for n in table.loc[table["algorithm"] == alg, "n_robots"].unique():
            cur = seed_curves(table, arm_label(alg, int(n)))
            settle = np.array([settling_iteration(cur[s].to_numpy()) for s in cur.columns], float)
            final = cur.iloc[-1].to_numpy()
            sm, slo, shi = _t(settle)
            fm, flo, fhi = _t(final)
            rows.append(dict(algorithm=alg, n_robots=int(n), n_seeds=cur.shape[1], settling_median=float(np.median(settle)),
                             settling_mean=sm, settling_lo=slo, settling_hi=shi, final_mm_s=fm, final_lo=flo,
                             final_hi=fhi))
    return pd.DataFrame(rows).sort_values(["algorithm", "n_robots"]).reset_index(drop=True)


# ------------------------------------------------------------------------------------------- verdicts
def specs(claims: dict | None = None) -> dict[str, ClaimSpec]:
    """The typed claims (:func:`hexlib.claimspec.claim_specs`) of the claims file."""
    return claim_specs(claims or load_claims())


def judge(tables: dict, *, rng: np.random.Generator, claims: dict | None = None, sizes=None) -> pd.DataFrame:
    """One row per claim (and per size where a claim is judged at two), by the frozen rules.

    ``tables``: ``fig10``, ``controls``, ``sa_pso``, ``sa_accept`` (per robot, :func:`sa_acceptance`),
    ``indiv``, ``size``, ``diversity`` (study tables); ``simulator`` (optional, :func:`load_simulator_table`);
    ``overlap``: {block: mean overlap} (optional). ``rng`` drives the bootstrap intervals. A claim whose
    tables are absent gets no row (a sensitivity run may hold a subset); ``sizes``: the Fig. 10 swarm sizes
    present (default :data:`FIG10_SIZES`). Claims are judged block by block (:data:`BLOCKS`), in the
    file's order within a block; every verdict comes from the claim's :class:`hexlib.claimspec.Rule`.
    """
    check_generator(rng)
    all_specs = specs(claims)
    overlap = tables.get("overlap", {})
    sizes = tuple(FIG10_SIZES if sizes is None else sizes)
    rows, closes = [], []

    for spec in sorted(all_specs.values(), key=lambda sp: BLOCKS.index(sp.table)):
        fn, needs = _JUDGES[spec.name]
        if any(tables.get(t) is None for t in needs):
            continue

        def add(size, ours, estimate, lo, hi, p_raw, data_key, *, judged=True, close=None, note="", spec=spec):
            rule = spec.rule
            rows.append(dict(claim=spec.name, size=size, where=spec.where, paper=spec.paper, role=spec.role,
                             rule=spec.rule_text, ours=ours, estimate=estimate, ci_lo=lo, ci_hi=hi, p_raw=p_raw,
                             decide=rule.decide_code(close) if judged and not rule.reports else "report",
                             overlap=overlap.get(data_key, np.nan), note=note))
            closes.append(close)

        fn(spec, tables, add, sizes, rng)

    out = pd.DataFrame(rows)
    confirm = out["role"].eq("confirmatory") & out["p_raw"].notna()
    out["p_holm"] = np.nan
    out.loc[confirm, "p_holm"] = holm(out.loc[confirm, "p_raw"].to_numpy())
    out["verdict"] = [
        "reported" if r.role != "confirmatory" or r.decide == "report" else
        all_specs[r.claim].rule.verdict(r.estimate, r.ci_lo, r.ci_hi, r.p_holm, close=c)
        for r, c in zip(out.itertuples(), closes)]
    # a claim judged on several tests is reproduced only if every one of its judged rows is
    out["claim_verdict"] = out["verdict"]
    for spec in all_specs.values():
        rows_of = (out["claim"] == spec.name) & (out["decide"] != "report")
        if spec.all_rows and rows_of.any():
            all_ok = bool((out.loc[rows_of, "verdict"] == "reproduced").all())
            out.loc[out["claim"] == spec.name, "claim_verdict"] = "reproduced" if all_ok else "not reproduced"
    return out


def _judge_pso_level(spec, tables, add, sizes, rng):
    fig, sim = tables["fig10"], tables.get("simulator")
    (arm,) = spec.arms
    for n in sizes:
        m, lo, hi = _t(_at(fig, arm_label(arm, n), 10))
        add(n, f"{m:.2f} [{lo:.2f}, {hi:.2f}] mm/s (tabulated)", m, lo, hi, np.nan, f"fig10@{n}")
    if sim is not None:
        m, lo, hi = _t(_at(sim, arm_label(arm, 200, " simulator"), 10))
        add("200 simulator", f"{m:.2f} [{lo:.2f}, {hi:.2f}] mm/s (simulator, fresh robots)", m, lo, hi, np.nan,
            "simulator")


def _judge_cpso_gain(spec, tables, add, sizes, rng):
    fig, sim = tables["fig10"], tables.get("simulator")
    last = int(fig["iteration"].max())
    for n in sizes:
        (a, b), = spec.pairs(n)
        r = _paired(fig, a, b, last)
        add(n, f"CPSO - PSO {r['estimate']:+.3f} [{r['ci_lo']:+.3f}, {r['ci_hi']:+.3f}] mm/s "
            f"({r['mean_b']:.2f} vs {r['mean_a']:.2f}; {100 * r['estimate'] / r['mean_a']:+.1f} %)",
            r["estimate"], r["ci_lo"], r["ci_hi"], r["p_raw"], f"fig10@{n}")
    if sim is not None:
        (a, b), = spec.pairs(200, " simulator")
        r = _paired(sim, a, b, int(sim["iteration"].max()))
        add("200 simulator", f"CPSO - PSO {r['estimate']:+.3f} [{r['ci_lo']:+.3f}, {r['ci_hi']:+.3f}]"
            f" mm/s on {r['n']} simulator swarms (exploratory check)", r["estimate"], r["ci_lo"], r["ci_hi"], np.nan,
            "simulator", judged=False)


def _judge_sensing_helps(spec, tables, add, sizes, rng):
    both = pd.concat([tables["fig10"], tables["controls"]], ignore_index=True)
    last = int(tables["fig10"]["iteration"].max())
    for n in sizes:
        for ctrl, cpso in spec.compares:
            r = _paired(both, arm_label(ctrl, n), arm_label(cpso, n), last)
            add(f"{n} vs {ARMS[ctrl].variant}", f"{ARMS[cpso].display} - {ARMS[ctrl].display} {r['estimate']:+.3f} "
                f"[{r['ci_lo']:+.3f}, {r['ci_hi']:+.3f}] mm/s", r["estimate"], r["ci_lo"], r["ci_hi"], r["p_raw"],
                f"fig10@{n}")


def _judge_flat_by_10(spec, tables, add, sizes, rng):
    fig = tables["fig10"]
    last = int(fig["iteration"].max())
    flat = {}
    for n in sizes:
        for arm in spec.arms:
            cur = seed_curves(fig, arm_label(arm, n)).to_numpy().T
            s = settling_iteration(cur.mean(axis=0), last)
            b = _bootstrap(cur.shape[0], lambda i, cur=cur: settling_iteration(cur[i].mean(axis=0), last), rng)
            flat[(n, arm)] = (s, b)
    pso, cpso = spec.arms
    for n in sizes:  # judged on the caption's swarms (the first size), the others reported
        (sp_, bp), (sc, bc) = flat[(n, pso)], flat[(n, cpso)]
        add(n, f"PSO {sp_} [{bp[0]:.0f}, {bp[1]:.0f}], CPSO {sc} [{bc[0]:.0f}, {bc[1]:.0f}]", max(sp_, sc), np.nan,
            np.nan, np.nan, f"fig10@{n}", judged=n == sizes[0])


def _judge_speed_classes(spec, tables, add, sizes, rng):
    fig = tables["fig10"]
    (arm,) = spec.arms
    frac = fig[(fig["label"] == arm_label(arm, sizes[0])) & (fig["iteration"] == 0)]
    slow, fast = float(frac["frac_slow"].mean()), float(frac["frac_fast"].mean())
    add(sizes[0], f"slow (< 2 mm/s) {slow:.2f}, fast (> 5 mm/s) {fast:.2f}", min(slow, fast), np.nan, np.nan, np.nan,
        f"fig10@{sizes[0]}")


def _judge_pso_vs_sa(spec, tables, add, sizes, rng):
    sp = tables["sa_pso"]
    (sa, pso), = spec.pairs()
    ratio = (_at(sp, pso, 19) / _at(sp, sa, 99, "mean_current_speed_mm_s")).dropna()
    m, lo, hi = _t(ratio)
    p = float(stats.ttest_1samp(ratio, 1.0, alternative="less").pvalue)
    add(50, f"PSO / SA {m:.2f} [{lo:.2f}, {hi:.2f}]", m, lo, hi, p, "sa_pso")


def _judge_sa_acceptance(spec, tables, add, sizes, rng):
    (arm,) = spec.labels()
    acc = tables["sa_accept"]
    acc = acc[acc["label"] == arm]
    counts = acc["n_accepted"].to_numpy()
    med = float(np.median(counts))
    lo, hi = _bootstrap(counts.size, lambda i: np.median(counts[i]), rng)
    add(50, f"median {med:g} of {int(acc['n_proposals'].iloc[0])} (range {acc['n_accepted'].min()}-"
        f"{acc['n_accepted'].max()}, {len(acc)} robots)", med, lo, hi, np.nan, "sa_pso")


def _judge_pso_settling(spec, tables, add, sizes, rng):
    (arm,) = spec.labels()
    pso_curves = seed_curves(tables["sa_pso"], arm).to_numpy().T  # seeds x iterations
    st = settling_iteration(pso_curves.mean(axis=0), 19)
    lo, hi = _bootstrap(pso_curves.shape[0], lambda i: settling_iteration(pso_curves[i].mean(axis=0), 19), rng)
    add(50, f"iteration {st} [{lo:.0f}, {hi:.0f}]", st, lo, hi, np.nan, "sa_pso")


def _judge_size(spec, tables, add, sizes, rng):
    size = tables["size"]
    (arm,) = spec.arms
    present = sorted(int(n) for n in size.loc[size["algorithm"] == ARMS[arm].algorithm, "n_robots"].unique())
    srows = []
    for n in present:
        cur = seed_curves(size, arm_label(arm, n))
        for seed in cur.columns:
            srows.append((n, seed, settling_iteration(cur[seed].to_numpy()), cur[seed].iloc[-1]))
    sdf = pd.DataFrame(srows, columns=["n", "seed", "settling", "final"])
    rho, p_rho = stats.spearmanr(sdf["n"], sdf["settling"], alternative="less")
    # the rule compares 50 and 200 robots; a smaller sweep (tests) compares its two largest sizes
    small, large = (50, 200) if {50, 200} <= set(present) else tuple(present[-2:])
    f_s, f_l = sdf[sdf.n == small]["final"].mean(), sdf[sdf.n == large]["final"].mean()
    med_settle = sdf.groupby("n")["settling"].median()
    add(f"{present[0]}-{present[-1]}",
        f"Spearman(n, settling) {rho:+.2f} (p {p_rho:.2g}); median settling " +
        ", ".join(f"{n}: {med_settle[n]:g}" for n in present) + f"; final {small} vs {large}: {f_s:.2f} vs {f_l:.2f} "
        f"mm/s ({100 * (f_s - f_l) / f_l:+.1f} %)", float(rho), np.nan, np.nan, float(p_rho), f"size@{large}",
        close=float(abs(f_s - f_l) / abs(f_l)))


def _judge_individual(spec, tables, add, sizes, rng):
    ind = tables["indiv"]
    (arm,) = spec.labels()
    li = int(ind["iteration"].max())
    ratio = (_at(ind, arm, li, "mean_true_speed_mm_s") / _at(ind, arm, li, "mean_deployed_mm_s"))
    m, lo, hi = _t(ratio)
    add(50, f"final / best seen {m:.2f} [{lo:.2f}, {hi:.2f}]", m, lo, hi, np.nan, "indiv")


def _judge_population(spec, tables, add, sizes, rng):
    ind = tables["indiv"]
    (arm,) = spec.labels()
    li = int(ind["iteration"].max())
    rel = (_at(ind, arm, li, "mean_true_speed_mm_s") / _at(ind, arm, 0, "mean_true_speed_mm_s") - 1)
    m, lo, hi = _t(rel)
    p = float(stats.ttest_1samp(rel, 0.0, alternative="greater").pvalue)
    add(50, f"relative change {100 * m:+.0f} % [{100 * lo:+.0f}, {100 * hi:+.0f}]", m, lo, hi, p, "indiv")


def _judge_diversity(spec, tables, add, sizes, rng):
    div = tables["diversity"]
    (arm,) = spec.arms
    ld = int(div["iteration"].max())
    drows = [(d, v) for d in DIVERSITY_POOLS for v in _at(div, arm_label(arm, f"d{d:g}"), ld, "frac_oracle").to_numpy()]
    dd = pd.DataFrame(drows, columns=["diversity", "score"])
    rho, p_rho = stats.spearmanr(dd["diversity"], dd["score"], alternative="less")
    means = dd.groupby("diversity")["score"].mean()
    add("50", f"Spearman(diversity, deployed / oracle) {rho:+.2f}; means " +
        ", ".join(f"d{d:g}: {means[d]:.2f}" for d in DIVERSITY_POOLS), float(rho), np.nan, np.nan, float(p_rho),
        "diversity")


#: claim -> (what computes its rows, the tables it needs)
_JUDGES = {
    "pso_level_200": (_judge_pso_level, ("fig10",)),
    "cpso_gain_fig10": (_judge_cpso_gain, ("fig10",)),
    "cpso_sensing_helps": (_judge_sensing_helps, ("fig10", "controls")),
    "flat_by_10": (_judge_flat_by_10, ("fig10",)),
    "speed_classes": (_judge_speed_classes, ("fig10",)),
    "pso_vs_sa": (_judge_pso_vs_sa, ("sa_pso", "sa_accept")),
    "sa_acceptance": (_judge_sa_acceptance, ("sa_pso", "sa_accept")),
    "pso_settling_50": (_judge_pso_settling, ("sa_pso", "sa_accept")),
    "more_robots_fewer_iterations": (_judge_size, ("size",)),
    "individual_unstable": (_judge_individual, ("indiv",)),
    "population_slight_gain": (_judge_population, ("indiv",)),
    "diversity_hurts_pso": (_judge_diversity, ("diversity",)),
}


def amendment2_verdict(diff, p_holm: float, *, margin: float, alpha: float = 0.05) -> str:
    """Amendment 2's rule (data/claims.toml ``[amendment_2] rule`` and ``precedence``) for one swarm size.

    ``diff``: the :class:`hexlib.statistics.PairedDifference` of CPSO - PSO over the registered swarms
    (its 95 % t interval); ``p_holm``: its one-sided p-value (mean > 0) after Holm over the family;
    ``margin``: the TOST equivalence margin. The first outcome that holds, in this order: "reproduced"
    (p_holm < alpha), "contradicted" (the 95 % CI lies below 0), "equivalent" (TOST at alpha against
    +-margin), "inconclusive" (:func:`hexlib.claimspec.amendment2_rule`).
    """
    if diff.margin != margin:
        raise ValueError(f"the paired difference was computed with margin {diff.margin}, the rule's is {margin}: "
                         "recompute it with paired_difference(d, margin=...)")
    if not np.isfinite(p_holm) or not 0.0 <= p_holm <= 1.0:
        raise ValueError(f"p_holm={p_holm!r}: expected a p-value in [0, 1]")
    rule = amendment2_rule({"amendment_2": {"equivalence_margin_mm_s": margin}, "meta": {"alpha": alpha}})
    return rule.verdict(diff.mean, diff.ci_lo, diff.ci_hi, p_holm, equivalent=diff.equivalent(alpha))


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
