"""Studies beyond the paper (notebooks 07+): one sweep cell per (configuration, seed) and the statistics.

A cell (:func:`study_cell`) draws a swarm of tabulated robots from an atlas pool
(:mod:`hexlib.atlas`), runs one optimiser for ``n_iter`` trials per robot from random initial
positions and returns one row per iteration with:

* ``mean_speed_mm_s`` - mean *measured* speed of the current trials (what the paper plots; it includes
  the observation noise);
* ``mean_true_speed_mm_s`` - the same trials without noise;
* ``mean_deployed_mm_s`` - mean true speed at each robot's personal best so far, i.e. what the swarm
  would walk at if the search stopped now (the number that matters to a user);
* ``frac_oracle`` - ``sum(deployed) / sum(oracle)`` over the swarm, the oracle being each robot's
  best tabulated speed; ``mean_regret_mm_s`` - mean of ``oracle - deployed``;
* ``frac_slow``, ``frac_fast`` - fractions of the current (true) trials below 2 and above 5 mm/s;
* SA only: ``mean_current_speed_mm_s`` (true speed of the chains' current states) and
  ``frac_accepted`` (fraction of robots that accepted their proposal at this step; 1 at iteration 0,
  whose start is the chains' first state);
* ``mean_norm_score`` - mean over robots of ``(deployed - worst) / (oracle - worst)``, ``worst``
  being the robot's lowest tabulated speed: 0 = the worst setting, 1 = the best. Unlike
  ``frac_oracle`` it stays meaningful when some robots only have negative speeds (robots that slide
  down a slope at large diversity, notebook 08).

Every algorithm gets the same budget: ``n_iter`` trials per robot, iteration 0 being the shared
initial trial. The random stream of a cell is split by :func:`hexlib.cells.run_cell` (swarm, start,
run) in that order for every configuration, so for a given seed all configurations that use the same pool and
swarm size optimise *the same robots from the same start* (paired comparisons).

Configurations are flat dicts built by :func:`study_config` (so every sweep table has the same
columns); statistics over seeds are in :mod:`hexlib.comparisons` (bands, final summaries, paired differences).
"""

from __future__ import annotations

import math

import numpy as np
import pandas as pd

from ._validation import check_choice, check_generator, check_int, check_real
from .atlas import CHANNEL_NAMES, AtlasObjective, load_atlas
from .cells import ALGORITHMS, OPTIMIZERS, cell_streams, make_optimizer, run_cell
from .landscape import FAST_MM_S, SLOW_MM_S
from .sensing import chosen_feature

__all__ = ["ALGORITHMS", "SENSING", "study_config", "study_cell", "simulator_cell", "study_optimizer", "PAPER_FEATURE",
           "run_study", "STUDY_VERSION", "initial_grouping_quality", "run_detail", "PAPER_SENSOR"]

#: the project's sensing feature (:func:`hexlib.sensing.chosen_feature`) as the simulator measures it,
#: and its atlas channel name
PAPER_SENSOR = chosen_feature()
PAPER_FEATURE = PAPER_SENSOR.channel_name
_FOOT_CHANNELS = tuple(c for c in CHANNEL_NAMES if c not in ("contact_fraction", "mean_height_m"))

#: sensing variant -> (feature given to the objective, w_ss); "none" means plain PSO (no clustering)
SENSING = {
    "speed": (PAPER_FEATURE, 0.0),                 # clustering on measured speed only
    "feature": (PAPER_FEATURE, 1.0),               # the paper: speed + one foot-height feature
    "legs6": (tuple(c for c in CHANNEL_NAMES if c.endswith("_340") and c.startswith("z_")), 1.0),
    "foot_all": (_FOOT_CHANNELS, 1.0),             # 15 foot channels: heights, velocities, scatter
    "hidden": ("hidden", 1.0),                     # true fabrication/terrain parameters (upper bound)
    "landscape": ("landscape", 1.0),               # each robot's whole tabulated landscape (upper bound)
}

_DEFAULTS = dict(
    label=None, algorithm="pso", pool="d1.0", n_robots=50, n_iter=50, sensing="feature", noise_mm_s=0.0,
    w_swarm=0.4, w_self=0.2, w_inertia=0.1, w_group=0.8, max_group=10, recluster_every=None,
    grouping="cluster", cluster_method="tree_split", normalize="minmax", pack=True, rand="per_dimension",
    proposal="local",
)


