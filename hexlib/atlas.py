"""Landscape atlas: every robot of a fixed pool simulated once on a (frequency x duty-cycle) grid.

Why it exists. The studies beyond the paper (notebooks 07+) run thousands of optimiser runs; at
~30 ms per simulated trial on this 2-core machine a single 200-robot x 50-iteration PSO run costs
five minutes, and the oracle ceiling needs each robot's whole landscape anyway. So each robot of a
*pool* is simulated once, with the full paper timeline (:class:`hexlib.model.sim.SimSettings`
defaults), at every node of :data:`ATLAS_FREQS_HZ` x :data:`ATLAS_DUTIES`; its speed and a set of
on-board sensing channels are stored, and the studies evaluate an :class:`AtlasObjective`, the
bilinear interpolation of those tables (a "tabulated robot").

What this changes, stated plainly:

* between nodes the tabulated robot is smoother than the simulated one (the grid is 25 Hz x 0.1;
  notebook 01 shows structure finer than that), and a trial has no cycle-to-cycle scatter beyond
  the explicit observation noise of the objective;
* the oracle is exact for the tabulated robot: the maximum of a bilinear surface is at a node;
* swarms of a study are drawn from a finite pool, so swarms of different seeds share robots.

Every node is an ordinary simulation: ``tests/test_atlas.py`` re-simulates random nodes and asserts
they match the stored values bit for bit, and ``python -m hexlib.atlas_build build`` regenerates the
files (resumable, through :func:`hexlib.sweep.run_sweep`; :mod:`hexlib.atlas_build`).

Pools (:data:`POOLS`): robots are ``sample_swarm(n, default_rng(seed), diversity)``, so robot ``k``
of a pool is fully defined by (seed, diversity, k).  A robot whose integration diverges at any node
is kept in the file but flagged ``valid = False`` and never drawn into a swarm.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._validation import check_generator, check_indices, check_int, check_real, param_array
from .data import data_dir, data_rule
from .optimize.objective import SwarmObjective
from .optimize.space import DEFAULT_BOUNDS
from .sensing import FootPhaseFeature, chosen_feature

__all__ = [
    "ATLAS_FREQS_HZ", "ATLAS_DUTIES", "POOLS", "CHANNELS", "Atlas", "AtlasObjective",
    "load_atlas", "save_atlas", "synthetic_atlas", "hidden_parameters", "atlas_path", "pool_robots",
    "AtlasError", "StaleAtlasError", "pool_digest", "check_atlas", "fidelity_check",
    "POOLS_V2", "load_atlas_v2", "v2_status", "v2_parts", "canonical", "restamp_atlas", "legacy_pool_digest",
]


class AtlasError(ValueError):
    """An atlas file that cannot be used (unreadable, foreign, inconsistent); names file and fix."""


class StaleAtlasError(AtlasError):
    """An atlas built from other inputs (robot parameters, model version, settings, grid, pool)."""

ATLAS_FREQS_HZ = np.arange(50.0, 1000.0 + 1e-9, 25.0)          # 39 nodes, Hz
ATLAS_DUTIES = np.round(np.arange(0.1, 0.9 + 1e-9, 0.1), 10)   # 9 nodes
ATLAS_VERSION = "atlas-v1"
#: where the pools live; ``HEXLIB_ATLAS_DIR`` overrides it (e.g. a shared file system on a cluster)
ATLAS_DIR = Path(os.environ.get("HEXLIB_ATLAS_DIR") or data_dir() / "atlas")

#: name -> (diversity, n_robots, seed).  d0.0 has one robot: with diversity 0 every robot is the
#: nominal robot on the nominal terrain, so one landscape describes the whole swarm.
POOLS = {
    "d1.0": (1.0, 400, 61001),
    "d2.0": (2.0, 80, 61002),
    "d0.5": (0.5, 80, 61003),
    "d0.0": (0.0, 1, 61000),
    "d1.0-uncal": (1.0, 160, 61001),
}
#: pools drawn from a named variant of hexlib/data/model_variants.toml instead of the default model
#: ("d1.0-uncal": the 160 robots the studies used before calibration, kept as a sensitivity row)
POOL_VARIANTS = {"d1.0-uncal": "uncalibrated-v1"}


@dataclass(frozen=True)
class Channel:
    """One stored sensing channel: a :class:`hexlib.sensing.FootPhaseFeature` or a scalar of SpeedDetails.

    Its name derives from what it is: the feature's ``channel_name`` (e.g. ``"z_L3_340"``) or the
    scalar's attribute name (e.g. ``"contact_fraction"``).
    """

    feature: FootPhaseFeature | None = None
    scalar: str | None = None    # attribute of SpeedDetails, e.g. "contact_fraction"

    def __post_init__(self):
        if (self.feature is None) == (self.scalar is None):
            raise ValueError("a Channel is either a feature or a scalar: give exactly one of feature=, scalar=")

    @property
    def name(self) -> str:
        return self.scalar if self.feature is None else self.feature.channel_name

    def __call__(self, details) -> np.ndarray:
        if self.scalar is not None:
            return np.asarray(getattr(details, self.scalar), dtype=float)
        return self.feature(details)

    def record(self) -> str:
        """What the atlas digest stores of this channel (the form the stored atlases were stamped with)."""
        f = self.feature or FootPhaseFeature(measure="z", leg=0, phase_deg=0.0)
        measure = None if self.feature is None else f.measure
        return (f"Channel(name={self.name!r}, measure={measure!r}, leg={f.leg!r}, phase_deg={f.phase_deg!r}, "
                f"stat={f.stat!r}, scalar={self.scalar!r})")


def _channels():
    z = FootPhaseFeature
    ch = [Channel(z("z", i, 340.0)) for i in range(6)]
    ch += [Channel(z("z", 2, float(p))) for p in (0, 90, 180, 270)]
    ch += [Channel(z(m, 2, float(p))) for m in ("vz", "vx") for p in (340, 90)]
    ch += [Channel(z("z", 2, 340.0, stat="std"))]
    if Channel(chosen_feature()) not in ch:  # the studies' feature is always stored
        ch.append(Channel(chosen_feature()))
    ch += [Channel(scalar="contact_fraction"), Channel(scalar="mean_height_m")]
    return tuple(ch)


#: the sensing channels stored per node (SI units: m, m/s, fraction); they include the chosen feature
CHANNELS = _channels()
CHANNEL_NAMES = tuple(c.name for c in CHANNELS)
#: the valid values of AtlasObjective(feature=...), for its error message
_FEATURE_FORMS = 'None, a FootPhaseFeature, a channel name, a list of them, "hidden" or "landscape"'


# ---------------------------------------------------------------------------- hidden parameters
def hidden_parameters(robots) -> tuple[np.ndarray, tuple]:
    """:meth:`hexlib.params.Robot.hidden_parameters` of every robot as a matrix ``(n, k)`` plus column names.

    These are what the robot cannot sense: the upper bound of the sensing study clusters on them.
    """
    rows = [r.hidden_parameters() for r in robots]
    names = tuple(rows[0]) if rows else None
    return np.asarray([list(d.values()) for d in rows], dtype=float), names


# ---------------------------------------------------------------------------- pools and provenance
def pool_robots(pool: str):
    """The robots of ``pool`` (a key of :data:`POOLS`), regenerated from its seed."""
    from .swarm import sample_swarm

    if pool not in POOLS:
        raise ValueError(f"pool={pool!r}: valid pools are {sorted(POOLS)}")
    diversity, n, seed = POOLS[pool]
    return sample_swarm(n, np.random.default_rng(seed), diversity=diversity, variant=POOL_VARIANTS.get(pool))


def atlas_path(pool: str, directory=None) -> Path:
    return Path(directory or ATLAS_DIR) / f"{pool}.npz"


def _rebuild_hint(pool: str) -> str:
    return f"rebuild it with `python -m hexlib.atlas_build build --pool {pool}` (or `make atlas`)"


def pool_inputs(pool: str, form: str = "canonical") -> dict:
    """Everything that determines the atlas of ``pool``, as plain JSON-able data.

    The robots are regenerated from the pool's seed, so their resolved parameters stand for the
    parameter files (hexlib/data/nominal_robot.toml, hexlib/data/swarm_variance.toml) as far as the pool uses them.
    ``form="canonical"`` (:func:`canonical`: 115 and 115.0 are one input) is what :func:`pool_digest`
    hashes; ``"legacy"`` (``repr()`` of robots and settings) is the form the files were first stamped with.
    """
    from .model import MODEL_VERSION
    from .model.sim import SimSettings

    if form not in ("canonical", "legacy"):
        raise ValueError(f"form={form!r}: valid values are 'canonical', 'legacy'")
    diversity, n, seed = POOLS[pool]
    robots, settings = pool_robots(pool), SimSettings()
    inputs = {
        "pool": pool, "diversity": diversity, "n_robots": n, "seed": seed, "variant": POOL_VARIANTS.get(pool),
        "robots": [repr(r) for r in robots] if form == "legacy" else robots,
        "model_version": MODEL_VERSION,
        "settings": repr(settings) if form == "legacy" else settings, "atlas_version": ATLAS_VERSION,
        "frequency_hz": ATLAS_FREQS_HZ.tolist(), "duty_cycle": ATLAS_DUTIES.tolist(),
        "channels": [c.record() for c in CHANNELS],
    }
    return inputs if form == "legacy" else canonical(inputs)


def pool_digest(pool: str) -> str:
    """sha256 of :func:`pool_inputs` in canonical form: an atlas whose stored digest differs is stale."""
    if pool not in POOLS:
        raise ValueError(f"pool={pool!r}: valid pools are {sorted(POOLS)}")
    return hashlib.sha256(json.dumps(pool_inputs(pool), sort_keys=True).encode()).hexdigest()


def legacy_pool_digest(pool: str) -> str:
    """The digest atlas files were stamped with before the canonical form (``repr()`` of robots and
    settings). Only :func:`restamp_atlas` uses it, to check that a file's inputs are today's before it
    is stamped with :func:`pool_digest`."""
    if pool not in POOLS:
        raise ValueError(f"pool={pool!r}: valid pools are {sorted(POOLS)}")
    return hashlib.sha256(json.dumps(pool_inputs(pool, "legacy"), sort_keys=True).encode()).hexdigest()


def save_atlas(atlas: Atlas, path) -> Path:
    """Write an atlas as a compressed ``.npz`` (channels as float32, speeds as float64)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = dict(atlas.meta, pool=atlas.pool, diversity=atlas.diversity, n_robots=atlas.n_robots,
                channels=list(atlas.channel_names),
                hidden_names=list(atlas.hidden_names))
    # channels as float32 keep the files small (the sensing features need ~4 significant digits);
    # speeds stay float64 so tests can compare them bit for bit with fresh simulations
    arrays = dict(speed_mm_s=atlas.speed_mm_s, channels=np.asarray(atlas.channels, np.float32), valid=atlas.valid,
                  hidden=atlas.hidden, frequency_hz=atlas.frequency_hz, duty_cycle=atlas.duty_cycle)
    meta["content_sha256"] = _arrays_sha256(arrays)  # checked on every load: an edited array is refused
    np.savez_compressed(path, meta=np.array(json.dumps(meta)), **arrays)
    return path


