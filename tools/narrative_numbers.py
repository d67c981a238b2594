"""The numbers a notebook's narrative states, traced to the outputs they come from, and carried to a re-run.

A markdown cell of an executed notebook quotes numbers that an earlier code cell printed. This tool
finds, for each decimal number of the narrative, the output token it quotes (same value at the
narrative's precision, in the code cells before it, nearest first), and after a re-run reads the
token at the same place in the new notebook:

    python tools/narrative_numbers.py check NB.ipynb            # every narrative number found in an output before it?
    python tools/narrative_numbers.py carry OLD.ipynb NEW.ipynb  # old -> new per number; --write edits NEW

``carry`` rewrites only numbers whose source token exists in both runs at the same place; it lists
the numbers it cannot trace or whose place is gone, and every changed number with the sentence
around it, so the words can be read against the new values (a number can change sign and leave a
sentence wrong). It never decides that a text is still true.
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from dataclasses import dataclass
from pathlib import Path

#: a decimal number of the narrative (an optional sign, the Unicode minus included)
NARRATIVE_NUMBER = re.compile(r"(?<![\w.^/])([−+-]?)(\d+\.\d+)(?!\w|\.\d)")
#: a number token of an output
OUTPUT_NUMBER = re.compile(r"(?<![\w.])-?\d+(?:\.\d+)?(?:e[+-]?\d+)?(?!\w|\.\d)")
_TEXT_KEYS = ("text/plain", "text/markdown", "text/html")
#: spans whose numbers are not quoted results: LaTeX ($...$, $$...$$) and inline code
_NOT_NARRATIVE = re.compile(r"\$\$.+?\$\$|\$[^$\n]+\$|`[^`\n]+`", re.S)


@dataclass(frozen=True)
class Place:
    """Where an output token is: code cell index, output index, MIME key, token index."""

    cell: int
    output: int
    key: str
    token: int


@dataclass
class Quote:
    """One number of a markdown cell: its text span, its value, and the output token it quotes."""

    cell: int
    start: int
    end: int
    sign: str
    digits: str
    place: Place | None = None
    scale: float = 1.0       # 100 when the narrative quotes a fraction as a percentage
    candidates: int = 0      # matching tokens in the output chosen (> 1: which one is quoted is a guess)

    @property
    def decimals(self) -> int:
        return len(self.digits.split(".")[1])

    @property
    def value(self) -> float:
        return (-1.0 if self.sign in ("-", "−") else 1.0) * float(self.digits)


def _outputs(nb: dict):
    """(code cell index, output index, MIME key, text) of every text output, in order: a cell's outputs
    in turn, each its stream text, then text/plain, text/markdown, text/html."""
    for i, c in enumerate(nb["cells"]):
        if c["cell_type"] != "code":
            continue
        for j, o in enumerate(c.get("outputs", [])):
            if "text" in o:
                yield i, j, "stream", "".join(o["text"])
            for key in _TEXT_KEYS:
                if key in o.get("data", {}):
                    yield i, j, key, "".join(o["data"][key])


def output_tokens(nb: dict) -> dict[Place, float]:
    """Every number token of the outputs, by place, in :func:`_outputs` order."""
    out = {}
    for i, j, key, text in _outputs(nb):
        for k, m in enumerate(OUTPUT_NUMBER.finditer(text)):
            out[Place(i, j, key, k)] = float(m.group(0))
    return out


def _matches(q: Quote, v: float, scale: float) -> bool:
    x = v * scale
    if q.sign == "" and x < 0:   # an unsigned narrative number may quote a magnitude
        x = -x
    return abs(round(x, q.decimals) - q.value) < 1e-12   # equal at the narrative's precision


def trace(nb: dict) -> list[Quote]:
    """The narrative's numbers with the output token each quotes (None where no code cell before it
    prints the value at the narrative's precision; percentages of printed fractions count). Nearest
    code cell first; within a cell the first token; text/plain before HTML. Numbers in LaTeX and in
    inline code are parameters and formulas, not quotes: skipped."""
    by_cell: dict[int, list[tuple[Place, float]]] = {}
    for p, v in output_tokens(nb).items():   # already in output order
        by_cell.setdefault(p.cell, []).append((p, v))
    quotes = []
    for i, c in enumerate(nb["cells"]):
        if c["cell_type"] != "markdown":
            continue
        src = "".join(c["source"])
        skip = [m.span() for m in _NOT_NARRATIVE.finditer(src)]
        before = sorted((k for k in by_cell if k < i), reverse=True)
        for m in NARRATIVE_NUMBER.finditer(src):
            if any(a <= m.start() < b for a, b in skip):
                continue
            q = Quote(cell=i, start=m.start(), end=m.end(), sign=m.group(1), digits=m.group(2))
            for scale in (1.0, 100.0):
                hits = [p for k in before for p, v in by_cell[k] if _matches(q, v, scale)]
                if hits:
                    first = hits[0]
                    # ambiguity within the output chosen (its HTML twin of a table repeats every number)
                    q.place, q.scale = first, scale
                    q.candidates = sum(1 for h in hits if (h.cell, h.output, h.key) == (first.cell, first.output, first.key))
                    break
            quotes.append(q)
    return quotes


def _minus(nb: dict) -> str:
    """The minus sign the notebook's narrative writes (the Unicode minus if it uses it anywhere)."""
    for c in nb["cells"]:
        if c["cell_type"] == "markdown" and re.search(r"−\d", "".join(c["source"])):
            return "−"
    return "-"


