"""On-board sensing: the feature type, the project's chosen feature, and the scans that choose it.

A robot reports at most one number per trial: a foot measure of one leg, relative to the body, at one
phase of the drive cycle, averaged over the measured cycles (:class:`FootPhaseFeature`; its
``channel_name`` is the name an atlas stores it under).  The feature every study senses is
:func:`chosen_feature`, read from ``hexlib/data/sensing_feature.toml``: the phase-plot notebook (02)
selects it by a stated criterion (:func:`feature_scan`, :func:`select_feature`) and checks that its
selection is the shipped one.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ._validation import check_generator
from .model.fast import MEASURES
from .params import LEG_NAMES, PACKAGE_DATA, load_package_toml

#: the project's sensing feature (one source of truth for notebooks, studies, claims and the bench)
CHOSEN_FEATURE_FILE = PACKAGE_DATA / "sensing_feature.toml"


@dataclass(frozen=True)
class FootPhaseFeature:
    """Mean (or cycle-to-cycle std) of ``measure`` of ``leg`` at drive phase ``phase_deg``.

    ``measure``: one of :data:`hexlib.model.fast.MEASURES` ("z", "x" displacement in m, "vz", "vx" in
    m/s, all of the foot relative to the body); ``leg``: 0..5 in :data:`hexlib.params.LEG_NAMES` order.
    Calling the feature on a :class:`~hexlib.model.SpeedDetails` returns one value per robot.
    """

    measure: str
    leg: int
    phase_deg: float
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

    @property
    def channel_name(self) -> str:
        """Short name, e.g. ``"z_L3_340"`` (``"zstd_L3_340"`` for the cycle-to-cycle std): atlas channels
        and study tables use it."""
        meas = self.measure if self.stat == "mean" else f"{self.measure}std"
        return f"{meas}_{LEG_NAMES[self.leg]}_{self.phase_deg:g}"

    def to_json(self, path) -> None:
        Path(path).write_text(json.dumps(asdict(self), indent=2) + "\n")

    @classmethod
    def from_json(cls, path) -> FootPhaseFeature:
        d = json.loads(Path(path).read_text())
        return cls(measure=d["measure"], leg=int(d["leg"]), phase_deg=float(d["phase_deg"]),
                   stat=d.get("stat", "mean"))


def FootHeightFeature(leg: int, phase_deg: float) -> FootPhaseFeature:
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


def chosen_feature() -> FootPhaseFeature:
    """The project's sensing feature (``hexlib/data/sensing_feature.toml``, chosen by notebook 02)."""
    d = load_package_toml(CHOSEN_FEATURE_FILE)
    try:
        return FootPhaseFeature(measure=d["measure"], leg=int(d["leg"]), phase_deg=float(d["phase_deg"]),
                                stat=d["stat"])
    except KeyError as e:
        raise ValueError(f"{CHOSEN_FEATURE_FILE}: key {e.args[0]!r} is missing") from None


def check_chosen_feature(selected: FootPhaseFeature) -> None:
    """Raise if a fresh selection differs from the shipped :func:`chosen_feature` (the studies would
    then sense a feature the selection no longer picks)."""
    shipped = chosen_feature()
    if selected != shipped:
        raise RuntimeError(f"the selection picked {selected.name} ({selected.channel_name}) but the project senses "
                           f"{shipped.name} ({shipped.channel_name}): if the model changed on purpose, write the new "
                           f"choice into {CHOSEN_FEATURE_FILE} and rebuild what depends on it (atlases, studies)")


def feature_stamp() -> str:
    """The line a stored table's stamp carries besides its digest: the sensing feature its runs sensed."""
    return f"sensing_feature {chosen_feature().channel_name}"


def stamp_is_current(stamp_text: str, digest: str) -> tuple[bool, str]:
    """``(ok, why)`` for a stamp file's text: its first line must be ``digest`` and a later line
    :func:`feature_stamp`; ``why`` says which input changed."""
    lines = [ln.strip() for ln in stamp_text.strip().splitlines()]
    if not lines or lines[0] != digest:
        return False, "model, parameter files, settings or protocol"
    if feature_stamp() not in lines[1:]:
        had = next((ln.split(" ", 1)[1] for ln in lines[1:] if ln.startswith("sensing_feature ")), "an unrecorded feature")
        return False, f"sensing feature (computed with {had}, the project now senses {chosen_feature().channel_name})"
    return True, ""


def chosen_feature_provenance() -> dict:
    """How the chosen feature was selected (criterion, score, notebook), as stored beside it."""
    return dict(load_package_toml(CHOSEN_FEATURE_FILE).get("provenance", {}))


