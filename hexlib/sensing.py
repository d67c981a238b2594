"""On-board sensing features and cycle-to-cycle variability, computed from :class:`SpeedDetails`.

A robot reports at most one number per trial: a foot measure of one leg, relative to the body, at one
phase of the drive cycle, averaged over the measured cycles.  The default feature of the project is
the average vertical foot displacement of leg L1 at one drive phase; notebook 02 selects leg and phase
by a stated criterion and stores the choice in ``data/results/sensing_feature.json``.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from .model.fast import MEASURES
from .params import LEG_NAMES


@dataclass(frozen=True)
class FootPhaseFeature:
    """Mean (or cycle-to-cycle std) of ``measure`` of ``leg`` at drive phase ``phase_deg``.

    ``measure``: one of :data:`hexlib.model.fast.MEASURES` ("z", "x" displacement in m, "vz", "vx" in
    m/s, all of the foot relative to the body); ``leg``: 0..5 in :data:`hexlib.params.LEG_NAMES` order.
    Calling the feature on a :class:`~hexlib.model.SpeedDetails` returns one value per robot.
    """

    measure: str = "z"
    leg: int = 0
    phase_deg: float = 90.0
    stat: str = "mean"

    def __post_init__(self):
        if self.measure not in MEASURES:
            raise ValueError(f"measure={self.measure!r}: valid values are {MEASURES}")
        if isinstance(self.leg, bool) or not isinstance(self.leg, (int, np.integer)) or not 0 <= self.leg < 6:
            raise ValueError(f"leg={self.leg!r}: valid range is 0..5 ({', '.join(LEG_NAMES)})")
        if not np.isfinite(self.phase_deg) or not 0.0 <= self.phase_deg < 360.0:
            raise ValueError(f"phase_deg={self.phase_deg!r}: valid range is [0, 360)")
        if self.stat not in ("mean", "std"):
            raise ValueError(f"stat={self.stat!r}: valid values are 'mean', 'std'")

    def __call__(self, details) -> np.ndarray:
        return details.feature(self.measure, int(self.leg), float(self.phase_deg), self.stat)

    @property
    def name(self) -> str:
        return f"{self.stat} {self.measure} of {LEG_NAMES[self.leg]} at {self.phase_deg:g} deg"

    def to_json(self, path) -> None:
        Path(path).write_text(json.dumps(asdict(self), indent=2) + "\n")

    @classmethod
    def from_json(cls, path) -> FootPhaseFeature:
        d = json.loads(Path(path).read_text())
        return cls(measure=d["measure"], leg=int(d["leg"]), phase_deg=float(d["phase_deg"]),
                   stat=d.get("stat", "mean"))


def FootHeightFeature(leg: int = 0, phase_deg: float = 90.0) -> FootPhaseFeature:
    """The paper's feature: average foot height relative to the body at one drive phase."""
    return FootPhaseFeature(measure="z", leg=leg, phase_deg=phase_deg, stat="mean")


@dataclass(frozen=True)
class MultiFeature:
    """Several features stacked as columns, (n, k): richer on-board sensing for the studies."""

    features: tuple

    def __post_init__(self):
        if len(self.features) == 0:
            raise ValueError("features must hold at least one feature")

    def __call__(self, details) -> np.ndarray:
        return np.column_stack([f(details) for f in self.features])


def cycle_variability(details, measure: str = "z") -> np.ndarray:
    """Mean over legs and phases of the cycle-to-cycle std of ``measure`` (m or m/s), per robot.

    The paper observed that faster robots move their legs more regularly from cycle to cycle;
    this is the number notebook 02 uses to test that.
    """
    if measure not in MEASURES:
        raise ValueError(f"measure={measure!r}: valid values are {MEASURES}")
    k = MEASURES.index(measure)
    return details.phase_std[:, k].mean(axis=(1, 2))


def feature_table(details) -> dict[str, np.ndarray]:
    """All candidate features: (measure, leg, phase) -> values per robot, for feature scans."""
    out = {}
    for k, meas in enumerate(details.measures):
        for leg in range(6):
            for b, ph in enumerate(details.phase_deg):
                out[(meas, leg, float(ph))] = details.phase_mean[:, k, leg, b]
    return out
