"""The hexapod dynamic model: leg beams, equations of motion, fast and reference integrators."""

from .sim import SimSettings, SimulationDiverged, SpeedDetails, Trajectory, simulate, walking_speed

__all__ = ["SimSettings", "SimulationDiverged", "SpeedDetails", "Trajectory", "simulate", "walking_speed"]
