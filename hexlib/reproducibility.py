"""What "the same numbers" means here: one environment gives bit-identical speeds; another gives
speeds that agree within their measured uncertainty.

The measured speed is a chaotic observable at part of the grid: a perturbation of the time step by
1e-12 moves some speeds by 10-20 %, and another CPU's BLAS kernels change the modal pre-computation in
its last bits, which has the same effect.  So every table built from now on records the environment that
made it (:func:`environment_fingerprint`; tables that predate it count as an unknown environment), and
every re-simulation check goes through
:func:`compare_simulated`: bit-identity when the fingerprints match, otherwise agreement within
``max(0.01 mm/s, 4 combined SE)``, with the SE measured by a perturbation ensemble
(:class:`hexlib.model.sim.Ensemble`: members whose drive starts at other phases of the drive cycle).
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np

from ._validation import check_int
from .data import data_dir

#: the agreement rule between environments: |stored - fresh| <= max(ABS_FLOOR_MM_S, N_SE * combined SE)
ABS_FLOOR_MM_S = 0.01
N_SE = 4.0
#: members of the ensemble a re-simulation check runs in another environment.  The SD estimate is
#: itself uncertain (t with K-1 dof): with 8 members ~1 in 60 stored atlas nodes fell outside 4 SE on
#: this project's first foreign machine, with 16 still one of 30 tested; with 32 the 4-SE band is ~4 true
#: SD wide.  Members are the default phase members of :class:`hexlib.model.sim.Ensemble`.
CHECK_MEMBERS = 32

#: the fields that decide the bits of a simulated number (the rest of a fingerprint is information)
BIT_FIELDS = ("python", "numpy", "scipy", "numba", "llvmlite", "blas", "cpu_model", "numba_cpu", "isa_level", "machine")

LOCK_FILE = Path(__file__).resolve().parents[1] / "requirements.lock"
REGISTRATION_FILE = data_dir() / "reproducibility.toml"  # the data directory's (hexlib.data)


def registration(path: Path | str = REGISTRATION_FILE) -> dict:
    """The registered reproducibility rules (``data/reproducibility.toml``)."""

    from ._validation import read_toml
    from .data import data_rule

    restore = "in a checkout restore it with `git checkout -- data/reproducibility.toml`"
    return read_toml(path, what="reproducibility rules", fix=restore,
                     missing=f"{data_rule()}; {restore}, elsewhere unpack a data archive (`python -m hexlib.data extract ARCHIVE`)")


def _isa_level(flags: set[str], machine: str) -> str:
    """The x86-64 micro-architecture level (v1-v4) from the CPU flags; the machine name elsewhere."""
    if machine not in ("x86_64", "AMD64"):
        return machine
    v2 = {"cx16", "lahf_lm", "popcnt", "sse4_1", "sse4_2", "ssse3"}
    v3 = {"avx", "avx2", "bmi1", "bmi2", "f16c", "fma", "abm", "movbe", "xsave"}
    v4 = {"avx512f", "avx512bw", "avx512cd", "avx512dq", "avx512vl"}
    level = "x86-64-v1"
    for name, need in (("x86-64-v2", v2), ("x86-64-v3", v3), ("x86-64-v4", v4)):
        if not need <= flags:
            break
        level = name
    return level


def _cpu() -> tuple[str, set[str]]:
    model, flags = platform.processor() or "unknown", set()
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            key, _, val = line.partition(":")
            key = key.strip()
            if key == "model name" and model in ("unknown", "", platform.machine()):
                model = val.strip()
            elif key == "flags" and not flags:
                flags = set(val.split())
    except OSError:
        pass
    return model, flags


def _blas() -> list[dict]:
    """The BLAS libraries loaded by numpy and scipy (threadpoolctl), with their kernel (core type)."""
    import scipy.linalg  # noqa: F401  (loads scipy's own BLAS, so threadpoolctl sees it)
    from threadpoolctl import threadpool_info

    keep = ("internal_api", "version", "architecture", "prefix")
    rows = [{k: str(i.get(k)) for k in keep} for i in threadpool_info() if i.get("user_api") == "blas"]
    return sorted(rows, key=lambda r: json.dumps(r, sort_keys=True))


def _version(pkg: str) -> str:
    try:
        return metadata.version(pkg)
    except metadata.PackageNotFoundError:
        return "not installed"


def lock_status(lock_file: Path = LOCK_FILE) -> str:
    """'locked' if every pin of the lock file is the installed version, else what differs (or why unknown)."""
    try:
        text = lock_file.read_text()
    except OSError:
        return f"unknown ({lock_file.name} not found)"
    off = []
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if "==" not in line or line.startswith("-"):
            continue
        name, _, ver = line.partition("==")
        name = name.split("[", 1)[0].strip()
        ver = ver.split(";", 1)[0].strip()
        got = _version(name)
        if got != ver:
            off.append(f"{name} {got} (lock {ver})")
    return "locked" if not off else f"not locked: {len(off)} differ, e.g. " + ", ".join(off[:3])


def environment_fingerprint() -> dict:
    """Python, numpy, scipy, numba and llvmlite versions, the BLAS libraries and their kernels, the CPU
    model, numba's target CPU and the ISA level: what decides the last bits of a simulated number."""
    import llvmlite.binding as llb
    import scipy

    model, flags = _cpu()
    machine = platform.machine()
    return {
        "python": platform.python_version(), "numpy": np.__version__, "scipy": scipy.__version__,
        "numba": _version("numba"), "llvmlite": _version("llvmlite"), "blas": _blas(),
        "openblas_coretype": os.environ.get("OPENBLAS_CORETYPE", ""),
        "cpu_model": model, "numba_cpu": llb.get_host_cpu_name(), "isa_level": _isa_level(flags, machine),
        "machine": machine, "os": platform.system(), "lock": lock_status(),
    }


