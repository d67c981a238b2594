"""hexlib.landscape: the one grid evaluation and its readings."""

import numpy as np
import pandas as pd
import pytest

import hexlib
from hexlib.landscape import FAST_MM_S, SLOW_MM_S, best_on_grid, best_per_robot, classify_speed, count_local_maxima, speed_landscape


def _grid_table(v, robot=0):
    d, f = np.meshgrid(np.arange(v.shape[0]) / 10 + 0.1, np.arange(v.shape[1]) * 50.0 + 50.0, indexing="ij")
    return pd.DataFrame({"robot": robot, "label": "r", "frequency_hz": f.ravel(), "duty_cycle": d.ravel(),
                         "speed_mm_s": v.ravel()})


def _maxima_by_loops(v, prominence):
    """The definition, written out: strict 8-neighbourhood maximum that clears its lowest neighbour."""
    pad = np.pad(v, 1, constant_values=-np.inf)
    count = 0
    for i in range(1, pad.shape[0] - 1):
        for j in range(1, pad.shape[1] - 1):
            nb = np.delete(pad[i - 1:i + 2, j - 1:j + 2].ravel(), 4)
            if np.all(pad[i, j] > nb) and pad[i, j] - nb[np.isfinite(nb)].min() >= prominence:
                count += 1
    return count


@pytest.mark.parametrize("seed", range(20))
def test_local_maxima_filter_matches_the_definition(seed):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(rng.integers(2, 9), rng.integers(2, 12)))
    if seed % 3 == 0:
        v = np.round(v, 1)  # ties: a plateau is not a strict maximum
    for prom in (0.0, 0.2, 1.0):
        assert count_local_maxima(_grid_table(v), 0, prom) == _maxima_by_loops(v, prom)


def test_best_per_robot_takes_the_first_of_ties_and_sorts_by_robot():
    t = pd.DataFrame({"robot": [1, 1, 0, 0], "speed_mm_s": [2.0, 2.0, 1.0, 3.0], "frequency_hz": [1, 2, 3, 4]})
    b = best_per_robot(t)
    assert b["robot"].tolist() == [0, 1] and b["frequency_hz"].tolist() == [4, 1]
    with pytest.raises(ValueError, match="no column 'x'"):
        best_per_robot(t, column="x")
    with pytest.raises(ValueError, match="DataFrame"):
        best_per_robot(t.to_numpy())


def test_speed_landscape_is_one_row_per_trial_and_agrees_with_walking_speed():
    r = hexlib.nominal_robot()
    kw = dict(transient_s=0.02, window_s=0.02)
    land = speed_landscape([r, r], [200.0, 600.0], [0.3, 0.7], details=("contact_fraction", "dt_s"), chunk=3, **kw)
    assert len(land) == 8 and land["robot"].tolist() == [0, 0, 0, 0, 1, 1, 1, 1]
    direct = hexlib.walking_speed([r] * 8, land["frequency_hz"].to_numpy(), land["duty_cycle"].to_numpy(), **kw)
    np.testing.assert_array_equal(land["speed_mm_s"].to_numpy(), direct)  # chunking changes no number
    assert set(land.columns) >= {"contact_fraction", "dt_s"}
    best = best_on_grid(land)
    assert list(best.columns) == ["robot", "label", "best_frequency_hz", "best_duty_cycle", "best_speed_mm_s"]


@pytest.mark.parametrize("kwargs, match", [
    (dict(frequency_hz=None), "frequency_hz=None is not a number"),
    (dict(frequency_hz=[]), "non-empty"),
    (dict(frequency_hz=[2.0]), "frequency_hz"),
    (dict(duty_cycle=[1.0]), "duty_cycle"),
    (dict(details=("speed",)), "valid columns"),
])
def test_speed_landscape_names_bad_input(kwargs, match):
    args = dict(frequency_hz=[500.0], duty_cycle=[0.5]) | kwargs
    with pytest.raises(ValueError, match=match):
        speed_landscape([hexlib.nominal_robot()], **args)


def test_speed_classes_are_the_papers():
    from hexlib import paper

    assert (SLOW_MM_S, FAST_MM_S) == (paper.value("speed_classes.slow_mm_s"), paper.value("speed_classes.fast_mm_s"))
    assert classify_speed([1.0, 3.0, 6.0]).tolist() == ["slow", "medium", "fast"]
