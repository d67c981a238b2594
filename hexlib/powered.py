"""Amendment 2 of ``data/claims.toml``: the registered runs, their files and the family of 14 verdicts.

The amendment was registered before any of its runs; this module only carries it out. Its runs are
*parts* (:data:`PARTS`): study configurations on the atlas-v2 pool ``d1.0`` (1600 robots, every node the
mean of two drive-phase members with its SE, :func:`hexlib.atlas.load_atlas_v2`) with the registered
seed blocks, each run through :func:`hexlib.studies.run_study` with ``trial_spread=True`` (a tabulated
trial scatters as a simulated one) and once more with ``trial_spread=False`` (the ``*_nospread``
sensitivity parts, no verdict); ``fresh`` is one simulated trial on each of 400 fresh robots. A part is
written in chunks of seeds, ``data/claims/a2/<part>.<first>-<last>.csv.gz`` with a JSON manifest
(digest of configurations, seeds and atlas content; environment fingerprint), so a part that spans
sessions or machines resumes at a chunk. :func:`load_part` refuses a chunk whose digest is not today's.

:func:`family` computes the 14 one-sided tests of ``[amendment_2] family``, Holm once over them (a test
without data enters with p = 1, ``family_missing``), and each claim's verdict by its registered rule.
``python -m hexlib.powered status|run|judge`` is the command line.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import math
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
from scipy import stats

from ._validation import check_generator, check_int
from .claims import (
    CLAIMS_DIR,
    DIVERSITY_POOLS,
    SIZES,
    StaleClaimsError,
    arm_config,
    holm,
    load_claims,
    seed_curves,
    settling_iteration,
    specs,
)
from .claimspec import arm_label
from .statistics import paired_difference, t_interval

__all__ = ["A2_DIR", "PARTS", "Part", "part_configs", "run_part", "load_part", "load_parts", "part_status",
           "part_counts", "fresh_trials", "family", "central_table", "diversity_table", "diversity_block",
           "instrument_check", "instrument_missing", "robustness_table", "FAMILY_TESTS"]

A2_DIR = CLAIMS_DIR / "a2"
POOL = "d1.0"
CENTRAL_ARMS = ("pso", "cpso", "cpso[random]", "cpso[one group]")
#: the size sweep's swarms of one seed: consecutive blocks of one draw of sum(SIZES) = 380 robots
SIZE_DRAW = int(sum(SIZES))
FRESH = dict(n_robots=400, seed=4200)
#: [amendment_2.interpretation] diversity: 3 groups x 8 disjoint blocks of 50 of one 400-robot draw per
#: pool (draw seed 6100 + group); block k of group g runs with seed 6000 + 8 g + k at every level
DIVERSITY = dict(groups=3, blocks=8, n_robots=50, draw=400, seed0=6000, draw_seed0=6100)
N_PERMUTATIONS = 10_000
N_BOOTSTRAP = 10_000


@dataclass(frozen=True)
class Part:
    """One registered run: a builder of its study configurations, its seeds and its chunk size."""

    name: str
    kind: str                   # "central", "sa_pso", "indiv", "size", "diversity", "robust", "simulated", "fresh"
    seeds: range
    n_robots: int = 50
    trial_spread: bool = True
    chunk: int = 0              # seeds per file (0: one file)
    what: str = field(default="", compare=False)
    pool: str = POOL            # the atlas-v2 pool the swarms are drawn from ("diversity": one per level)


def _parts() -> dict[str, Part]:
    out = {
        "central_200": Part("central_200", "central", range(2000, 2710), 200, chunk=355,
                            what="cpso_gain_fig10 and its controls at 200 robots (710 paired swarms)"),
        "central_50": Part("central_50", "central", range(3000, 3520), 50, chunk=520,
                           what="cpso_gain_fig10 and its controls at 50 robots (520 paired swarms)"),
        "sa_pso": Part("sa_pso", "sa_pso", range(100, 120), 50, what="pso_vs_sa and pso_faster_than_sa"),
        "indiv": Part("indiv", "indiv", range(200, 220), 50,
                      what="individual_below_coordinated (200-219) and population_slight_gain (200-209)"),
        "size": Part("size", "size", range(400, 420), what="more_robots_fewer_iterations (5 disjoint swarms per seed)"),
        "diversity": Part("diversity", "diversity", range(DIVERSITY["seed0"], DIVERSITY["seed0"]
                                                          + DIVERSITY["groups"] * DIVERSITY["blocks"]),
                          DIVERSITY["n_robots"], pool="diversity",
                          what="diversity_hurts_pso (PSO on 24 swarms of 50 per diversity level, 8 disjoint per draw)"),
    }
    for p in list(out.values()):
        out[p.name + "_nospread"] = Part(p.name + "_nospread", p.kind, p.seeds, p.n_robots, False, p.chunk,
                                         f"{p.what}: sensitivity without the replayed spread", p.pool)
    # [amendment_2.robustness]: the central test at 50 robots (PSO, CPSO) on each knob variant's pool
    from .atlas import POOL_V2_KNOBS

    for pool in POOL_V2_KNOBS:
        out[f"robust_{pool}"] = Part(f"robust_{pool}", "robust", range(5000, 5520), 50, chunk=520, pool=pool,
                                     what=f"robustness of cpso_gain_fig10 at 50 robots on pool {pool}")
    # the instrument check ([amendment_2.simulated]): the simulator in the loop on fresh robots of the model
    out["simulated_200"] = Part("simulated_200", "simulated", range(4000, 4020), 200, False, chunk=2,
                                what="instrument check: PSO and CPSO, simulator in the loop, 200 fresh robots")
    out["simulated_50"] = Part("simulated_50", "simulated", range(4100, 4120), 50, False, chunk=10,
                               what="instrument check: PSO and CPSO, simulator in the loop, 50 fresh robots")
    out["fresh"] = Part("fresh", "fresh", range(FRESH["seed"], FRESH["seed"] + 1), FRESH["n_robots"],
                        what="variability_falls_with_speed and feature_tracks_speed (400 fresh robots, one trial each)")
    return out


PARTS = _parts()


def _part(name: str) -> Part:
    if name not in PARTS:
        raise ValueError(f"part={name!r}: valid parts are {', '.join(PARTS)}")
    return PARTS[name]


def diversity_block(seed: int) -> tuple[int, int]:
    """(group, block) of a seed of the diversity part ([amendment_2.interpretation] diversity)."""
    seeds = PARTS["diversity"].seeds
    if seed not in seeds:
        raise ValueError(f"seed={seed!r}: the diversity part's seeds are {seeds[0]}-{seeds[-1]}")
    return divmod(seed - DIVERSITY["seed0"], DIVERSITY["blocks"])


def part_configs(name: str, seed: int | None = None) -> list[dict]:
    """The study configurations of a part (labels from :func:`hexlib.claimspec.arm_label`). The diversity
    parts' configurations depend on the seed (its block of the group's draw): ``seed`` picks them, None
    lists those of every seed in order."""
    p = _part(name)
    if seed is not None and p.kind != "diversity":
        raise ValueError(f"part_configs({name!r}, seed={seed!r}): only the diversity parts' configurations depend on "
                         "the seed; call it without seed")
    if p.kind == "diversity":
        out = []
        for s in (p.seeds if seed is None else [seed]):
            g, k = diversity_block(s)
            block = [DIVERSITY["draw"], k * DIVERSITY["n_robots"], DIVERSITY["draw_seed0"] + g]
            out += [arm_config("pso", p.n_robots, arm_label("pso", f"d{d:g}"), n_iter=50, pool=pool, atlas="v2",
                               trial_spread=p.trial_spread, draw_block=block) for d, pool in DIVERSITY_POOLS.items()]
        return out
    v2 = dict(pool=p.pool, atlas="v2", trial_spread=p.trial_spread)
    if p.kind == "robust":
        return [arm_config(a, p.n_robots, arm_label(a, p.n_robots), n_iter=50, w_group=0.8, **v2) for a in ("pso", "cpso")]
    if p.kind == "central":
        return [arm_config(a, p.n_robots, arm_label(a, p.n_robots), n_iter=50, w_group=0.8, **v2) for a in CENTRAL_ARMS]
    if p.kind == "sa_pso":
        return [arm_config("pso", p.n_robots, arm_label("pso"), n_iter=20, **v2),
                arm_config("sa", p.n_robots, arm_label("sa"), n_iter=100, **v2)]
    if p.kind == "indiv":
        return [arm_config(a, p.n_robots, arm_label(a), n_iter=20, **v2) for a in ("pso", "individual", "population")]
    if p.kind == "size":
        out, start = [], 0
        for n in SIZES:
            out += [arm_config(a, n, arm_label(a, n), n_iter=50, draw_block=[SIZE_DRAW, start], **v2) for a in ("pso", "cpso")]
            start += n
        return out
    return []


def _chunks(p: Part) -> list[range]:
    k = p.chunk or len(p.seeds)
    return [p.seeds[i:i + k] for i in range(0, len(p.seeds), k)]


def _chunk_stem(p: Part, seeds: range) -> str:
    return f"{p.name}.{seeds[0]}-{seeds[-1]}"


def _digest(p: Part, seeds: range) -> str:
    """What a chunk depends on: its configurations, seeds and the content of the atlas they read
    (:func:`hexlib.studies.study_version`), or for ``fresh`` the model (robot files, settings, feature)."""
    from .sensing import feature_stamp
    from .studies import study_config, study_version

    if p.kind in ("fresh", "simulated"):
        from .claims import simulator_configs, simulator_digest

        configs = [FRESH] if p.kind == "fresh" else simulator_configs(p.n_robots, 50)
        basis = [simulator_digest(configs, list(seeds)), feature_stamp()]
    else:
        if p.kind == "diversity":
            configs = [study_config(**c) for s in seeds for c in part_configs(p.name, s)]
        else:
            configs = [study_config(**c) for c in part_configs(p.name)]
        basis = [configs, list(seeds), study_version(configs)]
    return hashlib.sha256(json.dumps(basis, sort_keys=True, default=str).encode()).hexdigest()


def part_status(name: str, directory=None) -> dict[str, str]:
    """Per chunk file stem: "ok", "missing", "stale" (other inputs) or "damaged" (the table does not match
    the sha256 its manifest recorded)."""
    p, d = _part(name), Path(directory or A2_DIR)
    out = {}
    for seeds in _chunks(p):
        stem = _chunk_stem(p, seeds)
        man = d / f"{stem}.json"
        if not (d / f"{stem}.csv.gz").exists() or not man.exists():
            out[stem] = "missing"
            continue
        m = json.loads(man.read_text())
        if m.get("file_sha256") != hashlib.sha256((d / f"{stem}.csv.gz").read_bytes()).hexdigest():
            out[stem] = "damaged"  # the table is not the one its manifest was written for
        else:
            out[stem] = "ok" if m.get("digest") == _digest(p, seeds) else "stale"
    return out


def part_counts(name: str, directory=None) -> dict[str, int]:
    """How many chunk files of a part are in each state of :func:`part_status`, and ``total``."""
    st = part_status(name, directory)
    out = {k: sum(v == k for v in st.values()) for k in ("ok", "missing", "stale", "damaged")}
    out["total"] = len(st)
    return out


_KEEP = ("label", "algorithm", "pool", "n_robots", "seed", "iteration", "mean_speed_mm_s", "mean_true_speed_mm_s",
         "mean_deployed_mm_s", "frac_oracle", "mean_current_speed_mm_s", "mean_current_measured_mm_s", "n_groups")


def fresh_trials(n_robots: int = FRESH["n_robots"], seed: int = FRESH["seed"]) -> pd.DataFrame:
    """One simulated trial on each of ``n_robots`` fresh robots (``sample_swarm(n, default_rng(seed))``),
    at a uniform random setting of the optimisers' box drawn from the same generator after the swarm:
    speed, cycle-to-cycle variability of the foot height and the committed feature per robot."""
    from .model.sim import walking_speed
    from .optimize.space import DEFAULT_BOUNDS
    from .sensing import chosen_feature, cycle_variability
    from .swarm import sample_swarm

    n = check_int(n_robots, "n_robots", low=3)
    rng = np.random.default_rng(check_int(seed, "seed", low=0))
    robots = sample_swarm(n, rng)
    f = rng.uniform(*DEFAULT_BOUNDS["frequency_hz"], n)
    d = rng.uniform(*DEFAULT_BOUNDS["duty_cycle"], n)
    det = walking_speed(robots, f, d, return_details=True)
    return pd.DataFrame({"robot": np.arange(n), "frequency_hz": f, "duty_cycle": d, "speed_mm_s": det.speed_mm_s,
                         "variability_m": cycle_variability(det), "feature_m": chosen_feature()(det)})


def run_part(name: str, *, directory=None, cache_dir=None, n_jobs: int = 1, progress="auto",
             max_chunks: int | None = None) -> list[Path]:
    """Run the missing or stale chunks of a part and write them; returns the files written."""
    from .reproducibility import environment_fingerprint
    from .studies import run_study

    p, d = _part(name), Path(directory or A2_DIR)
    if max_chunks is not None:
        max_chunks = check_int(max_chunks, "max_chunks", low=1)
    d.mkdir(parents=True, exist_ok=True)
    status = part_status(name, d)
    written = []
    for seeds in _chunks(p):
        stem = _chunk_stem(p, seeds)
        if status[stem] == "ok":
            continue
        if max_chunks is not None and len(written) >= max_chunks:
            break
        t0 = time.perf_counter()
        digest = _digest(p, seeds)  # what the chunk is computed from; re-checked before it is written
        if p.kind == "fresh":
            table = fresh_trials(p.n_robots, seeds[0])
        elif p.kind == "simulated":
            from .claims import run_simulator, simulator_configs

            cache = Path(cache_dir or CLAIMS_DIR / "cache" / "a2") / p.name
            table = run_simulator(list(seeds), simulator_configs(p.n_robots, 50), cache_dir=cache, progress=progress)
        else:
            cache = Path(cache_dir or CLAIMS_DIR / "cache" / "a2") / p.name
            if p.kind == "diversity":  # each seed its own block: its four configurations, that seed alone
                table = pd.concat([run_study(part_configs(name, s), [s], n_jobs=n_jobs, cache_dir=cache,
                                             progress=progress) for s in seeds], ignore_index=True)
            else:
                table = run_study(part_configs(name), list(seeds), n_jobs=n_jobs, cache_dir=cache, progress=progress)
            table = table[[c for c in _KEEP if c in table.columns]]
        if _digest(p, seeds) != digest:
            raise StaleClaimsError(f"part {p.name} chunk {stem}: its inputs changed while it ran (atlas, model or "
                                   "configuration); nothing was written; run it again")
        path = d / f"{stem}.csv.gz"
        # mtime 0: the same table gives the same bytes (git status stays clean on a re-run)
        table.to_csv(path, index=False, float_format="%.10g", compression={"method": "gzip", "mtime": 0})
        manifest = {"part": p.name, "seeds": [seeds[0], seeds[-1]], "digest": digest, "rows": len(table),
                    "file_sha256": hashlib.sha256(path.read_bytes()).hexdigest(),
                    "seconds": round(time.perf_counter() - t0, 1), "environment": environment_fingerprint()}
        (d / f"{stem}.json").write_text(json.dumps(manifest, indent=1, sort_keys=True) + "\n")
        written.append(path)
    return written


def load_part(name: str, directory=None) -> pd.DataFrame:
    """A part's table, all chunks; refused (naming the command) when a chunk is missing or stale."""
    d = Path(directory or A2_DIR)
    status = part_status(name, d)
    bad = {s: st for s, st in status.items() if st != "ok"}
    if bad:
        err = FileNotFoundError if set(bad.values()) == {"missing"} else StaleClaimsError
        raise err(f"amendment-2 part {name!r}: " + ", ".join(f"{s} {st}" for s, st in bad.items())
                  + f" in {d}; run it with `python -m hexlib.powered run --part {name}`")
    return pd.concat([pd.read_csv(d / f"{s}.csv.gz") for s in status], ignore_index=True)


