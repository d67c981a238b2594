"""Where hexlib finds its data, by one rule, and ``python -m hexlib.data``.

The parameter files (``*.toml`` in this folder) ship with the package. The larger data (the atlases,
the calibration and claims tables, the registrations they are judged by) live in a **data directory**:

1. ``$HEXLIB_DATA_DIR`` when it is set;
2. else the checkout's ``data/`` folder, when hexlib is imported from a source checkout;
3. else a per-user directory (``platformdirs.user_data_dir("hexlib")``, e.g. ``~/.local/share/hexlib``).

Nothing is ever written into an installed package. ``HEXLIB_ATLAS_DIR`` still moves the atlases alone
(e.g. to a shared file system on a cluster). ``make dist`` packs a checkout's data into
``build/dist/hexlib-data-<version>.tar.gz``; ``python -m hexlib.data extract ARCHIVE`` unpacks it into
the data directory of the rule (``where`` prints it).
"""

from __future__ import annotations

import os
from pathlib import Path

__all__ = ["DATA_ENV", "data_dir", "data_rule", "checkout_data_dir"]

DATA_ENV = "HEXLIB_DATA_DIR"
#: what every "missing data" message says about where it looked
_RULE = (f"hexlib looks for its data in ${DATA_ENV}, else the checkout's data/ folder, else the per-user "
         "directory {user}")


def checkout_data_dir() -> Path | None:
    """The ``data/`` folder of the source checkout hexlib is imported from, or None (an installed package)."""
    root = Path(__file__).resolve().parents[2]
    if (root / "pyproject.toml").is_file() and (root / "data").is_dir() and (root / "hexlib").is_dir():
        return root / "data"
    return None


def _user_dir() -> Path:
    from platformdirs import user_data_dir

    return Path(user_data_dir("hexlib", appauthor=False))


def data_dir() -> Path:
    """The data directory by the rule of this module (not created)."""
    env = os.environ.get(DATA_ENV)
    if env:
        return Path(env).expanduser()
    return checkout_data_dir() or _user_dir()


def data_rule() -> str:
    """One sentence for messages: the rule, and the directory it gives now."""
    return _RULE.format(user=_user_dir()) + f" (now: {data_dir()})"
