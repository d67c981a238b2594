"""The locked environment: requirements.lock pins every dependency of pyproject.toml within its range."""

import tomllib
from pathlib import Path

from packaging.requirements import Requirement
from packaging.version import Version

ROOT = Path(__file__).resolve().parents[1]


def _pins() -> dict[str, str]:
    pins = {}
    for line in (ROOT / "requirements.lock").read_text().splitlines():
        line = line.split("#", 1)[0].strip()
        if line and not line.startswith("-"):
            name, _, ver = line.partition("==")
            assert ver, f"requirements.lock: {line!r} is not an exact pin"
            pins[name.strip().lower().replace("_", "-")] = ver.split(";")[0].strip()
    return pins


def test_lock_pins_every_dependency_within_its_range():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    reqs = list(project["dependencies"])
    for items in project["optional-dependencies"].values():
        reqs += [r for r in items if not r.startswith("hexlib[")]
    pins = _pins()
    for text in reqs:
        req = Requirement(text)
        name = req.name.lower().replace("_", "-")
        assert name in pins, f"{req.name} (pyproject.toml) is not pinned in requirements.lock: run `make lock`"
        assert req.specifier.contains(Version(pins[name]), prereleases=True), \
            f"requirements.lock pins {name}=={pins[name]}, outside pyproject.toml's {req.specifier}: run `make lock`"


def test_every_install_path_uses_the_lock():
    make = (ROOT / "Makefile").read_text()
    assert "pip install -r requirements.lock" in make
    assert "-r requirements.lock" in (ROOT / "environment.yml").read_text()
