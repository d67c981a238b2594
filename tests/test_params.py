"""Robot parameters (hexlib.params): nominal file, provenance, validation, immutability."""

import dataclasses
import math
import re
import tomllib

import numpy as np
import pytest

import hexlib
from hexlib import params
from hexlib.params import (
    Drive,
    LegVariation,
    Robot,
    nominal_robot,
    provenance,
)

# [R] read in a source, [P] paper, [I] inferred, ASSUMPTION, CALIBRATED (to a pre-registered target), standard
TAG = re.compile(r"^\s*(\[(R|P|I)\]|ASSUMPTION\b|CALIBRATED\b|standard\b)")


@pytest.fixture(scope="module")
def robot():
    return nominal_robot()


# ---- nominal file and provenance -----------------------------------------------------------------

def test_nominal_robot_loads(robot):
    assert isinstance(robot, Robot)
    assert hexlib.nominal_robot() == robot  # deterministic, equal on every call
    assert robot.label == "nominal"
    assert robot.variation == LegVariation()
    assert robot.leg.alpha_rad == pytest.approx(math.radians(10.0))
    assert robot.leg.beta_rad == pytest.approx(math.radians(15.0))
    assert robot.piezo.d31_m_per_v == pytest.approx(-190e-12)
    assert robot.drive.voltage_v == 115.0  # calibrated-v1 (notebook 03); uncalibrated-v1 had 100 V
    assert robot.gravity_m_s2 == 9.81


def test_every_number_has_a_tagged_source():
    rows = provenance()
    assert len(rows) >= 35
    for row in rows:
        src = row["source"]
        assert isinstance(src, str) and src.strip(), row
        assert TAG.match(src), f"{row['section']}.{row['key']}: source {src!r} lacks a [R]/[P]/[I]/ASSUMPTION/CALIBRATED tag"
    # the file itself: every entry is a table with exactly a value and a source
    with open(params.NOMINAL_FILE, "rb") as fh:
        raw = tomllib.load(fh)
    n = 0
    for sec, entries in raw.items():
        for key, ent in entries.items():
            assert set(ent) == {"value", "source"}, (sec, key)
            n += 1
    assert n == len(rows)


def test_read_sources_cite_something():
    """[R] entries (read in a source) must say where: more than the bare tag."""
    for row in provenance():
        if row["source"].startswith("[R]"):
            assert len(row["source"]) > 10, row


def test_provenance_covers_every_robot_field(robot):
    """Every numeric field of the nominal robot comes from the file (no hidden hard-coded numbers)."""
    rows = {(r["section"], r["key"]): r["value"] for r in provenance()}
    for sec, obj in (("piezo", robot.piezo), ("leg", robot.leg), ("body", robot.body),
                     ("terrain", robot.terrain), ("drive", robot.drive)):
        for f in dataclasses.fields(obj):
            name = f.name
            if name == "roughness_seed":
                continue  # an integer seed, not a physical number
            val = getattr(obj, name)
            if name.endswith("_rad"):
                key = name[:-4] + "_deg"
                assert (sec, key) in rows, (sec, key)
                assert val == pytest.approx(math.radians(rows[(sec, key)]), abs=1e-15)
            else:
                assert (sec, name) in rows, (sec, name)
                assert val == rows[(sec, name)]
    assert robot.gravity_m_s2 == rows[("constants", "gravity_m_s2")]


def test_variance_file_has_sources():
    spec = params.variance_spec()
    for group in ("per_leg", "per_robot", "terrain"):
        assert spec[group]
        for key, ent in spec[group].items():
            assert TAG.match(ent["source"]), (group, key)


# ---- validation -----------------------------------------------------------------------------------

def _replace(robot, part, **kw):
    return dataclasses.replace(getattr(robot, part), **kw)