# ---------------------------------------------------------------------------- loading
@dataclass(frozen=True)
class Atlas:
    """Tabulated landscapes of one pool: ``speed_mm_s[robot, fi, di]``, ``channels[robot, fi, di, c]``."""

    pool: str
    diversity: float
    frequency_hz: np.ndarray
    duty_cycle: np.ndarray
    speed_mm_s: np.ndarray
    channels: np.ndarray
    channel_names: tuple
    valid: np.ndarray
    hidden: np.ndarray
    hidden_names: tuple
    meta: dict = field(default_factory=dict)
    #: atlas-v2: the standard error of each node's speed (the mean of its members), shape of
    #: ``speed_mm_s``; None for atlas-v1 files (one member per node, no uncertainty stored)
    speed_se_mm_s: np.ndarray | None = None

    @property
    def fingerprint(self) -> dict | None:
        """The environment that built the atlas (:mod:`hexlib.reproducibility`); None for atlases built
        before fingerprints were recorded (their re-simulation is judged statistically everywhere)."""
        return self.meta.get("environment")

    @property
    def n_robots(self) -> int:
        return int(self.speed_mm_s.shape[0])

    @property
    def valid_robots(self) -> np.ndarray:
        return np.flatnonzero(self.valid)

    def oracle_speed_mm_s(self, robots=None) -> np.ndarray:
        """Each robot's best speed over the grid (exact maximum of its tabulated landscape)."""
        idx = self._idx(robots)
        return self.speed_mm_s[idx].reshape(idx.size, -1).max(axis=1)

    def worst_speed_mm_s(self, robots=None) -> np.ndarray:
        """Each robot's lowest tabulated speed (the bottom of the normalised score)."""
        idx = self._idx(robots)
        return self.speed_mm_s[idx].reshape(idx.size, -1).min(axis=1)

    def slides_on_slope(self) -> np.ndarray:
        """Robots whose static friction cannot hold them on their slope (``tan|slope| >= mu_static``).

        They slide under gravity whatever the drive does (only possible at large ``diversity``); kept
        in the pool, reported by the studies. Needs the hidden parameters ``mu_static``, ``slope_rad``.
        """
        names = list(self.hidden_names)
        if "mu_static" not in names or "slope_rad" not in names:
            raise ValueError("this atlas has no mu_static / slope_rad hidden parameters")
        mu = self.hidden[:, names.index("mu_static")]
        return np.tan(np.abs(self.hidden[:, names.index("slope_rad")])) >= mu

    def best_shared(self, robots=None) -> tuple[float, float, float]:
        """The single grid setting that is best for the robots on average: (mean speed, f, D).

        The ceiling of any method that drives every robot alike (what a swarm converging on one
        setting can reach), to set beside the mean of the robots' own oracles.
        """
        idx = self._idx(robots)
        mean = self.speed_mm_s[idx].mean(axis=0)
        fi, di = np.unravel_index(int(np.argmax(mean)), mean.shape)
        return float(mean[fi, di]), float(self.frequency_hz[fi]), float(self.duty_cycle[di])

    def oracle_params(self, robots=None) -> np.ndarray:
        """(n, 2) frequency_hz, duty_cycle of each robot's best node."""
        idx = self._idx(robots)
        flat = self.speed_mm_s[idx].reshape(idx.size, -1).argmax(axis=1)
        fi, di = np.unravel_index(flat, self.speed_mm_s.shape[1:])
        return np.column_stack([self.frequency_hz[fi], self.duty_cycle[di]])

    def channel_index(self, name: str) -> int:
        if name not in self.channel_names:
            raise ValueError(f"channel {name!r} is not in the atlas; valid channels are {self.channel_names}")
        return self.channel_names.index(name)

    def draw_swarm(self, n_robots: int, rng: np.random.Generator, order: str = "sorted") -> np.ndarray:
        """Indices of ``n_robots`` distinct valid robots drawn without replacement (``order="drawn"``:
        in the order drawn, so consecutive blocks of one draw are disjoint random swarms).

        A pool of one robot (diversity 0) returns that robot ``n_robots`` times: identical robots.
        """
        n_robots = check_int(n_robots, "n_robots", low=1)
        check_generator(rng)
        if order not in ("sorted", "drawn"):
            raise ValueError(f"order={order!r}: valid values are 'sorted', 'drawn'")
        v = self.valid_robots
        if v.size == 1:
            return np.repeat(v, n_robots)
        if n_robots > v.size:
            raise ValueError(f"n_robots={n_robots} exceeds the {v.size} valid robots of pool {self.pool!r}")
        drawn = rng.choice(v, size=n_robots, replace=False)
        return drawn if order == "drawn" else np.sort(drawn)

    def _idx(self, robots):
        if robots is None:
            return np.arange(self.n_robots)
        return check_indices(robots, "robots", self.n_robots, what=f"robot indices of pool {self.pool!r}")


