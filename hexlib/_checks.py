"""Input validation shared by the simulator and the optimisers' objectives (no heavy imports).

Both take drive parameters as "a scalar or one value per robot" and must reject bad input with an
error that names the parameter, the offending robot and the valid range.
"""

from __future__ import annotations

import numpy as np

__all__ = ["check_in_range", "param_array", "check_real_number"]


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


def check_real_number(name: str, value, lo: float, hi: float, unit: str = "") -> float:
    """``value`` as a float if it is a real number (not bool, str or None) in [lo, hi]; else a ValueError
    naming the parameter, the value and the range."""
    import numbers

    u = f" {unit}" if unit else ""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name}={value!r} is not a number: valid range is [{lo:g}, {hi:g}]{u}")
    v = float(value)
    if not (np.isfinite(v) and lo <= v <= hi):
        raise ValueError(f"{name}={value!r} is invalid: valid range is [{lo:g}, {hi:g}]{u}")
    return v
