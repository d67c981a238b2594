"""Public simulation entry points: :func:`simulate` (one trajectory) and :func:`walking_speed` (swarm).

Timeline of every run: the robot settles on its legs with the drive off for ``settle_s``; the drive
then starts (tripod A first); the first ``transient_s`` of driving are discarded; the speed and the
phase statistics are measured over the following whole drive cycles covering at least ``window_s``.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from .._validation import check_real_number, param_array
from ..params import LEG_NAMES, Robot
from . import fast
from .assemble import FREQ_MAX_HZ, FREQ_MIN_HZ, pack
from .equations import F_FX, F_FY, F_FZ, F_GAP, F_PX, F_PY, F_PZ, N_FOOT_OUT, N_STATE

DUTY_MIN, DUTY_MAX = 0.0, 1.0
#: largest accepted time step: the dt study of notebook 00 goes up to 2e-5 s, where speeds already
#: move by up to ~25 % at sensitive settings; anything coarser is refused
DT_MAX_ACCURATE_S = 2e-5


class SimulationDiverged(RuntimeError):
    """A robot's integration blew up; the message names the robot and its drive parameters."""


@dataclass(frozen=True)
class SimSettings:
    """Durations (s), time step rule and phase resolution of a simulation."""

    settle_s: float = 0.02
    transient_s: float = 0.25
    window_s: float = 0.5
    dt_s: float | None = None
    steps_per_period: float = 40.0
    dt_max_s: float = 7.5e-6
    n_phase: int = 36
    #: "full" measures over the whole window; "adaptive" stops at the first cycle start after
    #: ``min_window_s`` where the speed's standard error is below max(speed_se_mm_s,
    #: speed_se_rel * |speed|) - a shorter, slightly different estimate (tests/test_adaptive_window.py)
    window_mode: str = "full"
    min_window_s: float = 0.1
    speed_se_mm_s: float = 0.01
    speed_se_rel: float = 0.002

    def __post_init__(self):
        for name, lo, hi in (("settle_s", 0.0, 10.0), ("transient_s", 0.0, 100.0), ("window_s", 1e-4, 100.0)):
            check_real_number(name, getattr(self, name), lo, hi, "s")
        # coarser steps bias the speeds (dt 1e-4 s moves the nominal 200 Hz speed from 6.2 to 4.0 mm/s;
        # notebook 00 shows the dt sensitivity): refuse them instead of returning biased numbers
        if self.dt_s is not None:
            check_real_number("dt_s", self.dt_s, 1e-8, DT_MAX_ACCURATE_S, "s (or None for the automatic step; "
                              f"steps above {DT_MAX_ACCURATE_S:g} s bias the speeds)")
        check_real_number("steps_per_period", self.steps_per_period, 5, 1e4)
        check_real_number("dt_max_s", self.dt_max_s, 1e-8, DT_MAX_ACCURATE_S,
                          f"s (steps above {DT_MAX_ACCURATE_S:g} s bias the speeds)")
        if isinstance(self.n_phase, bool) or int(self.n_phase) != self.n_phase or not 4 <= self.n_phase <= 360:
            raise ValueError(f"n_phase={self.n_phase!r}: must be an integer in [4, 360]")
        object.__setattr__(self, "n_phase", int(self.n_phase))
        if self.window_mode not in ("full", "adaptive"):
            raise ValueError(f"window_mode={self.window_mode!r}: valid values are 'full', 'adaptive'")
        # min_window_s above window_s simply means "never stop early" (the timeline clips it)
        for name, lo, hi in (("min_window_s", 1e-3, 100.0), ("speed_se_mm_s", 0.0, 100.0),
                             ("speed_se_rel", 0.0, 1.0)):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"{name}={v!r} is invalid: valid range is [{lo:g}, {hi:g}]")


def resolve_settings(settings, kwargs) -> SimSettings:
    if settings is None:
        return SimSettings(**kwargs)
    if kwargs:
        return replace(settings, **kwargs)
    return settings


def as_robots(robots) -> list:
    if isinstance(robots, Robot):
        return [robots]
    try:
        lst = list(robots)
    except TypeError:
        raise ValueError(f"robots must be a hexlib Robot or a sequence of Robot, got {type(robots).__name__}") from None
    if len(lst) == 0:
        raise ValueError("robots is empty: need at least one Robot")
    for i, r in enumerate(lst):
        if not isinstance(r, Robot):
            raise ValueError(f"robots[{i}] is a {type(r).__name__}, expected hexlib.Robot")
    return lst