def synthetic_atlas(n_robots: int, rng: np.random.Generator, pool: str = "synthetic",
                    diversity: float = 1.0) -> Atlas:
    """A cheap stand-in atlas (no simulation) for tests and examples: two robot families.

    Robot ``i`` of family ``c`` (``i % 2``) has one Gaussian speed bump whose centre is the family's
    centre plus ``diversity`` times a small per-robot shift; every channel is the family label plus
    noise, so clustering on the channels can recover the families. Not physical.
    """
    n_robots = check_int(n_robots, "n_robots", low=1)
    check_generator(rng)
    diversity = check_real(diversity, "diversity", low=0.0)
    f, d = ATLAS_FREQS_HZ, ATLAS_DUTIES
    fam = np.arange(n_robots) % 2
    centre = np.array([[250.0, 0.3], [800.0, 0.7]])[fam] + diversity * rng.normal(0, [20.0, 0.03], (n_robots, 2))
    peak = 3.0 + diversity * rng.uniform(-1, 1, n_robots)
    F, D = np.meshgrid(f, d, indexing="ij")
    speed = peak[:, None, None] * np.exp(-(((F[None] - centre[:, 0, None, None]) / 120.0) ** 2
                                           + ((D[None] - centre[:, 1, None, None]) / 0.2) ** 2))
    chan = fam[:, None, None, None] + 0.1 * rng.standard_normal((n_robots, f.size, d.size, len(CHANNELS)))
    hidden = np.column_stack([fam + 0.1 * rng.standard_normal(n_robots), rng.standard_normal(n_robots)])
    return Atlas(pool=pool, diversity=diversity, frequency_hz=f.copy(), duty_cycle=d.copy(), speed_mm_s=speed,
                 channels=chan, channel_names=CHANNEL_NAMES, valid=np.ones(n_robots, bool), hidden=hidden,
                 hidden_names=("family", "noise"), meta={"synthetic": True, "family": fam.tolist()})


_CACHE: dict = {}


