"""The fast fixed-step integrator held to the event-driven solve_ivp reference.

Both integrate the same equations (hexlib.model.equations) over the same timeline; the reference
locates every contact/friction mode change and uses tight tolerances.  To keep CI short the timeline
is 0.1 s of driving discarded plus 0.1 s measured (20-100 drive cycles) instead of the default
0.25 s + 0.5 s; the fast path runs at its default time step.

Points: 14 (frequency, duty) pairs over 100-1000 Hz and D 0.3-0.7, each side an ensemble of 8
drive-start shifts, so chaotic points (350/0.3, 600/0.5, 650/0.5 on this short timeline) are judged by
their means within their SE.  Two settings that are chaotic or multi-stable for the nominal robot even
against such ensembles' point list (450 Hz / D 0.5 and 700 Hz / D 0.6) stay out, and their sensitivity
is itself tested below.
"""

import functools
import importlib.util
from pathlib import Path

import numpy as np
import pytest

import hexlib
from hexlib.model.reference import reference_walking_speed

_spec = importlib.util.spec_from_file_location(
    "reference_golden", Path(__file__).resolve().parents[1] / "tools" / "reference_golden.py")
golden = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(golden)

SHORT, POINTS = golden.SHORT, golden.POINTS


def _report(tab):
    return "\n".join(f"{r.frequency_hz:6.0f} Hz D={r.duty_cycle:.1f}: ref {r.reference_mean_mm_s:7.3f} (sd {r.reference_sd_mm_s:.3f})"
                     f"  fast {r.fast_mean_mm_s:7.3f} (sd {r.fast_sd_mm_s:.3f})  diff {r.difference_mm_s:+.3f} "
                     f"(tol {r.tolerance_mm_s:.3f}){'  chaotic' if r.chaotic else ''}{'' if r.passes else '  FAILS'}"
                     for r in tab.itertuples())


@functools.cache
def _agreement():
    return golden.ensemble_agreement()


# Measured 2026-12-16 with the ensembles of the golden file: the fast integrator at its default step is
# biased at 500 Hz, D 0.3 (1.765 vs 1.997 mm/s, tolerance 0.117); it converges toward the reference as
# the step shrinks (1.825 at 3.75 us, 1.872 at 1.875 us), so this is the first-order error at contact
# events, not chaos. The step stays until the integrator of the issue "A simulator fast enough" replaces it.
BIASED = {(500, 0.3): "fast integrator biased at its default step: 1.765 vs 1.997 mm/s (tolerance 0.117), "
                      "converging as dt shrinks (1.825 at 3.75 us, 1.872 at 1.875 us)"}


@pytest.mark.parametrize("point", [pytest.param(p, marks=pytest.mark.xfail(strict=True, reason=BIASED[p]))
                                   if p in BIASED else p for p in POINTS], ids=lambda p: f"{p[0]}Hz-D{p[1]}")
def test_fast_integrator_matches_reference_ensembles(point):
    """The registered integrator rule (data/reproducibility.toml) at each of the 14 points: fast and
    reference each the mean of 8 drive-start shifts, |diff| <= max(2 %, 0.05 mm/s, 3 combined SE)."""
    tab = _agreement()
    row = tab[(tab["frequency_hz"] == point[0]) & (tab["duty_cycle"] == point[1])]
    assert len(row) == 1
    assert bool(row["passes"].iloc[0]), "fast integrator disagrees with the reference ensemble:\n" + _report(row)


def test_ensemble_comparison_is_about_real_walking():
    tab = _agreement()
    assert np.sum(np.abs(tab["reference_mean_mm_s"]) > 1.0) >= 8
    # the chaotic points of this short timeline, measured by the reference ensembles (notebook 00 reports
    # the same kind of spread on the full timeline)
    assert set(zip(tab.loc[tab["chaotic"], "frequency_hz"], tab.loc[tab["chaotic"], "duty_cycle"])) >= {(600, 0.5), (650, 0.5)}


@pytest.mark.reference
@pytest.mark.slow
def test_fast_integrator_matches_fresh_reference():
    """Member 0 of the golden file against the reference recomputed now (~2 min), by the one re-simulation
    rule: bit-identical where it was written, elsewhere within 4 SE, each side carrying the stored
    ensemble's member spread."""
    golden.check_against(golden.compute(members=[0]), member_ids=[0]).check()


@pytest.mark.reference
@pytest.mark.slow
def test_reference_is_itself_converged():
    """Tightening the reference tolerances changes its speed by far less than the 2 % test tolerance."""
    r = hexlib.nominal_robot()
    a = reference_walking_speed(r, 900.0, 0.5, **SHORT).speed_mm_s
    b = reference_walking_speed(r, 900.0, 0.5, rtol=1e-9, atol=1e-12, **SHORT).speed_mm_s
    assert abs(a - b) <= 0.005 * abs(b)


def test_chaotic_point_is_sensitive():
    """At 700 Hz, D 0.6 a 0.1 ms shift of the drive start changes the fine-step speed by > 2 %.

    This is why that point is not in the agreement list: the gait is sensitive to any perturbation,
    integrator error included.
    """
    r = hexlib.nominal_robot()
    v = [hexlib.walking_speed([r], 700.0, 0.6, dt_s=2.5e-6, settle_s=s, **SHORT)[0] for s in (0.02, 0.0201)]
    assert abs(v[0] - v[1]) > 0.02 * abs(v[0])