@pytest.mark.parametrize("part, field, value, range_text", [
    ("body", "chassis_mass_kg", -2e-3, "(0, inf]"),
    ("body", "chassis_mass_kg", 0.0, "(0, inf]"),
    ("body", "inertia_roll_kg_m2", -1e-6, "(0, inf]"),
    ("leg", "foot_mass_kg", -1e-4, "[0, 1]"),
    ("leg", "pla_youngs_modulus_pa", -3.5e9, "(0, inf]"),
    ("leg", "pla_density_kg_m3", float("nan"), "(0, inf]"),
    ("leg", "length_m", float("inf"), "(0, inf]"),
    ("leg", "damping_ratio", 0.0, "(0, 1)"),
    ("leg", "damping_ratio", 1.0, "(0, 1)"),
    ("leg", "alpha_rad", 2.0, "(-1.5708, 1.5708)"),
    ("leg", "bonded_length_m", 0.04, "(0, 0.035]"),
    ("piezo", "density_kg_m3", -7800.0, "(0, inf]"),
    ("piezo", "youngs_modulus_pa", float("nan"), "(0, inf]"),
    ("piezo", "d31_m_per_v", 1e-6, "[-1e-09, 1e-09]"),
    ("terrain", "normal_stiffness_n_m", -2e4, "[100, 1e+06]"),
    ("terrain", "tangential_stiffness_n_m", 0.0, "[100, 1e+06]"),
    ("terrain", "restitution", 0.0, "(0, 1)"),
    ("terrain", "restitution", 1.0, "(0, 1)"),
    ("terrain", "restitution", 1.5, "(0, 1)"),
    ("terrain", "restitution", float("nan"), "(0, 1)"),
    ("terrain", "mu_kinetic", 0.5, "(0, 0.5)"),     # == mu_static
    ("terrain", "mu_kinetic", 0.6, "(0, 0.5)"),     # > mu_static
    ("terrain", "mu_kinetic", -0.1, "(0, 0.5)"),
    ("terrain", "mu_static", 0.0, "(0, 3]"),
    ("terrain", "slope_rad", 0.5, "[-0.3, 0.3]"),
    ("drive", "voltage_v", -10.0, "[0, 600]"),
    ("drive", "voltage_v", float("nan"), "[0, 600]"),
])
def test_bad_values_name_field_and_range(robot, part, field, value, range_text):
    with pytest.raises(ValueError) as exc:
        _replace(robot, part, **{field: value})
    msg = str(exc.value)
    assert field in msg
    assert range_text in msg, msg


def test_valid_boundary_values_accepted(robot):
    _replace(robot, "leg", foot_mass_kg=0.0)
    _replace(robot, "terrain", mu_kinetic=0.499, restitution=0.999)
    _replace(robot, "drive", voltage_v=0.0)
    _replace(robot, "leg", bonded_length_m=robot.leg.length_m)


def test_com_offset_limited_by_layout(robot):
    with pytest.raises(ValueError, match=r"com_offset_x_m.*\[-0\.01, 0\.01\]"):
        _replace(robot, "body", com_offset_x_m=0.02)
    with pytest.raises(ValueError, match="com_offset_y_m"):
        _replace(robot, "body", com_offset_y_m=-0.011)


def test_drive_tripod_shift_values(robot):
    assert _replace(robot, "drive", tripod_shift="complement").tripod_shift == "complement"
    with pytest.raises(ValueError, match="tripod_shift.*half_period.*complement"):
        Drive(tripod_shift="quarter")


def test_roughness_seed_must_be_nonnegative_integer(robot):
    for bad in (-1, 1.5):
        with pytest.raises(ValueError, match="roughness_seed"):
            _replace(robot, "terrain", roughness_seed=bad)


@pytest.mark.parametrize("field", ["ei_scale", "foot_mass_scale", "alpha_offset_rad", "beta_offset_rad",
                                   "gain_scale", "damping_scale", "root_height_offset_m"])
@pytest.mark.parametrize("n", [0, 5, 7])
def test_per_leg_tuples_need_six_values(field, n):
    with pytest.raises(ValueError, match=rf"variation\.{field} must have 6 values.*got {n}"):
        LegVariation(**{field: (0.0 if "offset" in field else 1.0,) * n})