def _read_atlas_file(path: Path, pool: str) -> Atlas:
    """Read and check one atlas file; every failure names the file and the rebuild command."""
    import zipfile

    fix = _rebuild_hint(pool)
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = {"speed_mm_s", "channels", "valid", "hidden", "frequency_hz", "duty_cycle", "meta"} - set(z.files)
            if missing:
                raise AtlasError(f"{path} is not a hexlib atlas (missing arrays {sorted(missing)}); {fix}")
            meta = json.loads(str(z["meta"]))
            arrays = {k: z[k] for k in ("speed_mm_s", "channels", "valid", "hidden", "frequency_hz", "duty_cycle")}
    except AtlasError:
        raise
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError, json.JSONDecodeError) as e:
        # the numpy message is not passed on: for a non-npz file it suggests allow_pickle, which
        # would execute whatever the file holds
        raise AtlasError(f"{path} cannot be read as an atlas ({type(e).__name__}); "
                         f"the file is truncated or not an atlas: {fix}") from None
    if meta.get("pool") != pool:
        raise AtlasError(f"{path} holds pool {meta.get('pool')!r}, not {pool!r} (copied or renamed file?); {fix}")
    n = meta.get("n_robots")
    nf, nd = arrays["frequency_hz"].size, arrays["duty_cycle"].size
    nc, nh = len(meta.get("channels", [])), len(meta.get("hidden_names", []))
    expect = {"speed_mm_s": (n, nf, nd), "channels": (n, nf, nd, nc), "valid": (n,), "hidden": (n, nh)}
    for key, shape in expect.items():
        if arrays[key].shape != shape:
            raise AtlasError(f"{path}: array {key} has shape {arrays[key].shape}, its metadata says {shape}; {fix}")
    if "content_sha256" not in meta:
        raise AtlasError(f"{path} carries no content hash (written before atlases had one): stamp it with `python -m "
                         f"hexlib.atlas_build restamp --pool {pool}` (checks its inputs are today's first) or {fix}")
    if _arrays_sha256(arrays) != meta["content_sha256"]:
        raise AtlasError(f"{path}: its arrays do not match their stored sha256 (edited or damaged file); {fix}")
    if pool in POOLS and not (np.array_equal(arrays["frequency_hz"], ATLAS_FREQS_HZ)
                              and np.array_equal(arrays["duty_cycle"], ATLAS_DUTIES)):
        raise StaleAtlasError(f"{path}: its grid ({nf} x {nd}) is not today's ({ATLAS_FREQS_HZ.size} x "
                              f"{ATLAS_DUTIES.size}); {fix}")
    bad = ~np.isfinite(arrays["speed_mm_s"][arrays["valid"].astype(bool)])
    if bad.any():
        raise AtlasError(f"{path}: {int(bad.sum())} speeds of valid robots are not finite; {fix}")
    return Atlas(pool=pool, diversity=float(meta["diversity"]), frequency_hz=arrays["frequency_hz"],
                 duty_cycle=arrays["duty_cycle"], speed_mm_s=arrays["speed_mm_s"],
                 channels=arrays["channels"].astype(float), channel_names=tuple(meta["channels"]),
                 valid=arrays["valid"], hidden=arrays["hidden"], hidden_names=tuple(meta["hidden_names"]), meta=meta)


def restamp_atlas(pool: str, directory=None) -> str:
    """Stamp an atlas file written before the canonical digest and the content hash: only if its stored
    digest is the legacy digest of today's inputs (nothing it depends on changed), rewrite it with the
    canonical :func:`pool_digest` and the sha256 of its arrays, the arrays untouched. Returns "restamped",
    "current" (already stamped) or raises :class:`StaleAtlasError` (its inputs changed: rebuild it)."""
    path = atlas_path(pool, directory)
    with np.load(path, allow_pickle=False) as z:
        meta = json.loads(str(z["meta"]))
        arrays = {k: z[k] for k in ("speed_mm_s", "channels", "valid", "hidden", "frequency_hz", "duty_cycle")}
    if "content_sha256" in meta and meta.get("inputs_digest") == pool_digest(pool):
        return "current"
    if meta.get("inputs_digest") != legacy_pool_digest(pool):
        raise StaleAtlasError(f"{path}: its stored digest is not that of today's inputs, so it cannot be restamped; "
                              f"{_rebuild_hint(pool)}")
    meta.update(inputs_digest=pool_digest(pool), restamped_from=meta["inputs_digest"],
                content_sha256=_arrays_sha256(arrays))
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez_compressed(tmp, meta=np.array(json.dumps(meta)), **arrays)
    os.replace(tmp, path)
    return "restamped"


def check_atlas(atlas: Atlas, path=None) -> None:
    """Raise :class:`StaleAtlasError` unless ``atlas`` was built from today's inputs of its pool."""
    where = path or atlas_path(atlas.pool)
    stored = atlas.meta.get("inputs_digest")
    if atlas.pool not in POOLS:
        return  # not a registered pool (synthetic / test atlases): nothing to compare with
    current = pool_digest(atlas.pool)
    if stored != current:
        raise StaleAtlasError(
            f"{where} is stale: it was built from other inputs than the current model "
            f"(stored digest {str(stored)[:12]}, current {current[:12]}; robot parameter files, "
            f"model version, simulation settings, grid or pool changed); {_rebuild_hint(atlas.pool)}")


def load_atlas(pool: str = "d1.0", directory=None, *, check: bool = True) -> Atlas:
    """Load ``data/atlas/<pool>.npz`` (built by ``python -m hexlib.atlas_build build --pool <pool>``).

    The file's pool name and array shapes are checked against its metadata and, for the registered
    pools, its inputs digest against the current model (``check=False`` skips only the latter, for
    inspecting an old file). Errors name the file and the rebuild command.
    """
    path = atlas_path(pool, directory)
    if not path.exists():
        if pool not in POOLS:  # else the hint below names a build the CLI refuses
            raise ValueError(f"pool={pool!r} is not a known pool (and {path} does not exist): "
                             f"valid pools are {sorted(POOLS)}")
        raise FileNotFoundError(f"{path} is missing: {data_rule()}; HEXLIB_ATLAS_DIR moves the atlases alone. Unpack a "
                                f"data archive there (`python -m hexlib.data extract ARCHIVE`, from `make dist` in a checkout) "
                                f"or build it with `python -m hexlib.atlas_build build --pool {pool}`")
    st = path.stat()
    key = (str(path), st.st_mtime_ns, st.st_size)
    if key not in _CACHE:
        _CACHE[key] = _read_atlas_file(path, pool)
    atlas = _CACHE[key]
    if check:
        check_atlas(atlas, path)
    return atlas


def atlas_digest(atlas: Atlas) -> str:
    """Short sha256 of the stored speeds (identifies the data a study ran on, as printed)."""
    return hashlib.sha256(np.ascontiguousarray(atlas.speed_mm_s).tobytes()).hexdigest()[:12]


def content_digest(atlas: Atlas) -> str:
    """sha256 of everything a study reads from an atlas (speeds, channels, validity, hidden
    parameters): part of the sweep-cache key, so cached cells die with the data they came from."""
    h = hashlib.sha256()
    for arr in (atlas.speed_mm_s, atlas.channels, atlas.valid, atlas.hidden, atlas.frequency_hz, atlas.duty_cycle):
        h.update(np.ascontiguousarray(arr).tobytes())
    if atlas.speed_se_mm_s is not None:  # atlas-v1 digests stay what they were
        h.update(np.ascontiguousarray(atlas.speed_se_mm_s).tobytes())
    return h.hexdigest()


