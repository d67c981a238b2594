"""Give every figure of an exported notebook page an alt text (nbconvert writes <img> without one).

Usage: python tools/html_alt_text.py build/html/NN_name.html [...]
The text names the notebook, the figure's number and the section heading it stands under, e.g.
"Figure 3 of notebook 03 (Calibrating ...), section: Confirmations on fresh swarms".
"""

from __future__ import annotations

import html
import re
import sys
from pathlib import Path

TOKEN = re.compile(r"<h([1-3])\b[^>]*>(.*?)</h\1>|<img\b([^>]*?)(/?)>", re.S | re.I)
TAGS = re.compile(r"<[^>]+>")


def _text(fragment: str) -> str:
    return html.unescape(TAGS.sub("", fragment)).replace("¶", "").strip()


def add_alt_text(page: str, notebook: str) -> tuple[str, int]:
    title, section, k, added = None, None, 0, 0
    out, pos = [], 0
    for m in TOKEN.finditer(page):
        out.append(page[pos:m.start()])
        pos = m.end()
        if m.group(1):
            text = _text(m.group(2))
            if m.group(1) == "1" and title is None:
                title = text
            section = text
            out.append(m.group(0))
            continue
        k += 1
        attrs = m.group(3)
        # nbconvert's placeholder counts as no alt text
        attrs = re.sub(r'\s*\balt\s*=\s*"No description has been provided for this image"', "", attrs)
        if re.search(r"\balt\s*=", attrs, re.I):
            out.append(m.group(0))
            continue
        alt = f"Figure {k} of notebook {notebook}" + (f" ({title})" if title else "") + (
            f", section: {section}" if section and section != title else "")
        out.append(f'<img alt="{html.escape(alt, quote=True)}"{attrs}{m.group(4)}>')
        added += 1
    out.append(page[pos:])
    return "".join(out), added


def main(argv=None) -> int:
    paths = [Path(p) for p in (argv if argv is not None else sys.argv[1:])]
    if not paths:
        print(__doc__)
        return 2
    for p in paths:
        new, n = add_alt_text(p.read_text(encoding="utf-8"), p.stem[:2])
        p.write_text(new, encoding="utf-8")
        print(f"html_alt_text: {p}: {n} figure(s) given an alt text")
    return 0


if __name__ == "__main__":
    sys.exit(main())