#: keys a configuration holds only when they differ from these defaults, so the tables and cache keys
#: of every study run before they existed stay what they were: ``atlas`` "v2" reads the pool's atlas-v2
#: (:func:`hexlib.atlas.load_atlas_v2`), ``trial_spread`` replays each node's single-trial spread
#: (:class:`hexlib.atlas.AtlasObjective`; atlas-v2 only)
#: ``draw_block`` [total, start]: the swarm is the ``n_robots`` robots at positions start.. of one draw
#: of ``total`` pool robots without replacement (the seed fixes the draw), so swarms of one seed with
#: disjoint blocks share no robot (the size sweep of amendment 2); [total, start, draw_seed]: the draw
#: is made by ``default_rng(draw_seed)`` instead, so swarms of *different* seeds (own starts and
#: streams) can be disjoint blocks of one draw (the diversity swarms of amendment 2). A pool of one
#: robot (diversity 0) gives ``total`` copies of it, as :meth:`hexlib.atlas.Atlas.draw_swarm` does.
_OPTIONAL = dict(atlas="v1", trial_spread=False, draw_block=None)


def study_config(**kw) -> dict:
    """A complete, validated study configuration (defaults: Table I weights, 50 robots x 50 trials)."""
    unknown = set(kw) - set(_DEFAULTS) - set(_OPTIONAL)
    if unknown:
        raise ValueError(f"unknown configuration keys {sorted(unknown)}; valid keys are {sorted({**_DEFAULTS, **_OPTIONAL})}")
    for key, default in _OPTIONAL.items():
        if key in kw and kw[key] == default and type(kw[key]) is type(default):
            del kw[key]
    check_choice(kw.get("atlas", "v1"), "atlas", ("v1", "v2"))
    if not isinstance(kw.get("trial_spread", False), bool):
        raise ValueError(f"trial_spread must be True or False, got {kw['trial_spread']!r}")
    if kw.get("trial_spread") and kw.get("atlas") != "v2":
        raise ValueError("trial_spread=True needs atlas='v2' (the atlas-v1 pools store no per-node SE)")
    if "draw_block" in kw:
        block = kw["draw_block"]
        if (not isinstance(block, (list, tuple)) or len(block) not in (2, 3)
                or not all(isinstance(v, int) and not isinstance(v, bool) for v in block)):
            raise ValueError(f"draw_block must be [total, start] or [total, start, draw_seed] (integers), got {block!r}")
        total, start = block[:2]
        n = kw.get("n_robots", _DEFAULTS["n_robots"])
        if not (isinstance(n, int) and 0 <= start and start + n <= total):
            raise ValueError(f"draw_block={list(block)!r} with n_robots={n!r}: needs 0 <= start and start + n_robots "
                             f"<= total")
        if len(block) == 3 and block[2] < 0:
            raise ValueError(f"draw_block={list(block)!r}: draw_seed must be >= 0, got {block[2]}")
        kw["draw_block"] = [int(v) for v in block]
    c = dict(_DEFAULTS, **kw)
    check_choice(c["algorithm"], "algorithm", ALGORITHMS)
    check_choice(c["sensing"], "sensing", tuple(SENSING))
    check_int(c["n_robots"], "n_robots", low=1)
    check_int(c["n_iter"], "n_iter", low=1)
    check_real(c["noise_mm_s"], "noise_mm_s", low=0.0)
    # the optimisers' parameters are validated by their own constructors, every one the table carries
    for cls in OPTIMIZERS.values():
        own = {k: c[k] for k in cls._param_names() if k in c}
        if own:
            cls(**own)
    if c["label"] is None:
        c["label"] = c["algorithm"] if c["algorithm"] != "cpso" else f"cpso[{c['sensing']}]"
    return c


def study_optimizer(config: dict):
    """The optimiser a study configuration names (:func:`hexlib.cells.make_optimizer`); CPSO's
    sensing weight ``w_ss`` follows the configuration's sensing variant."""
    extra = {"w_ss": SENSING[config["sensing"]][1]} if config["algorithm"] == "cpso" else {}
    return make_optimizer(config["algorithm"], config, **extra)


def study_cell(config: dict, rng: np.random.Generator) -> pd.DataFrame:
    """One optimiser run on one swarm drawn from the atlas (see module docstring for the columns)."""
    return _scored_run(config, rng, simulator=False)


def simulator_cell(config: dict, rng: np.random.Generator) -> pd.DataFrame:
    """:func:`study_cell` with the *simulator* in the loop instead of the tabulated robots.

    Same swarm (the pool robots regenerated from their seed), same initial trial and the same
    random stream split, but every trial is a full :func:`hexlib.walking_speed` simulation (~30 ms
    per trial here), so a study can be re-checked on the model itself. Scores use the atlas's
    oracle and worst node; an off-grid trial can beat the grid's best, so ``frac_oracle`` and
    ``mean_norm_score`` may exceed 1. Only ``noise_mm_s = 0`` and, for CPSO, sensing ``"feature"``
    or ``"speed"`` are supported.
    """
    return _scored_run(config, rng, simulator=True)


