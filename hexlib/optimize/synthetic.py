"""Cheap analytic heterogeneous swarms for tests and algorithm studies.

All objectives are defined in the unit coordinates of their ``bounds`` (default: the
model's useful band, 50-1000 Hz and duty 0.1-0.9), i.e. ``u = (x - low)/(high - low)``
per parameter, and expose the true per-robot optimum so regret can be measured:

* ``optimum_params_`` (n, 2): physical (frequency_hz, duty_cycle) of each robot's optimum;
* ``optimum_speed_`` (n,): the speed reached there (mm/s).

The sensing feature of the synthetic swarms is a fixed property of each robot (it does
not depend on the drive), standing in for an on-board measurement that correlates with
how the robot responds to the drive.
"""

from __future__ import annotations

import numpy as np

from .._validation import check_generator, check_int, check_real
from .objective import SwarmObjective
from .space import DEFAULT_BOUNDS

__all__ = ["BumpSwarm", "TwoFamilySwarm", "Sphere"]


def _check_bounds(bounds):
    if bounds is None:
        return DEFAULT_BOUNDS
    from .space import SearchSpace

    space = SearchSpace(frequency_hz=bounds["frequency_hz"], duty_cycle=bounds["duty_cycle"])
    return space.bounds_dict()


class _UnitSwarm(SwarmObjective):
    def __init__(self, bounds=None, noise_mm_s=0.0):
        super().__init__(noise_mm_s=noise_mm_s)
        self.bounds = _check_bounds(bounds)
        self._lower = np.array([self.bounds["frequency_hz"][0], self.bounds["duty_cycle"][0]])
        self._upper = np.array([self.bounds["frequency_hz"][1], self.bounds["duty_cycle"][1]])

    def _unit(self, f, d):
        x = np.column_stack([f, d])
        return (x - self._lower) / (self._upper - self._lower)

    def _physical(self, u):
        return self._lower + np.asarray(u, dtype=float) * (self._upper - self._lower)


class BumpSwarm(_UnitSwarm):
    """Each robot is a Gaussian bump with its own optimum, height and width.

    ``speed_i(u) = baseline + height_i * exp(-|u - c_i|^2 / (2 width_i^2))`` with ``u``
    the unit coordinates of (frequency_hz, duty_cycle).

    Parameters
    ----------
    n_robots : int
    rng : numpy.random.Generator
        Draws the robots: centres ``c_i ~ N(center, center_spread^2)`` clipped to
        [0.05, 0.95], heights and widths uniform in the given ranges.
    feature_noise : float
        The sensing feature is the unit frequency of the robot's optimum plus fixed
        Gaussian scatter of this standard deviation.
    noise_mm_s : float
        Observation noise added at every evaluation.
    """

    def __init__(
        self,
        n_robots=20,
        rng=None,
        *,
        center=(0.5, 0.5),
        center_spread=0.2,
        height_mm_s=(4.0, 12.0),
        width=(0.15, 0.3),
        baseline_mm_s=0.1,
        feature_noise=0.05,
        noise_mm_s=0.0,
        bounds=None,
    ):
        n = check_int(n_robots, "n_robots", low=1)
        check_generator(rng)
        spread = check_real(center_spread, "center_spread", low=0.0)
        centers = np.clip(np.asarray(center, float) + spread * rng.standard_normal((n, 2)), 0.05, 0.95)
        heights = rng.uniform(*height_mm_s, size=n)
        widths = rng.uniform(*width, size=n)
        feature = centers[:, 0] + check_real(feature_noise, "feature_noise", low=0.0) * rng.standard_normal(n)
        self._setup(centers, heights, widths, feature, baseline_mm_s, noise_mm_s, bounds)

    def _setup(self, centers, heights, widths, feature, baseline_mm_s, noise_mm_s, bounds):
        _UnitSwarm.__init__(self, bounds=bounds, noise_mm_s=noise_mm_s)
        self.centers_ = np.atleast_2d(np.asarray(centers, dtype=float))
        n = self.centers_.shape[0]
        self.heights_ = np.broadcast_to(np.asarray(heights, float), (n,)).copy()
        self.widths_ = np.broadcast_to(np.asarray(widths, float), (n,)).copy()
        if self.centers_.shape != (n, 2) or np.any(self.centers_ < 0) or np.any(self.centers_ > 1):
            raise ValueError("centers must be an (n, 2) array of unit coordinates in [0, 1]")
        if np.any(self.widths_ <= 0):
            raise ValueError("widths must be > 0")
        self.feature_ = None if feature is None else np.asarray(feature, dtype=float).copy()
        self.baseline_mm_s = check_real(baseline_mm_s, "baseline_mm_s")

    @classmethod
    def from_arrays(
        cls, centers, heights_mm_s, widths, feature=None, *, baseline_mm_s=0.1, noise_mm_s=0.0, bounds=None
    ):
        """Build a swarm from explicit unit-coordinate centres, heights and widths."""
        obj = cls.__new__(cls)
        BumpSwarm._setup(obj, centers, heights_mm_s, widths, feature, baseline_mm_s, noise_mm_s, bounds)
        return obj

    @property
    def n_robots(self) -> int:
        return self.centers_.shape[0]

    @property
    def has_feature(self) -> bool:
        return self.feature_ is not None

    @property
    def optimum_params_(self) -> np.ndarray:
        return self._physical(self.centers_)

    @property
    def optimum_speed_(self) -> np.ndarray:
        return self.baseline_mm_s + self.heights_

    def speed_at_unit(self, u):
        """Noise-free speed of every robot at unit positions ``u`` (n, 2)."""
        r2 = np.sum((np.asarray(u, float) - self.centers_) ** 2, axis=1)
        return self.baseline_mm_s + self.heights_ * np.exp(-0.5 * r2 / self.widths_**2)

    def _speed(self, frequency_hz, duty_cycle, need_feature):
        speed = self.speed_at_unit(self._unit(frequency_hz, duty_cycle))
        return speed, (self.feature_ if need_feature else None)

    def subset(self, robots):
        idx = np.atleast_1d(np.asarray(robots, dtype=int))
        obj = BumpSwarm.from_arrays(
            self.centers_[idx],
            self.heights_[idx],
            self.widths_[idx],
            None if self.feature_ is None else self.feature_[idx],
            baseline_mm_s=self.baseline_mm_s,
            noise_mm_s=self.noise_mm_s,
            bounds=self.bounds,
        )
        return obj

    def __repr__(self):
        return f"{type(self).__name__}(n_robots={self.n_robots}, noise_mm_s={self.noise_mm_s})"


