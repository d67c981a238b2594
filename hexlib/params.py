"""Robot parameters: frozen dataclasses in SI units with provenance.

The nominal numbers live in ``hexlib/data/nominal_robot.toml``; every number there carries a source or an
``ASSUMPTION`` tag, which :func:`provenance` returns.  Per-leg fabrication scatter lives in
:class:`LegVariation` (six values per field, legs ordered L1, L2, L3, R1, R2, R3 — L/R = left/right,
1 = front), so a :class:`Robot` fully describes one physical robot on its own terrain patch.

Every dataclass validates itself on construction and raises ``ValueError`` naming the offending
field and its valid range.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from functools import cache
from importlib import resources
from pathlib import Path

from ._validation import check_real, read_toml
from .data import data_dir

#: the parameter files ship inside the package (importlib.resources), so a wheel install works anywhere
PACKAGE_DATA = resources.files("hexlib") / "data"
NOMINAL_FILE = PACKAGE_DATA / "nominal_robot.toml"
VARIANCE_FILE = PACKAGE_DATA / "swarm_variance.toml"
VARIANTS_FILE = PACKAGE_DATA / "model_variants.toml"
#: the data directory (atlases, calibration and claims tables and their registrations), by the one rule
#: of :mod:`hexlib.data`: $HEXLIB_DATA_DIR, else the checkout's data/, else a per-user directory
DATA_DIR = data_dir()

LEG_NAMES = ("L1", "L2", "L3", "R1", "R2", "R3")
#: tripod membership of each leg in LEG_NAMES order: A = {L1, R2, L3}, B = {R1, L2, R3}
TRIPOD = (0, 1, 0, 1, 0, 1)
N_LEGS = 6


def _check(name: str, value: float, lo: float, hi: float, *, lo_open=False, hi_open=False) -> None:
    """Raise ValueError unless ``value`` is a finite real number inside the stated interval."""
    check_real(value, name, low=lo, high=hi, low_open=lo_open, high_open=hi_open)


def _check_pos(name: str, value: float, hi: float = math.inf) -> None:
    _check(name, value, 0.0, hi, lo_open=True)


@dataclass(frozen=True)
class PiezoStrip:
    """Bimorph PZT strip (series poled).  SI units."""

    length_m: float
    width_m: float
    thickness_m: float
    d31_m_per_v: float
    youngs_modulus_pa: float
    density_kg_m3: float

    def __post_init__(self):
        for f in ("length_m", "width_m", "thickness_m", "youngs_modulus_pa", "density_kg_m3"):
            _check_pos(f"piezo.{f}", getattr(self, f))
        _check("piezo.d31_m_per_v", self.d31_m_per_v, -1e-9, 1e-9)

    @property
    def blocked_moment_per_volt(self) -> float:
        """Blocked bending moment per volt of a series bimorph, N m / V: E w t |d31| / 4."""
        return self.youngs_modulus_pa * self.width_m * self.thickness_m * abs(self.d31_m_per_v) / 4.0


@dataclass(frozen=True)
class LegDesign:
    """Nominal leg: PLA beam with the strip bonded on top, tip (foot) mass, damping, misalignment."""

    pla_youngs_modulus_pa: float
    pla_density_kg_m3: float
    width_m: float
    thickness_m: float
    length_m: float
    bonded_length_m: float
    foot_mass_kg: float
    damping_ratio: float
    alpha_rad: float
    beta_rad: float

    def __post_init__(self):
        for f in ("pla_youngs_modulus_pa", "pla_density_kg_m3", "width_m", "thickness_m", "length_m"):
            _check_pos(f"leg.{f}", getattr(self, f))
        _check("leg.bonded_length_m", self.bonded_length_m, 0.0, self.length_m, lo_open=True)
        _check("leg.foot_mass_kg", self.foot_mass_kg, 0.0, 1.0)
        _check("leg.damping_ratio", self.damping_ratio, 0.0, 1.0, lo_open=True, hi_open=True)
        _check("leg.alpha_rad", self.alpha_rad, -math.pi / 2, math.pi / 2, lo_open=True, hi_open=True)
        _check("leg.beta_rad", self.beta_rad, -math.pi / 2, math.pi / 2, lo_open=True, hi_open=True)


@dataclass(frozen=True)
class BodyDesign:
    """Rigid chassis and leg layout (body frame: x forward, y left, z up, origin at the CoM)."""

    chassis_mass_kg: float
    inertia_roll_kg_m2: float
    inertia_pitch_kg_m2: float
    leg_spacing_x_m: float
    root_offset_y_m: float
    foot_post_height_m: float
    com_offset_x_m: float = 0.0
    com_offset_y_m: float = 0.0

    def __post_init__(self):
        for f in ("chassis_mass_kg", "inertia_roll_kg_m2", "inertia_pitch_kg_m2", "leg_spacing_x_m",
                  "root_offset_y_m", "foot_post_height_m"):
            _check_pos(f"body.{f}", getattr(self, f))
        _check("body.com_offset_x_m", self.com_offset_x_m, -0.5 * self.leg_spacing_x_m, 0.5 * self.leg_spacing_x_m)
        _check("body.com_offset_y_m", self.com_offset_y_m, -self.root_offset_y_m, self.root_offset_y_m)


@dataclass(frozen=True)
class Terrain:
    """Foot-ground contact and terrain of one robot's patch of ground."""

    normal_stiffness_n_m: float
    tangential_stiffness_n_m: float
    restitution: float
    mu_static: float
    mu_kinetic: float
    slope_rad: float = 0.0
    roughness_rms_m: float = 0.0
    roughness_corr_m: float = 2e-3
    roughness_seed: int = 0

    def __post_init__(self):
        _check("terrain.normal_stiffness_n_m", self.normal_stiffness_n_m, 1e2, 1e6)
        _check("terrain.tangential_stiffness_n_m", self.tangential_stiffness_n_m, 1e2, 1e6)
        _check("terrain.restitution", self.restitution, 0.0, 1.0, lo_open=True, hi_open=True)
        _check("terrain.mu_static", self.mu_static, 0.0, 3.0, lo_open=True)
        # mu_kinetic < mu_static keeps the re-stick speed threshold positive (see hexlib.model.equations)
        _check("terrain.mu_kinetic", self.mu_kinetic, 0.0, self.mu_static, lo_open=True, hi_open=True)
        _check("terrain.slope_rad", self.slope_rad, -0.3, 0.3)
        _check("terrain.roughness_rms_m", self.roughness_rms_m, 0.0, 1e-3)
        _check("terrain.roughness_corr_m", self.roughness_corr_m, 1e-4, 0.05)
        if int(self.roughness_seed) != self.roughness_seed or self.roughness_seed < 0:
            raise ValueError(f"terrain.roughness_seed={self.roughness_seed!r} must be a non-negative integer")


