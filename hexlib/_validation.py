"""The one home of argument checks (numpy only, no heavy imports).

Every check raises ``ValueError`` whose message names the offending argument, its value and
the valid range. One scalar check, ``check_real(value, name, low=, high=, unit=)`` ("name=value is
invalid: valid range is [lo, hi]"); ``check_int``, ``check_choice``, ``check_in_range`` and
``param_array`` (per robot, for arrays) beside it. ``check_generator`` is the single
"rng must be a numpy.random.Generator" check; ``check_indices`` checks index arrays and
``check_memory`` refuses requests that could not fit in memory before anything is allocated.
"""

from __future__ import annotations

import numbers
import os
from collections.abc import Mapping

import numpy as np

__all__ = [
    "PARAMETER_NAMES",
    "auto_progress_allowed",
    "check_choice",
    "check_generator",
    "check_in_range",
    "check_indices",
    "check_int",
    "check_memory",
    "check_progress",
    "check_real",
    "grid_axis",
    "memory_limit_bytes",
    "param_array",
    "per_parameter",
]

PARAMETER_NAMES = ("frequency_hz", "duty_cycle")


def check_real(value, name, *, low=None, high=None, low_open=False, high_open=False, unit: str = ""):
    """Return ``value`` as a float after checking it is a finite real (not bool, str or None) in the range;
    else a ValueError naming the parameter, the value and the valid range (``unit`` after it).

    ``low``/``high`` are the bounds (``None`` = unbounded); ``low_open``/``high_open``
    make the corresponding bound exclusive. The project's one scalar check.
    """
    interval = (("(" if low_open or low is None else "[") + ("-inf" if low is None else f"{float(low):g}") + ", "
                + ("inf" if high is None else f"{float(high):g}") + (")" if high_open or high is None else "]"))
    u = f" {unit}" if unit else ""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}={value!r} is not a number: valid range is {interval}{u}")
    v = float(value)
    too_low = low is not None and (v <= low if low_open else v < low)
    too_high = high is not None and (v >= high if high_open else v > high)
    if not np.isfinite(v) or too_low or too_high:
        raise ValueError(f"{name}={value!r} is invalid: valid range is {interval}{u}")
    return v


def check_int(value, name, *, low=None, high=None):
    """Return ``value`` as an int after checking it is an integer in [low, high]."""
    rng_txt = f"[{'-inf' if low is None else low}, {'inf' if high is None else high}]"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer in {rng_txt}; got {value!r}")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        raise ValueError(f"{name} must be an integer in {rng_txt}; got {value!r}")
    return value


def check_indices(value, name, n, *, negative=False, what="indices"):
    """``value`` as a 1-d int array of indices into ``n`` items: a 1-d sequence of integers in
    [0, n - 1] (``negative=True``: [-n, n - 1], numpy's positions). Floats, booleans, strings and
    arrays of other shapes are refused: ``np.asarray(value, dtype=int)`` would truncate 0.5 to 0,
    read a mask as 0/1 and flatten a 2-d array without a word."""
    lo, hi = (-n if negative else 0), n - 1
    expect = f"{name} must be a 1-d sequence of integers ({what} in [{lo}, {hi}])"
    if value is None or isinstance(value, (str, bytes, Mapping)):
        raise ValueError(f"{expect}; got {value!r}")
    try:
        a = np.asarray(value)
    except (TypeError, ValueError):  # ragged nesting
        raise ValueError(f"{expect}; got {value!r}") from None
    if a.ndim != 1:
        hint = " (a single index: wrap it in a list)" if a.ndim == 0 else ""
        raise ValueError(f"{expect}; got an array of shape {a.shape}{hint}")
    if a.size == 0:
        return np.zeros(0, dtype=int)  # [] has dtype float but holds no index
    if a.dtype == object and all(isinstance(v, numbers.Integral) and not isinstance(v, (bool, np.bool_))
                                 for v in a):
        a = a.astype(int)
    if a.dtype == bool or not np.issubdtype(a.dtype, np.integer):
        i = next((i for i, v in enumerate(a.tolist())
                  if isinstance(v, bool) or not isinstance(v, numbers.Integral)), 0)
        raise ValueError(f"{expect}; {name}[{i}]={a.tolist()[i]!r} is not an integer")
    bad = np.flatnonzero((a < lo) | (a > hi))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"{name}[{i}]={int(a[i])} is invalid: {what} must be in [{lo}, {hi}]")
    return np.asarray(a, dtype=int)