def _format(q: Quote, old_v: float, new_v: float, minus: str) -> tuple[str, str]:
    """The narrative text of ``new_v`` in the style of quote ``q`` (sign, precision, percentage) and a
    flag: "sign" when the quoted value changed sign (read the sentence), "" otherwise."""
    x = round(new_v * q.scale, q.decimals)
    x = 0.0 if x == 0 else x
    flag = "sign" if (old_v < 0) != (new_v < 0) and x != 0 and round(old_v * q.scale, q.decimals) != 0 else ""
    body = f"{abs(x):.{q.decimals}f}"
    if q.sign:   # a signed quote stays signed
        return ("+" if x >= 0 else minus) + body, flag
    if old_v < 0:   # an unsigned quote of a negative value: a magnitude ("falls by 0.2")
        return (body if x <= 0 else minus + body), flag
    return (body if x >= 0 else minus + body), flag


@dataclass
class Carried:
    quote: Quote
    old: str
    new: str | None        # None: the place is gone in the new run
    context: str
    flag: str = ""


def carry(old_nb: dict, new_nb: dict) -> tuple[list[Carried], list[Quote]]:
    """Each traced narrative number of ``old_nb`` with its value at the same place of ``new_nb``;
    and the numbers that could not be traced."""
    quotes = trace(old_nb)
    old_tok, new_tok = output_tokens(old_nb), output_tokens(new_nb)
    minus = _minus(old_nb)
    carried, untraced = [], []
    for q in quotes:
        src = "".join(old_nb["cells"][q.cell]["source"])
        old = src[q.start:q.end]
        ctx = _ctx(src, q)
        if q.place is None:
            untraced.append(q)
        elif q.place not in new_tok:
            carried.append(Carried(q, old, None, ctx))
        else:
            new, flag = _format(q, old_tok[q.place], new_tok[q.place], minus)
            carried.append(Carried(q, old, new, ctx, flag))
    return carried, untraced


def apply(nb: dict, carried: list[Carried]) -> dict:
    """``nb`` with each carried number replaced in its markdown cell (positions of the old run)."""
    by_cell: dict[int, list[Carried]] = {}
    for c in carried:
        if c.new is not None and c.new != c.old:
            by_cell.setdefault(c.quote.cell, []).append(c)
    for i, items in by_cell.items():
        src = "".join(nb["cells"][i]["source"])
        for c in sorted(items, key=lambda c: -c.quote.start):
            if src[c.quote.start:c.quote.end] != c.old:
                raise ValueError(f"cell {i}: the markdown changed between the runs at {c.old!r}; carry by hand")
            src = src[:c.quote.start] + c.new + src[c.quote.end:]
        nb["cells"][i]["source"] = src.splitlines(keepends=True)
    return nb


def _ctx(src: str, q: Quote) -> str:
    return src[max(0, q.start - 60):q.end + 40].replace("\n", " ")


def _load(path) -> dict:
    p = Path(path)
    if not p.exists():
        raise SystemExit(f"{p}: no such notebook")
    return json.loads(p.read_text())


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python tools/narrative_numbers.py", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    c = sub.add_parser("check", help="list the narrative numbers no output before them prints")
    c.add_argument("notebook", nargs="+")
    k = sub.add_parser("carry", help="carry the narrative numbers of OLD to the outputs of NEW")
    k.add_argument("old")
    k.add_argument("new")
    k.add_argument("--write", action="store_true", help="rewrite NEW's markdown with the carried numbers")
    args = ap.parse_args(argv)
    if args.cmd == "check":
        bad = 0
        for path in args.notebook:
            nb = _load(path)
            qs = trace(nb)
            miss = [q for q in qs if q.place is None]
            bad += len(miss)
            print(f"{path}: {len(qs)} narrative numbers, {len(qs) - len(miss)} traced to an output, {len(miss)} not")
            for q in miss:
                src = "".join(nb["cells"][q.cell]["source"])
                print(f"  cell {q.cell}: {src[q.start:q.end]}   ...{_ctx(src, q)}...")
        return 1 if bad else 0
    old_nb, new_nb = _load(args.old), _load(args.new)
    carried, untraced = carry(old_nb, new_nb)
    changed = [c for c in carried if c.new is not None and c.new != c.old]
    gone = [c for c in carried if c.new is None]
    print(f"{len(carried) + len(untraced)} narrative numbers: {len(carried) - len(changed) - len(gone)} unchanged, "
          f"{len(changed)} changed, {len(gone)} whose output place is gone, {len(untraced)} not traced")
    for c in changed:
        many = f" (first of {c.quote.candidates} matching tokens of its output)" if c.quote.candidates > 1 else ""
        print(f"  {'SIGN ' if c.flag else ''}cell {c.quote.cell}: {c.old} -> {c.new}{many}   ...{c.context}...")
    for c in gone:
        print(f"  GONE cell {c.quote.cell}: {c.old}   ...{c.context}...")
    for q in untraced:
        src = "".join(old_nb["cells"][q.cell]["source"])
        print(f"  UNTRACED cell {q.cell}: {src[q.start:q.end]}   ...{_ctx(src, q)}...")
    if args.write:
        if any("".join(o["source"]) != "".join(n["source"]) for o, n in zip(old_nb["cells"], new_nb["cells"])
               if o["cell_type"] == "markdown") or len(old_nb["cells"]) != len(new_nb["cells"]):
            raise SystemExit(f"{args.new}: its markdown differs from {args.old}'s; carry by hand")
        text = Path(args.new).read_text()
        Path(args.new).write_text(json.dumps(apply(new_nb, carried), indent=1, ensure_ascii=False)
                                  + ("\n" if text.endswith("\n") else ""))
        print(f"wrote {args.new}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