@dataclass(frozen=True)
class Timeline:
    dt_s: np.ndarray
    n_steps: np.ndarray
    m_start: np.ndarray
    m_end: np.ndarray
    n_cycles: np.ndarray
    m_min_end: np.ndarray


def timeline(freq, dt, s: SimSettings) -> Timeline:
    """Step counts and the measured window in units of drive phase samples (cycle * n_phase)."""
    k0 = np.ceil(s.transient_s * freq - 1e-9).astype(np.int64)  # first measured cycle start
    ncyc = np.maximum(np.ceil(s.window_s * freq - 1e-9).astype(np.int64), 2)
    t_end = s.settle_s + (k0 + ncyc) / freq
    n_steps = np.ceil(t_end / dt + 1e-9).astype(np.int64) + 1
    kmin = np.minimum(np.maximum(np.ceil(s.min_window_s * freq - 1e-9).astype(np.int64), 3), ncyc)
    return Timeline(dt, n_steps, k0 * s.n_phase, (k0 + ncyc) * s.n_phase, ncyc, (k0 + kmin) * s.n_phase)


@dataclass
class SpeedDetails:
    """Everything one batch of ``walking_speed`` measured, per robot (arrays with leading dim n).

    ``phase_mean[r, measure, leg, phase]`` / ``phase_std`` are the mean and cycle-to-cycle standard
    deviation of the foot measures :data:`hexlib.model.fast.MEASURES` (relative to the body, metres or
    m/s) at drive phases ``phase_deg``.
    """

    speed_mm_s: np.ndarray
    lateral_speed_mm_s: np.ndarray
    contact_fraction: np.ndarray
    mean_height_m: np.ndarray
    mean_pitch_rad: np.ndarray
    mean_roll_rad: np.ndarray
    phase_mean: np.ndarray
    phase_std: np.ndarray
    phase_deg: np.ndarray
    frequency_hz: np.ndarray
    duty_cycle: np.ndarray
    dt_s: np.ndarray
    n_cycles: np.ndarray
    measures: tuple = fast.MEASURES
    legs: tuple = LEG_NAMES

    def feature(self, measure: str, leg: int, phase_deg: float, stat: str = "mean") -> np.ndarray:
        """One sensing feature per robot: ``stat`` of ``measure`` of ``leg`` at the nearest phase bin."""
        if measure not in self.measures:
            raise ValueError(f"measure={measure!r}: valid values are {self.measures}")
        if not (isinstance(leg, (int, np.integer)) and 0 <= leg < 6):
            raise ValueError(f"leg={leg!r}: valid range is 0..5 ({', '.join(self.legs)})")
        if not np.isfinite(phase_deg):
            raise ValueError(f"phase_deg={phase_deg!r} must be finite (0-360)")
        arr = {"mean": self.phase_mean, "std": self.phase_std}.get(stat)
        if arr is None:
            raise ValueError(f"stat={stat!r}: valid values are 'mean', 'std'")
        n_phase = self.phase_deg.size
        b = int(round((phase_deg % 360.0) / 360.0 * n_phase)) % n_phase
        return arr[:, self.measures.index(measure), leg, b].copy()


def _check_finite(robots, freq, duty, out, what="walking_speed"):
    status = out[:, fast.O_STATUS]
    bad = np.flatnonzero((status != fast.STATUS_OK) | ~np.isfinite(out[:, fast.O_SPEED_X]))
    if bad.size:
        i = int(bad[0])
        raise SimulationDiverged(
            f"{what}: integration of robot {i} ({robots[i].label!r}) diverged at t={out[i, fast.O_T_FAIL]:.4g} s "
            f"with frequency_hz={freq[i]:g}, duty_cycle={duty[i]:g}; "
            f"{bad.size} robot(s) affected: {bad[:10].tolist()}")


def _prepare(robots, frequency_hz, duty_cycle, s):
    robots = as_robots(robots)
    n = len(robots)
    freq = param_array(frequency_hz, "frequency_hz", n, FREQ_MIN_HZ, FREQ_MAX_HZ, lo_open=False)
    duty = param_array(duty_cycle, "duty_cycle", n, DUTY_MIN, DUTY_MAX, lo_open=True, hi_open=True)
    dt = None if s.dt_s is None else np.full(n, float(s.dt_s))
    P, LEG, TER, Y0, dt = pack(robots, freq, duty, dt, s.settle_s, s.steps_per_period, s.dt_max_s)
    return robots, freq, duty, dt, P, LEG, TER, Y0


