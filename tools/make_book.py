"""Build the book: a Jupyter Book (1.x: Sphinx + myst-nb, offline) of the executed notebooks, opening with
the answer (``make book``; ``make reproduce`` runs it last).

Usage: python tools/make_book.py [--notebooks DIR] [--out DIR]

The notebooks are taken as executed (``execute_notebooks: off``): from ``build/notebooks`` when every
notebook has been executed there, else the committed copies in ``notebooks/``. The landing page is
generated from notebook 13's verdicts (``data/results/13_claims.csv``): the three-line answer, the
verdict counts as coloured badges, the Fig. 10 figure, and every claim as one row (short name, verdict
badge, estimate) with its rule behind a details element and a link to notebook 13. The site lands in
``<out>/_build/html/index.html``.
"""

from __future__ import annotations

import argparse
import html
import json
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "data" / "results"
FIGURES = ROOT / "figures"

CSS = """
table.claims td, table.claims th { padding: 0.25em 0.5em; vertical-align: top; }
table.claims details summary { cursor: pointer; color: #57606a; }
"""


def _title(nb_path: Path) -> str:
    cells = json.loads(nb_path.read_text())["cells"]
    for c in cells:
        if c["cell_type"] == "markdown":
            first = "".join(c["source"]).strip().splitlines()[0]
            return first.lstrip("# ").strip()
    return nb_path.stem


def landing_figure() -> tuple[str, str]:
    """The Fig. 10 the landing page shows, with its caption: amendment 2's registered swarms (notebook 15)
    once they exist, else notebook 13's 20 swarms per size."""
    from hexlib import powered

    if (FIGURES / "15_fig10_powered.png").exists():
        n200, n50 = len(powered.PARTS["central_200"].seeds), len(powered.PARTS["central_50"].seeds)
        return "15_fig10_powered.png", (
            "PSO and CPSO at the paper's Fig. 10 setting (Table I weights, 50 iterations, identical starts) over "
            f"amendment 2's registered swarms, {n200} of 200 robots and {n50} of 50 (tabulated robots of the "
            "1600-robot atlas-v2 pool): mean with its 95 % t band; dashed, the instrument check's swarms of fresh "
            "robots with the simulator in the loop where they exist; the paper's 3.55 and 3.7 mm/s where it reads "
            "its curves (notebook 15).")
    return "13_fig10_bands.png", (
        "PSO and CPSO at the paper's Fig. 10 setting (Table I weights, 50 iterations, identical starts): mean over "
        "20 swarms of tabulated robots with 95 % t bands, and (dashed) 5 swarms of 200 fresh robots with the "
        "simulator in the loop (notebook 13). Dotted: the paper's 3.55 and 3.7 mm/s.")


def landing_page(claims: pd.DataFrame, notebooks: list[Path]) -> str:
    from hexlib.book.claims import answer_from, answer_html, badge_html, claim_titles

    name, caption = landing_figure()
    summary = answer_from(RESULTS)
    # the central answer, the figure that shows it, then the other claims (all on the first screens)
    out = ["# hexswarm: the answer first", "", answer_html(summary, "central"), "",
            f"```{{figure}} figures/{name}",
            ":alt: PSO and CPSO swarm mean speed per iteration at 200 and 50 robots, with 95 % bands",
            ":width: 100%", "", caption, "```", "", answer_html(summary, "rest"), "",
            "## Every claim, by its frozen rule", "",
            "One row per claim and swarm size; the rule is the one committed in `data/claims.toml` before the runs "
            "that judge it (open a row's rule). The analysis is in [notebook 13](notebooks/13_claims.ipynb).", "",
            '<table class="claims"><thead><tr><th>Claim</th><th>Swarm</th><th>Verdict</th><th>Ours</th><th>Rule</th>'
            "</tr></thead><tbody>"]
    span = claims.groupby("claim", sort=False).size()
    titles = claim_titles()
    seen = set()
    for r in claims.itertuples():
        title = titles.get(r.claim, r.claim.replace("_", " "))
        first = "" if r.claim in seen else f'<td rowspan="{span[r.claim]}">{html.escape(title)}</td>'
        seen.add(r.claim)
        out.append(f"<tr>{first}<td>{html.escape(str(r.size))}</td><td>{badge_html(str(r.verdict))}</td>"
                   f"<td>{html.escape(str(r.ours))}</td><td><details><summary>rule</summary>"
                   f"{html.escape(str(r.rule))} <em>({html.escape(str(r.where))})</em></details></td></tr>")
    out += ["</tbody></table>", "", "## The notebooks", ""]
    for p in notebooks:
        out.append(f"- [{_title(p)}](notebooks/{p.name})")
    out.append("")
    return "\n".join(out)