@dataclass(frozen=True)
class Drive:
    """Piezo drive amplitude and tripod phasing (frequency and duty cycle are per-call arguments)."""

    voltage_v: float = 100.0
    tripod_shift: str = "half_period"

    def __post_init__(self):
        _check("drive.voltage_v", self.voltage_v, 0.0, 600.0)
        if self.tripod_shift not in ("half_period", "complement"):
            raise ValueError(f"drive.tripod_shift={self.tripod_shift!r}: valid values are 'half_period', 'complement'")


def _six(name: str, value, lo: float, hi: float) -> tuple:
    t = tuple(float(v) for v in value)
    if len(t) != N_LEGS:
        raise ValueError(f"{name} must have {N_LEGS} values (one per leg {LEG_NAMES}), got {len(t)}")
    for i, v in enumerate(t):
        _check(f"{name}[{i}]", v, lo, hi)
    return t


@dataclass(frozen=True)
class LegVariation:
    """Per-leg fabrication scatter (legs in LEG_NAMES order); all-ones/zeros is the nominal robot."""

    ei_scale: tuple = (1.0,) * N_LEGS
    foot_mass_scale: tuple = (1.0,) * N_LEGS
    alpha_offset_rad: tuple = (0.0,) * N_LEGS
    beta_offset_rad: tuple = (0.0,) * N_LEGS
    gain_scale: tuple = (1.0,) * N_LEGS
    damping_scale: tuple = (1.0,) * N_LEGS
    root_height_offset_m: tuple = (0.0,) * N_LEGS

    def __post_init__(self):
        lim = {
            "ei_scale": (0.05, 5.0), "foot_mass_scale": (0.0, 10.0), "alpha_offset_rad": (-1.0, 1.0),
            "beta_offset_rad": (-1.0, 1.0), "gain_scale": (0.0, 5.0), "damping_scale": (0.05, 10.0),
            "root_height_offset_m": (-3e-3, 3e-3),
        }
        for f, (lo, hi) in lim.items():
            object.__setattr__(self, f, _six(f"variation.{f}", getattr(self, f), lo, hi))