@pytest.mark.parametrize("field, value, range_text", [
    ("ei_scale", 0.0, "[0.05, 5]"), ("ei_scale", float("nan"), "[0.05, 5]"),
    ("foot_mass_scale", -0.5, "[0, 10]"), ("gain_scale", 6.0, "[0, 5]"),
    ("damping_scale", 0.01, "[0.05, 10]"), ("root_height_offset_m", 4e-3, "[-0.003, 0.003]"),
])
def test_per_leg_values_checked_with_leg_index(field, value, range_text):
    vals = [0.0 if "offset" in field else 1.0] * 6
    vals[3] = value
    with pytest.raises(ValueError) as exc:
        LegVariation(**{field: tuple(vals)})
    msg = str(exc.value)
    assert f"variation.{field}[3]" in msg and range_text in msg, msg


def test_per_leg_tuples_normalised_to_float_tuples():
    v = LegVariation(ei_scale=np.array([1, 1, 1, 1, 1, 2]))
    assert isinstance(v.ei_scale, tuple) and all(type(x) is float for x in v.ei_scale)
    assert v.ei_scale[5] == 2.0
    assert v == LegVariation(ei_scale=(1.0, 1.0, 1.0, 1.0, 1.0, 2.0))


def test_total_misalignment_checked_per_leg(robot):
    """alpha + per-leg offset must stay inside (-pi/2, pi/2) even if each part is valid alone."""
    var = LegVariation(alpha_offset_rad=(0.0, 0.0, 0.0, 0.0, 1.0, 0.0))
    leg = _replace(robot, "leg", alpha_rad=1.0)
    with pytest.raises(ValueError, match="alpha of leg R2"):
        robot.replace(leg=leg, variation=var)


@pytest.mark.parametrize("field, bad", [
    ("piezo", {"length_m": 0.03}), ("leg", None), ("body", "body"), ("terrain", 1.0),
    ("drive", 100.0), ("variation", (1.0,) * 6),
])
def test_robot_rejects_wrong_types(robot, field, bad):
    with pytest.raises(ValueError) as exc:
        robot.replace(**{field: bad})
    msg = str(exc.value)
    assert f"Robot.{field}" in msg and type(bad).__name__ in msg


def test_gravity_validated(robot):
    with pytest.raises(ValueError, match=r"gravity_m_s2.*\[0, 100\]"):
        robot.replace(gravity_m_s2=-9.81)


@pytest.mark.parametrize("bad", [None, "abc", "0.002"])
def test_numeric_fields_reject_non_numbers_naming_the_field(robot, bad):
    with pytest.raises(ValueError, match="chassis_mass_kg"):
        _replace(robot, "body", chassis_mass_kg=bad)


# ---- immutability ---------------------------------------------------------------------------------

@pytest.mark.parametrize("part, field", [
    (None, "label"), (None, "gravity_m_s2"), ("piezo", "length_m"), ("leg", "length_m"),
    ("body", "chassis_mass_kg"), ("terrain", "mu_static"), ("drive", "voltage_v"), ("variation", "ei_scale"),
])
def test_dataclasses_are_frozen(robot, part, field):
    obj = robot if part is None else getattr(robot, part)
    before = getattr(obj, field)
    with pytest.raises(dataclasses.FrozenInstanceError):
        setattr(obj, field, before)
    assert getattr(obj, field) == before


def test_replace_returns_new_robot_and_keeps_original(robot):
    r2 = robot.replace(drive=Drive(voltage_v=50.0), label="half")
    assert r2.drive.voltage_v == 50.0 and r2.label == "half"
    assert robot.drive.voltage_v == 115.0 and robot.label == "nominal"
    assert r2 != robot
    assert r2.leg is robot.leg


def test_hidden_parameters(robot):
    hp = robot.hidden_parameters()
    assert hp["chassis_mass_kg"] == robot.body.chassis_mass_kg
    assert [hp[f"ei_scale[{i}]"] for i in range(6)] == [1.0] * 6
    assert len(hp) == 7 * 6 + 10
    assert hp["log10_normal_stiffness"] == pytest.approx(math.log10(2e4))
    assert all(np.isfinite(v) for v in hp.values())
