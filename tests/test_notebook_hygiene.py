"""The committed notebooks read cleanly: no stderr blocks, no absolute paths, no internal bookkeeping."""

import json
import re
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("[0-9][0-9]_*.ipynb"))
ABS_PATH = re.compile(r"(?<![\w.:/~])/(?:work|root|home|tmp|usr|opt)/[\w.+\-/]*")
BOOKKEEPING = re.compile(r"model-spec\.md|spec section|\bissue \d+|created by the lead|TqdmWarning", re.I)


def _texts(cell):
    yield "source", "".join(cell.get("source", ""))
    for out in cell.get("outputs", []):
        if out.get("output_type") == "stream":
            yield f"stream:{out.get('name')}", "".join(out.get("text", ""))
        for key in ("text/plain", "text/html", "text/markdown"):
            data = out.get("data", {}).get(key)
            if data:
                yield key, "".join(data)
        if out.get("output_type") == "error":
            yield "error", "\n".join(out.get("traceback", []))


@pytest.mark.parametrize("nb", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_committed_notebook_is_clean(nb):
    d = json.loads(nb.read_text())
    problems = []
    for i, cell in enumerate(d["cells"]):
        for kind, text in _texts(cell):
            if kind == "stream:stderr" and text.strip():
                problems.append(f"cell {i}: stderr output {text.strip()[:80]!r}")
            if kind == "error":
                problems.append(f"cell {i}: error output")
            m = ABS_PATH.search(text)
            if m:
                problems.append(f"cell {i} ({kind}): absolute path {m.group(0)!r}")
            m = BOOKKEEPING.search(text)
            if m:
                problems.append(f"cell {i} ({kind}): {m.group(0)!r}")
    assert not problems, "\n".join(problems[:20])


def test_every_notebook_has_outputs_and_a_checked_cell():
    for nb in NOTEBOOKS:
        d = json.loads(nb.read_text())
        code = [c for c in d["cells"] if c["cell_type"] == "code"]
        checked = [c for c in code if "# NBVAL_CHECK_OUTPUT" in "".join(c["source"])]
        assert len(checked) == 1, nb.name
        assert checked[0]["outputs"], f"{nb.name}: the checked cell has no committed output (run make reproduce publish)"
