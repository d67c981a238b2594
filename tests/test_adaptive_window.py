"""The adaptive measurement window: an option, validated against the full window."""

import numpy as np
import pytest

import hexlib
from hexlib.model.sim import SimSettings


def test_default_is_the_full_window():
    assert SimSettings().window_mode == "full"


def test_adaptive_window_is_shorter_and_close_to_the_full_window():
    rng = np.random.default_rng(3)
    sw = hexlib.sample_swarm(8, rng)
    f, d = rng.uniform(50, 1000, 8), rng.uniform(0.1, 0.9, 8)
    full = hexlib.walking_speed(sw, f, d, return_details=True, transient_s=0.1, window_s=0.3)
    ad = hexlib.walking_speed(sw, f, d, return_details=True, transient_s=0.1, window_s=0.3,
                              window_mode="adaptive", min_window_s=0.05)
    assert np.all(ad.n_cycles <= full.n_cycles) and np.any(ad.n_cycles < full.n_cycles)
    assert np.all(ad.n_cycles >= np.minimum(np.ceil(0.05 * f - 1e-9), full.n_cycles))
    # a robot measured over its whole window gets exactly the full-window number
    same = ad.n_cycles == full.n_cycles
    np.testing.assert_array_equal(ad.speed_mm_s[same], full.speed_mm_s[same])
    assert np.median(np.abs(ad.speed_mm_s - full.speed_mm_s)) < 0.05


def test_zero_tolerance_never_stops_early_on_a_walking_robot():
    r = hexlib.nominal_robot()
    kw = dict(transient_s=0.05, window_s=0.1)
    full = hexlib.walking_speed([r], 800.0, 0.5, **kw)
    ad = hexlib.walking_speed([r], 800.0, 0.5, window_mode="adaptive", speed_se_mm_s=0.0, speed_se_rel=0.0, **kw)
    np.testing.assert_array_equal(ad, full)


@pytest.mark.parametrize("kw, msg", [
    (dict(window_mode="short"), "window_mode='short'"),
    (dict(min_window_s=1000.0), r"min_window_s=1000.0 is invalid: valid range is \[0.001, 100\]"),
    (dict(speed_se_mm_s=-1.0), "speed_se_mm_s=-1.0"),
    (dict(speed_se_rel="0.1"), "speed_se_rel='0.1'"),
])
def test_bad_adaptive_settings_are_named(kw, msg):
    with pytest.raises(ValueError, match=msg):
        SimSettings(**kw)


def test_window_comparison_table_and_its_zero_tolerance_limit():
    from hexlib.book.model_analysis import window_comparison

    r = hexlib.nominal_robot()
    exact = SimSettings(transient_s=0.05, window_s=0.1, window_mode="adaptive", speed_se_mm_s=0.0, speed_se_rel=0.0)
    import hexlib.landscape as L

    win, secs = window_comparison([r], [300.0, 800.0], [0.5], adaptive=exact)
    assert list(win.columns[-6:]) == ["full_mm_s", "adaptive_mm_s", "difference_mm_s", "relative_difference",
                                      "full_cycles", "adaptive_cycles"]
    full = L.speed_landscape([r], [300.0, 800.0], [0.5])["speed_mm_s"].to_numpy()
    np.testing.assert_array_equal(win["full_mm_s"].to_numpy(), full)  # the full column is the default window
    assert set(secs) == {"full_s", "adaptive_s"}
    with pytest.raises(ValueError, match="expected 'adaptive'"):
        window_comparison([r], [300.0], [0.5], adaptive=SimSettings())