# ---------------------------------------------------------------------------- objective
def _bilinear(grid_f, grid_d, table, f, d):
    """Bilinear interpolation of table[r, fi, di, ...] at (f[r], d[r]) for r = 0..n-1.

    Kept by hand rather than ``scipy.interpolate.RegularGridInterpolator`` over (robot, f, d): that
    agrees to 1 ulp but not bit for bit (11 of 50 random queries on d1.0 differ by <= 9e-16 mm/s),
    and every stored study result was computed with this arithmetic.
    """
    fi = np.clip(np.searchsorted(grid_f, f, side="right") - 1, 0, grid_f.size - 2)
    di = np.clip(np.searchsorted(grid_d, d, side="right") - 1, 0, grid_d.size - 2)
    tf = (f - grid_f[fi]) / (grid_f[fi + 1] - grid_f[fi])
    td = (d - grid_d[di]) / (grid_d[di + 1] - grid_d[di])
    r = np.arange(f.size)
    extra = (None,) * (table.ndim - 3)
    tf_ = tf[(slice(None),) + extra]
    td_ = td[(slice(None),) + extra]
    return ((1 - tf_) * (1 - td_) * table[r, fi, di] + tf_ * (1 - td_) * table[r, fi + 1, di]
            + (1 - tf_) * td_ * table[r, fi, di + 1] + tf_ * td_ * table[r, fi + 1, di + 1])


class AtlasObjective(SwarmObjective):
    """A swarm of tabulated robots: speed and sensing by bilinear interpolation of an :class:`Atlas`.

    Parameters
    ----------
    atlas : Atlas
    robots : sequence of int
        Pool indices of the swarm's robots (repeats allowed: identical robots).
    feature : None, FootPhaseFeature, str, a sequence of them, "hidden" or "landscape"
        Sensing returned with ``need_feature``: a :class:`hexlib.sensing.FootPhaseFeature` (its stored
        channel) or one channel name (e.g. ``"z_L3_340"``), several
        (an ``(n, k)`` feature), ``"hidden"`` (the robots' true fabrication/terrain parameters,
        standardised over the pool; an upper bound no real robot has) or ``"landscape"`` (each
        robot's whole tabulated speed landscape: the similarity the clustering is trying to guess).
    noise_mm_s : float >= 0
        Standard deviation of the outside observer's Gaussian speed-measurement noise (mm/s).
    trial_spread : bool
        atlas-v2 only: replay each node's single-trial spread (the SD of one member around the
        tabulated mean, ``speed_se_mm_s * sqrt(members)``, interpolated like the speed) as seeded
        Gaussian noise, so a tabulated trial scatters as a simulated one does; :meth:`true_speed`
        stays the tabulated mean.

    The search box must lie inside the atlas grid; by default it is :data:`DEFAULT_BOUNDS`, the
    optimisers' box, which coincides with the grid (50-1000 Hz, 0.1-0.9).
    """

    def __init__(self, atlas: Atlas, robots, feature=None, noise_mm_s: float = 0.0, trial_spread: bool = False):
        super().__init__(noise_mm_s=noise_mm_s)
        if not isinstance(atlas, Atlas):
            raise ValueError(f"atlas must be a hexlib.atlas.Atlas, got {type(atlas).__name__}")
        if not isinstance(trial_spread, (bool, np.bool_)):
            raise ValueError(f"trial_spread must be True or False, got {trial_spread!r}")
        if trial_spread and atlas.speed_se_mm_s is None:
            raise ValueError(f"trial_spread=True needs an atlas-v2 (nodes with their SE); pool {atlas.pool!r} is "
                             f"{atlas.meta.get('version', 'atlas-v1')}: load it with hexlib.atlas.load_atlas_v2")
        self.trial_spread = bool(trial_spread)
        self.atlas = atlas
        self.robots = atlas._idx(robots)
        if self.robots.size == 0:
            raise ValueError("robots must hold at least one pool index")
        if not np.all(atlas.valid[self.robots]):
            raise ValueError(f"robots {self.robots[~atlas.valid[self.robots]].tolist()} are not valid in the atlas")
        for name, (lo, hi) in DEFAULT_BOUNDS.items():
            g = atlas.frequency_hz if name == "frequency_hz" else atlas.duty_cycle
            if lo < g[0] - 1e-12 or hi > g[-1] + 1e-12:
                raise ValueError(f"the atlas grid {g[0]}..{g[-1]} does not cover the {name} bounds {lo}..{hi}")
        # a FootPhaseFeature (the feature's one type) reads its stored channel
        if isinstance(feature, FootPhaseFeature):
            feature = feature.channel_name
        elif isinstance(feature, (list, tuple)) and any(isinstance(f, FootPhaseFeature) for f in feature):
            feature = [f.channel_name if isinstance(f, FootPhaseFeature) else f for f in feature]
        names = [feature] if isinstance(feature, str) else None
        if feature is not None and names is None:
            try:
                names = list(feature)
            except TypeError:
                raise ValueError(f"feature must be {_FEATURE_FORMS}; got {feature!r}") from None
            if not all(isinstance(n, str) for n in names):
                raise ValueError(f"feature must be {_FEATURE_FORMS}; got {feature!r} (channel names are strings)")
        self.feature = feature
        self._feature_table = None
        self._static_feature = None
        if feature is None:
            pass
        elif isinstance(feature, str) and feature == "hidden":
            h = atlas.hidden[atlas.valid]
            sd = h.std(axis=0)
            keep = sd > 0
            if not np.any(keep):
                raise ValueError("feature='hidden' needs robots that differ (the pool has diversity 0)")
            self._static_feature = (atlas.hidden[self.robots][:, keep] - h.mean(axis=0)[keep]) / sd[keep]
        elif isinstance(feature, str) and feature == "landscape":
            self._static_feature = atlas.speed_mm_s[self.robots].reshape(self.robots.size, -1)
        else:
            if not names:
                raise ValueError("feature must name at least one channel")
            idx = [atlas.channel_index(n) for n in names]
            self._feature_table = atlas.channels[self.robots][..., idx]
            if len(idx) == 1:
                self._feature_table = self._feature_table[..., 0]
        self._speed_table = atlas.speed_mm_s[self.robots]
        self._sd_table = None
        if self.trial_spread:
            members = int(atlas.meta.get("members", ATLAS_V2_MEMBERS))
            self._sd_table = atlas.speed_se_mm_s[self.robots] * np.sqrt(members)

    @property
    def n_robots(self) -> int:
        return int(self.robots.size)

    @property
    def has_feature(self) -> bool:
        return self.feature is not None

    def oracle_speed_mm_s(self) -> np.ndarray:
        """Each swarm member's best tabulated speed (noise-free)."""
        return self.atlas.oracle_speed_mm_s(self.robots)

    def worst_speed_mm_s(self) -> np.ndarray:
        """Each swarm member's lowest tabulated speed (noise-free)."""
        return self.atlas.worst_speed_mm_s(self.robots)

    def true_speed(self, frequency_hz, duty_cycle) -> np.ndarray:
        """Noise-free speed at the given parameters (not counted as trials: for scoring only)."""
        n = self.n_robots
        f = param_array(frequency_hz, "frequency_hz", n, *self.bounds["frequency_hz"])
        d = param_array(duty_cycle, "duty_cycle", n, *self.bounds["duty_cycle"])
        return _bilinear(self.atlas.frequency_hz, self.atlas.duty_cycle, self._speed_table, f, d)

    def _speed(self, frequency_hz, duty_cycle, need_feature):
        g_f, g_d = self.atlas.frequency_hz, self.atlas.duty_cycle
        speed = _bilinear(g_f, g_d, self._speed_table, frequency_hz, duty_cycle)
        feat = None
        if need_feature:
            if self._static_feature is not None:
                feat = self._static_feature
            else:
                feat = _bilinear(g_f, g_d, self._feature_table, frequency_hz, duty_cycle)
        return speed, feat

    def _trial_sd(self, frequency_hz, duty_cycle):
        if self._sd_table is None:
            return None
        return _bilinear(self.atlas.frequency_hz, self.atlas.duty_cycle, self._sd_table, frequency_hz, duty_cycle)

    def subset(self, robots) -> AtlasObjective:
        """The objective of the swarm members at positions ``robots`` (numpy positions: -1 is the last)."""
        idx = check_indices(robots, "robots", self.n_robots, negative=True,
                            what=f"positions in this swarm of {self.n_robots}")
        return AtlasObjective(self.atlas, self.robots[idx], feature=self.feature, noise_mm_s=self.noise_mm_s,
                              trial_spread=self.trial_spread)

    def __repr__(self):
        return (f"AtlasObjective(pool={self.atlas.pool!r}, n_robots={self.n_robots}, "
                f"feature={self.feature!r}, noise_mm_s={self.noise_mm_s}, trial_spread={self.trial_spread})")