def load_parts(directory=None) -> dict[str, pd.DataFrame]:
    """Every part whose chunks are all present and current (the others are left out)."""
    out = {}
    for name in PARTS:
        try:
            out[name] = load_part(name, directory)
        except (FileNotFoundError, StaleClaimsError):
            continue
    return out


# ---------------------------------------------------------------------------------- the family of 14
#: (test, claim, part) in the order of ``[amendment_2] family``
FAMILY_TESTS = (
    ("cpso_gain_fig10@200", "cpso_gain_fig10", "central_200"),
    ("cpso_gain_fig10@50", "cpso_gain_fig10", "central_50"),
    ("cpso - cpso[random]@200", "cpso_sensing_helps", "central_200"),
    ("cpso - cpso[one group]@200", "cpso_sensing_helps", "central_200"),
    ("cpso - cpso[random]@50", "cpso_sensing_helps", "central_50"),
    ("cpso - cpso[one group]@50", "cpso_sensing_helps", "central_50"),
    ("pso_vs_sa", "pso_vs_sa", "sa_pso"),
    ("population_slight_gain", "population_slight_gain", "indiv"),
    ("more_robots_fewer_iterations", "more_robots_fewer_iterations", "size"),
    ("diversity_hurts_pso", "diversity_hurts_pso", "diversity"),
    ("individual_below_coordinated", "individual_below_coordinated", "indiv"),
    ("variability_falls_with_speed", "variability_falls_with_speed", "fresh"),
    ("feature_tracks_speed", "feature_tracks_speed", "fresh"),
    ("cpso_no_extra_time (upper)", "cpso_no_extra_time", "central_200"),
)
METRIC = "mean_speed_mm_s"  # [amendment_2.interpretation] metric: the speed a trial reports
#: SA's current state as its trials reported it (with trial_spread the measured, not the tabulated,
#: speed of the accepted trial), so PSO / SA compares like with like
SA_CURRENT = "mean_current_measured_mm_s"
LAST = 49