def fingerprint_id(fp: dict) -> str:
    """A short digest of the bit-deciding fields of a fingerprint (equal ids: bit-identical numbers expected)."""
    core = {k: fp.get(k) for k in BIT_FIELDS}
    return hashlib.sha256(json.dumps(core, sort_keys=True).encode()).hexdigest()[:16]


def same_environment(stored: dict | None, current: dict | None = None) -> bool:
    """True when a stored fingerprint names this environment (None: unknown, never the same)."""
    if not stored:
        return False
    current = environment_fingerprint() if current is None else current
    return fingerprint_id(stored) == fingerprint_id(current)


def describe(fp: dict | None) -> str:
    if not fp:
        return "unknown environment (built before fingerprints were recorded)"
    blas = "; ".join(f"{b['internal_api']} {b['version']} {b['architecture']}" for b in fp.get("blas", []))
    return (f"Python {fp.get('python')}, numpy {fp.get('numpy')}, scipy {fp.get('scipy')}, numba {fp.get('numba')}, "
            f"llvmlite {fp.get('llvmlite')}; BLAS {blas or 'none'}; {fp.get('cpu_model')} ({fp.get('numba_cpu')}, "
            f"{fp.get('isa_level')}); {fp.get('lock', 'lock unknown')} [{fingerprint_id(fp)}]")


@dataclass(frozen=True)
class Agreement:
    """The outcome of :func:`compare_simulated`."""

    what: str
    rule: str  # "bit-identical" or "statistical"
    n_compared: int
    n_bit_identical: int
    n_outside: int
    max_abs_diff: float
    max_diff_over_tolerance: float
    detail: str
    floor: str = f"{ABS_FLOOR_MM_S} mm/s"
    n_se: float = N_SE

    @property
    def passed(self) -> bool:
        return self.n_outside == 0

    def __str__(self) -> str:
        if self.rule == "bit-identical":
            head = (f"{self.what}: {self.n_compared} values compared bit for bit (same environment): "
                    f"{self.n_bit_identical} identical, {self.n_outside} differ")
        else:
            head = (f"{self.what}: {self.n_compared} values compared statistically (another environment), "
                    f"rule |diff| <= max({self.floor}, {self.n_se:g} SE): {self.n_outside} outside, "
                    f"{self.n_bit_identical} bit-identical, max |diff| {self.max_abs_diff:.3g}, "
                    f"max |diff|/tolerance {self.max_diff_over_tolerance:.2f}")
        return head + (("\n" + self.detail) if self.detail and not self.passed else "")

    def check(self) -> Agreement:
        """Raise AssertionError with the report when any value is outside its rule."""
        if not self.passed:
            raise AssertionError(str(self))
        return self