def study_atlas(config: dict):
    """The atlas a (complete) study configuration reads: its pool's atlas-v1 or, with atlas "v2", atlas-v2."""
    if config.get("atlas", "v1") == "v2":
        from .atlas import load_atlas_v2

        return load_atlas_v2(config["pool"])
    return load_atlas(config["pool"])


def run_detail(config: dict, rng: np.random.Generator, simulator: bool = False):
    """The optimiser run behind :func:`study_cell` (or :func:`simulator_cell`): returns
    ``(result, atlas, robots, objective)`` so per-robot details (acceptances, groups) can be read from
    exactly the swarm, start and random stream of the cell with the same ``rng``."""
    check_generator(rng)
    config = study_config(**config)
    atlas = study_atlas(config)
    cpso = config["algorithm"] == "cpso"
    if simulator:
        from .atlas import pool_robots, v2_pool_robots
        from .optimize import RobotSwarmObjective
        if config["noise_mm_s"] != 0:
            raise ValueError("simulator_cell supports noise_mm_s = 0 only (scores need the true speed)")
        if cpso and config["sensing"] not in ("feature", "speed"):
            raise ValueError(f"simulator_cell: sensing={config['sensing']!r} is atlas-only; use 'feature' or 'speed'")
        pool = v2_pool_robots(config["pool"]) if config.get("atlas") == "v2" else pool_robots(config["pool"])

    def make_swarm(swarm_rng):
        if config.get("draw_block") is not None:
            block = config["draw_block"]
            total, start = block[:2]
            if total > atlas.valid_robots.size > 1:
                raise ValueError(f"draw_block={block!r}: a draw of {total} robots exceeds the "
                                 f"{atlas.valid_robots.size} valid robots of pool {config['pool']!r}")
            draw_rng = swarm_rng if len(block) == 2 else np.random.default_rng(block[2])
            robots = np.sort(atlas.draw_swarm(total, draw_rng, order="drawn")[start:start + config["n_robots"]])
        else:
            robots = atlas.draw_swarm(config["n_robots"], swarm_rng)
        if simulator:
            return robots, RobotSwarmObjective([pool[i] for i in robots], feature=PAPER_SENSOR if cpso else None)
        feature = SENSING[config["sensing"]][0] if cpso else None
        return robots, AtlasObjective(atlas, robots, feature=feature, noise_mm_s=config["noise_mm_s"],
                                      trial_spread=config.get("trial_spread", False))

    cell = run_cell(make_swarm, study_optimizer(config), config["n_iter"], rng)
    return cell.result, atlas, cell.robots, cell.objective


def _scored_run(config, rng, simulator):
    config = study_config(**config)
    res, atlas, robots, objective = run_detail(config, rng, simulator)
    h = res.history
    n = objective.n_robots
    oracle = atlas.oracle_speed_mm_s(robots)
    worst = atlas.worst_speed_mm_s(robots)
    span = oracle - worst
    flat = span <= 0  # a landscape without any difference: every setting is the best one
    rows = []
    for k, g in h.groupby("iteration", sort=True):
        g = g.sort_values("robot")
        if simulator:  # noise-free: the measured speed is the true speed
            true_now = g["speed_mm_s"].to_numpy()
            deployed = g["best_speed_mm_s"].to_numpy()
        else:
            true_now = objective.true_speed(g["frequency_hz"].to_numpy(), g["duty_cycle"].to_numpy())
            deployed = objective.true_speed(g["best_frequency_hz"].to_numpy(), g["best_duty_cycle"].to_numpy())
        row = {
            "iteration": int(k), "trials_per_robot": int(k) + 1,
            "mean_speed_mm_s": float(g["speed_mm_s"].mean()),
            "mean_true_speed_mm_s": float(true_now.mean()),
            "mean_deployed_mm_s": float(deployed.mean()),
            "frac_oracle": float(deployed.sum() / oracle.sum()),
            "mean_regret_mm_s": float((oracle - deployed).mean()),
            "mean_norm_score": float(np.where(flat, 1.0, (deployed - worst) / np.where(flat, 1.0, span)).mean()),
            "mean_oracle_mm_s": float(oracle.mean()),
            "frac_slow": float(np.mean(true_now < SLOW_MM_S)), "frac_fast": float(np.mean(true_now > FAST_MM_S)),
        }
        if "current_speed_mm_s" in g:  # SA: the chain's state after the decision, and the decisions
            current = g["current_speed_mm_s"].to_numpy() if simulator else objective.true_speed(
                g["current_frequency_hz"].to_numpy(), g["current_duty_cycle"].to_numpy())
            row["mean_current_speed_mm_s"] = float(current.mean())
            if config.get("atlas") == "v2":  # the state's speed as its trial reported it (replayed spread)
                row["mean_current_measured_mm_s"] = float(g["current_speed_mm_s"].mean())
            row["frac_accepted"] = float(g["accepted"].astype(float).mean())  # iteration 0: 1 (the start)
        rows.append(row)
    out = pd.DataFrame(rows)
    if res.groups_ is not None:
        out["n_groups"] = int(np.unique(res.groups_).size)
    else:
        out["n_groups"] = 1 if config["algorithm"] == "pso" else n
    return out