@dataclass(frozen=True)
class Robot:
    """One physical robot: design, fabrication scatter, its terrain and its drive amplitude."""

    piezo: PiezoStrip
    leg: LegDesign
    body: BodyDesign
    terrain: Terrain
    drive: Drive = field(default_factory=Drive)
    variation: LegVariation = field(default_factory=LegVariation)
    gravity_m_s2: float = 9.81
    label: str = "nominal"

    def __post_init__(self):
        for name, cls in (("piezo", PiezoStrip), ("leg", LegDesign), ("body", BodyDesign),
                          ("terrain", Terrain), ("drive", Drive), ("variation", LegVariation)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"Robot.{name} must be a {cls.__name__}, got {type(getattr(self, name)).__name__}")
        _check("gravity_m_s2", self.gravity_m_s2, 0.0, 100.0)
        for i in range(N_LEGS):
            a = self.leg.alpha_rad + self.variation.alpha_offset_rad[i]
            b = self.leg.beta_rad + self.variation.beta_offset_rad[i]
            _check(f"alpha of leg {LEG_NAMES[i]} (rad)", a, -math.pi / 2, math.pi / 2, lo_open=True, hi_open=True)
            _check(f"beta of leg {LEG_NAMES[i]} (rad)", b, -math.pi / 2, math.pi / 2, lo_open=True, hi_open=True)

    def replace(self, **changes) -> Robot:
        """Copy with fields replaced (dataclasses.replace); nested dataclasses are replaced whole."""
        return dataclasses.replace(self, **changes)

    def hidden_parameters(self) -> dict:
        """The parameters an observer cannot see, flat: per-leg fabrication scatter (``ei_scale[0]`` ...),
        body and terrain. The sensing studies' upper bound clusters on them (:func:`hexlib.atlas.hidden_parameters`)."""
        v, t, b = self.variation, self.terrain, self.body
        out = {}
        for fld in ("ei_scale", "foot_mass_scale", "alpha_offset_rad", "beta_offset_rad", "gain_scale",
                    "damping_scale", "root_height_offset_m"):
            for i, x in enumerate(getattr(v, fld)):
                out[f"{fld}[{i}]"] = float(x)
        out["chassis_mass_kg"] = b.chassis_mass_kg
        out["com_offset_x_m"] = b.com_offset_x_m
        out["com_offset_y_m"] = b.com_offset_y_m
        out["mu_static"] = t.mu_static
        out["mu_kinetic"] = t.mu_kinetic
        out["restitution"] = t.restitution
        out["log10_normal_stiffness"] = math.log10(t.normal_stiffness_n_m)
        out["slope_rad"] = t.slope_rad
        out["roughness_rms_m"] = t.roughness_rms_m
        out["roughness_corr_m"] = t.roughness_corr_m
        return out