# ---------------------------------------------------------------------------- choosing a feature
def feature_scan(details, speed_mm_s=None, measures=None, stat: str = "mean") -> pd.DataFrame:
    """Spearman rank correlation of every candidate feature with speed across a swarm.

    Candidates are (measure, leg, drive phase) of :class:`hexlib.model.SpeedDetails`; the table has
    columns measure, leg, leg_name, phase_deg, spearman_rho, abs_rho, feature_spread (std across
    robots), sorted by abs_rho descending.
    """
    from scipy.stats import spearmanr

    v = details.speed_mm_s if speed_mm_s is None else np.asarray(speed_mm_s, float)
    arr = details.phase_mean if stat == "mean" else details.phase_std
    measures = details.measures if measures is None else measures
    rows = []
    for meas in measures:
        k = details.measures.index(meas)
        for leg in range(arr.shape[2]):
            for b, ph in enumerate(details.phase_deg):
                x = arr[:, k, leg, b]
                if np.ptp(x) == 0:
                    rho = 0.0
                else:
                    rho = float(spearmanr(x, v).statistic)
                rows.append({"measure": meas, "leg": leg, "leg_name": LEG_NAMES[leg], "phase_deg": float(ph),
                             "stat": stat, "spearman_rho": rho, "abs_rho": abs(rho), "feature_spread": float(x.std())})
    return pd.DataFrame(rows).sort_values("abs_rho", ascending=False, kind="stable").reset_index(drop=True)


def select_feature(scan: pd.DataFrame, measure: str = "z", stat: str = "mean") -> FootPhaseFeature:
    """The candidate of ``measure`` with the largest |rank correlation| with speed (ties: first row)."""
    sub = scan[(scan.measure == measure) & (scan.stat == stat)]
    if sub.empty:
        raise ValueError(f"no candidates with measure={measure!r}, stat={stat!r} in the scan")
    best = sub.iloc[0]
    return FootPhaseFeature(measure=measure, leg=int(best.leg), phase_deg=float(best.phase_deg), stat=stat)


def save_feature_choice(feature: FootPhaseFeature, path, criterion: str, score: float) -> None:
    """Write a selected feature and why it was selected (JSON), as the selecting notebook's record."""
    d = {"measure": feature.measure, "leg": int(feature.leg), "leg_name": LEG_NAMES[feature.leg],
         "phase_deg": float(feature.phase_deg), "stat": feature.stat, "criterion": criterion, "score": float(score)}
    Path(path).write_text(json.dumps(d, indent=2) + "\n")


def feature_scan_null(details, speed_mm_s=None, measure: str = "z", n_perm: int = 200,
                      rng: np.random.Generator | None = None, stat: str = "mean") -> np.ndarray:
    """Permutation null of the best |Spearman rho| of a feature scan over one measure.

    The speeds are shuffled ``n_perm`` times; each time the largest |rho| over all (leg, phase)
    candidates of ``measure`` is recorded.  A selected feature whose |rho| is well above this
    distribution is not an artefact of scanning many candidates.
    """
    from scipy.stats import rankdata

    check_generator(rng)
    v = details.speed_mm_s if speed_mm_s is None else np.asarray(speed_mm_s, float)
    arr = details.phase_mean if stat == "mean" else details.phase_std
    x = arr[:, details.measures.index(measure)].reshape(v.size, -1)
    keep = np.ptp(x, axis=0) > 0
    rx = rankdata(x[:, keep], axis=0)
    rx = (rx - rx.mean(0)) / rx.std(0)
    rv = rankdata(v)
    rv = (rv - rv.mean()) / rv.std()
    out = np.empty(int(n_perm))
    for i in range(int(n_perm)):
        out[i] = np.max(np.abs(rx.T @ rng.permutation(rv))) / v.size
    return out


def relative_cycle_variability(details, measure: str = "z") -> np.ndarray:
    """Cycle-to-cycle std relative to the size of the motion, per robot (dimensionless).

    Per leg: mean over phases of the cycle-to-cycle std of ``measure``, divided by the peak-to-peak
    of its cycle-averaged curve; then averaged over the six legs.  Unlike :func:`cycle_variability`
    (absolute, m) it does not grow just because the legs move more.
    """
    k = details.measures.index(measure)
    sd = details.phase_std[:, k].mean(axis=2)
    ptp = np.ptp(details.phase_mean[:, k], axis=2)
    return np.mean(np.divide(sd, ptp, out=np.full_like(sd, np.nan), where=ptp > 0), axis=1)