def _per_seed(table, label, iteration, metric=METRIC) -> pd.Series:
    sel = table[(table["label"] == label) & (table["iteration"] == iteration)]
    return sel.set_index("seed")[metric].sort_index()


def central_table(table: pd.DataFrame, n: int) -> pd.DataFrame:
    """Per seed of a central part: each arm's swarm-mean speed at iteration 49 (measured and tabulated
    mean) and its settling iteration (own curve, 5 % band of iteration 49)."""
    out = {}
    missing = [arm_label(a, n) for a in CENTRAL_ARMS if arm_label(a, n) not in set(table["label"])]
    if missing:
        raise ValueError(f"central_table(n={n}): arms {missing} are not in the table (labels present: "
                         f"{sorted(set(table['label']))})")
    for arm in CENTRAL_ARMS:
        lab = arm_label(arm, n)
        out[f"{arm}_mm_s"] = _per_seed(table, lab, LAST)
        out[f"{arm}_true_mm_s"] = _per_seed(table, lab, LAST, "mean_true_speed_mm_s")
        cur = seed_curves(table, lab, METRIC)
        out[f"{arm}_settling"] = pd.Series({s: settling_iteration(cur[s].to_numpy(), LAST) for s in cur.columns})
    return pd.DataFrame(out).rename_axis("seed").reset_index()


