"""The results dashboard (build/html/index.html): it loads in a real headless browser, every link and
image resolves, and it carries the claims table generated from the same CSVs as the README."""

import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


class _Refs(HTMLParser):
    def __init__(self):
        super().__init__()
        self.links, self.images, self.alts = [], [], []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "a" and "href" in a:
            self.links.append(a["href"])
        if tag == "img":
            self.images.append(a.get("src"))
            self.alts.append(a.get("alt"))


@pytest.fixture(scope="module")
def dashboard(tmp_path_factory):
    out = tmp_path_factory.mktemp("html")
    subprocess.run([sys.executable, str(ROOT / "tools" / "make_index.py"), "--html-dir", str(out),
                    "--notebook-dir", str(out), "--fallback-dir", str(ROOT / "notebooks")], check=True, cwd=ROOT)
    return out / "index.html"


def test_every_link_and_image_resolves(dashboard):
    p = _Refs()
    text = dashboard.read_text()
    p.feed(text)
    assert len(p.images) >= 10 and all(p.alts), "every notebook card needs a figure with alt text"
    for ref in p.links + p.images:
        if re.match(r"^[a-z]+://", ref) or ref.startswith("#"):
            continue
        assert (dashboard.parent / ref).resolve().exists(), f"broken reference {ref!r}"
    assert "calibration target" in text and "held out" in text
    assert "Findings beyond the paper" in text


@pytest.mark.skipif(CHROMIUM is None and os.environ.get("HEXLIB_REQUIRE_BROWSER") != "1",
                    reason="Chromium not installed (Debian package chromium; CI installs it)")
def test_dashboard_renders_in_headless_chromium(dashboard, tmp_path):
    assert CHROMIUM, "HEXLIB_REQUIRE_BROWSER=1 but no chromium on PATH"
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'profile'}", "--allow-file-access-from-files"]
    dom = subprocess.run([CHROMIUM, *flags, "--dump-dom", dashboard.as_uri()], capture_output=True, text=True,
                         timeout=120)
    assert "results dashboard" in dom.stdout and "<table" in dom.stdout, dom.stderr[-1500:]
    shot = tmp_path / "dashboard.png"
    subprocess.run([CHROMIUM, *flags, "--window-size=1280,2400", f"--screenshot={shot}", dashboard.as_uri()],
                   capture_output=True, timeout=120)
    assert shot.exists() and shot.stat().st_size > 20_000
    keep = os.environ.get("HEXLIB_SCREENSHOT")
    if keep:
        shutil.copy(shot, keep)


def test_notebook_html_export_gives_every_figure_an_alt_text(tmp_path):
    nb = ROOT / "notebooks" / "03_calibration.ipynb"
    subprocess.run([sys.executable, "-m", "jupyter", "nbconvert", "--to", "html", "--output-dir", str(tmp_path), str(nb)],
                   check=True, capture_output=True)
    page = tmp_path / "03_calibration.html"
    subprocess.run([sys.executable, str(ROOT / "tools" / "html_alt_text.py"), str(page)], check=True, capture_output=True)
    p = _Refs()
    p.feed(page.read_text())
    assert len(p.images) >= 3
    assert all(a and a.startswith("Figure ") and "notebook 03" in a for a in p.alts), p.alts
