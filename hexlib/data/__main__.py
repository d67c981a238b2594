"""python -m hexlib.data where | extract ARCHIVE: the data directory, and unpacking a data archive into it."""

from __future__ import annotations

import argparse
import sys
import tarfile
from pathlib import Path

from . import data_dir, data_rule


def extract(archive: Path, target: Path | None = None) -> Path:
    """Unpack a ``make dist`` data archive (members under ``data/``) into the data directory."""
    target = Path(target) if target is not None else data_dir()
    site = Path(__file__).resolve().parents[1]
    if site in [target.resolve(), *target.resolve().parents]:
        raise ValueError(f"refusing to write into the installed package ({site}): set HEXLIB_DATA_DIR")
    try:
        with tarfile.open(archive) as tar:
            members = [m for m in tar.getmembers() if m.name.startswith("data/")]
            if not members:
                raise ValueError(f"{archive} holds no data/ folder: is it a hexlib data archive (make dist)?")
            for m in members:
                m.name = m.name[len("data/"):]
            target.mkdir(parents=True, exist_ok=True)
            tar.extractall(target, members=[m for m in members if m.name], filter="data")
    except (FileNotFoundError, tarfile.ReadError) as e:
        raise ValueError(f"{archive} cannot be read as a data archive ({type(e).__name__}): build one with "
                         "`make dist` in a checkout") from None
    return target


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m hexlib.data", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("where", help="print the rule and the data directory it gives")
    e = sub.add_parser("extract", help="unpack a data archive (make dist) into the data directory")
    e.add_argument("archive", type=Path)
    args = ap.parse_args(argv)
    if args.cmd == "where":
        print(data_rule())
        return 0
    try:
        print(f"extracted {args.archive} into {extract(args.archive)}")
    except ValueError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