def fidelity_check(atlas: Atlas, n_points: int, rng: np.random.Generator):
    """The atlas against the simulator at ``n_points`` off-grid trials: random robots of the pool and
    uniform (f, D) in :data:`DEFAULT_BOUNDS`, simulated afresh and read from the atlas by bilinear
    interpolation. Returns a table robot, frequency_hz, duty_cycle, simulated_mm_s, atlas_mm_s, error_mm_s."""
    import pandas as pd

    from .model.sim import walking_speed

    check_generator(rng)
    n_points = check_int(n_points, "n_points", low=1)
    ridx = rng.choice(atlas.valid_robots, n_points)
    f = rng.uniform(*DEFAULT_BOUNDS["frequency_hz"], n_points)
    d = rng.uniform(*DEFAULT_BOUNDS["duty_cycle"], n_points)
    robots = pool_robots(atlas.pool)
    v_sim = walking_speed([robots[i] for i in ridx], f, d)
    v_atl = AtlasObjective(atlas, ridx).true_speed(f, d)
    return pd.DataFrame({"robot": ridx, "frequency_hz": f, "duty_cycle": d,
                         "simulated_mm_s": v_sim, "atlas_mm_s": v_atl, "error_mm_s": v_atl - v_sim})


# ---------------------------------------------------------------------------- atlas-v2: nodes with their SE
#: atlas-v2 (amendment 2 of data/claims.toml, issue "every speed a measurement with its uncertainty"):
#: every node is the mean of ATLAS_V2_MEMBERS drive-phase members (hexlib.model.sim.Ensemble, kind
#: "phase": member 0 is the plain trial, member 1 starts the drive frac(0.618...) periods later), stored
#: with its standard error |m0 - m1| / 2 (the SD of two values over sqrt(2))
ATLAS_V2_VERSION = "atlas-v2"
ATLAS_V2_MEMBERS = 2
#: robots per part file: a part is built, checked and committed whole (~25 min on 2 cores), so a build
#: that spans sessions or machines loses at most one part, and each part records its own environment
ATLAS_V2_PART = 100
#: name -> (diversity, n_robots, seed); robot k is robot k of sample_swarm(n_robots, default_rng(seed)), drawn
#: from the knob setting of POOL_V2_KNOBS where the pool has one. In build order: the central pool of
#: amendment 2 (1600 robots: 200-robot swarms overlap by 1/8), the diversity pools of diversity_hurts_pso
#: (400 robots; d1.0 is the level 1 pool; d0.0 is one robot, as in atlas-v1), both in its family of 14
#: tests, then the robustness rows ([amendment_2.robustness]: V0 110/115/120 V x leg root-height sigma
#: 0/0.05 mm, and uncalibrated-v1; 400 robots each; sensitivity, no verdict in the family)
POOLS_V2 = {
    "d1.0": (1.0, 1600, 61001),
    "d0.0": (0.0, 1, 61000),
    "d0.5": (0.5, 400, 62003),
    "d2.0": (2.0, 400, 62002),
    "V110-s0.00": (1.0, 400, 63110), "V110-s0.05": (1.0, 400, 63111),
    "V115-s0.00": (1.0, 400, 63115), "V115-s0.05": (1.0, 400, 63116),
    "V120-s0.00": (1.0, 400, 63120), "V120-s0.05": (1.0, 400, 63121),
    "d1.0-uncal": (1.0, 400, 62001),
}
#: pool -> (drive_voltage_v, root_height_sigma_m) of hexlib.params.knob_setting, or a variant name of
#: hexlib/data/model_variants.toml; pools not listed use the default (calibrated) model
POOL_V2_KNOBS = {**{name: (float(name[1:4]), float(name.split("-s")[1]) * 1e-3) for name in POOLS_V2 if name[0] == "V"},
                 "d1.0-uncal": "uncalibrated-v1"}


