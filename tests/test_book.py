"""The book (tools/make_book.py, Jupyter Book 1): built from the committed notebooks, its landing page
opens with the answer and a figure in a real headless browser, and every internal link resolves."""

import html
import os
import re
import shutil
import subprocess
import sys
from html.parser import HTMLParser
from pathlib import Path
from urllib.parse import unquote, urlparse

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")


class _Refs(HTMLParser):
    def __init__(self):
        super().__init__()
        self.refs = []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        for key in ("href", "src"):
            if tag in ("a", "img", "link", "script") and a.get(key):
                self.refs.append(a[key])


@pytest.fixture(scope="module")
def book(tmp_path_factory):
    out = tmp_path_factory.mktemp("book")
    subprocess.run([sys.executable, str(ROOT / "tools" / "make_book.py"), "--notebooks", str(ROOT / "notebooks"),
                    "--out", str(out)], check=True, cwd=ROOT, capture_output=True)
    return out / "_build" / "html"


def test_every_internal_link_resolves(book):
    # the pages (the theme's own template fragments under _static/ are not pages)
    pages = sorted(p for p in book.rglob("*.html") if "_static" not in p.relative_to(book).parts)
    notebooks = sorted((ROOT / "notebooks").glob("[0-9][0-9]_*.ipynb"))
    assert len(pages) >= len(notebooks) + 1
    for nb in notebooks:
        assert (book / "notebooks" / f"{nb.stem}.html").exists(), f"no page for {nb.name}"
    broken = []
    for page in pages:
        p = _Refs()
        p.feed(page.read_text(errors="replace"))
        for ref in p.refs:
            u = urlparse(ref)
            if u.scheme or ref.startswith(("#", "mailto:", "data:")):
                continue
            target = (page.parent / unquote(u.path)).resolve()
            if not target.exists():
                broken.append(f"{page.relative_to(book)} -> {ref}")
    assert not broken, "broken links:\n" + "\n".join(broken[:20])


def test_landing_page_states_the_answer_from_the_verdicts(book):
    from hexlib.book.claims import answer_from

    text = (book / "index.html").read_text()
    s = answer_from(ROOT / "data" / "results")
    for line in s["lines"]:
        assert html.escape(line.split(":")[0]) in text
    assert re.search(r"1[35]_fig10_(bands|powered)\.png", text) and "<details>" in text and 'class="badge"' in text
    # the central answer, then the figure that shows it, then the other claims
    central = text.index(html.escape(s["lines"][0].split(":")[0]))
    figure = re.search(r"1[35]_fig10_(bands|powered)\.png", text).start()
    rest = text.index(html.escape(s["lines"][s["n_central"]].split(":")[0]))
    assert central < figure < rest


@pytest.mark.skipif(CHROMIUM is None and os.environ.get("HEXLIB_REQUIRE_BROWSER") != "1",
                    reason="Chromium not installed (Debian package chromium; CI installs it)")
def test_first_screen_holds_the_answer_and_a_figure(book, tmp_path):
    """Rendered at 1280 x 900 in headless Chromium: the answer block and the Fig. 10 image start within
    the first screen (their top edges, measured by the page's own layout)."""
    assert CHROMIUM, "HEXLIB_REQUIRE_BROWSER=1 but no chromium on PATH"
    probe = tmp_path / "probe.html"
    index = (book / "index.html").read_text()
    script = """<script>window.addEventListener('load', () => {
      const a = document.querySelector('.answer'), f = document.querySelector('img[src*="_fig10_"]');
      document.title = 'TOPS ' + (a ? a.getBoundingClientRect().top : -1) + ' ' + (f ? f.getBoundingClientRect().top : -1)
        + ' ' + (f && f.complete ? f.naturalWidth : 0);
    });</script>"""
    probe.write_text(index.replace("</body>", script + "</body>"))
    shutil.copy(probe, book / "probe.html")
    flags = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
             "--disable-background-networking", "--disable-component-update", "--disable-sync",
             f"--user-data-dir={tmp_path / 'profile'}", "--allow-file-access-from-files", "--window-size=1280,900",
             "--virtual-time-budget=5000"]
    dom = subprocess.run([CHROMIUM, *flags, "--dump-dom", (book / "probe.html").as_uri()], capture_output=True,
                         text=True, timeout=120).stdout
    m = re.search(r"<title>TOPS (-?[\d.]+) (-?[\d.]+) (\d+)</title>", dom)
    assert m, "the probe did not run: " + dom[:300]
    answer_top, figure_top, width = float(m.group(1)), float(m.group(2)), int(m.group(3))
    assert 0 <= answer_top < 900 and 0 <= figure_top < 900, (answer_top, figure_top)
    assert width > 0, "the figure did not load"


