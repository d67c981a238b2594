"""Swarm objectives: one speed function per robot, evaluated for the whole swarm at once.

The optimizers never call the simulator directly; they talk to a
:class:`SwarmObjective`. One call of :meth:`SwarmObjective.evaluate` runs one trial on
every robot (robot ``i`` driven at ``frequency_hz[i]``, ``duty_cycle[i]``) and counts
``n_robots`` trials.

:class:`RobotSwarmObjective` wraps the hexlib simulator (imported lazily, so this
module stays importable while the simulator is absent or being edited);
:mod:`hexlib.optimize.synthetic` holds cheap analytic swarms for tests.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .._validation import check_generator, check_real, param_array
from .space import DEFAULT_BOUNDS

__all__ = [
    "Evaluation",
    "SwarmObjective",
    "RobotSwarmObjective",
    "as_objective",
]


@dataclass(frozen=True)
class Evaluation:
    """Outcome of one trial per robot.

    Attributes
    ----------
    speed_mm_s : ndarray (n,)
        Measured walking speed of each robot (mm/s), observation noise included.
    feature : ndarray (n,) or (n, k) or None
        On-board sensing feature(s), when requested and available.
    """

    speed_mm_s: np.ndarray
    feature: np.ndarray | None = None


class SwarmObjective(abc.ABC):
    """A heterogeneous swarm: robot ``i`` has its own speed function ``v_i(f, D)``.

    Subclasses implement :attr:`n_robots` and :meth:`_speed` (noise-free); the base
    class validates inputs, adds Gaussian observation noise of standard deviation
    :attr:`noise_mm_s` (drawn from the ``rng`` passed to :meth:`evaluate`, nothing is
    drawn when it is 0) and counts trials.

    Attributes
    ----------
    bounds : dict
        Valid input domain per parameter; evaluation outside raises ``ValueError``.
    count : int
        Number of trials performed so far (``n_robots`` per :meth:`evaluate` call).
    """

    bounds = DEFAULT_BOUNDS
    noise_mm_s = 0.0

    def __init__(self, noise_mm_s=0.0):
        self.noise_mm_s = check_real(noise_mm_s, "noise_mm_s", low=0.0)
        self._count = 0

    # -------------------------------------------------------------- interface
    @property
    @abc.abstractmethod
    def n_robots(self) -> int:
        """Number of robots in the swarm."""

    @property
    def has_feature(self) -> bool:
        """Whether :meth:`evaluate` can return a sensing feature."""
        return False

    @abc.abstractmethod
    def _speed(self, frequency_hz, duty_cycle, need_feature):
        """Return ``(speed_mm_s (n,), feature or None)`` without observation noise."""

    def _trial_sd(self, frequency_hz, duty_cycle) -> np.ndarray | None:
        """Standard deviation of a single trial around :meth:`_speed` per robot, replayed as seeded
        noise by :meth:`evaluate`; None (the default) when the speeds already are single trials."""
        return None

    def subset(self, robots) -> SwarmObjective:
        """A new objective with only the robots at the given indices (optional)."""
        raise NotImplementedError(f"{type(self).__name__} does not support subset()")

    # -------------------------------------------------------------- evaluation
    @property
    def count(self) -> int:
        return getattr(self, "_count", 0)

    def reset_count(self) -> None:
        self._count = 0

    def evaluate(self, frequency_hz, duty_cycle, *, rng=None, need_feature=False) -> Evaluation:
        """Run one trial on every robot.

        Parameters
        ----------
        frequency_hz, duty_cycle : array (n_robots,) or scalar
            Drive parameters per robot (Hz, fraction).
        rng : numpy.random.Generator, optional
            Source of the observation noise; required when ``noise_mm_s > 0``.
        need_feature : bool
            Also compute the sensing feature (raises if the objective has none).
        """
        n = self.n_robots
        f = param_array(frequency_hz, "frequency_hz", n, *self.bounds["frequency_hz"])
        d = param_array(duty_cycle, "duty_cycle", n, *self.bounds["duty_cycle"])
        if need_feature and not self.has_feature:
            raise ValueError(
                f"{type(self).__name__} has no sensing feature; configure one "
                "(e.g. RobotSwarmObjective(robots, feature=hexlib.sensing.chosen_feature()))"
            )
        speed, feature = self._speed(f, d, bool(need_feature))
        speed = np.asarray(speed, dtype=float)
        if speed.shape != (n,):
            raise ValueError(f"objective returned speeds of shape {speed.shape}, expected ({n},)")
        if not np.all(np.isfinite(speed)):
            raise ValueError(
                f"objective returned non-finite speeds for robots {np.flatnonzero(~np.isfinite(speed)).tolist()}"
            )
        spread = self._trial_sd(f, d)
        if spread is not None:  # drawn before the observation noise; nothing is drawn without it
            if rng is None:
                raise ValueError(f"rng must be given (numpy.random.Generator): {type(self).__name__} replays "
                                 "each trial's spread")
            check_generator(rng)
            spread = np.asarray(spread, dtype=float)
            if spread.shape != (n,) or not np.all(np.isfinite(spread) & (spread >= 0)):
                raise ValueError(f"objective returned a trial spread that is not ({n},) finite values >= 0")
            speed = speed + spread * rng.standard_normal(n)
        noise = getattr(self, "noise_mm_s", 0.0)
        if noise > 0:
            if rng is None:
                raise ValueError("rng must be given (numpy.random.Generator) when noise_mm_s > 0")
            check_generator(rng)
            speed = speed + rng.normal(0.0, noise, size=n)
        if need_feature:
            feature = np.asarray(feature, dtype=float)
            if feature.ndim not in (1, 2) or feature.shape[0] != n:
                raise ValueError(f"feature must have shape ({n},) or ({n}, k); got {feature.shape}")
            if not np.all(np.isfinite(feature)):
                raise ValueError("feature contains NaN or infinite values")
        else:
            feature = None
        self._count = self.count + n
        return Evaluation(speed_mm_s=speed, feature=feature)


# ---------------------------------------------------------------------- simulator
def _robot_class():
    """The simulator's Robot class, or the ImportError explaining why it is missing."""
    try:
        from hexlib.params import Robot
    except Exception as exc:  # noqa: BLE001 - report any failure of the lazy import
        return None, exc
    return Robot, None


