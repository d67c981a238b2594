"""Small argument checks shared by the optimizers.

Every check raises ``ValueError`` whose message names the offending argument and
states the valid range, so a bad configuration fails at construction time with an
actionable message.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping

import numpy as np

PARAMETER_NAMES = ("frequency_hz", "duty_cycle")


def check_real(value, name, *, low=None, high=None, low_open=False, high_open=False):
    """Return ``value`` as a float after checking it is a finite real in the range.

    ``low``/``high`` are the bounds (``None`` = unbounded); ``low_open``/``high_open``
    make the corresponding bound exclusive.
    """
    interval = (
        ("(" if low_open else "[")
        + ("-inf" if low is None else repr(float(low)))
        + ", "
        + ("inf" if high is None else repr(float(high)))
        + (")" if high_open or high is None else "]")
    )
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a real number in {interval}; got {value!r}")
    value = float(value)
    if not np.isfinite(value):
        raise ValueError(f"{name} must be a finite real number in {interval}; got {value!r}")
    too_low = low is not None and (value <= low if low_open else value < low)
    too_high = high is not None and (value >= high if high_open else value > high)
    if too_low or too_high:
        raise ValueError(f"{name} must be in {interval}; got {value!r}")
    return value


def check_int(value, name, *, low=None, high=None):
    """Return ``value`` as an int after checking it is an integer in [low, high]."""
    rng_txt = f"[{'-inf' if low is None else low}, {'inf' if high is None else high}]"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise ValueError(f"{name} must be an integer in {rng_txt}; got {value!r}")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        raise ValueError(f"{name} must be an integer in {rng_txt}; got {value!r}")
    return value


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