def test_the_powered_verdict_answers_once_judged():
    """Notebook 15's central verdict replaces the 20-swarm answer once it exists; before, the answer
    says it is pending (tables made here, not the committed ones)."""
    from hexlib.book.claims import answer_summary

    claims = pd.read_csv(ROOT / "data" / "results" / "13_claims.csv")
    pending = pd.DataFrame({"claim": ["cpso_gain_fig10"] * 2, "size": [200, 50], "verdict": ["not judged"] * 2,
                            "ours": ["-"] * 2})
    assert "not judged yet" in answer_summary(claims, pending)["lines"][0]
    done = pending.assign(verdict=["contradicted", "equivalent"], ours=["CPSO - pso -0.150 [-0.21, -0.09]", "x"],
                          estimate=[-0.15, 0.02], ci_lo=[-0.21, -0.05], ci_hi=[-0.09, 0.09])
    line = answer_summary(claims, done)["lines"][0]
    assert line.startswith("Does CPSO beat PSO? It depends on the swarm size (amendment 2's powered test, notebook 15): "
                           "contradicted at 200 robots, CPSO - PSO -0.15 [-0.21, -0.09] mm/s (the CI rules out the "
                           "paper's +0.15 mm/s and any gain above -0.09)")
    assert "equivalent at 50 robots" in line and "not judged" not in line and "any gain above +0.09" in line
    up = done.assign(verdict="reproduced", ci_lo=[0.05, -0.01], ci_hi=[0.25, 0.3])
    line = answer_summary(claims, up)["lines"][0]
    assert line.startswith("Does CPSO beat PSO? Yes ")
    assert "rules out no gain and any gain below +0.05" in line and "holds both 0 and the paper's" in line
    no = done.assign(verdict="contradicted", n_units=pd.array([710, None], dtype="Int64"))
    assert "No, CPSO ends slower" in answer_summary(claims, no)["lines"][0]
    # the number of swarms comes from the table's n_units column, not from its text
    assert "[-0.21, -0.09] mm/s over 710 swarms (the CI" in answer_summary(claims, no)["lines"][0]
    assert "over" not in answer_summary(claims, no)["lines"][0].split("50 robots")[1]
    assert answer_summary(claims)["lines"][0] == answer_summary(claims, None)["lines"][0]
    # the instrument check follows the answer, once the central claim is judged
    check = pd.DataFrame([dict(n_robots=200, simulated_mm_s=-0.36, simulated_swarms=20, tabulated_mm_s=-0.2,
                               tabulated_swarms=710, difference_mm_s=-0.16, ci_lo=-0.61, ci_hi=0.29, agree=True)])
    assert answer_summary(claims, no, check)["n_central"] == 2
    assert answer_summary(claims, no, check)["lines"][1].startswith(
        "Do the simulator and the tabulated swarms agree? Yes at 200 robots")
    # before the central verdict the instrument table cannot exist (it needs the central parts): no line
    assert answer_summary(claims, pending)["n_central"] == 1
    assert not any(t.startswith("Do the simulator") for t in answer_summary(claims, pending)["lines"])
    assert "its registered central parts are missing" in answer_summary(claims, pending)["lines"][0]