def atlas_v2_dir(pool: str, directory=None) -> Path:
    """The folder of the part files of an atlas-v2 pool: ``<ATLAS_DIR>/v2/<pool>/``."""
    return Path(directory or ATLAS_DIR) / "v2" / pool


def _check_v2_pool(pool: str) -> tuple:
    if pool not in POOLS_V2:
        raise ValueError(f"pool={pool!r}: valid atlas-v2 pools are {sorted(POOLS_V2)}")
    return POOLS_V2[pool]


def v2_parts(pool: str) -> list[tuple[int, int]]:
    """The (start, stop) robot ranges of the part files of an atlas-v2 pool."""
    n = _check_v2_pool(pool)[1]
    return [(a, min(a + ATLAS_V2_PART, n)) for a in range(0, n, ATLAS_V2_PART)]


def v2_part_path(pool: str, start: int, stop: int, directory=None) -> Path:
    return atlas_v2_dir(pool, directory) / f"robots_{start:05d}-{stop - 1:05d}.npz"


_V2_ROBOTS: dict = {}


def _parameter_files_sha() -> str:
    """sha256 of the robot parameter files the pools are drawn from (read each call: they are small)."""
    from . import params

    h = hashlib.sha256()
    for path in (params.NOMINAL_FILE, params.VARIANCE_FILE, params.VARIANTS_FILE):
        h.update(Path(path).read_bytes())
    return h.hexdigest()


def v2_pool_robots(pool: str, start: int = 0, stop: int | None = None):
    """Robots ``start:stop`` of an atlas-v2 pool, regenerated from its seed (memoised per pool entry)."""
    from .swarm import sample_swarm

    diversity, n, seed = _check_v2_pool(pool)
    knobs = POOL_V2_KNOBS.get(pool)
    key = (diversity, n, seed, knobs, _parameter_files_sha())  # an edited parameter file is not memoised over
    if _V2_ROBOTS.get(pool, (None,))[0] != key:
        rng = np.random.default_rng(seed)
        if isinstance(knobs, str):
            robots = sample_swarm(n, rng, diversity=diversity, variant=knobs)
        elif knobs is not None:
            from .params import knob_setting

            base, spec = knob_setting(*knobs)
            robots = sample_swarm(n, rng, diversity=diversity, base=base, spec=spec)
        else:
            robots = sample_swarm(n, rng, diversity=diversity)
        _V2_ROBOTS[pool] = (key, robots)
    return _V2_ROBOTS[pool][1][start:stop]


