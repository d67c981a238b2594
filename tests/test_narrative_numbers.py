"""tools/narrative_numbers.py: narrative numbers traced to the outputs they quote and carried to a re-run."""

import copy
import importlib.util
import json
import sys
from pathlib import Path

import pytest

_spec = importlib.util.spec_from_file_location(
    "narrative_numbers", Path(__file__).resolve().parents[1] / "tools" / "narrative_numbers.py")
nn = importlib.util.module_from_spec(_spec)
sys.modules[_spec.name] = nn   # dataclasses look their module up
_spec.loader.exec_module(nn)


def _nb(stream: str, table: str, text: str) -> dict:
    return {"cells": [
        {"cell_type": "code", "source": ["x = 1\n"], "outputs": [{"output_type": "stream", "name": "stdout", "text": [stream]}]},
        {"cell_type": "code", "source": ["t\n"], "outputs": [{"output_type": "execute_result", "data": {"text/plain": [table]}}]},
        {"cell_type": "markdown", "source": [text]},
    ], "metadata": {}, "nbformat": 4, "nbformat_minor": 5}


TEXT = "PSO ends at 3.55 mm/s, CPSO − PSO is −0.22 [−0.66, +0.23]; the score falls by 0.41, 18.4 % of trials; 9.99 is not printed."


def test_trace_finds_each_quoted_token_nearest_first():
    nb = _nb("mean 3.5512 mm/s\n", "diff -0.2213 lo -0.6612 hi 0.2311 fall -0.4099 frac 0.18412\n", TEXT)
    q = {(''.join(nb["cells"][2]["source"]))[x.start:x.end]: x for x in nn.trace(nb)}
    assert q["3.55"].place.cell == 0 and q["−0.22"].place.cell == 1        # the nearest code cell wins... if it prints it
    assert q["0.41"].place is not None and q["18.4"].scale == 100.0
    assert q["9.99"].place is None


def test_carry_rewrites_in_the_narrative_style_and_flags_a_sign_change(tmp_path):
    old = _nb("mean 3.5512 mm/s\n", "diff -0.2213 lo -0.6612 hi 0.2311 fall -0.4099 frac 0.18412\n", TEXT)
    new = copy.deepcopy(old)
    new["cells"][0]["outputs"][0]["text"] = ["mean 3.7049 mm/s\n"]
    new["cells"][1]["outputs"][0]["data"]["text/plain"] = ["diff 0.0512 lo -0.3 hi 0.4 fall -0.5 frac 0.2\n"]
    carried, untraced = nn.carry(old, new)
    by_old = {c.old: c for c in carried}
    assert by_old["3.55"].new == "3.70" and by_old["−0.22"].new == "+0.05" and by_old["−0.22"].flag == "sign"
    assert by_old["−0.66"].new == "−0.30" and by_old["+0.23"].new == "+0.40"
    assert by_old["0.41"].new == "0.50" and by_old["0.41"].flag == ""     # a magnitude stays one
    assert by_old["18.4"].new == "20.0"
    assert [nn.Quote.__name__ for _ in untraced] == ["Quote"]
    out = nn.apply(copy.deepcopy(new), carried)
    assert "".join(out["cells"][2]["source"]) == (
        "PSO ends at 3.70 mm/s, CPSO − PSO is +0.05 [−0.30, +0.40]; the score falls by 0.50, 20.0 % of trials; "
        "9.99 is not printed.")
    # the CLI: --write edits NEW in place; a place gone in NEW is reported, not guessed
    (tmp_path / "old.ipynb").write_text(json.dumps(old))
    gone = copy.deepcopy(new)
    gone["cells"][0]["outputs"][0]["text"] = ["no numbers\n"]
    (tmp_path / "new.ipynb").write_text(json.dumps(gone))
    assert nn.main(["carry", str(tmp_path / "old.ipynb"), str(tmp_path / "new.ipynb"), "--write"]) == 0
    written = json.loads((tmp_path / "new.ipynb").read_text())
    assert "3.55 mm/s" in "".join(written["cells"][2]["source"])
    assert "+0.05 [" in "".join(written["cells"][2]["source"])


def test_check_fails_on_an_untraced_number_and_carry_refuses_edited_markdown(tmp_path):
    nb = _nb("mean 3.5512\n", "x\n", "PSO ends at 3.55 and 7.77.")
    (tmp_path / "a.ipynb").write_text(json.dumps(nb))
    assert nn.main(["check", str(tmp_path / "a.ipynb")]) == 1
    edited = copy.deepcopy(nb)
    edited["cells"][2]["source"] = ["PSO ends at 3.55."]
    (tmp_path / "b.ipynb").write_text(json.dumps(edited))
    with pytest.raises(SystemExit, match="differs"):
        nn.main(["carry", str(tmp_path / "a.ipynb"), str(tmp_path / "b.ipynb"), "--write"])