def test_notebook02_readings_follow_the_numbers():
    """The prose of notebook 02 is generated: directions and verdict words come from the run's numbers."""
    import pandas as pd

    from hexlib.book.sensing_study import _arc, variability_lines

    assert _arc([0, 340, 320, 300, 20]) == "300-20 deg" and _arc([10, 30, 20]) == "10-30 deg"
    classes = ["slow", "medium", "fast"]
    vbc = pd.DataFrame([dict(quantity=q, speed_class=c, median=m) for q in ("variability_z_um", "rel_variability_z")
                        for c, m in zip(classes, (1.0, 2.0, 3.0))])

    def corr(rho_abs, rho_rel, p_abs, p_rel=None):
        p_rel = p_abs if p_rel is None else p_rel
        return pd.DataFrame([dict(trials=t, quantity=q, n=400, spearman_rho=r, p_value=p)
                             for t in ("all trials", "initial trial", "good trial")
                             for q, r, p in (("variability_z_um", rho_abs, p_abs), ("rel_variability_z", rho_rel, p_rel))])

    up = variability_lines(vbc, corr(0.5, 0.3, 1e-6), 100, 0.1, 0.4)
    assert "rises with speed" in up[0] and up[-1].startswith("This run contradicts")
    down = variability_lines(vbc, corr(-0.5, -0.3, 1e-6), 100, 0.9, 0.6)
    assert "falls with speed" in down[0] and down[-1].startswith("This run agrees")
    mixed = variability_lines(vbc, corr(0.5, -0.01, 1e-6, 0.6), 100, 0.5, 0.5)
    assert "against it in absolute and inconclusive in relative" in mixed[-1]


def test_notebook01_members_reading_follows_the_table():
    import pandas as pd

    from hexlib.book.landscape_study import members_lines

    summary = pd.DataFrame(dict(robot=["nominal", "r0", "r1", "nominal"], grid=["c", "c", "c", "fine"],
                                f_V_hz=[250.0, 245.0, 255.0, 250.0], f_H_hz=[800.0, 792.0, 816.0, 800.0],
                                best_frequency_hz=[200.0, 200.0, 350.0, 825.0], best_duty_cycle=[0.4, 0.4, 0.5, 0.6],
                                best_speed_mm_s=[16.0, 5.0, 7.0, 17.0], median_speed_mm_s=[2.0, 1.0, 0.5, 2.1],
                                local_maxima=[9, 8, 11, 19], frac_freq_steps_over_rel_change=[0.3, 0.2, 0.4, 0.2],
                                mean_share_at_others_optima=[0.5, 0.6, 0.9, float("nan")]))
    cross = pd.DataFrame([[16.0, 16.0, 2.0], [5.0, 5.0, 3.0], [6.0, 6.0, 7.0]])
    lines = members_lines(summary, cross, (250.0, 800.0))
    assert "span 150 Hz and 0.1 in duty cycle, from 200 to 350 Hz" in lines[0]
    assert "-2.0 % to +2.0 %" in lines[1]
    assert "the worst pair: nominal at r1's optimum keeps 2.00 of 16.00 mm/s (12 %)" in lines[2]
    assert "8-11" in lines[3] and "more than 50 %: 20-40 %" in lines[3]


def test_notebook07_simulated_readings_follow_the_numbers():
    import pandas as pd

    from hexlib.book.studies_report import simulated_reading_lines

    fid = pd.DataFrame(dict(simulated_mm_s=[1.0, 2.0, 3.0, 4.0], atlas_mm_s=[1.1, 1.9, 3.5, 4.0],
                            error_mm_s=[0.1, -0.1, 0.5, 0.0]))

    def cmp(sim_random, atlas_random):
        return pd.DataFrame(dict(objective=["simulator", "simulator", "atlas", "atlas"], label=["pso", "random"] * 2,
                                 seed=0, frac_oracle=[0.3, sim_random, 0.3, atlas_random]))

    wide = simulated_reading_lines(fid, cmp(0.6, 0.5), 20)
    assert "the atlas is above the simulation at 2 of the 4 points" in wide[0] and "worst 0.50" in wide[0]
    assert "(gap +0.30)" in wide[1] and "wider on the simulator" in wide[1]
    narrow = simulated_reading_lines(fid, cmp(0.4, 0.5), 20)
    assert "narrower on the simulator" in narrow[1] and "about 0.10 of the oracle" in narrow[1]
    flipped = simulated_reading_lines(fid, cmp(0.2, 0.5), 20)
    assert "trails PSO" in flipped[1] and "disagree on which of the two is ahead" in flipped[1]
    both_neg = simulated_reading_lines(fid, cmp(0.25, 0.1), 20)  # PSO ahead on both: a deficit of random search
    assert "narrower on the simulator: the atlas overstates it by about 0.15" in both_neg[1]
    two = pd.concat([cmp(0.6, 0.5), cmp(0.4, 0.5).assign(seed=1)], ignore_index=True)
    many = simulated_reading_lines(fid, two, 20)[1]
    assert "2 swarms, seeds 0, 1" in many and "0.500 of the oracle against 0.300" in many and "small sample" in many


