"""Public simulation entry points: :func:`simulate` (one trajectory) and :func:`walking_speed` (swarm).

Timeline of every run: the robot settles on its legs with the drive off for ``settle_s``; the drive
then starts (tripod A first); the first ``transient_s`` of driving are discarded; the speed and the
phase statistics are measured over the following whole drive cycles covering at least ``window_s``.
"""

from __future__ import annotations

import math
from collections.abc import Sized
from dataclasses import dataclass, field, replace

import numpy as np

from .._validation import check_memory, check_real, param_array
from ..params import LEG_NAMES, N_LEGS, Robot
from . import fast
from .assemble import FREQ_MAX_HZ, FREQ_MIN_HZ, pack
from .equations import F_FX, F_FY, F_FZ, F_GAP, F_PX, F_PY, F_PZ, N_FOOT_OUT, N_L, N_P, N_STATE, P_DT, P_TON
from .terrain import N_TRACK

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
            check_real(getattr(self, name), name, low=lo, high=hi, unit="s")
        # coarser steps bias the speeds (dt 1e-4 s moves the nominal 200 Hz speed from 6.2 to 4.0 mm/s;
        # notebook 00 shows the dt sensitivity): refuse them instead of returning biased numbers
        if self.dt_s is not None:
            check_real(self.dt_s, "dt_s", low=1e-8, high=DT_MAX_ACCURATE_S, unit="s (or None for the automatic step; "
                       f"steps above {DT_MAX_ACCURATE_S:g} s bias the speeds)")
        check_real(self.steps_per_period, "steps_per_period", low=5, high=1e4)
        check_real(self.dt_max_s, "dt_max_s", low=1e-8, high=DT_MAX_ACCURATE_S,
                   unit=f"s (steps above {DT_MAX_ACCURATE_S:g} s bias the speeds)")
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
    if not isinstance(settings, SimSettings):  # else replace() / attribute access fails obscurely
        raise ValueError(f"settings must be a hexlib SimSettings or None, got {type(settings).__name__} "
                         f"({settings!r}); e.g. settings=SimSettings(window_s=0.2) or the keyword window_s=0.2")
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


def timeline(freq, dt, s: SimSettings, settle_s=None) -> Timeline:
    """Step counts and the measured window in units of drive phase samples (cycle * n_phase).
    ``settle_s``: per-row drive start (default ``s.settle_s``), for phase-shifted ensemble members."""
    k0 = np.ceil(s.transient_s * freq - 1e-9).astype(np.int64)  # first measured cycle start
    ncyc = np.maximum(np.ceil(s.window_s * freq - 1e-9).astype(np.int64), 2)
    t_end = (s.settle_s if settle_s is None else settle_s) + (k0 + ncyc) / freq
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
    #: With an :class:`Ensemble` (``walking_speed(..., ensemble=...)``): ``speed_mm_s`` is the mean of
    #: ``n_members`` perturbed members, ``speed_se_mm_s`` its standard error and ``speed_sd_mm_s`` the
    #: spread of one member (what a single trial on another machine can differ by);
    #: ``member_speed_mm_s[r, k]`` holds member k (NaN where the adaptive rule did not run it).  The
    #: other fields are member means.  Without an ensemble these five are None: one member, no
    #: uncertainty measured.
    speed_se_mm_s: np.ndarray | None = None
    speed_sd_mm_s: np.ndarray | None = None
    #: member spread (SD) of ``phase_mean`` (ensemble only): ``feature(..., stat="mean_sd")``
    phase_mean_sd: np.ndarray | None = None
    n_members: np.ndarray | None = None
    member_speed_mm_s: np.ndarray | None = None

    def feature(self, measure: str, leg: int, phase_deg: float, stat: str = "mean") -> np.ndarray:
        """One sensing feature per robot: ``stat`` of ``measure`` of ``leg`` at the nearest phase bin."""
        if measure not in self.measures:
            raise ValueError(f"measure={measure!r}: valid values are {self.measures}")
        if not (isinstance(leg, (int, np.integer)) and 0 <= leg < 6):
            raise ValueError(f"leg={leg!r}: valid range is 0..5 ({', '.join(self.legs)})")
        if not np.isfinite(phase_deg):
            raise ValueError(f"phase_deg={phase_deg!r} must be finite (0-360)")
        arr = {"mean": self.phase_mean, "std": self.phase_std, "mean_sd": self.phase_mean_sd}.get(stat)
        if stat == "mean_sd" and arr is None:
            raise ValueError("stat='mean_sd' needs details measured with an ensemble (walking_speed(..., ensemble=True))")
        if arr is None:
            raise ValueError(f"stat={stat!r}: valid values are 'mean', 'std', 'mean_sd'")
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