def instrument_missing(parts: dict) -> dict[int, list[str]]:
    """Per swarm size, the parts its instrument check still needs (the simulator part and the central
    one); empty lists for the sizes that can be checked."""
    return {n: [p for p in (f"simulated_{n}", f"central_{n}") if p not in parts] for n in (200, 50)}


def instrument_check(parts: dict) -> pd.DataFrame:
    """[amendment_2.simulated] rule: per swarm size, the simulator's mean paired difference CPSO - PSO
    (iteration 49) against the tabulated one of the registered swarms; they agree when the 95 % Welch CI
    of the difference of the two means contains 0. Sizes whose parts are missing are left out."""
    rows = []
    for n, missing in instrument_missing(parts).items():
        sim_name, tab_name = f"simulated_{n}", f"central_{n}"
        if missing:
            continue
        sim = parts[sim_name]
        d_sim = (_per_seed(sim, arm_label("cpso", n, " simulator"), LAST)
                 - _per_seed(sim, arm_label("pso", n, " simulator"), LAST)).dropna()
        c = central_table(parts[tab_name], n)
        d_tab = c["cpso_mm_s"] - c["pso_mm_s"]
        w = stats.ttest_ind(d_sim, d_tab, equal_var=False)
        ci = w.confidence_interval(0.95)
        rows.append(dict(n_robots=n, simulated_mm_s=float(d_sim.mean()), simulated_swarms=len(d_sim),
                         tabulated_mm_s=float(d_tab.mean()), tabulated_swarms=len(d_tab),
                         difference_mm_s=float(d_sim.mean() - d_tab.mean()), ci_lo=float(ci.low), ci_hi=float(ci.high),
                         agree=bool(ci.low <= 0 <= ci.high)))
    return pd.DataFrame(rows)