def test_notebook00_readings_follow_the_numbers():
    import pandas as pd

    from hexlib.book.model_analysis import swarm_best_lines, window_lines

    best = pd.DataFrame(dict(speed_mm_s=[1.0, 3.0, 6.0, 7.0, 20.0], frequency_hz=[280.0, 280.0, 460.0, 820.0, 820.0],
                             duty_cycle=[0.5, 0.5, 0.3, 0.5, 0.5]))
    lines = swarm_best_lines(best, 2.0, 5.0, 3.55)
    assert "from 1.00 to 20.00 mm/s (mean 7.40, median 6.00 mm/s): 1 slow (< 2 mm/s, 20 %)" in lines[0]
    assert "1 medium (20 %) and 3 fast (> 5 mm/s, 60 %)" in lines[0]
    assert "the largest class: fast; the mean lies above the median" in lines[0]
    tie = swarm_best_lines(best.assign(speed_mm_s=[1.0, 1.5, 3.0, 4.0, 6.0]), 2.0, 5.0, 3.55)[0]
    assert "the largest class: slow and medium" in tie
    assert "2.1x" in lines[1] and "280 Hz for 2" in lines[2] and "D = 0.5 for 4" in lines[2]
    win = pd.DataFrame(dict(difference_mm_s=[0.01, -0.2, 0.03, 1.0], relative_difference=[0.001, -0.1, 0.05, 0.5],
                            full_cycles=[100, 100, 100, 100], adaptive_cycles=[30, 40, 50, 60]))
    w = window_lines(win, {"full_s": 6.0, "adaptive_s": 4.0}, 1, 2)
    assert "180 drive cycles instead of 400" in w[0] and "1.5x" in w[0]
    assert "50 % of the trials agree" in w[1] and "50 % miss it" in w[1] and "for 1 of the 2 robots" in w[1]
    assert "1.5x slower" in window_lines(win, {"full_s": 4.0, "adaptive_s": 6.0}, 1, 2)[0]