def batch_bytes_per_robot(s: SimSettings, members: int = 1) -> int:
    """A lower bound of the bytes a batch allocates per robot: the packed rows (P, LEG, TER, Y0, dt),
    their copy for each of ``members`` runs and the kernel's outputs (numpy arrays only)."""
    packed = N_P + N_LEGS * N_L + 2 * N_TRACK + N_STATE + 1
    kernel = fast.N_OUT + 2 * s.n_phase * N_LEGS * fast.N_MEAS + s.n_phase
    return 8 * (packed + members * (packed + kernel) + 2)


def _prepare(robots, frequency_hz, duty_cycle, s, members=1):
    sized = isinstance(robots, Sized) and not isinstance(robots, Robot)
    if sized:  # refuse a batch that cannot fit before copying and type-checking a huge list
        check_memory("len(robots)", len(robots), batch_bytes_per_robot(s, members), "the batch", "robot")
    robots = as_robots(robots)
    n = len(robots)
    if not sized:
        check_memory("len(robots)", n, batch_bytes_per_robot(s, members), "the batch", "robot")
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


#: relative step of the time-step perturbation between ensemble members: member k integrates with
#: dt * (1 + k * 1e-12), a change ~1e4 times below the step's own accuracy and of the order of what
#: another CPU's BLAS kernels do to the modal pre-computation (last bits)
ENSEMBLE_DT_STEP = 1e-12
#: phase step between "phase" ensemble members, in drive cycles: the golden-ratio conjugate, so that
#: members 0..K-1 (and any other K consecutive members) spread evenly over one drive cycle
PHASE_STEP = (math.sqrt(5.0) - 1.0) / 2.0


