"""The landscape explorer: widgets when interactive, one static figure when headless."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

import hexlib  # noqa: E402
from hexlib.book import explorer  # noqa: E402
from hexlib.landscape import speed_landscape  # noqa: E402


@pytest.fixture(scope="module")
def case():
    r = hexlib.nominal_robot()
    return [r], speed_landscape([r], [100, 500, 900], [0.3, 0.7], transient_s=0.02, window_s=0.02), ["nominal"]


def test_headless_draws_one_static_figure(case, monkeypatch):
    monkeypatch.setenv("HEXLIB_HEADLESS", "1")
    plt.close("all")
    assert not explorer.interactive_available()
    assert explorer.landscape_explorer(*case, frequency_hz=500.0, duty_cycle=0.3) is None
    fig = plt.gcf()
    assert len(fig.axes) >= 2 and any("speed" in ax.get_title() and "mm/s" in ax.get_title() for ax in fig.axes)


def test_interactive_gives_three_widgets(case, monkeypatch):
    pytest.importorskip("ipywidgets")
    monkeypatch.delenv("HEXLIB_HEADLESS", raising=False)
    w = explorer.landscape_explorer(*case)
    names = {c.description for c in w.children[:-1]}
    assert names == {"robot", "f (Hz)", "D"}


def test_bad_robot_is_named(case):
    with pytest.raises(ValueError, match=r"robot=3: valid range is 0..0"):
        explorer.draw_explorer(*case, robot=3)