def canonical(obj):
    """Plain JSON-able data with one form per value: every real number a float (115 == 115.0), tuples
    and arrays as lists, dataclasses as {"type": name, fields...}. Digests hash this, not ``repr()``."""
    import dataclasses
    import numbers

    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        out = {"type": type(obj).__name__}
        out.update({f.name: canonical(getattr(obj, f.name)) for f in dataclasses.fields(obj)})
        return out
    if isinstance(obj, dict):
        return {str(k): canonical(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [canonical(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [canonical(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)) or obj is None or isinstance(obj, str):
        return bool(obj) if isinstance(obj, np.bool_) else obj
    if isinstance(obj, numbers.Real):
        return float(obj)
    raise TypeError(f"canonical: cannot represent {type(obj).__name__} {obj!r}")


def v2_part_inputs(pool: str, start: int, stop: int) -> dict:
    """Everything that determines one atlas-v2 part, as canonical data (see :func:`canonical`). A pool's
    knob setting (:data:`POOL_V2_KNOBS`) enters through its robots' resolved parameters."""
    from .model import MODEL_VERSION
    from .model.sim import Ensemble, SimSettings

    diversity, n, seed = _check_v2_pool(pool)
    return canonical({
        "pool": pool, "diversity": diversity, "n_robots": n, "seed": seed, "start": start, "stop": stop,
        "robots": v2_pool_robots(pool, start, stop), "model_version": MODEL_VERSION,
        "settings": SimSettings(), "atlas_version": ATLAS_V2_VERSION, "members": ATLAS_V2_MEMBERS,
        "ensemble": Ensemble.full(ATLAS_V2_MEMBERS),
        "frequency_hz": ATLAS_FREQS_HZ, "duty_cycle": ATLAS_DUTIES,
        "channels": [c.record() for c in CHANNELS],
    })


def v2_part_digest(pool: str, start: int, stop: int) -> str:
    """sha256 of :func:`v2_part_inputs`: a part whose stored digest differs is stale."""
    return hashlib.sha256(json.dumps(v2_part_inputs(pool, start, stop), sort_keys=True).encode()).hexdigest()


def _arrays_sha256(arrays: dict) -> str:
    h = hashlib.sha256()
    for key in sorted(arrays):
        a = np.ascontiguousarray(arrays[key])
        h.update(f"{key}|{a.dtype.str}|{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


_V2_ARRAYS = ("speed_mm_s", "speed_se_mm_s", "channels", "valid", "hidden", "frequency_hz", "duty_cycle")


def save_v2_part(path, arrays: dict, meta: dict) -> Path:
    """Write one part: its arrays (channels as float32) and meta with the sha256 of the arrays."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = dict(arrays, channels=np.asarray(arrays["channels"], np.float32))
    meta = dict(meta, content_sha256=_arrays_sha256(arrays))
    tmp = path.with_name(path.stem + ".tmp.npz")
    np.savez_compressed(tmp, meta=np.array(json.dumps(meta, sort_keys=True)), **arrays)
    os.replace(tmp, path)  # a killed build never leaves a half-written part under the real name
    return path


def read_v2_part(path: Path, pool: str, start: int, stop: int, *, check: bool = True) -> tuple[dict, dict]:
    """(arrays, meta) of one part, its content hash, shapes and grid checked; with ``check`` its inputs
    digest against today's model. Every failure names the file and the command that rebuilds it."""
    import zipfile

    fix = f"rebuild it with `python -m hexlib.atlas_build build-v2 --pool {pool}` (deletes nothing else)"
    try:
        with np.load(path, allow_pickle=False) as z:
            missing = set(_V2_ARRAYS + ("meta",)) - set(z.files)
            if missing:
                raise AtlasError(f"{path} is not an atlas-v2 part (missing arrays {sorted(missing)}); {fix}")
            meta = json.loads(str(z["meta"]))
            arrays = {k: z[k] for k in _V2_ARRAYS}
    except AtlasError:
        raise
    except (zipfile.BadZipFile, EOFError, OSError, ValueError, KeyError, json.JSONDecodeError) as e:
        raise AtlasError(f"{path} cannot be read as an atlas-v2 part ({type(e).__name__}); {fix}") from None
    if _arrays_sha256(arrays) != meta.get("content_sha256"):
        raise AtlasError(f"{path}: its arrays do not match their stored sha256 (edited or damaged file); {fix}")
    if (meta.get("pool"), meta.get("start"), meta.get("stop")) != (pool, start, stop):
        raise AtlasError(f"{path} holds pool {meta.get('pool')!r} robots {meta.get('start')}..{meta.get('stop')}, "
                         f"not {pool!r} {start}..{stop} (copied or renamed file?); {fix}")
    if not (np.array_equal(arrays["frequency_hz"], ATLAS_FREQS_HZ) and np.array_equal(arrays["duty_cycle"], ATLAS_DUTIES)):
        raise AtlasError(f"{path}: its grid ({arrays['frequency_hz'].size} x {arrays['duty_cycle'].size}) is not "
                         f"today's ({ATLAS_FREQS_HZ.size} x {ATLAS_DUTIES.size}); {fix}")
    n, nf, nd, nc = stop - start, ATLAS_FREQS_HZ.size, ATLAS_DUTIES.size, len(meta.get("channels", []))
    expect = {"speed_mm_s": (n, nf, nd), "speed_se_mm_s": (n, nf, nd), "channels": (n, nf, nd, nc), "valid": (n,)}
    for key, shape in expect.items():
        if arrays[key].shape != shape:
            raise AtlasError(f"{path}: array {key} has shape {arrays[key].shape}, expected {shape}; {fix}")
    valid = arrays["valid"].astype(bool)
    for key in ("speed_mm_s", "speed_se_mm_s"):
        bad = ~np.isfinite(arrays[key][valid])
        if bad.any():
            raise AtlasError(f"{path}: {int(bad.sum())} values of {key} of valid robots are not finite; {fix}")
    if (arrays["speed_se_mm_s"][valid] < 0).any():
        raise AtlasError(f"{path}: negative speed_se_mm_s at valid robots; {fix}")
    if check and meta.get("inputs_digest") != v2_part_digest(pool, start, stop):
        raise StaleAtlasError(f"{path} is stale: built from other inputs than today's model (robot parameter "
                              f"files, model version, settings, grid or pool changed); {fix}")
    return arrays, meta


def v2_status(pool: str, directory=None) -> dict:
    """Per part (start, stop): "ok", "missing", "stale" or "unreadable"."""
    out = {}
    for a, b in v2_parts(pool):
        path = v2_part_path(pool, a, b, directory)
        if not path.exists():
            out[(a, b)] = "missing"
            continue
        try:
            read_v2_part(path, pool, a, b)
            out[(a, b)] = "ok"
        except StaleAtlasError:
            out[(a, b)] = "stale"
        except AtlasError:
            out[(a, b)] = "unreadable"
    return out


def load_atlas_v2(pool: str = "d1.0", directory=None, *, partial: bool = False) -> Atlas:
    """The atlas-v2 pool assembled from its part files (every part's content hash and inputs digest
    checked). ``partial=True`` loads the parts that exist (for inspection during a build); otherwise a
    missing part is an error naming the parts and the build command. ``meta["environments"]`` maps
    each part's first robot to the environment fingerprint that built it."""
    diversity = _check_v2_pool(pool)[0]
    paths = {r: v2_part_path(pool, *r, directory) for r in v2_parts(pool)}
    stats = tuple((str(p), p.stat().st_mtime_ns, p.stat().st_size) if p.exists() else (str(p),) for p in paths.values())
    key = ("v2", pool, POOLS_V2[pool], POOL_V2_KNOBS.get(pool), partial, stats, _parameter_files_sha())
    if key in _CACHE:  # same files, same pool entry: already checked
        return _CACHE[key]
    parts, missing = [], []
    for (a, b), path in paths.items():
        if path.exists():
            parts.append(((a, b),) + read_v2_part(path, pool, a, b))
        else:
            missing.append(f"{a}-{b - 1}")
    if partial and missing and len(parts) and parts[-1][0][0] > int(missing[0].split("-")[0]):
        raise FileNotFoundError(f"atlas-v2 pool {pool!r}: partial=True loads only parts from robot 0 on without a "
                                f"gap (robot indices must stay the pool's); robots {missing[0]} are missing before "
                                f"a later part")
    if missing and not partial:
        raise FileNotFoundError(f"atlas-v2 pool {pool!r}: parts of robots {', '.join(missing)} are missing in "
                                f"{atlas_v2_dir(pool, directory)}; build them with `python -m hexlib.atlas_build "
                                f"build-v2 --pool {pool}` (resumable, ~25 min per part on 2 cores)")
    if not parts:
        raise FileNotFoundError(f"atlas-v2 pool {pool!r}: no part in {atlas_v2_dir(pool, directory)}; build them with "
                                f"`python -m hexlib.atlas_build build-v2 --pool {pool}`")
    cat = {k: np.concatenate([arr[k] for _, arr, _ in parts]) for k in ("speed_mm_s", "speed_se_mm_s", "channels",
                                                                       "valid", "hidden")}
    meta0 = parts[0][2]
    meta = {"pool": pool, "diversity": diversity, "version": ATLAS_V2_VERSION, "members": ATLAS_V2_MEMBERS,
            "robot_ranges": [list(r) for r, _, _ in parts], "channels": meta0["channels"],
            "hidden_names": meta0["hidden_names"],
            "environments": {str(r[0]): m.get("environment") for r, _, m in parts},
            "inputs_digest": [m["inputs_digest"] for _, _, m in parts]}
    _CACHE[key] = Atlas(pool=pool, diversity=diversity, frequency_hz=ATLAS_FREQS_HZ.copy(),
                        duty_cycle=ATLAS_DUTIES.copy(), speed_mm_s=cat["speed_mm_s"],
                        channels=cat["channels"].astype(float), channel_names=tuple(meta0["channels"]),
                        valid=cat["valid"], hidden=cat["hidden"], hidden_names=tuple(meta0["hidden_names"]),
                        meta=meta, speed_se_mm_s=cat["speed_se_mm_s"])
    return _CACHE[key]
