"""Pack a checkout's data into a release archive: build/dist/hexlib-data-<version>.tar.gz (``make dist``).

An installed hexlib unpacks it with ``python -m hexlib.data extract ARCHIVE`` into its data directory
(``$HEXLIB_DATA_DIR``, else a per-user directory; see :mod:`hexlib.data`). The archive holds what the
library reads: the registrations (``data/*.toml``), the atlases, the calibration and claims tables;
not the caches (rebuildable) nor the results of the notebooks.
"""

from __future__ import annotations

import argparse
import sys
import tarfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data"
PARTS = ("atlas", "calibration", "claims")


def members() -> list[Path]:
    files = sorted(DATA.glob("*.toml"))
    for part in PARTS:
        files += sorted(p for p in (DATA / part).rglob("*") if p.is_file() and "cache" not in p.relative_to(DATA).parts)
    return files


def main(argv=None) -> int:
    import hexlib

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "dist")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"hexlib-data-{hexlib.__version__}.tar.gz"

    def clean(info):  # reproducible archive: no owner, no time stamps
        info.uid = info.gid = 0
        info.uname = info.gname = ""
        info.mtime = 0
        return info

    files = members()
    with tarfile.open(path, "w:gz") as tar:
        for f in files:
            tar.add(f, arcname=str(Path("data") / f.relative_to(DATA)), filter=clean)
    print(f"wrote {path} ({len(files)} files, {path.stat().st_size / 1e6:.1f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