def test_amendment2_verdict_lines_and_notebook02_summary(tmp_path):
    import pandas as pd

    from hexlib.book.claims import amendment2_verdict_lines
    from hexlib.book.sensing_study import first_trial_lines, in_short_lines

    assert "run it for the verdicts" in amendment2_verdict_lines(tmp_path, ["feature_tracks_speed"])[0]
    pd.DataFrame([dict(claim="cpso_gain_fig10", size=200, verdict="inconclusive", ours="a"),
                  dict(claim="cpso_gain_fig10", size=50, verdict="not judged", ours="b"),
                  dict(claim="feature_tracks_speed", size=400, verdict="contradicted", ours="c")]).to_csv(
        tmp_path / "15_verdicts.csv", index=False)
    pd.DataFrame([dict(test="cpso_gain_fig10@200", claim="cpso_gain_fig10", n_units=710),
                  dict(test="cpso_gain_fig10@50", claim="cpso_gain_fig10", n_units=520),
                  dict(test="feature_tracks_speed", claim="feature_tracks_speed", n_units=400)]).to_csv(
        tmp_path / "15_family.csv", index=False)
    lines = amendment2_verdict_lines(tmp_path, ["cpso_gain_fig10", "feature_tracks_speed"])
    assert lines == ["Notebook 15 (amendment 2), cpso_gain_fig10 (200): inconclusive (a; 710 independent units).",
                     "Notebook 15 (amendment 2), cpso_gain_fig10 (50): not judged (b).",
                     "Notebook 15 (amendment 2), feature_tracks_speed (400): contradicted (c; 400 independent units)."]
    # each size its own units; a row of both sizes names both
    pd.DataFrame([dict(claim="cpso_gain_fig10", size=50, verdict="contradicted", ours="d"),
                  dict(claim="cpso_gain_fig10", size="200, 50", verdict="not reproduced", ours="e")]).to_csv(
        tmp_path / "15_verdicts.csv", index=False)
    assert amendment2_verdict_lines(tmp_path, ["cpso_gain_fig10"]) == [
        "Notebook 15 (amendment 2), cpso_gain_fig10 (50): contradicted (d; 520 independent units).",
        "Notebook 15 (amendment 2), cpso_gain_fig10 (200, 50): not reproduced (e; 710 and 520 independent units)."]
    corr = pd.DataFrame([dict(trials="all trials", quantity=q, n=10, spearman_rho=r, p_value=p)
                         for q, r, p in (("variability_z_um", -0.5, 1e-4), ("rel_variability_z", -0.3, 1e-3))])
    counts = pd.DataFrame({"slow": [6, 2], "medium": [3, 3], "fast": [1, 5], "mean speed (mm/s)": [1.5, 4.0],
                           "median speed (mm/s)": [1.0, 3.5]}, index=["initial", "good"])
    scan = pd.DataFrame([dict(measure="vx", leg_name="R1", phase_deg=110.0, spearman_rho=-0.4)])
    short = in_short_lines(counts, corr, "f", -0.3, 0.01, -0.2, scan)
    assert "both fall with speed, as the paper's remark says" in short[1] and "60.0 % of the robots are slow" in short[0]
    first = first_trial_lines(None, counts, [1, 2, 3], [1, 2, 3.5], [280.0, 280.0, 900.0], 2.0, 5.0, 3.55, n_settings=4)
    assert "most of the swarm is slow: 6 of the 10 robots" in first[0] and "best-of-4-settings mean is above it" in first[2]


def test_the_answer_takes_amendment2_verdicts_where_it_has_them():
    """A claim amendment 2 judged again counts by its powered verdict (tagged); its new claims get a line."""
    from hexlib.book.claims import answer_summary

    claims = pd.read_csv(ROOT / "data" / "results" / "13_claims.csv")
    conf = claims[claims["role"] == "confirmatory"].drop_duplicates("claim").set_index("claim")["claim_verdict"]
    assert conf["more_robots_fewer_iterations"] != "reproduced"  # the override below changes something
    powered = pd.DataFrame({"claim": ["more_robots_fewer_iterations", "pso_faster_than_sa", "cpso_no_extra_time",
                                      "diversity_hurts_pso"],
                            "size": ["10-200", 50, 200, 50],
                            "verdict": ["reproduced", "reproduced", "not shown", "not judged"], "ours": ["-"] * 4})
    s = answer_summary(claims, powered)
    n_rep = int((conf == "reproduced").sum()) + 1
    assert s["lines"][1].startswith(f"Reproduced ({n_rep} of {len(conf)} confirmatory claims; 1 judged with power "
                                    "in notebook 15)")
    assert "more robots need fewer iterations (amendment 2)" in s["lines"][1]
    assert s["counts"]["reproduced"] == n_rep and sum(s["counts"].values()) == len(conf)
    assert s["lines"][3] == ("Amendment 2's new claims (2, notebook 15): Reproduced (1): PSO converges much faster "
                             "than SA. Not shown (1): CPSO converges as fast as PSO.")
    # a row not judged changes nothing: diversity keeps notebook 13's verdict, untagged
    assert "(amendment 2)" not in s["titles"]["diversity_hurts_pso"]


def test_answer_html_before_any_verdict_says_how_to_get_them(tmp_path):
    """An empty results directory (notebook 13 not run): the answer block names the command, the rest is empty,
    and a part that does not exist is refused."""
    from hexlib.book.claims import NO_VERDICTS_HTML, answer_from, answer_html

    assert answer_from(tmp_path) is None
    assert answer_html(None) == answer_html(None, "central") == NO_VERDICTS_HTML and "make reproduce" in NO_VERDICTS_HTML
    assert answer_html(None, "rest") == ""
    with pytest.raises(ValueError, match="part='first'"):
        answer_html(None, "first")