def write_source(src: Path, notebook_dir: Path) -> list[Path]:
    """The book's source tree under ``src``: config, table of contents, landing page, notebooks, figures."""
    if src.exists():
        shutil.rmtree(src)
    (src / "notebooks").mkdir(parents=True)
    (src / "figures").mkdir()
    (src / "_static").mkdir()
    notebooks = sorted(notebook_dir.glob("[0-9][0-9]_*.ipynb"))
    if not notebooks:
        raise SystemExit(f"no notebooks NN_*.ipynb in {notebook_dir}")
    for p in notebooks:
        shutil.copy2(p, src / "notebooks" / p.name)
    name = landing_figure()[0]
    shutil.copy2(FIGURES / name, src / "figures" / name)
    from hexlib.book.claims import ANSWER_CSS

    (src / "_static" / "verdicts.css").write_text(ANSWER_CSS.lstrip() + CSS.lstrip())
    claims = pd.read_csv(RESULTS / "13_claims.csv")
    (src / "index.md").write_text(landing_page(claims, notebooks))
    toc = ["format: jb-book", "root: index", "chapters:"] + [f"- file: notebooks/{p.stem}" for p in notebooks]
    (src / "_toc.yml").write_text("\n".join(toc) + "\n")
    (src / "_config.yml").write_text("""title: hexswarm
author: the hexswarm contributors
only_build_toc_files: true
execute:
  execute_notebooks: "off"
html:
  use_repository_button: false
  use_issues_button: false
  use_edit_page_button: false
launch_buttons:
  notebook_interface: ""
  binderhub_url: ""
  thebe: false
sphinx:
  config:
    html_static_path: ["_static"]
    html_css_files: ["verdicts.css"]
    html_show_copyright: false
    nb_merge_streams: true
    suppress_warnings: ["mystnb.unknown_mime_type"]
""")
    return notebooks


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--notebooks", type=Path, default=None, help="executed notebooks (default: build/notebooks if complete)")
    ap.add_argument("--out", type=Path, default=ROOT / "build" / "book")
    args = ap.parse_args(argv)
    nb_dir = args.notebooks
    if nb_dir is None:
        built = ROOT / "build" / "notebooks"
        names = {p.name for p in (ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb")}
        nb_dir = built if names and names <= {p.name for p in built.glob("[0-9][0-9]_*.ipynb")} else ROOT / "notebooks"
    src = args.out / "src"
    write_source(src, nb_dir)
    if (args.out / "_build").exists():  # a full build: Sphinx's incremental one keeps stale sidebars
        shutil.rmtree(args.out / "_build")
    jb = Path(sys.executable).with_name("jupyter-book")
    cmd = [str(jb), "build", str(src), "--path-output", str(args.out), "--quiet"]
    res = subprocess.run(cmd, capture_output=True, text=True)
    if res.returncode != 0:
        print(res.stdout[-4000:], res.stderr[-4000:], sep="\n", file=sys.stderr)
        raise SystemExit(f"jupyter-book build failed (exit {res.returncode})")
    index = args.out / "_build" / "html" / "index.html"
    print(f"book: {index} ({len(list((args.out / '_build' / 'html').rglob('*.html')))} pages, notebooks from {nb_dir})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