def memory_limit_bytes() -> int:
    """The most memory one request may need: the machine's physical RAM (``os.sysconf``), or 16 GiB
    where that is unknown. Requests above it could never run; ones below it are never refused."""
    try:
        return int(os.sysconf("SC_PAGE_SIZE")) * int(os.sysconf("SC_PHYS_PAGES"))
    except (AttributeError, ValueError, OSError):
        return 16 * 2**30


def _size(nbytes: float) -> str:
    for unit, k in (("TiB", 40), ("GiB", 30), ("MiB", 20), ("KiB", 10)):
        if nbytes >= 2**k:
            return f"{nbytes / 2**k:.3g} {unit}"
    return f"{nbytes:.0f} B"


def check_memory(name, n, bytes_each, what, unit="item"):
    """Refuse ``n`` items of ~``bytes_each`` bytes each when they exceed :func:`memory_limit_bytes`
    (numpy would otherwise fail mid-way with "Unable to allocate ..." or the machine would swap)."""
    need, limit = float(n) * bytes_each, memory_limit_bytes()
    if need > limit:
        raise ValueError(f"{name}={n} is too large: {what} would need about {_size(need)} ({_size(bytes_each)} "
                         f"per {unit}), more than the memory limit of {_size(limit)} (the physical RAM); "
                         f"split it into batches of at most {int(limit // bytes_each)} {unit}s")
    return n


def check_choice(value, name, choices):
    if not isinstance(value, str) or value not in choices:
        raise ValueError(f"{name} must be one of {tuple(choices)}; got {value!r}")
    return value


def check_generator(rng, name="rng"):
    """Require an explicit :class:`numpy.random.Generator` (never the global state)."""
    if not isinstance(rng, np.random.Generator):
        raise ValueError(
            f"{name} must be a numpy.random.Generator, e.g. numpy.random.default_rng(seed); "
            f"got {type(rng).__name__}"
        )
    return rng


def auto_progress_allowed() -> bool:
    """``progress="auto"`` may show a bar unless ``HEXLIB_PROGRESS=0`` (set by make for notebooks run
    by papermill and nbval, where a bar would only leave stderr noise in the saved outputs)."""
    import os

    v = os.environ.get("HEXLIB_PROGRESS", "")
    if v not in ("", "0", "1"):
        raise ValueError(f"HEXLIB_PROGRESS={v!r}: valid values are '0' (no automatic progress bars) or '1'")
    return v != "0"


def check_progress(progress):
    if isinstance(progress, (bool, np.bool_)):
        return bool(progress)
    if progress == "auto":
        return "auto"
    raise ValueError(f"progress must be True, False or 'auto'; got {progress!r}")


def per_parameter(value, name, *, low=0.0, low_open=False, allow_none=False):
    """Normalise a per-parameter setting to a float array ordered (frequency_hz, duty_cycle).

    Accepts a scalar (same value for both), a length-2 sequence in that order, or a
    mapping with the keys ``frequency_hz`` and ``duty_cycle``.
    """
    if value is None:
        if allow_none:
            return None
        raise ValueError(f"{name} must not be None")
    if isinstance(value, Mapping):
        unknown = set(value) - set(PARAMETER_NAMES)
        missing = set(PARAMETER_NAMES) - set(value)
        if unknown or missing:
            raise ValueError(
                f"{name} as a mapping needs exactly the keys {PARAMETER_NAMES}; "
                f"got {sorted(map(str, value))}"
            )
        items = [value[p] for p in PARAMETER_NAMES]
    elif isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_)):
        items = [value, value]
    else:
        try:
            items = list(value)
        except TypeError:
            raise ValueError(
                f"{name} must be a number, a pair (frequency_hz, duty_cycle) or a mapping; "
                f"got {value!r}"
            ) from None
        if len(items) != 2:
            raise ValueError(
                f"{name} must have 2 entries ordered (frequency_hz, duty_cycle); got {value!r}"
            )
    out = np.array(
        [
            check_real(v, f"{name}[{p!r}]", low=low, low_open=low_open)
            for v, p in zip(items, PARAMETER_NAMES)
        ],
        dtype=float,
    )
    return out


