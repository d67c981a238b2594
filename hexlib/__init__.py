"""hexlib — simulation and swarm optimisation of small-scale piezoelectric hexapod robots.

Layers: :mod:`hexlib.params` (dataclasses, SI units, provenance) -> :mod:`hexlib.model` (beam modes,
equations of motion, fast and reference integrators) -> :mod:`hexlib.sensing` -> :mod:`hexlib.optimize`.
"""

from importlib import metadata as _metadata

from .model import Ensemble, SimSettings, SimulationDiverged, SpeedDetails, Trajectory, simulate, walking_speed
from .params import Robot, nominal_robot
from .swarm import sample_swarm

try:  # one source of truth: the version in pyproject.toml, as installed
    __version__ = _metadata.version("hexlib")
except _metadata.PackageNotFoundError:  # imported from a source tree that was never installed
    __version__ = "0+unknown"

__all__ = ["Robot", "nominal_robot", "sample_swarm", "simulate", "walking_speed", "Ensemble", "SimSettings",
           "SimulationDiverged", "SpeedDetails", "Trajectory"]