def robustness_table(parts: dict, claims: dict | None = None) -> pd.DataFrame:
    """[amendment_2.robustness]: per knob variant whose part exists, CPSO - PSO at iteration 49 (50 robots)
    with its 95 % CI and the central rule's verdict on the raw one-sided p (no Holm family: sensitivity)."""
    from .atlas import POOL_V2_KNOBS
    from .claims import amendment2_verdict

    claims = claims or load_claims()
    margin = float(claims["amendment_2"]["equivalence_margin_mm_s"])
    rows = []
    for pool, knobs in POOL_V2_KNOBS.items():
        t = parts.get(f"robust_{pool}")
        if t is None:
            continue
        d = _per_seed(t, arm_label("cpso", 50), LAST) - _per_seed(t, arm_label("pso", 50), LAST)
        r = paired_difference(d.dropna().to_numpy(), margin=margin)
        v0, sigma = (knobs, None) if isinstance(knobs, str) else knobs
        rows.append(dict(pool=pool, drive_voltage_v=v0, root_height_sigma_mm=None if sigma is None else 1e3 * sigma,
                         swarms=r.n, estimate=r.mean, ci_lo=r.ci_lo, ci_hi=r.ci_hi, p_raw=r.p_greater,
                         verdict=amendment2_verdict(r, r.p_greater, margin=margin)))
    return pd.DataFrame(rows)


def _spearman_perm(x, y, alternative, rng):
    res = stats.permutation_test((np.asarray(x), np.asarray(y)), lambda a, b: stats.spearmanr(a, b).statistic,
                                 permutation_type="pairings", n_resamples=N_PERMUTATIONS, alternative=alternative,
                                 rng=rng)
    return float(res.statistic), float(res.pvalue)


def _spearman_within_seeds(sdf, label, value, rng):
    """Spearman(label, value) over the rows of ``sdf`` and its one-sided p (rho this low or lower) from
    permuting the labels among the rows of each seed (:data:`N_PERMUTATIONS`)."""
    rho = float(stats.spearmanr(sdf[label], sdf[value]).statistic)
    groups = list(sdf.groupby("seed").indices.values())
    lab, val = sdf[label].to_numpy(), sdf[value].to_numpy()
    count = 0
    for _ in range(N_PERMUTATIONS):
        perm = lab.copy()
        for pos in groups:
            perm[pos] = rng.permutation(lab[pos])
        count += stats.spearmanr(perm, val).statistic <= rho
    return rho, (count + 1) / (N_PERMUTATIONS + 1)


def _size_permutation(table, rng):
    """Spearman(n, settling) over the size sweep's PSO swarms, p from permuting size labels within seeds."""
    rows = []
    for n in SIZES:
        cur = seed_curves(table, arm_label("pso", n))
        rows += [(n, s, settling_iteration(cur[s].to_numpy()), float(cur[s].iloc[-1])) for s in cur.columns]
    sdf = pd.DataFrame(rows, columns=["n", "seed", "settling", "final"]).sort_values(["seed", "n"], ignore_index=True)
    rho, p = _spearman_within_seeds(sdf, "n", "settling", rng)
    f50, f200 = sdf[sdf.n == 50]["final"].mean(), sdf[sdf.n == 200]["final"].mean()
    return rho, p, float(abs(f50 - f200) / abs(f200)), sdf


