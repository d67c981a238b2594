"""Heterogeneous swarms: robots drawn with fabrication scatter and their own terrain.

Distributions come from ``hexlib/data/swarm_variance.toml`` (all ASSUMPTIONs, see that file).  ``diversity``
scales every spread: 0 gives n copies of the base robot, 1 the nominal spread, 2 twice as wide.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

from . import params
from ._validation import check_generator, check_memory, check_real
from .params import N_LEGS, LegVariation, Robot, model_variant, nominal_robot, variance_spec

#: memory of one sampled Robot (its dataclasses and tuples), a lower bound: tracemalloc measures 2.2 kB
#: (shared terrain) to 2.6 kB; sample_swarm refuses an n whose robots exceed the physical RAM
ROBOT_BYTES = 2_000

#: the entries sample_swarm draws, per section of swarm_variance.toml
SPEC_ENTRIES = {
    "per_leg": ("ei_scale", "foot_mass_scale", "alpha_offset_deg", "beta_offset_deg", "gain_scale",
                "damping_scale", "root_height_offset_m"),
    "per_robot": ("chassis_mass_scale", "com_offset_x_m", "com_offset_y_m"),
    "terrain": ("mu_static", "mu_kinetic_ratio", "restitution", "log10_normal_stiffness_n_m", "slope_deg",
                "roughness_rms_m", "roughness_corr_m"),
}
#: the numbers each kind of distribution needs, and the (low, high) pairs that must be ordered
KIND_KEYS = {
    "scale_normal": (("sigma", "clip_lo", "clip_hi"), (("clip_lo", "clip_hi"),)),
    "add_normal": (("sigma",), ()),
    "scale_uniform": (("lo_rel", "hi_rel"), (("lo_rel", "hi_rel"),)),
    "range": (("lo", "hi", "phys_lo", "phys_hi"), (("lo", "hi"), ("phys_lo", "phys_hi"))),
}


def check_spec(spec, where: str = "spec") -> dict:
    """Refuse a sampling specification (the layout of ``swarm_variance.toml``) that sample_swarm would
    misread: a missing section, entry or key, an unknown kind, a non-number, a negative ``sigma`` or a
    low bound above its high bound (np.clip would then give every robot the same value)."""
    if not isinstance(spec, dict) or not all(isinstance(spec.get(sec), dict) for sec in SPEC_ENTRIES):
        found = sorted(spec) if isinstance(spec, dict) else type(spec).__name__
        raise ValueError(f"{where} must be a dict with sections {list(SPEC_ENTRIES)} (the layout of "
                         f"hexlib/data/swarm_variance.toml); found {found}")
    for sec, names in SPEC_ENTRIES.items():
        missing = [n for n in names if n not in spec[sec]]
        if missing:
            raise ValueError(f"{where}: [{sec}] has no entry {missing[0]!r} (entries needed: {list(names)})")
        for name, ent in spec[sec].items():
            label = f"{where}: [{sec}] {name}"
            if not isinstance(ent, dict) or "kind" not in ent:
                raise ValueError(f"{label} has no 'kind' (expected {name} = {{ kind = ..., ... }} "
                                 f"with kind one of {list(KIND_KEYS)})")
            if ent["kind"] not in KIND_KEYS:
                raise ValueError(f"{label} has kind={ent['kind']!r}: valid kinds are {list(KIND_KEYS)}")
            keys, ordered = KIND_KEYS[ent["kind"]]
            for key in keys:
                if key not in ent:
                    raise ValueError(f"{label} (kind {ent['kind']!r}) has no {key!r}: it needs {list(keys)}")
                v = ent[key]
                if isinstance(v, bool) or not isinstance(v, numbers.Real) or not math.isfinite(v):
                    raise ValueError(f"{label} {key}={v!r} is not a finite number")
            if "sigma" in keys and ent["sigma"] < 0:
                raise ValueError(f"{label} sigma={ent['sigma']!r} is invalid: a standard deviation must be >= 0")
            for lo, hi in ordered:
                if ent[lo] > ent[hi]:
                    raise ValueError(f"{label} has {lo}={ent[lo]!r} > {hi}={ent[hi]!r}: {lo} must be <= {hi} "
                                     "(else every robot gets the same value)")
    return spec


def _draw(spec: dict, rng: np.random.Generator, diversity: float, size=None, nominal: float = 0.0):
    kind = spec["kind"]
    d = diversity
    if kind == "scale_normal":
        z = rng.standard_normal(size)
        lo = 1.0 + d * (spec["clip_lo"] - 1.0)
        hi = 1.0 + d * (spec["clip_hi"] - 1.0)
        return np.maximum(np.clip(1.0 + d * spec["sigma"] * z, lo, hi), 0.05)
    if kind == "add_normal":
        return d * spec["sigma"] * rng.standard_normal(size)
    if kind == "scale_uniform":
        u = rng.uniform(spec["lo_rel"], spec["hi_rel"], size)
        return np.maximum(1.0 + d * u, 0.05)
    if kind == "range":
        u = rng.uniform(spec["lo"], spec["hi"], size)
        return np.clip(nominal + d * (u - nominal), spec["phys_lo"], spec["phys_hi"])
    raise ValueError(f"unknown distribution kind {kind!r} in swarm_variance.toml")


def sample_swarm(n: int, rng: np.random.Generator, diversity: float = 1.0, base: Robot | None = None,
                 terrain: bool = True, spec: dict | None = None, variant: str | None = None) -> list:
    """Draw ``n`` different robots (a list of :class:`Robot`).

    ``rng`` must be a ``numpy.random.Generator`` (the same generator state gives the same swarm);
    ``diversity`` >= 0 scales all spreads; ``terrain=False`` keeps every robot on the base terrain;
    ``spec`` replaces the distributions of ``hexlib/data/swarm_variance.toml`` (same layout as
    :func:`hexlib.params.variance_spec`, e.g. from :func:`hexlib.calibration.variance_with`);
    ``variant`` names a knob setting of ``hexlib/data/model_variants.toml`` (e.g. ``"uncalibrated-v1"``)
    and replaces both ``base`` and ``spec``.
    """
    where = "spec"
    if variant is not None:
        if base is not None or spec is not None:
            raise ValueError("give either variant or base/spec, not both")
        base, spec = model_variant(variant)
        where = f"parameter file {params.VARIANCE_FILE} (variant {variant!r})"
    check_generator(rng)
    if isinstance(n, bool) or not isinstance(n, (numbers.Integral, numbers.Real)) or not math.isfinite(n) \
            or int(n) != n or n < 1:
        raise ValueError(f"n={n!r} is invalid: the number of robots must be an integer >= 1")
    check_memory("n", int(n), ROBOT_BYTES, f"{int(n)} robots", "robot")
    diversity = check_real(diversity, "diversity", low=0.0, high=5.0)
    base = base or nominal_robot()
    if not isinstance(base, Robot):
        raise ValueError(f"base must be a hexlib Robot, got {type(base).__name__}")
    if spec is None:
        spec, where = variance_spec(), f"parameter file {params.VARIANCE_FILE}"
    check_spec(spec, where)
    pl, pr, pt = spec["per_leg"], spec["per_robot"], spec["terrain"]
    robots = []
    for k in range(int(n)):
        legs = {name: _draw(pl[name], rng, diversity, N_LEGS) for name in pl}
        var = LegVariation(
            ei_scale=tuple(legs["ei_scale"]), foot_mass_scale=tuple(legs["foot_mass_scale"]),
            alpha_offset_rad=tuple(np.radians(legs["alpha_offset_deg"])),
            beta_offset_rad=tuple(np.radians(legs["beta_offset_deg"])),
            gain_scale=tuple(legs["gain_scale"]), damping_scale=tuple(legs["damping_scale"]),
            root_height_offset_m=tuple(legs["root_height_offset_m"]),
        )
        b = base.body
        mass_scale = float(_draw(pr["chassis_mass_scale"], rng, diversity))
        body = type(b)(
            chassis_mass_kg=b.chassis_mass_kg * mass_scale,
            inertia_roll_kg_m2=b.inertia_roll_kg_m2, inertia_pitch_kg_m2=b.inertia_pitch_kg_m2,
            leg_spacing_x_m=b.leg_spacing_x_m, root_offset_y_m=b.root_offset_y_m,
            foot_post_height_m=b.foot_post_height_m,
            com_offset_x_m=b.com_offset_x_m + float(np.clip(_draw(pr["com_offset_x_m"], rng, diversity), -5e-3, 5e-3)),
            com_offset_y_m=b.com_offset_y_m + float(np.clip(_draw(pr["com_offset_y_m"], rng, diversity), -5e-3, 5e-3)),
        )
        t = base.terrain
        # always draw the terrain numbers so robot k's fabrication does not depend on `terrain`
        mu_s = float(_draw(pt["mu_static"], rng, diversity, nominal=t.mu_static))
        ratio = float(_draw(pt["mu_kinetic_ratio"], rng, diversity, nominal=t.mu_kinetic / t.mu_static))
        e = float(_draw(pt["restitution"], rng, diversity, nominal=t.restitution))
        logk = float(_draw(pt["log10_normal_stiffness_n_m"], rng, diversity, nominal=math.log10(t.normal_stiffness_n_m)))
        slope = math.radians(float(_draw(pt["slope_deg"], rng, diversity, nominal=math.degrees(t.slope_rad))))
        rough = float(_draw(pt["roughness_rms_m"], rng, diversity, nominal=t.roughness_rms_m))
        corr = float(_draw(pt["roughness_corr_m"], rng, diversity, nominal=t.roughness_corr_m))
        seed = int(rng.integers(0, 2**31 - 1))
        if terrain and diversity == 0:
            ter = t  # exact copy (10**log10(k) is not always k to the last bit)
        elif terrain:
            ter = type(t)(normal_stiffness_n_m=10**logk, tangential_stiffness_n_m=10**logk, restitution=e,
                          mu_static=mu_s, mu_kinetic=ratio * mu_s, slope_rad=slope, roughness_rms_m=rough,
                          roughness_corr_m=corr, roughness_seed=seed)
        else:
            ter = t
        robots.append(base.replace(body=body, terrain=ter, variation=var, label=f"robot{k:03d}"))
    return robots