def step_counts(robots, frequency_hz, duty_cycle, *, settings: SimSettings | None = None, **settings_kwargs) -> np.ndarray:
    """Integration steps each robot's trial takes with these settings (full window), for cost estimates."""
    s = resolve_settings(settings, settings_kwargs)
    robots, freq, duty, dt, *_ = _prepare(robots, frequency_hz, duty_cycle, s)
    return timeline(freq, dt, s).n_steps


def _adaptive_tolerances(s: SimSettings) -> tuple[float, float]:
    """(absolute m/s, relative) standard-error tolerances for the fast kernel; -1 = full window."""
    if s.window_mode == "full":
        return -1.0, 0.0
    return s.speed_se_mm_s * 1e-3, s.speed_se_rel


def walking_speed(robots, frequency_hz, duty_cycle, *, settings: SimSettings | None = None,
                  return_details: bool = False, **settings_kwargs):
    """Steady-state forward speed (mm/s) of every robot at its own (frequency, duty cycle).

    ``robots``: a Robot or a sequence of them; ``frequency_hz`` / ``duty_cycle``: scalars or arrays of
    shape (n,).  Keyword settings (``transient_s``, ``window_s``, ``dt_s``, ...) override
    :class:`SimSettings`.  With ``return_details`` a :class:`SpeedDetails` is returned instead.
    Raises ``ValueError`` on bad input and :class:`SimulationDiverged` if any robot blows up.
    """
    s = resolve_settings(settings, settings_kwargs)
    robots, freq, duty, dt, P, LEG, TER, Y0 = _prepare(robots, frequency_hz, duty_cycle, s)
    n = len(robots)
    tl = timeline(freq, dt, s)
    out = np.zeros((n, fast.N_OUT))
    fsum = np.zeros((n, s.n_phase, 6, fast.N_MEAS))
    fsq = np.zeros_like(fsum)
    fcnt = np.zeros((n, s.n_phase))
    se_abs, se_rel = _adaptive_tolerances(s)
    fast.run_batch(P, LEG, TER, Y0, tl.n_steps, tl.m_start, tl.m_end, int(s.n_phase), bool(return_details),
                   out, fsum, fsq, fcnt, tl.m_min_end, se_abs, se_rel)
    _check_finite(robots, freq, duty, out)
    speed = out[:, fast.O_SPEED_X] * 1e3
    if not return_details:
        return speed
    cnt = fcnt[:, :, None, None]
    mean = fsum / cnt
    var = np.maximum(fsq / cnt - mean**2, 0.0)
    # -> [robot, measure, leg, phase]
    mean = np.ascontiguousarray(mean.transpose(0, 3, 2, 1))
    var = np.ascontiguousarray(var.transpose(0, 3, 2, 1))
    return SpeedDetails(
        speed_mm_s=speed,
        lateral_speed_mm_s=out[:, fast.O_SPEED_Y] * 1e3,
        contact_fraction=out[:, fast.O_CONTACT].copy(),
        mean_height_m=out[:, fast.O_MEAN_Z].copy(),
        mean_pitch_rad=out[:, fast.O_MEAN_PITCH].copy(),
        mean_roll_rad=out[:, fast.O_MEAN_ROLL].copy(),
        phase_mean=mean, phase_std=np.sqrt(var),
        phase_deg=np.arange(s.n_phase) * 360.0 / s.n_phase,
        frequency_hz=freq, duty_cycle=duty, dt_s=dt,
        n_cycles=np.maximum(out[:, fast.O_N_STROBE].astype(np.int64) - 1, 0),
    )


@dataclass
class Trajectory:
    """A recorded run of one robot (SI units; arrays indexed by sample first).

    ``body``: (n, 10) x, y, z, roll, pitch and their rates; ``q``/``qdot``: (n, 6, 2) modal coordinates
    (foot deflection along d_V, d_H); ``foot_world``: (n, 6, 3) foot positions; ``foot_body``: (n, 6, 3)
    foot positions relative to the CoM in body axes; ``foot_force``: (n, 6, 3) contact force on each
    foot (world); ``gap``: (n, 6); ``contact_mode``: (n, 6) 0 air / 1 stick / 2 slip; ``voltage``: (n, 2)
    tripod A/B drive; ``phase``: (n,) drive phase of tripod A in [0, 1) (NaN before the drive starts).
    """

    time_s: np.ndarray
    body: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    foot_world: np.ndarray
    foot_body: np.ndarray
    foot_force: np.ndarray
    gap: np.ndarray
    contact_mode: np.ndarray
    voltage: np.ndarray
    phase: np.ndarray
    speed_mm_s: float
    frequency_hz: float
    duty_cycle: float
    dt_s: float
    drive_start_s: float
    window_start_s: float
    legs: tuple = LEG_NAMES
    extra: dict = field(default_factory=dict)


