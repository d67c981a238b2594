"""Search space of the actuation parameters: square-wave frequency and duty cycle.

Positions are always carried as ``(n_robots, 2)`` float arrays in physical units,
column 0 = ``frequency_hz`` (Hz) and column 1 = ``duty_cycle`` (fraction of the
period the drive is high, 0..1), whichever parameters are optimised.

Bounds
------
The defaults are the model's useful band, frequency 50-1000 Hz and duty cycle
0.1-0.9 (hexlib simulator contract; the model spec lists the same drive ranges for
the optimizer). The first vertical leg mode of the nominal robot sits near 244 Hz and
the horizontal one near 800 Hz, so the band covers both resonances plus sub-harmonic
driving; duty cycles closer to 0 or 1 leave almost no energy in the fundamental.

Normalised ("unit") coordinates
-------------------------------
``u = (x - lower) / (upper - lower)`` maps the box onto [0, 1]^2. PSO, CPSO and SA
work in unit coordinates so that one set of weights / step sizes fits both
parameters although they differ by three orders of magnitude in their units.

Boundary rule
-------------
``boundary="reflect"`` (default): a coordinate that leaves [0, 1] is mirrored back at
the wall it crossed, repeatedly if needed (a triangle-wave fold, so any real value
maps inside); when a velocity is supplied its component is negated if the position
was mirrored an odd number of times (elastic wall). ``boundary="clip"``: the
coordinate is clipped to the nearest bound and the corresponding velocity component
is set to zero (absorbing wall). Either way the returned positions are inside the
closed box, and inactive parameters are reset to their fixed value.

Single-parameter variants
-------------------------
``parameters=("frequency_hz",)`` optimises frequency only; the duty cycle is held at
``fixed["duty_cycle"]`` (default: the middle of its bounds, 0.5). Likewise for
``parameters=("duty_cycle",)``.
"""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .._validation import PARAMETER_NAMES, check_choice, check_generator, check_int

__all__ = ["SearchSpace", "initial_positions", "PARAMETER_NAMES", "DEFAULT_BOUNDS"]

DEFAULT_BOUNDS = {"frequency_hz": (50.0, 1000.0), "duty_cycle": (0.1, 0.9)}
_PHYSICAL_LIMITS = {"frequency_hz": (0.0, np.inf), "duty_cycle": (0.0, 1.0)}


def _check_bounds(value, name):
    try:
        lo, hi = value
        lo, hi = float(lo), float(hi)
    except (TypeError, ValueError):
        raise ValueError(f"{name} bounds must be a pair (low, high); got {value!r}") from None
    plo, phi = _PHYSICAL_LIMITS[name]
    if not (np.isfinite(lo) and np.isfinite(hi) and plo <= lo < hi <= phi):
        raise ValueError(
            f"{name} bounds must be finite with {plo} <= low < high <= {phi}; got ({lo}, {hi})"
        )
    return (lo, hi)