class TwoFamilySwarm(BumpSwarm):
    """Two families of robots whose optima are far apart; the feature tells them apart.

    Robot ``i`` belongs to family ``i % 2``. Family 0 is faster (taller bumps), so the
    swarm-wide best always lies in family 0's region: a plain PSO drags family 1
    towards parameters that are poor for it, whereas grouping by the feature lets
    each family follow its own group best.

    The feature is the family index (0 or 1) plus fixed Gaussian scatter
    ``feature_noise``; ``families_`` holds the true labels.
    """

    def __init__(
        self,
        n_robots=20,
        rng=None,
        *,
        centers=((0.25, 0.3), (0.75, 0.7)),
        heights_mm_s=(10.0, 6.0),
        width=0.2,
        center_jitter=0.03,
        height_jitter_mm_s=0.5,
        baseline_mm_s=0.1,
        feature_noise=0.05,
        noise_mm_s=0.0,
        bounds=None,
    ):
        n = check_int(n_robots, "n_robots", low=2)
        check_generator(rng)
        families = np.arange(n) % 2
        fam_c = np.asarray(centers, dtype=float)
        fam_h = np.asarray(heights_mm_s, dtype=float)
        c = np.clip(fam_c[families] + center_jitter * rng.standard_normal((n, 2)), 0.0, 1.0)
        h = fam_h[families] + height_jitter_mm_s * rng.uniform(-1.0, 1.0, size=n)
        feature = families + feature_noise * rng.standard_normal(n)
        self._setup(c, h, np.full(n, float(width)), feature, baseline_mm_s, noise_mm_s, bounds)
        self.families_ = families

    def subset(self, robots):
        idx = np.atleast_1d(np.asarray(robots, dtype=int))
        obj = TwoFamilySwarm.__new__(TwoFamilySwarm)
        BumpSwarm._setup(
            obj, self.centers_[idx], self.heights_[idx], self.widths_[idx], self.feature_[idx],
            self.baseline_mm_s, self.noise_mm_s, self.bounds,
        )
        obj.families_ = self.families_[idx]
        return obj


class Sphere(_UnitSwarm):
    """Homogeneous textbook objective: every robot has ``speed = -|u - center|^2``.

    ``u`` are unit coordinates; the maximum 0 is at ``center`` for every robot. Used to
    cross-check the PSO update equations against the known behaviour on the sphere.
    """

    def __init__(self, n_robots=20, center=(0.3, 0.6), *, noise_mm_s=0.0, bounds=None):
        super().__init__(bounds=bounds, noise_mm_s=noise_mm_s)
        self._n = check_int(n_robots, "n_robots", low=1)
        self.center = np.asarray(center, dtype=float)
        if self.center.shape != (2,) or np.any(self.center < 0) or np.any(self.center > 1):
            raise ValueError(f"center must be 2 unit coordinates in [0, 1]; got {center!r}")

    @property
    def n_robots(self) -> int:
        return self._n

    @property
    def optimum_params_(self) -> np.ndarray:
        return np.tile(self._physical(self.center), (self._n, 1))

    @property
    def optimum_speed_(self) -> np.ndarray:
        return np.zeros(self._n)

    def _speed(self, frequency_hz, duty_cycle, need_feature):
        u = self._unit(frequency_hz, duty_cycle)
        return -np.sum((u - self.center) ** 2, axis=1), None

    def subset(self, robots):
        idx = np.atleast_1d(np.asarray(robots, dtype=int))
        return Sphere(len(idx), self.center, noise_mm_s=self.noise_mm_s, bounds=self.bounds)

    def __repr__(self):
        return f"Sphere(n_robots={self._n}, center={tuple(self.center)})"