def _check_robots(robots):
    if isinstance(robots, (str, bytes)) or not isinstance(robots, (Sequence, np.ndarray)):
        raise ValueError(
            "swarm must be a SwarmObjective or a sequence of hexlib.params.Robot; "
            f"got {type(robots).__name__}"
        )
    robots = list(robots)
    if not robots:
        raise ValueError("swarm must contain at least one robot; got an empty sequence")
    Robot, err = _robot_class()
    bad = [r for r in robots if Robot is None or not isinstance(r, Robot)]
    if bad:
        why = "" if Robot is not None else f" (hexlib.params.Robot could not be imported: {err!r})"
        types = sorted({type(r).__name__ for r in bad})
        raise ValueError(
            f"swarm must contain hexlib.params.Robot objects; got {len(bad)} item(s) of type "
            f"{', '.join(types)}{why}"
        )
    return robots


def _resolve_feature(feature):
    # a feature is named by its one type, hexlib.sensing.FootPhaseFeature (or any callable of the details)
    if feature is None or callable(feature):
        return feature
    raise ValueError(
        "feature must be None, a hexlib.sensing.FootPhaseFeature (e.g. hexlib.sensing.chosen_feature(), the "
        f"project's feature) or a callable details -> (n,) / (n, k) array; got {feature!r}"
    )


class RobotSwarmObjective(SwarmObjective):
    """Swarm of simulated hexapods, evaluated with :func:`hexlib.walking_speed`.

    Parameters
    ----------
    robots : sequence of hexlib.params.Robot
    feature : None, FootPhaseFeature or callable
        Sensing feature computed from the simulator details (``return_details=True``
        is only requested when a feature is needed), e.g. the project's feature
        :func:`hexlib.sensing.chosen_feature`.
    noise_mm_s : float
        Standard deviation of additive Gaussian observation noise on the speed.
    sim_kwargs : dict, optional
        Extra keyword arguments for :func:`hexlib.walking_speed`.
    """

    def __init__(self, robots, feature=None, noise_mm_s=0.0, sim_kwargs=None):
        super().__init__(noise_mm_s=noise_mm_s)
        self.robots = _check_robots(robots)
        self.feature = _resolve_feature(feature)
        if sim_kwargs is not None and not isinstance(sim_kwargs, dict):
            raise ValueError(f"sim_kwargs must be a dict or None; got {type(sim_kwargs).__name__}")
        self.sim_kwargs = dict(sim_kwargs or {})

    @property
    def n_robots(self) -> int:
        return len(self.robots)

    @property
    def has_feature(self) -> bool:
        return self.feature is not None

    def _speed(self, frequency_hz, duty_cycle, need_feature):
        from hexlib import walking_speed  # lazy: keep hexlib.optimize light

        if need_feature:
            details = walking_speed(
                self.robots, frequency_hz, duty_cycle, return_details=True, **self.sim_kwargs
            )
            return details.speed_mm_s, self.feature(details)
        return walking_speed(self.robots, frequency_hz, duty_cycle, **self.sim_kwargs), None

    def subset(self, robots) -> RobotSwarmObjective:
        idx = np.atleast_1d(np.asarray(robots, dtype=int))
        return RobotSwarmObjective(
            [self.robots[i] for i in idx],
            feature=self.feature,
            noise_mm_s=self.noise_mm_s,
            sim_kwargs=self.sim_kwargs,
        )

    def __repr__(self):
        return (
            f"RobotSwarmObjective(n_robots={self.n_robots}, feature={self.feature!r}, "
            f"noise_mm_s={self.noise_mm_s})"
        )


def as_objective(swarm, feature=None) -> SwarmObjective:
    """Return ``swarm`` as a :class:`SwarmObjective`.

    Accepts a SwarmObjective (returned unchanged; ``feature`` must then be None), a
    single ``hexlib.params.Robot`` or a sequence of them (wrapped in a
    :class:`RobotSwarmObjective` with the given ``feature``). Anything else raises
    ``ValueError`` naming the offending type.
    """
    if isinstance(swarm, SwarmObjective):
        if feature is not None:
            raise ValueError(
                "feature can only be given when wrapping robots; configure it on the objective"
            )
        return swarm
    Robot, _ = _robot_class()
    if Robot is not None and isinstance(swarm, Robot):
        swarm = [swarm]
    return RobotSwarmObjective(swarm, feature=feature)

