"""The hexapod dynamic model: leg beams, equations of motion, fast and reference integrators."""

import hashlib as _hashlib
from pathlib import Path as _Path

#: Version of the model's numbers. Bump it whenever a change of the equations, the integrator or the
#: measurement would change any simulated speed: every stored table (atlases, calibration runs) is
#: stamped with it and refused once it no longer matches.
MODEL_VERSION = "model-v1"


def _invalidate_stale_numba_cache():
    """Drop numba's on-disk cache when any jitted source of this package changed.

    numba only checks the file that defines a cached function, not the functions it inlines from
    other modules (the fast kernel inlines :mod:`.equations`), so a stale binary could otherwise
    survive an edit of the equations.
    """
    here = _Path(__file__).resolve().parent
    cache = here / "__pycache__"
    digest = _hashlib.sha256()
    for name in ("equations.py", "fast.py", "reference.py"):
        p = here / name
        if p.exists():
            digest.update(p.read_bytes())
    stamp = cache / "numba_sources.sha256"
    new = digest.hexdigest()
    try:
        if stamp.exists() and stamp.read_text() == new:
            return
        cache.mkdir(exist_ok=True)
        for f in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            f.unlink(missing_ok=True)
        stamp.write_text(new)
    except OSError:  # read-only install: numba falls back to compiling in memory
        pass


_invalidate_stale_numba_cache()

from .assemble import leg_modes, max_model_frequency_hz, total_mass  # noqa: E402
from .sim import Ensemble, SimSettings, SimulationDiverged, SpeedDetails, Trajectory, simulate, walking_speed  # noqa: E402

__all__ = ["MODEL_VERSION", "Ensemble", "SimSettings", "SimulationDiverged", "SpeedDetails", "Trajectory", "simulate", "walking_speed",
           "leg_modes", "max_model_frequency_hz", "total_mass"]