def diversity_table(table: pd.DataFrame) -> pd.DataFrame:
    """Per swarm of the diversity part: seed, group, diversity and frac_oracle at iteration 49."""
    rows = []
    for d in DIVERSITY_POOLS:
        score = _per_seed(table, arm_label("pso", f"d{d:g}"), LAST, "frac_oracle")
        rows += [(int(s), diversity_block(int(s))[0], d, float(v)) for s, v in score.items()]
    if not rows:
        raise ValueError(f"diversity_table: no PSO rows of levels {list(DIVERSITY_POOLS)} at iteration {LAST}; labels "
                         f"present: {sorted(set(table['label']))}")
    return pd.DataFrame(rows, columns=["seed", "group", "diversity", "frac_oracle"]).sort_values(
        ["seed", "diversity"], ignore_index=True)


def _bootstrap_median(x, rng):
    res = stats.bootstrap((np.asarray(x, float),), np.median, n_resamples=N_BOOTSTRAP, method="percentile", rng=rng)
    return float(res.confidence_interval.low), float(res.confidence_interval.high)


def family(parts: dict, *, rng: np.random.Generator, claims: dict | None = None) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(tests, verdicts): the 14 one-sided tests of the family with raw and Holm-adjusted p-values, and one
    row per claim of the amendment with its estimate, interval and verdict by its registered rule. A test
    whose part is absent enters Holm with p = 1 and its claim is "not judged". ``n_units`` (both tables):
    the independent units a test or verdict rests on: paired swarms for the swarm tests (for
    more_robots_fewer_iterations, the swarms of all five sizes), robots for the 400-robot fresh-trial
    claims; empty in the verdicts where a claim pools tests of different sizes or is not judged."""
    check_generator(rng)
    # every randomised test draws from its own child stream (in the order of FAMILY_TESTS, then the
    # verdicts' bootstrap), so whether one part exists never moves another test's p-value or interval
    streams = dict(zip([t for t, _, _ in FAMILY_TESTS] + ["pso_faster_than_sa"], rng.spawn(len(FAMILY_TESTS) + 1)))
    claims = claims or load_claims()
    a2 = claims["amendment_2"]
    margin = float(a2["equivalence_margin_mm_s"])
    alpha = float(claims.get("meta", {}).get("alpha", 0.05))
    sp = specs(claims)
    tests, extra = [], {}

    def add(test, claim, part, est=math.nan, lo=math.nan, hi=math.nan, p=math.nan, n=0, text=""):
        tests.append(dict(test=test, claim=claim, part=part, estimate=est, ci_lo=lo, ci_hi=hi, p_raw=p,
                          n_units=n, judged=part is not None and part in parts, ours=text))

    central = {n: central_table(parts[f"central_{n}"], n) for n in (200, 50) if f"central_{n}" in parts}
    for test, claim, part in FAMILY_TESTS:
        if part is None or part not in parts:
            add(test, claim, None if part is None else part, p=1.0, text="not judged: its data do not exist yet")
            tests[-1]["judged"] = False
            continue
        if claim in ("cpso_gain_fig10", "cpso_sensing_helps"):
            n = int(test.rsplit("@", 1)[1])
            c = central[n]
            ctrl = "pso" if claim == "cpso_gain_fig10" else test.split(" - ")[1].split("@")[0]
            r = paired_difference(c["cpso_mm_s"] - c[f"{ctrl}_mm_s"], margin=margin)
            extra[test] = r
            add(test, claim, part, r.mean, r.ci_lo, r.ci_hi, r.p_greater, r.n,
                f"CPSO - {ctrl} {r.mean:+.3f} [{r.ci_lo:+.3f}, {r.ci_hi:+.3f}] mm/s over {r.n} swarms")
        elif claim == "cpso_no_extra_time":
            c = central[200]
            dset = (c["cpso_settling"] - c["pso_settling"]).to_numpy(float)
            r = paired_difference(dset, margin=2.0)
            p_up = float(stats.ttest_1samp(dset, 2.0, alternative="less").pvalue)
            p_lo = float(stats.ttest_1samp(dset, -2.0, alternative="greater").pvalue)
            p_over = float(stats.ttest_1samp(dset, 2.0, alternative="greater").pvalue)
            extra[test] = (r, p_lo, p_over)
            add(test, claim, part, r.mean, r.ci_lo, r.ci_hi, p_up, r.n,
                f"settling CPSO - PSO {r.mean:+.2f} [{r.ci_lo:+.2f}, {r.ci_hi:+.2f}] iterations "
                f"(medians {np.median(c['cpso_settling']):g} vs {np.median(c['pso_settling']):g})")
        elif claim == "pso_vs_sa":
            t = parts[part]
            ratio = (_per_seed(t, "pso", 19) / _per_seed(t, "sa", 99, SA_CURRENT)).dropna()
            m, lo, hi = t_interval(ratio)
            p = float(stats.ttest_1samp(ratio, 1.0, alternative="less").pvalue)
            add(test, claim, part, m, lo, hi, p, len(ratio), f"PSO / SA {m:.3f} [{lo:.3f}, {hi:.3f}]")
        elif claim == "population_slight_gain":
            t = parts[part]
            t = t[t["seed"].between(200, 209)]
            li = int(t.loc[t["label"] == "population", "iteration"].max())
            rel = _per_seed(t, "population", li) / _per_seed(t, "population", 0) - 1  # measured: [interpretation]
            m, lo, hi = t_interval(rel)
            p = float(stats.ttest_1samp(rel, 0.0, alternative="greater").pvalue)
            add(test, claim, part, m, lo, hi, p, len(rel), f"relative change {100 * m:+.1f} % [{100 * lo:+.1f}, {100 * hi:+.1f}]")
        elif claim == "individual_below_coordinated":
            t = parts[part]
            r = paired_difference(_per_seed(t, "pso", 19) - _per_seed(t, "individual", 19))
            add(test, claim, part, r.mean, r.ci_lo, r.ci_hi, r.p_greater, r.n,
                f"PSO - Individual {r.mean:+.3f} [{r.ci_lo:+.3f}, {r.ci_hi:+.3f}] mm/s over {r.n} swarms")
        elif claim == "more_robots_fewer_iterations":
            rho, p, close, sdf = _size_permutation(parts[part], streams[test])
            extra[test] = close
            add(test, claim, part, rho, math.nan, math.nan, p, len(sdf),
                f"Spearman(n, settling) {rho:+.3f} (permutation p {p:.3g}); final 50 vs 200 differ by {100 * close:.1f} %")
        elif claim == "diversity_hurts_pso":
            ddf = diversity_table(parts[part])
            rho, p = _spearman_within_seeds(ddf, "diversity", "frac_oracle", streams[test])
            means = ddf.groupby("diversity")["frac_oracle"].mean()
            add(test, claim, part, rho, math.nan, math.nan, p, len(ddf),
                f"Spearman(diversity, deployed / oracle) {rho:+.3f} (within-seed permutation p {p:.3g}) over "
                f"{len(ddf)} swarms; means " + ", ".join(f"d{d:g} {m:.3f}" for d, m in means.items()))
        elif claim in ("variability_falls_with_speed", "feature_tracks_speed"):
            t = parts[part]
            col, alt = ("variability_m", "less") if claim == "variability_falls_with_speed" else ("feature_m", "greater")
            rho, p = _spearman_perm(t["speed_mm_s"], t[col], alt, streams[test])
            _, p2 = _spearman_perm(t["speed_mm_s"], t[col], "two-sided", streams[test])
            extra[test] = p2
            add(test, claim, part, rho, math.nan, math.nan, p, len(t),
                f"Spearman(speed, {col[:-2]}) {rho:+.3f} (one-sided permutation p {p:.3g}, two-sided {p2:.3g})")
    tab = pd.DataFrame(tests)
    # an undefined p-value (constant differences) counts as no evidence: p = 1, so the family stays 14
    tab["p_raw"] = tab["p_raw"].fillna(1.0)
    tab["p_holm"] = holm(tab["p_raw"].to_numpy())
    return tab, _verdicts(tab, extra, parts, sp, margin, alpha, streams["pso_faster_than_sa"])


def _verdicts(tab, extra, parts, sp, margin, alpha, rng):
    from .claims import amendment2_verdict

    rows = []
    row = {r.test: r for r in tab.itertuples()}

    def put(claim, size, verdict, text, est=math.nan, lo=math.nan, hi=math.nan, p_holm=math.nan, n_units=None):
        # n_units: the independent units (swarms, robots) the verdict rests on; None where a claim pools
        # tests of different sizes (cpso_sensing_helps) or has not been judged
        rows.append(dict(claim=claim, size=size, verdict=verdict, ours=text, estimate=est, ci_lo=lo, ci_hi=hi,
                         p_holm=p_holm, n_units=n_units))

    def units(r):
        return int(r.n_units) if r.judged else None

    for n in (200, 50):
        r = row[f"cpso_gain_fig10@{n}"]
        v = amendment2_verdict(extra[r.test], r.p_holm, margin=margin, alpha=alpha) if r.judged else "not judged"
        put("cpso_gain_fig10", n, v, r.ours, r.estimate, r.ci_lo, r.ci_hi, r.p_holm, units(r))
    ctrl = [row[t] for t, c, _ in FAMILY_TESTS if c == "cpso_sensing_helps"]
    if all(r.judged for r in ctrl):  # [decisions.cpso_sensing_helps] per row, all_rows for the claim
        rule = sp["cpso_sensing_helps"].rule
        each = [rule.verdict(r.estimate, r.ci_lo, r.ci_hi, r.p_holm) for r in ctrl]
        v = "reproduced" if all(e == "reproduced" for e in each) else "not reproduced"
        put("cpso_sensing_helps", "200, 50", v, "; ".join(f"{r.test}: {e}, {r.ours}" for r, e in zip(ctrl, each)))
    else:
        put("cpso_sensing_helps", "200, 50", "not judged", "a central part is missing")
    for claim in ("pso_vs_sa", "population_slight_gain"):
        r = row[claim]
        v = sp[claim].rule.verdict(r.estimate, r.ci_lo, r.ci_hi, r.p_holm) if r.judged else "not judged"
        put(claim, 50, v, r.ours, r.estimate, r.ci_lo, r.ci_hi, r.p_holm, units(r))
    r = row["more_robots_fewer_iterations"]
    v = (sp["more_robots_fewer_iterations"].rule.verdict(r.estimate, p_holm=r.p_holm, close=extra[r.test])
         if r.judged else "not judged")
    put("more_robots_fewer_iterations", "10-200", v, r.ours, r.estimate, p_holm=r.p_holm, n_units=units(r))
    r = row["diversity_hurts_pso"]
    if r.judged:
        put("diversity_hurts_pso", 50, sp["diversity_hurts_pso"].rule.verdict(r.estimate, p_holm=r.p_holm), r.ours,
            r.estimate, p_holm=r.p_holm, n_units=units(r))
    else:
        put("diversity_hurts_pso", 50, "not judged", "the diversity part has not run (it reads the atlas-v2 pools "
            "d0.0, one robot, d0.5 and d2.0, 400 robots each, and d1.0, 1600: python -m hexlib.atlas_build status-v2)")
    r = row["individual_below_coordinated"]
    v = ("reproduced" if r.p_holm < alpha else "contradicted" if r.ci_hi < 0 else "not shown") if r.judged else "not judged"
    put("individual_below_coordinated", 50, v, r.ours, r.estimate, r.ci_lo, r.ci_hi, r.p_holm, units(r))
    for claim, sign in (("variability_falls_with_speed", 1), ("feature_tracks_speed", -1)):
        r = row[claim]
        v = ("reproduced" if r.p_holm < alpha else "contradicted" if sign * r.estimate > 0 and extra[r.test] < alpha
             else "not shown") if r.judged else "not judged"
        put(claim, FRESH["n_robots"], v, r.ours, r.estimate, p_holm=r.p_holm, n_units=units(r))
    r = row["cpso_no_extra_time (upper)"]
    if r.judged:
        d, p_lo, p_over = extra[r.test]
        v = "reproduced" if r.p_holm < alpha and p_lo < alpha else "contradicted" if p_over < alpha else "not shown"
        put("cpso_no_extra_time", 200, v, r.ours + f" (TOST +-2: lower p {p_lo:.3g}, upper p {r.p_raw:.3g}; "
            f"p of > 2: {p_over:.3g})", r.estimate, r.ci_lo, r.ci_hi, r.p_holm, units(r))
    else:
        put("cpso_no_extra_time", 200, "not judged", "central_200 is missing")
    if "sa_pso" in parts:
        t = parts["sa_pso"]
        sa, pso = seed_curves(t, "sa", SA_CURRENT), seed_curves(t, "pso")
        ratio = np.array([(settling_iteration(sa[s].to_numpy(), 99) + 1) / (settling_iteration(pso[s].to_numpy(), 19) + 1)
                          for s in sa.columns])
        lo, hi = _bootstrap_median(ratio, rng)
        med = float(np.median(ratio))
        v = "reproduced" if med >= 2 and lo > 1 else "contradicted" if hi < 1 else "not shown"
        put("pso_faster_than_sa", 50, v, f"median ratio of settling trials SA / PSO {med:.2f} [{lo:.2f}, {hi:.2f}] "
            f"over {ratio.size} swarms", med, lo, hi, n_units=int(ratio.size))
    else:
        put("pso_faster_than_sa", 50, "not judged", "sa_pso is missing")
    out = pd.DataFrame(rows)
    out["n_units"] = out["n_units"].astype("Int64")
    return out


# ------------------------------------------------------------------------------------------------ CLI
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hexlib.powered", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("status", help="the state of every chunk of every part")
    r = sub.add_parser("run", help="run the missing chunks of parts (resumable; in the order given)")
    r.add_argument("--part", action="append", choices=list(PARTS), required=True)
    r.add_argument("--n-jobs", type=int, default=1)
    r.add_argument("--max-chunks", type=int, default=None)
    j = sub.add_parser("judge", help="print the family and the verdicts of the parts that exist")
    j.add_argument("--seed", type=int, default=2026)
    args = ap.parse_args(argv)
    if args.cmd == "status":
        for name, p in PARTS.items():
            st = part_status(name)
            # a stem is "<part>.<first>-<last>", and part names hold dots (robust_V110-s0.05)
            print(f"{name}: " + ", ".join(f"{s[len(name) + 1:]} {v}" for s, v in st.items()) + f"  ({p.what})")
        return 0
    if args.cmd == "run":
        for name in args.part:
            for path in run_part(name, n_jobs=args.n_jobs, max_chunks=args.max_chunks):
                print(f"wrote {path}", flush=True)
        return 0
    tab, verdicts = family(load_parts(), rng=np.random.default_rng(args.seed))
    with pd.option_context("display.width", 200, "display.max_colwidth", 120):
        print(tab[["test", "estimate", "p_raw", "p_holm", "judged"]].to_string(index=False))
        print(verdicts[["claim", "size", "verdict", "ours"]].to_string(index=False))
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