@dataclass(frozen=True)
class SearchSpace:
    """Box of actuation parameters with normalisation, sampling and a boundary rule.

    Parameters
    ----------
    frequency_hz, duty_cycle : (low, high)
        Bounds in Hz and in fraction of the period.
    parameters : tuple of str
        Which parameters are optimised, any non-empty subset of
        ``("frequency_hz", "duty_cycle")``.
    boundary : {"reflect", "clip"}
        Rule for positions that leave the box (see module docstring).
    fixed : mapping, optional
        Values of the parameters that are *not* optimised. Defaults to the midpoint
        of their bounds.
    """

    frequency_hz: tuple = DEFAULT_BOUNDS["frequency_hz"]
    duty_cycle: tuple = DEFAULT_BOUNDS["duty_cycle"]
    parameters: tuple = PARAMETER_NAMES
    boundary: str = "reflect"
    fixed: Mapping | None = field(default=None)

    def __post_init__(self):
        object.__setattr__(self, "frequency_hz", _check_bounds(self.frequency_hz, "frequency_hz"))
        object.__setattr__(self, "duty_cycle", _check_bounds(self.duty_cycle, "duty_cycle"))
        params = (self.parameters,) if isinstance(self.parameters, str) else self.parameters
        try:
            params = tuple(params)
        except TypeError:
            raise ValueError(
                f"parameters must be a non-empty subset of {PARAMETER_NAMES}; got {self.parameters!r}"
            ) from None
        if (
            not params
            or len(set(params)) != len(params)
            or any(p not in PARAMETER_NAMES for p in params)
        ):
            raise ValueError(
                f"parameters must be a non-empty subset of {PARAMETER_NAMES} without repeats; "
                f"got {self.parameters!r}"
            )
        # canonical order
        object.__setattr__(self, "parameters", tuple(p for p in PARAMETER_NAMES if p in params))
        check_choice(self.boundary, "boundary", ("reflect", "clip"))
        fixed = {} if self.fixed is None else dict(self.fixed)
        for key, val in fixed.items():
            if key not in PARAMETER_NAMES:
                raise ValueError(f"fixed has unknown parameter {key!r}; valid: {PARAMETER_NAMES}")
            if key in self.parameters:
                raise ValueError(f"fixed[{key!r}] given but {key!r} is an optimised parameter")
            lo, hi = getattr(self, key)
            if not isinstance(val, numbers.Real) or not (lo <= float(val) <= hi):
                raise ValueError(f"fixed[{key!r}] must be within [{lo}, {hi}]; got {val!r}")
            fixed[key] = float(val)
        for key in PARAMETER_NAMES:
            if key not in self.parameters and key not in fixed:
                lo, hi = getattr(self, key)
                fixed[key] = 0.5 * (lo + hi)
        object.__setattr__(self, "fixed", fixed)

    # ------------------------------------------------------------------ geometry
    @property
    def lower(self) -> np.ndarray:
        return np.array([self.frequency_hz[0], self.duty_cycle[0]])

    @property
    def upper(self) -> np.ndarray:
        return np.array([self.frequency_hz[1], self.duty_cycle[1]])

    @property
    def active(self) -> np.ndarray:
        """Boolean mask (2,) of the optimised parameters."""
        return np.array([p in self.parameters for p in PARAMETER_NAMES])

    @property
    def n_active(self) -> int:
        return len(self.parameters)

    @property
    def fixed_values(self) -> np.ndarray:
        """(2,) array with the fixed value of inactive parameters, NaN for active ones."""
        return np.array([self.fixed.get(p, np.nan) for p in PARAMETER_NAMES])

    def bounds_dict(self) -> dict:
        return {"frequency_hz": self.frequency_hz, "duty_cycle": self.duty_cycle}

    def to_unit(self, x) -> np.ndarray:
        """Physical (..., 2) -> unit coordinates in [0, 1]."""
        x = np.asarray(x, dtype=float)
        return (x - self.lower) / (self.upper - self.lower)

    def from_unit(self, u) -> np.ndarray:
        """Unit (..., 2) -> physical coordinates."""
        u = np.asarray(u, dtype=float)
        return self.lower + u * (self.upper - self.lower)

    # ------------------------------------------------------------------ sampling
    def sample(self, n, rng) -> np.ndarray:
        """``n`` positions uniform in the box (inactive parameters at their fixed value)."""
        n = check_int(n, "n", low=1)
        check_generator(rng)
        u = np.empty((n, 2))
        u[:, self.active] = rng.random((n, self.n_active))
        x = self.from_unit(u)
        return self._apply_fixed(x)

    def _apply_fixed(self, x):
        x = np.array(x, dtype=float, copy=True)
        inactive = ~self.active
        x[:, inactive] = self.fixed_values[inactive]
        return x

    # ------------------------------------------------------------------ boundary
    def enforce_unit(self, u, velocity=None):
        """Apply the boundary rule in unit coordinates.

        Returns ``(u_inside, velocity_adjusted)``; ``velocity_adjusted`` is ``None``
        when no velocity was given.
        """
        u = np.array(u, dtype=float, copy=True)
        v = None if velocity is None else np.array(velocity, dtype=float, copy=True)
        outside = (u < 0.0) | (u > 1.0)
        if self.boundary == "reflect":
            folded = np.mod(u, 2.0)
            folded = np.where(folded > 1.0, 2.0 - folded, folded)
            if v is not None:
                odd = outside & (np.mod(np.floor(u), 2.0) == 1.0)
                v = np.where(odd, -v, v)
            u = folded
        else:  # clip
            u = np.clip(u, 0.0, 1.0)
            if v is not None:
                v = np.where(outside, 0.0, v)
        u = np.clip(u, 0.0, 1.0)  # guards round-off only
        inactive = ~self.active
        u[..., inactive] = self.to_unit(np.nan_to_num(self.fixed_values))[inactive]
        if v is not None:
            v[..., inactive] = 0.0
        return u, v

    def enforce(self, x) -> np.ndarray:
        """Apply the boundary rule to physical positions (n, 2); returns a new array."""
        u, _ = self.enforce_unit(self.to_unit(x))
        x = np.clip(self.from_unit(u), self.lower, self.upper)
        return self._apply_fixed(x)

    # ------------------------------------------------------------------ validation
    def validate_positions(self, x, n=None, name="init") -> np.ndarray:
        """Check an (n, 2) array of physical positions; return a float copy.

        Inactive columns are overwritten with their fixed value (documented rule, so
        initial positions of a two-parameter run can be reused by a single-parameter
        run).
        """
        try:
            arr = np.array(x, dtype=float)
        except (TypeError, ValueError):
            raise ValueError(f"{name} must be a numeric (n_robots, 2) array; got {type(x).__name__}") from None
        expected = "(n_robots, 2)" if n is None else f"({n}, 2)"
        if arr.ndim != 2 or arr.shape[1] != 2 or (n is not None and arr.shape[0] != n):
            raise ValueError(
                f"{name} must have shape {expected} with columns (frequency_hz, duty_cycle); "
                f"got shape {arr.shape}"
            )
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{name} contains NaN or infinite values")
        arr = self._apply_fixed(arr)
        for j, p in enumerate(PARAMETER_NAMES):
            lo, hi = getattr(self, p)
            bad = (arr[:, j] < lo) | (arr[:, j] > hi)
            if np.any(bad):
                raise ValueError(
                    f"{name}[:, {j}] ({p}) must be within [{lo}, {hi}]; "
                    f"rows {np.flatnonzero(bad).tolist()[:10]} are outside"
                )
        return arr


def initial_positions(space: SearchSpace | None, n: int, rng) -> np.ndarray:
    """Draw initial positions to share between runs (e.g. PSO and CPSO, Fig. 10).

    Pass the returned array as ``init=`` to several ``run`` calls.
    """
    space = SearchSpace() if space is None else space
    if not isinstance(space, SearchSpace):
        raise ValueError(f"space must be a SearchSpace or None; got {type(space).__name__}")
    return space.sample(n, rng)