def simulate(robot: Robot, frequency_hz: float, duty_cycle: float, *, settings: SimSettings | None = None,
             record_every: int | None = None, record_dt_s: float | None = 1e-4, **settings_kwargs) -> Trajectory:
    """Simulate one robot and return its :class:`Trajectory` (recorded every ``record_dt_s``).

    The run covers settle + transient + the measured window of ``walking_speed`` with the same settings;
    ``speed_mm_s`` of the trajectory equals what ``walking_speed`` returns for the robot.
    """
    if not isinstance(robot, Robot):
        raise ValueError(f"robot must be a hexlib Robot, got {type(robot).__name__}")
    s = resolve_settings(settings, settings_kwargs)
    robots, freq, duty, dt, P, LEG, TER, Y0 = _prepare([robot], frequency_hz, duty_cycle, s)
    tl = timeline(freq, dt, s)
    if record_every is None:
        if record_dt_s is None or not np.isfinite(record_dt_s) or record_dt_s <= 0:
            raise ValueError(f"record_dt_s={record_dt_s!r} must be > 0 s (or give record_every)")
        record_every = max(1, int(round(record_dt_s / dt[0])))
    if int(record_every) != record_every or record_every < 1:
        raise ValueError(f"record_every={record_every!r} must be an integer >= 1")
    record_every = int(record_every)
    n_steps = int(tl.n_steps[0])
    n_rec = (n_steps - 1) // record_every + 1
    if n_rec > 5_000_000:
        raise ValueError(f"record_every={record_every} would store {n_rec} samples; use a larger value")
    out = np.zeros(fast.N_OUT)
    fsum = np.zeros((s.n_phase, 6, fast.N_MEAS))
    fsq = np.zeros_like(fsum)
    fcnt = np.zeros(s.n_phase)
    rec_y = np.zeros((n_rec, N_STATE))
    rec_f = np.zeros((n_rec, 6, N_FOOT_OUT))
    rec_m = np.zeros((n_rec, 6), dtype=np.int8)
    rec_u = np.zeros((n_rec, 2))
    se_abs, se_rel = _adaptive_tolerances(s)
    got = fast.run_one(P[0], LEG[0], TER[0], Y0[0], n_steps, int(tl.m_start[0]), int(tl.m_end[0]),
                       int(s.n_phase), int(record_every), True, out, fsum, fsq, fcnt, rec_y, rec_f, rec_m, rec_u,
                       int(tl.m_min_end[0]), se_abs, se_rel)
    _check_finite(robots, freq, duty, out[None, :], what="simulate")
    t = np.arange(got) * record_every * dt[0]
    rec_y, rec_f, rec_m, rec_u = rec_y[:got], rec_f[:got], rec_m[:got], rec_u[:got]
    q = rec_y[:, 10:22].reshape(-1, 6, 2)
    qd = rec_y[:, 22:34].reshape(-1, 6, 2)
    leg = LEG[0]
    dv = leg[:, 6:9]
    dh = leg[:, 9:12]
    foot_body = leg[None, :, 0:3] + q[:, :, 0:1] * dv[None] + q[:, :, 1:2] * dh[None]
    phase = (t - s.settle_s) * freq[0]
    phase = np.where(phase >= 0, phase - np.floor(phase), np.nan)
    k0 = tl.m_start[0] // s.n_phase
    return Trajectory(
        time_s=t, body=rec_y[:, :10].copy(), q=q.copy(), qdot=qd.copy(),
        foot_world=rec_f[:, :, [F_PX, F_PY, F_PZ]].copy(), foot_body=foot_body,
        foot_force=rec_f[:, :, [F_FX, F_FY, F_FZ]].copy(), gap=rec_f[:, :, F_GAP].copy(),
        contact_mode=rec_m.copy(), voltage=rec_u.copy(), phase=phase,
        speed_mm_s=float(out[fast.O_SPEED_X] * 1e3), frequency_hz=float(freq[0]), duty_cycle=float(duty[0]),
        dt_s=float(dt[0]), drive_start_s=s.settle_s, window_start_s=s.settle_s + k0 / freq[0],
        extra={"contact_fraction": float(out[fast.O_CONTACT]), "lateral_speed_mm_s": float(out[fast.O_SPEED_Y] * 1e3)},
    )