def compare_simulated(stored, fresh, *, stored_se=None, fresh_se=None, stored_fingerprint: dict | None = None,
                      what: str = "simulated values", labels=None, abs_floor: float = ABS_FLOOR_MM_S,
                      n_se: float = N_SE, current_fingerprint: dict | None = None, unit: str | None = None) -> Agreement:
    """Stored simulated numbers against a fresh computation, by the one rule of this project.

    Same environment (``stored_fingerprint`` names this one): every value must be bit-identical.
    Otherwise: ``|stored - fresh| <= max(abs_floor, n_se * sqrt(stored_se**2 + fresh_se**2))`` for every
    value; the SEs come from perturbation ensembles (a stored single trial carries the member spread
    ``speed_sd_mm_s`` of a fresh ensemble as its SE).  ``abs_floor`` is in the values' unit (``unit``,
    mm/s when None).
    """
    shape = np.shape(stored)
    a = np.asarray(stored, float).ravel()
    b = np.asarray(fresh, float).ravel()
    if a.shape != b.shape:
        raise ValueError(f"{what}: stored has {a.size} values, fresh {b.size}")
    if a.size == 0:
        raise ValueError(f"{what}: nothing to compare")
    bad = ~(np.isfinite(a) & np.isfinite(b))
    if bad.any():
        raise ValueError(f"{what}: {int(bad.sum())} non-finite values (first at {int(np.flatnonzero(bad)[0])})")
    labels = [str(i) for i in range(a.size)] if labels is None else [str(x) for x in labels]
    diff = np.abs(a - b)
    identical = a.view(np.int64) == b.view(np.int64)
    if same_environment(stored_fingerprint, current_fingerprint):
        rule, tol = "bit-identical", np.zeros_like(a)
        out = ~identical
    else:
        if stored_se is None and fresh_se is None:
            raise ValueError(f"{what}: another environment needs a measured SE (stored_se and/or fresh_se) for the "
                             "statistical rule; none was given")
        se = np.zeros_like(a)
        for side, s in (("stored_se", stored_se), ("fresh_se", fresh_se)):
            if s is not None:
                s = np.broadcast_to(np.asarray(s, float), shape).ravel()
                bad_se = ~(np.isfinite(s) & (s >= 0))
                if bad_se.any():
                    k = int(np.flatnonzero(bad_se)[0])
                    raise ValueError(f"{what}: {side} must be finite and >= 0; value {k} is {float(s[k])!r}")
                se = se + s**2
        floor = np.broadcast_to(np.asarray(abs_floor, float), shape).ravel()
        rule, tol = "statistical", np.maximum(floor, n_se * np.sqrt(se))
        out = diff > tol
    ratio = np.where(tol > 0, diff / np.where(tol > 0, tol, 1.0), np.where(identical, 0.0, np.inf))
    lines = [f"  {labels[i]}: stored {a[i]:.6g}, fresh {b[i]:.6g}, |diff| {diff[i]:.3g}, tolerance {tol[i]:.3g}"
             for i in np.flatnonzero(out)[:20]]
    return Agreement(what=what, rule=rule, n_compared=int(a.size), n_bit_identical=int(identical.sum()),
                     n_outside=int(out.sum()), max_abs_diff=float(diff.max()),
                     max_diff_over_tolerance=float(ratio.max()), detail="\n".join(lines),
                     floor=_floor_text(abs_floor, unit),
                     n_se=float(n_se))


def _floor_text(abs_floor, unit) -> str:
    text = f"{np.min(abs_floor):.3g} {unit or 'mm/s'}"
    return text if np.ndim(abs_floor) == 0 else text + " (smallest; per value)"


def write_fingerprint(path: Path | str, fp: dict | None = None) -> Path:
    """Write a fingerprint beside a stored table (``<table>.env.json``)."""
    path = Path(path)
    path.write_text(json.dumps(environment_fingerprint() if fp is None else fp, indent=1, sort_keys=True) + "\n")
    return path