@cache
def load_package_toml(path: Path) -> dict:
    """A data file of the package (``hexlib/data/*.toml``), read once per session; a missing file or a
    syntax error names the file and how to restore it."""
    restore = f"it ships with the package; restore it with `git checkout -- hexlib/data/{Path(path).name}`"
    return read_toml(path, what="parameter file", missing=restore, fix=restore)




def _section(d: dict, name: str, path: Path) -> dict:
    if name not in d or not isinstance(d[name], dict):
        raise ValueError(f"parameter file {path} has no [{name}] section (sections found: {sorted(d)})")
    return d[name]


def _values(section: dict, name: str = "?", path: Path | str = "?") -> dict:
    out = {}
    for k, v in section.items():
        if not isinstance(v, dict) or "value" not in v:
            raise ValueError(f"parameter file {path}: [{name}] {k} has no 'value' "
                             f"(expected {k} = {{ value = ..., source = \"...\" }})")
        out[k] = v["value"]
    return out


def provenance(path: Path = NOMINAL_FILE) -> list[dict]:
    """Every nominal number with its unit-bearing key and source tag, as a list of records."""
    rows = []
    for sec, entries in load_package_toml(path).items():
        for key, ent in entries.items():
            rows.append({"section": sec, "key": key, "value": ent["value"], "source": ent["source"]})
    return rows


def nominal_robot() -> Robot:
    """The nominal robot of ``hexlib/data/nominal_robot.toml`` (identical legs, nominal terrain)."""
    path = NOMINAL_FILE
    d = load_package_toml(path)
    sec = {name: _values(_section(d, name, path), name, path)
           for name in ("piezo", "leg", "body", "terrain", "drive", "constants")}
    leg, ter = dict(sec["leg"]), dict(sec["terrain"])
    try:
        leg["alpha_rad"] = math.radians(leg.pop("alpha_deg"))
        leg["beta_rad"] = math.radians(leg.pop("beta_deg"))
        ter["slope_rad"] = math.radians(ter.pop("slope_deg"))
        gravity = sec["constants"]["gravity_m_s2"]
    except KeyError as e:
        raise ValueError(f"parameter file {path} lacks the key {e.args[0]!r}") from None
    try:
        return Robot(
            piezo=PiezoStrip(**sec["piezo"]), leg=LegDesign(**leg), body=BodyDesign(**sec["body"]),
            terrain=Terrain(**ter), drive=Drive(**sec["drive"]), gravity_m_s2=gravity, label="nominal")
    except TypeError as e:  # a missing or unknown key of a section
        raise ValueError(f"parameter file {path}: {e}") from None


def variance_spec() -> dict:
    """The sampling distributions of ``hexlib/data/swarm_variance.toml``."""
    return load_package_toml(VARIANCE_FILE)


def model_variants() -> dict:
    """The named knob settings of ``hexlib/data/model_variants.toml`` (name -> values and source)."""
    d = load_package_toml(VARIANTS_FILE)
    return dict(d.get("variants", {}))


def knob_setting(drive_voltage_v: float, root_height_sigma_m: float) -> tuple[Robot, dict]:
    """Base robot and sampling distributions with the two calibrated knobs set (for
    ``sample_swarm(base=, spec=)``): every robot's drive amplitude and the leg root-height scatter;
    everything else is the default model."""
    import copy

    base = nominal_robot()
    base = base.replace(drive=Drive(voltage_v=float(drive_voltage_v), tripod_shift=base.drive.tripod_shift))
    spec = copy.deepcopy(variance_spec())
    spec["per_leg"]["root_height_offset_m"]["sigma"] = float(root_height_sigma_m)
    return base, spec


def model_variant(name: str) -> tuple[Robot, dict]:
    """Base robot and sampling distributions of a named variant (:func:`knob_setting` of its values)."""
    variants = model_variants()
    if name not in variants:
        raise ValueError(f"variant={name!r}: valid variants are {sorted(variants)} (hexlib/data/model_variants.toml)")
    v = variants[name]
    return knob_setting(v["drive_voltage_v"], v["root_height_sigma_m"])
