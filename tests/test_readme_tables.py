"""The README's results block is generated from data/results/*.csv, never typed by hand."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_readme_results_block_matches_csvs():
    r = subprocess.run([sys.executable, str(ROOT / "tools" / "results_tables.py"), "--check"],
                       capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_results_block_has_every_claim():
    """Every claim of the frozen rules file has a row, under its short name, with a verdict word and its
    rule text (behind a details element) in the README table."""
    import tomllib

    from hexlib.book.claims import claim_titles

    titles = claim_titles()
    text = (ROOT / "README.md").read_text()
    block = text.split("<!-- results:start -->", 1)[1].split("<!-- results:end -->", 1)[0]
    claims = tomllib.loads((ROOT / "data" / "claims.toml").read_text())["claims"]
    for name, c in claims.items():
        rows = [line for line in block.splitlines() if line.startswith(f"| {titles[name]} |")]
        assert rows and all(f"<details><summary>rule</summary>{c['paper']}" in line and c["rule"] in line for line in rows), name
        assert rows, name
        assert all(any(w in line for w in ("**reproduced**", "**not reproduced**", "**not shown**",
                                           "**contradicted**", "**reported**")) for line in rows), name


def test_findings_block_covers_every_study():
    text = (ROOT / "README.md").read_text()
    block = text.split("<!-- findings:start -->", 1)[1].split("<!-- findings:end -->", 1)[0]
    rows = [line for line in block.splitlines() if line.startswith("| ") and not line.startswith("| Question")]
    studies = {line.rstrip(" |").rsplit("|", 1)[1].strip() for line in rows}
    assert studies == {"07", "08", "09", "10", "11", "12", "13"}, studies
    # every finding carries an interval, or says plainly that it has none
    assert all("[" in line or "no CI" in line for line in rows)


def test_readme_pool_sizes_are_the_registered_pools():
    """The README's list of atlas pools states every pool of hexlib.atlas.POOLS with its size."""
    import re

    from hexlib.atlas import POOLS

    text = (ROOT / "README.md").read_text()
    block = text.split("<!-- pools:start -->", 1)[1].split("<!-- pools:end -->", 1)[0]
    said = {p: int(n) for p, n in re.findall(r"`([^`]+)`\s+(\d+)\s+robots?", block)}
    assert said == {pool: n for pool, (_, n, _) in POOLS.items()}