# ============================================================================ drivers for the notebooks
#: bump when study_cell's numbers would change (invalidates sweep caches)
STUDY_VERSION = "study-v3"


def run_study(configs, seeds, *, n_jobs=1, cache_dir=None, progress="auto", base_seed=None) -> pd.DataFrame:
    """:func:`hexlib.sweep.run_sweep` of :func:`study_cell` over ``configs`` (dicts for
    :func:`study_config`) and ``seeds``; parallel with joblib, cached/resumable with ``cache_dir``,
    on a Dask cluster with ``backend="dask"`` through ``run_sweep`` directly."""
    from .sweep import DEFAULT_BASE_SEED, run_sweep

    configs = [study_config(**c) for c in configs]
    labels = [c["label"] for c in configs]
    keys = [json_key(c) for c in configs]
    if len(set(keys)) != len(keys):
        raise ValueError("configs contain duplicates")
    if len(set(labels)) != len(labels):
        raise ValueError(f"config labels must be unique (they name the rows); got {labels}")
    return run_sweep(study_cell, configs, list(seeds), n_jobs=n_jobs, cache_dir=cache_dir, progress=progress,
                     base_seed=DEFAULT_BASE_SEED if base_seed is None else base_seed,
                     version=study_version(configs), cell_id="hexlib.studies:study_cell")


def study_version(configs) -> str:
    """Sweep-cache version of a study: :data:`STUDY_VERSION`, the content digest of every atlas the
    configs read and the sensing feature, so a rebuilt atlas or another feature never serves cells
    computed before."""
    from .atlas import content_digest

    pools = sorted({(c["pool"], c.get("atlas", "v1")) for c in configs})
    atlases = ",".join(f"{p}{'' if v == 'v1' else ':' + v}={content_digest(study_atlas({'pool': p, 'atlas': v}))[:16]}"
                       for p, v in pools)
    return f"{STUDY_VERSION}|{atlases}|{PAPER_FEATURE}"


def json_key(config: dict) -> str:
    import json

    return json.dumps(config, sort_keys=True, default=str)


def initial_grouping_quality(config: dict, seed: int, base_seed: int | None = None) -> dict:
    """How alike are the robots CPSO puts together at iteration 0?

    Runs iteration 0 of ``study_cell(config, seed)`` (the same cell, :func:`run_detail` with one
    iteration: the same swarm, start, measurement and clustering) and returns the mean Pearson
    correlation of the tabulated landscapes over pairs of robots in the same group (``within``), over
    all pairs (``overall``) and the number of groups.
    """
    from .sweep import DEFAULT_BASE_SEED, cell_rng

    config = study_config(**config)
    if config["algorithm"] != "cpso":
        raise ValueError("initial_grouping_quality needs algorithm='cpso'")
    rng = cell_rng(DEFAULT_BASE_SEED if base_seed is None else base_seed, int(seed))
    res, atlas, robots, _ = run_detail(dict(config, n_iter=1), rng)
    labels = res.groups_
    land = atlas.speed_mm_s[robots].reshape(robots.size, -1)
    corr = np.corrcoef(land)
    iu = np.triu_indices(robots.size, 1)
    same = labels[iu[0]] == labels[iu[1]]
    return {"within": float(corr[iu][same].mean()) if same.any() else math.nan,
            "overall": float(corr[iu].mean()), "n_groups": int(np.unique(labels).size)}


def swarm_overlap(pool: str, n_robots: int, seeds) -> dict:
    """How much the swarms of a study share robots: for every pair of seeds, the fraction of a swarm's
    robots that are also in the other swarm (drawn exactly as :func:`study_cell` draws them).

    Returns the mean and the maximum over the pairs, and the value expected for independent draws
    (``n_robots / valid pool size``).
    """
    atlas = load_atlas(pool)
    sets = []
    for seed in seeds:
        from .sweep import DEFAULT_BASE_SEED, cell_rng

        swarm_rng = cell_streams(cell_rng(DEFAULT_BASE_SEED, int(seed))).swarm
        sets.append(set(atlas.draw_swarm(int(n_robots), swarm_rng).tolist()))
    pairs = [len(a & b) / n_robots for i, a in enumerate(sets) for b in sets[i + 1:]]
    return {"pool": pool, "pool_valid": int(atlas.valid.sum()), "n_robots": int(n_robots), "swarms": len(sets),
            "mean_overlap": float(np.mean(pairs)) if pairs else 0.0, "max_overlap": float(np.max(pairs)) if pairs else 0.0,
            "expected_random": float(n_robots / atlas.valid.sum())}