@dataclass(frozen=True)
class Ensemble:
    """How a trial's uncertainty is measured: members that differ only in a perturbation far below any
    the speed is meant to depend on (when the drive starts, against the settled robot: a steady-state
    speed should not depend on it); member 0 is the plain trial.  By default (``kind="phase"``) member k starts the
    drive frac(k * 0.618...) drive periods later, so the members sample the drive's phase against the
    settled robot evenly (see ``kind`` for the alternatives).

    Adaptive (``first < size``): every trial runs members ``offset .. offset + first - 1``; only where
    their speeds spread by more than ``max(agree_mm_s, agree_rel * |mean|)`` (max - min) are the
    remaining members up to ``size`` run.  ``offset`` shifts the member indices: an ensemble with
    ``offset=1000`` is another, independent set (notebook 00's coverage study uses it).
    """

    # the default adaptive rule: chosen by the registered rule of data/reproducibility.toml from notebook
    # 00 (i), seed 2026: first 3, size 16 had the best member coverage (0.895, 12.5 members per speed, no
    # false alarm of the re-simulation rule in 380 nodes); it misses the registered 0.90 by 0.005
    size: int = 16
    first: int = 3
    agree_mm_s: float = 0.005
    agree_rel: float = 0.0
    offset: int = 0
    #: "phase" (default): member k starts the drive frac(k * PHASE_STEP) drive periods later (the robot
    #: settles that much longer), so the members sample the drive's phase against the settled robot
    #: evenly; "drive_start": member k starts it k * drive_shift_s later; "dt": member k integrates with
    #: dt * (1 + k * ENSEMBLE_DT_STEP), a last-bit perturbation.  The first coverage study (the
    #: [[change]] entry of data/reproducibility.toml) found "dt" members correlated: their spread depends
    #: on the size of the perturbation, which has not grown to its full effect within the window, and an
    #: independent set fell within +-2 predicted SD only ~0.6 of the time
    kind: str = "phase"
    drive_shift_s: float = 5e-5

    def __post_init__(self):
        if self.kind not in ("phase", "dt", "drive_start"):
            raise ValueError(f"Ensemble kind={self.kind!r}: valid values are 'phase', 'dt', 'drive_start'")
        check_real(self.drive_shift_s, "drive_shift_s", low=1e-7, high=1e-2, unit="s")
        if self.kind == "drive_start" and self.drive_shift_s * (self.offset + self.size) > 1.0:
            raise ValueError(f"Ensemble drive_shift_s={self.drive_shift_s:g} s x (offset {self.offset} + size {self.size}) "
                             "delays the drive by more than 1 s: valid range is drive_shift_s * (offset + size) <= 1 s")
        for name, lo, hi in (("size", 2, 256), ("first", 2, 256), ("offset", 0, 10_000)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
                raise ValueError(f"Ensemble {name}={v!r}: must be an integer in [{lo}, {hi}]")
        if self.first > self.size:
            raise ValueError(f"Ensemble first={self.first} exceeds size={self.size}: first must be in [2, size]")
        check_real(self.agree_mm_s, "agree_mm_s", low=0.0, high=100.0, unit="mm/s")
        check_real(self.agree_rel, "agree_rel", low=0.0, high=1.0)

    def needs_all(self, first_speeds_mm_s) -> np.ndarray:
        """The adaptive rule: True for every robot (row of the first members' speeds) whose first
        members spread (max - min) by more than max(agree_mm_s, agree_rel * |mean|)."""
        m = np.asarray(first_speeds_mm_s, float)
        spread = m.max(axis=1) - m.min(axis=1)
        return spread > np.maximum(self.agree_mm_s, self.agree_rel * np.abs(m.mean(axis=1)))

    @classmethod
    def full(cls, size: int = 8, offset: int = 0, **kw) -> Ensemble:
        """Every trial runs all ``size`` members (no adaptive stop)."""
        return cls(size=size, first=size, offset=offset, **kw)


def as_ensemble(ensemble) -> Ensemble | None:
    """None, an :class:`Ensemble`, True (the default adaptive one) or an int K (a full K-member one)."""
    if ensemble is None or ensemble is False:
        return None
    if ensemble is True:
        return Ensemble()
    if isinstance(ensemble, Ensemble):
        return ensemble
    if isinstance(ensemble, (int, np.integer)):
        return Ensemble.full(int(ensemble))
    raise ValueError(f"ensemble={ensemble!r}: give None, True, an int K >= 2 or a hexlib.Ensemble")


def _run_rows(P, LEG, TER, Y0, dt, freq, s: SimSettings, want_phase: bool, settle_s=None):
    """One fast-kernel batch over packed rows: raw outputs and phase sums (``settle_s``: per-row drive
    start, already written into ``P``)."""
    n = P.shape[0]
    tl = timeline(freq, dt, s, settle_s)
    out = np.zeros((n, fast.N_OUT))
    fsum = np.zeros((n, s.n_phase, 6, fast.N_MEAS))
    fsq = np.zeros_like(fsum)
    fcnt = np.zeros((n, s.n_phase))
    se_abs, se_rel = _adaptive_tolerances(s)
    fast.run_batch(P, LEG, TER, Y0, tl.n_steps, tl.m_start, tl.m_end, int(s.n_phase), bool(want_phase),
                   out, fsum, fsq, fcnt, tl.m_min_end, se_abs, se_rel)
    return out, fsum, fsq, fcnt


def _details(out, fsum, fsq, fcnt, freq, duty, dt, s: SimSettings) -> SpeedDetails:
    cnt = fcnt[:, :, None, None]
    with np.errstate(invalid="ignore", divide="ignore"):  # no phase samples when they were not asked for
        mean = fsum / cnt
        var = np.maximum(fsq / cnt - mean**2, 0.0)
    # -> [robot, measure, leg, phase]
    mean = np.ascontiguousarray(mean.transpose(0, 3, 2, 1))
    var = np.ascontiguousarray(var.transpose(0, 3, 2, 1))
    return SpeedDetails(
        speed_mm_s=out[:, fast.O_SPEED_X] * 1e3,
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


def _members(robots, freq, duty, packed, s, want_phase, rows, ks, kind="phase", drive_shift_s=0.0):
    """Members ``ks`` (one per entry) of the robots ``rows``: perturbed trials (member 0 is the plain
    trial, bit for bit), checked for divergence."""
    P, LEG, TER, Y0, dt = packed
    rows, ks = np.asarray(rows, dtype=np.int64), np.asarray(ks, dtype=np.int64)
    P2 = P[rows].copy()
    settle = None
    if kind == "dt":
        P2[:, P_DT] = P2[:, P_DT] * (1.0 + ks * ENSEMBLE_DT_STEP)
    else:  # the drive starts later (the robot settles longer); the timeline moves with it
        # "phase": k golden-ratio steps around the drive cycle, so any run of members covers it evenly
        shift = ks * drive_shift_s if kind == "drive_start" else np.mod(ks * PHASE_STEP, 1.0) / freq[rows]
        settle = s.settle_s + shift
        P2[:, P_TON] = settle
    dt2 = P2[:, P_DT].copy()
    raw = _run_rows(P2, LEG[rows], TER[rows], Y0[rows], dt2, freq[rows], s, want_phase, settle)
    _check_finite([robots[i] for i in rows], freq[rows], duty[rows], raw[0])
    return raw, dt2


def _ensemble_runs(robots, freq, duty, packed, s, ens: Ensemble, want_phase):
    """The members of every robot by the adaptive rule: the speeds [robot, member] (NaN where not run)
    and the batches run, as (robots of the rows, member columns, their details), first members first;
    a robot's members are always its first ``n_members`` columns."""
    n = len(robots)
    ks = np.arange(ens.offset, ens.offset + ens.size)
    member = np.full((n, ens.size), np.nan)
    batches = []

    def run(rows, js):
        raw, dt2 = _members(robots, freq, duty, packed, s, want_phase, rows, ks[js], ens.kind, ens.drive_shift_s)
        d = _details(*raw, freq[rows], duty[rows], dt2, s)
        member[rows, js] = d.speed_mm_s
        batches.append((rows, js, d))

    run(np.tile(np.arange(n), ens.first), np.repeat(np.arange(ens.first), n))
    wide = np.flatnonzero(ens.needs_all(member[:, :ens.first]))
    if wide.size and ens.size > ens.first:
        rest = ens.size - ens.first
        run(np.tile(wide, rest), np.repeat(np.arange(ens.first, ens.size), wide.size))
    return member, batches


def _member_stat(batches, attr, n, n_members, mean=None):
    """Per-robot mean over its members of a details field (or, given ``mean``, the SD with ddof 1),
    summed in member order as numpy's mean and std over the stacked members do."""
    first = getattr(batches[0][2], attr)
    if first.ndim == 1:  # per-robot scalars: numpy sums short vectors pairwise, so reduce each robot's own row
        table = np.full((n, n_members.max()), np.nan)
        for rows, js, d in batches:
            table[rows, js] = getattr(d, attr)
        return np.array([np.mean(table[r, :k]) for r, k in enumerate(n_members)])
    acc = np.zeros((n,) + first.shape[1:])
    for rows, _, d in batches:
        x = getattr(d, attr)
        np.add.at(acc, rows, x if mean is None else (x - mean[rows]) ** 2)
    k = n_members.reshape((n,) + (1,) * (acc.ndim - 1))
    return acc / k if mean is None else np.sqrt(acc / (k - 1))


def _ensemble_details(robots, freq, duty, packed, s, ens: Ensemble, member, batches) -> SpeedDetails:
    n = len(robots)
    n_members = np.sum(np.isfinite(member), axis=1)
    sd = np.nanstd(member, axis=1, ddof=1)

    def avg(attr):
        return _member_stat(batches, attr, n, n_members)

    phase_mean = avg("phase_mean")
    # every robot's first member is in the first batch, in robot order
    first = batches[0][2]
    return SpeedDetails(
        speed_mm_s=np.nanmean(member, axis=1), lateral_speed_mm_s=avg("lateral_speed_mm_s"),
        contact_fraction=avg("contact_fraction"), mean_height_m=avg("mean_height_m"),
        mean_pitch_rad=avg("mean_pitch_rad"), mean_roll_rad=avg("mean_roll_rad"),
        phase_mean=phase_mean, phase_std=avg("phase_std"), phase_deg=first.phase_deg,
        frequency_hz=freq, duty_cycle=duty, dt_s=packed[4], n_cycles=first.n_cycles[:n].copy(),
        speed_se_mm_s=sd / np.sqrt(n_members), speed_sd_mm_s=sd, n_members=n_members, member_speed_mm_s=member,
        phase_mean_sd=_member_stat(batches, "phase_mean", n, n_members, mean=phase_mean),
    )


def walking_speed(robots, frequency_hz, duty_cycle, *, settings: SimSettings | None = None,
                  return_details: bool = False, ensemble=None, member: int = 0, **settings_kwargs):
    """Steady-state forward speed (mm/s) of every robot at its own (frequency, duty cycle).

    ``robots``: a Robot or a sequence of them; ``frequency_hz`` / ``duty_cycle``: scalars or arrays of
    shape (n,).  Keyword settings (``transient_s``, ``window_s``, ``dt_s``, ...) override
    :class:`SimSettings`.  With ``return_details`` a :class:`SpeedDetails` is returned instead.
    ``ensemble`` (an :class:`Ensemble`, True for the default adaptive one, or an int K for K members)
    measures each trial's uncertainty: the speed is then the member mean and the details carry
    ``speed_se_mm_s``.  Without it (the default, as every stored table was built) a trial is one member,
    ``member`` (0: the plain trial; k: the drive started frac(k * 0.618...) periods later, as in the
    default :class:`Ensemble`).
    Raises ``ValueError`` on bad input and :class:`SimulationDiverged` if any robot blows up.
    """
    s = resolve_settings(settings, settings_kwargs)
    ens = as_ensemble(ensemble)
    robots, freq, duty, dt, P, LEG, TER, Y0 = _prepare(robots, frequency_hz, duty_cycle, s,
                                                       1 if ens is None else ens.first)
    if isinstance(member, bool) or not isinstance(member, (int, np.integer)) or not 0 <= member <= 10_000:
        raise ValueError(f"member={member!r}: must be an integer in [0, 10000] (0 = the plain trial)")
    if ens is not None and member:
        raise ValueError(f"member={member} with an ensemble: member must be 0 then; give the ensemble's offset instead")
    packed = (P, LEG, TER, Y0, dt)
    if ens is not None:
        members, batches = _ensemble_runs(robots, freq, duty, packed, s, ens, return_details)
        if not return_details:
            return np.nanmean(members, axis=1)
        return _ensemble_details(robots, freq, duty, packed, s, ens, members, batches)
    raw, dt = _members(robots, freq, duty, packed, s, return_details, np.arange(len(robots)),
                       np.full(len(robots), member))
    if not return_details:
        return raw[0][:, fast.O_SPEED_X] * 1e3
    return _details(*raw, freq, duty, dt, s)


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