# ----------------------------------------------------------------- simulator-style checks


def check_in_range(name, a, lo, hi, *, lo_open=False, hi_open=False):
    """Return ``a`` unless an entry is non-finite or outside the range; the error names ``name[i]``."""
    bad = ~np.isfinite(a)
    bad |= (a <= lo) if lo_open else (a < lo)
    bad |= (a >= hi) if hi_open else (a > hi)
    if bad.any():
        idx = np.flatnonzero(bad)
        i = int(idx[0])
        lb, rb = ("(" if lo_open else "["), (")" if hi_open else "]")
        more = f"; {idx.size} entries are invalid: {idx[:10].tolist()}" if idx.size > 1 else ""
        raise ValueError(f"{name}[{i}]={float(a[i])!r} is invalid: {name} must be finite and within "
                         f"{lb}{lo:g}, {hi:g}{rb}{more}")
    return a


def param_array(value, name, n, lo, hi, *, lo_open=False, hi_open=False) -> np.ndarray:
    """``value`` (a scalar or shape ``(n,)``) as a new float array of shape ``(n,)``, range-checked."""
    if value is None or isinstance(value, (str, bytes, bool)):
        raise ValueError(f"{name}={value!r} is not a number: expected a number in [{lo:g}, {hi:g}] "
                         "or an array of them (one per robot)")
    try:
        a = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not numeric: expected a number or an array of numbers") from None
    if a.ndim > 0 and any(v is None or isinstance(v, (str, bytes, bool)) for v in np.ravel(np.asarray(value, dtype=object))):
        raise ValueError(f"{name} holds a non-number ({value!r}): expected numbers in [{lo:g}, {hi:g}]")
    if a.ndim == 0:
        a = np.full(n, float(a))
    elif a.shape != (n,):
        raise ValueError(f"{name} has shape {a.shape}; it must be a scalar or have shape ({n},) (one per robot)")
    return check_in_range(name, a, lo, hi, lo_open=lo_open, hi_open=hi_open)


def grid_axis(name: str, value, lo: float, hi: float, *, lo_open: bool = False, hi_open: bool = False) -> np.ndarray:
    """A grid axis: a scalar or a non-empty 1-d sequence of finite numbers in [lo, hi] (ends open on
    request), as a 1-d float array."""
    if value is None or isinstance(value, (str, bytes, bool)):
        raise ValueError(f"{name}={value!r} is not a number: expected a number in [{lo:g}, {hi:g}] or a 1-d sequence")
    try:
        a = np.atleast_1d(np.asarray(value, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is invalid: expected a number or a 1-d sequence of numbers") from None
    if a.ndim != 1 or a.size == 0:
        raise ValueError(f"{name} must be a scalar or a non-empty 1-d sequence, got shape {a.shape}")
    return check_in_range(name, a, lo, hi, lo_open=lo_open, hi_open=hi_open)


def read_toml(path, *, what: str, missing: str, fix: str) -> dict:
    """The one TOML reader: ``what`` names the file's role (e.g. "parameter file"); a missing file
    raises FileNotFoundError with ``missing`` (where it should come from), an unreadable or invalid one
    ValueError with ``fix``; both name the file."""
    import tomllib
    from pathlib import Path

    path = Path(path) if not hasattr(path, "read_bytes") else path
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise FileNotFoundError(f"{what} {path} not found: {missing}") from None
    except OSError as e:
        raise ValueError(f"{what} {path} cannot be read ({type(e).__name__}: {e}); {fix}") from None
    try:
        return tomllib.loads(data.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as e:
        raise ValueError(f"{what} {path} is not valid TOML ({e}); {fix}") from None