def read_fingerprint(path: Path | str) -> dict | None:
    """The fingerprint stored at ``path``; None if the table predates fingerprints (file absent)."""
    path = Path(path)
    if not path.exists():
        return None
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as e:
        raise ValueError(f"{path} is not a valid fingerprint ({e}): delete it and rebuild the table beside it") from None


def recheck_trials(stored_speed_mm_s, robots, frequency_hz, duty_cycle, *, stored_fingerprint: dict | None,
                   what: str, stored_se_mm_s=None, stored_feature=None, feature=None, ensemble=None,
                   settings=None, stored_ensemble=None, stored_members: int | None = None) -> list[Agreement]:
    """Re-simulate stored trials and judge them by :func:`compare_simulated`.

    Same environment: the stored numbers must be the plain trial (member 0), or, when they are the means
    of ``stored_ensemble``, that ensemble's means, bit for bit.
    Another environment: the stored speed against the mean of a fresh perturbation ensemble; a stored
    single trial (``stored_se_mm_s`` None) carries the fresh member spread as its SE.  ``feature``
    (measure, leg, phase_deg) also compares ``stored_feature`` (stored as float32: its floor is two
    float32 spacings).  ``stored_members`` K: the stored speeds are means of the first K members of the
    default ensemble (atlas-v2: 2), re-run as such in the same environment; elsewhere their SE is the
    fresh ensemble's member SD / sqrt(K) (a K-member spread is itself too uncertain to be the yardstick).
    Returns the speed agreement and, with a feature, the feature agreement.
    """
    from .model.sim import Ensemble, as_ensemble, walking_speed

    if stored_members is not None:
        if stored_ensemble is not None or stored_se_mm_s is not None:
            raise ValueError(f"{what}: stored_members sets the stored ensemble and its SE; give it alone, without "
                             "stored_ensemble or stored_se_mm_s")
        stored_members = check_int(stored_members, "stored_members", low=2, high=256)
        stored_ensemble = Ensemble.full(stored_members)

    current = environment_fingerprint()
    same = same_environment(stored_fingerprint, current)
    labels = [f"{getattr(r, 'label', i)} @ {f:g} Hz, D {d:g}" for i, (r, f, d)
              in enumerate(zip(robots, np.broadcast_to(frequency_hz, len(robots)), np.broadcast_to(duty_cycle, len(robots))))]
    kw = {} if settings is None else {"settings": settings}
    if same:
        det = walking_speed(robots, frequency_hz, duty_cycle, return_details=True, ensemble=stored_ensemble, **kw)
        fresh, fresh_se, stored_se = det.speed_mm_s, None, None
        fresh_feat = None if feature is None else det.feature(*feature).astype(np.float32)
        feat_se = None
    else:
        det = walking_speed(robots, frequency_hz, duty_cycle, return_details=True,
                            ensemble=Ensemble.full(CHECK_MEMBERS) if ensemble is None else as_ensemble(ensemble), **kw)
        fresh, fresh_se = det.speed_mm_s, det.speed_se_mm_s
        if stored_members is not None:
            stored_se_mm_s = det.speed_sd_mm_s / np.sqrt(stored_members)
        if stored_se_mm_s is None and stored_ensemble is not None:
            raise ValueError(f"{what}: stored ensemble means need their stored SE (stored_se_mm_s)")
        stored_se = det.speed_sd_mm_s if stored_se_mm_s is None else stored_se_mm_s
        fresh_feat = None if feature is None else det.feature(*feature)
        feat_se = None if feature is None else det.feature(*feature, stat="mean_sd")
    out = [compare_simulated(stored_speed_mm_s, fresh, stored_se=stored_se, fresh_se=fresh_se,
                             stored_fingerprint=stored_fingerprint, current_fingerprint=current,
                             what=f"{what}: speed_mm_s", labels=labels)]
    if feature is not None:
        sf = np.asarray(stored_feature, float)
        floor = 2.0 * np.spacing(np.abs(sf).astype(np.float32)).astype(float)
        se = None if feat_se is None else feat_se * np.sqrt(1.0 + 1.0 / det.n_members)
        out.append(compare_simulated(sf, fresh_feat, stored_se=se, stored_fingerprint=stored_fingerprint,
                                     current_fingerprint=current, what=f"{what}: feature {feature}",
                                     labels=labels, abs_floor=floor, unit="m"))
    return out
