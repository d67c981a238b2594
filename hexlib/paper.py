"""The paper's headline numbers (``hexlib/data/paper_values.toml``): one home for every comparison.

``value("fig10.pso_mean_mm_s")`` -> 3.55. The claims built on them, with their frozen pass rules, are
in ``data/claims.toml`` (:mod:`hexlib.claims`).
"""

from __future__ import annotations

from .params import PACKAGE_DATA, load_package_toml

__all__ = ["PAPER_VALUES_FILE", "value", "values"]

PAPER_VALUES_FILE = PACKAGE_DATA / "paper_values.toml"


def values() -> dict:
    """The whole table, ``{section: {key: number}}``."""
    return load_package_toml(PAPER_VALUES_FILE)


def value(key: str) -> float:
    """One number by ``"section.key"``, e.g. ``"fig9.sa_accepted_steps"``."""
    section, _, name = key.partition(".")
    table = values()
    if section not in table or name not in table[section]:
        known = [f"{s}.{k}" for s, d in table.items() for k in d]
        raise ValueError(f"key={key!r} is not in {PAPER_VALUES_FILE.name}; valid keys are {known}")
    return table[section][name]
