"""Cantilever-with-tip-mass leg model (hexlib.model.beam) against known values and the model spec.

Spec sections 1.2 (frequency equation, mode shape, modal data), 2.2 (nominal leg) and 4.1.
"""

import math

import numpy as np
import pytest
from scipy.integrate import quad

import hexlib
from hexlib.model import assemble, beam

# ---- roots of the frequency equation ---------------------------------------------------------------

@pytest.mark.parametrize("mu, expected", [
    (0.0, (1.87510407, 4.69409113)),   # classical clamped-free beam
    (1.0, (1.24791741, 4.03113944)),   # standard tip-mass tables
])
def test_eigenvalues_known_values(mu, expected):
    lam = beam.eigenvalues(mu, 2)
    assert lam.shape == (2,)
    np.testing.assert_allclose(lam, expected, rtol=0, atol=1e-6)
    # they really are zeros of the characteristic equation (scaled by cosh to make it O(1))
    assert np.all(np.abs(beam.characteristic(lam, mu) / np.cosh(lam)) < 1e-10)


@pytest.mark.parametrize("mu, expected", [
    (0.1, (1.7227, 4.3995)),
    (0.25, (1.5738, 4.2251)),
    (0.5, (1.4200, 4.1111)),
    (2.0, (1.0762, 3.9826)),
])
def test_eigenvalues_spec_table(mu, expected):
    lam = beam.eigenvalues(mu, 2)
    np.testing.assert_allclose(lam, expected, rtol=0, atol=0.6e-4)  # 4 decimals as printed in spec 1.2


def test_eigenvalues_decrease_with_tip_mass_and_no_root_skipped():
    mus = [0.0, 0.05, 0.25, 1.0, 4.0, 10.0]
    l1 = [beam.eigenvalues(m, 3)[0] for m in mus]
    assert np.all(np.diff(l1) < 0)
    for m in mus:
        lam = beam.eigenvalues(m, 3)
        assert np.all(np.diff(lam) > 2.0)  # consecutive roots of a cantilever are ~pi apart
        # the second root always lies between the first roots of the clamped-free (mu=0) and
        # clamped-pinned-like limits: 3.9266 (mu -> inf) and 4.6941 (mu = 0)
        assert 3.92 < lam[1] <= 4.69409114


# ---- mode shape -------------------------------------------------------------------------------------

@pytest.mark.parametrize("mu", [0.0, 0.25, 1.0, 3.0])
@pytest.mark.parametrize("n", [0, 1])
def test_mode_shape_boundary_conditions(mu, n):
    lam = beam.eigenvalues(mu, 2)[n]
    phi = lambda x: float(beam.mode_shape(lam, x))  # noqa: E731
    assert phi(1.0) == pytest.approx(1.0, abs=1e-12)       # tip-normalised
    assert abs(phi(0.0)) < 1e-12                            # clamped: w(0) = 0
    assert abs(float(beam.mode_slope(lam, 0.0))) < 1e-12    # clamped: w'(0) = 0
    # zero tip moment: phi''(1) ~ 0 (central difference; the analytic shape extends past xi = 1)
    h = 1e-4
    d2_tip = (phi(1 + h) - 2 * phi(1.0) + phi(1 - h)) / h**2
    d2_root = (phi(2 * h) - 2 * phi(h) + phi(0.0)) / h**2
    assert abs(d2_root) > 1.0
    assert abs(d2_tip) < 1e-5 * abs(d2_root)
    # tip shear balances the tip-mass inertia: phi'''(1) = -mu lam^4 phi(1)
    h = 1e-3
    d3_tip = (phi(1 + 2 * h) - 2 * phi(1 + h) + 2 * phi(1 - h) - phi(1 - 2 * h)) / (2 * h**3)
    assert d3_tip == pytest.approx(-mu * lam**4, rel=1e-4, abs=1e-4 * lam**4)


def test_mode_slope_matches_numerical_derivative():
    lam = beam.eigenvalues(0.25, 2)[0]
    xi = np.linspace(0.05, 0.95, 7)
    h = 1e-6
    num = (beam.mode_shape(lam, xi + h) - beam.mode_shape(lam, xi - h)) / (2 * h)
    np.testing.assert_allclose(beam.mode_slope(lam, xi), num, rtol=1e-7)


@pytest.mark.parametrize("mu", [0.0, 0.25, 1.0, 5.0])
def test_modes_orthogonal_with_tip_mass(mu):
    """int phi1 phi2 m' L dxi + m_tip phi1(1) phi2(1) = 0 (per unit beam mass m' L)."""
    l1, l2 = beam.eigenvalues(mu, 2)
    cross = quad(lambda z: beam.mode_shape(l1, z) * beam.mode_shape(l2, z), 0, 1, epsabs=1e-13)[0] + mu
    m1 = quad(lambda z: beam.mode_shape(l1, z) ** 2, 0, 1, epsabs=1e-13)[0] + mu
    m2 = quad(lambda z: beam.mode_shape(l2, z) ** 2, 0, 1, epsabs=1e-13)[0] + mu
    assert abs(cross) < 1e-8 * math.sqrt(m1 * m2)
    # without the tip-mass term the modes would NOT be orthogonal (unless mu = 0)
    if mu > 0:
        assert abs(cross - mu) > 1e-3 * math.sqrt(m1 * m2)


# ---- nominal leg --------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def nominal():
    r = hexlib.nominal_robot()
    sec = beam.composite_section(r.leg, r.piezo)
    args = (sec.mass_per_length_kg_m, r.leg.length_m, r.leg.foot_mass_kg, 0.0, r.leg.bonded_length_m)
    return r, sec, beam.modal_data(sec.ei_vertical_n_m2, *args), beam.modal_data(sec.ei_horizontal_n_m2, *args)


def test_nominal_composite_section(nominal):
    _, sec, _, _ = nominal
    assert sec.ei_vertical_n_m2 == pytest.approx(9.85e-3, rel=0.01)
    assert sec.ei_horizontal_n_m2 == pytest.approx(0.105, rel=0.01)
    assert sec.mass_per_length_kg_m == pytest.approx(0.0170, rel=0.01)


def test_nominal_modal_data(nominal):
    r, sec, v, h = nominal
    assert v.frequency_hz == pytest.approx(244.0, rel=0.01)
    assert h.frequency_hz == pytest.approx(799.0, rel=0.01)
    for md in (v, h):
        assert md.modal_mass_kg == pytest.approx(0.294e-3, rel=0.01)
        assert md.piezo_input_per_m == pytest.approx(40.1, rel=0.01)
        assert md.participation_kg == pytest.approx(0.378e-3, rel=0.01)
        assert md.modal_stiffness_n_m == pytest.approx(md.omega_rad_s**2 * md.modal_mass_kg, rel=1e-12)
    assert v.modal_stiffness_n_m == pytest.approx(694.0, rel=0.01)
    assert h.modal_stiffness_n_m == pytest.approx(7411.0, rel=0.01)
    mu = r.leg.foot_mass_kg / (sec.mass_per_length_kg_m * r.leg.length_m)
    assert mu == pytest.approx(0.25, rel=0.02)
    # leg mass 0.594 g (spec 2.2)
    assert sec.mass_per_length_kg_m * r.leg.length_m == pytest.approx(0.594e-3, rel=0.01)


def test_nominal_second_modes(nominal):
    r, sec, _, _ = nominal
    args = (sec.mass_per_length_kg_m, r.leg.length_m, r.leg.foot_mass_kg, 0.0, r.leg.bonded_length_m)
    v2 = beam.modal_data(sec.ei_vertical_n_m2, *args, mode=2)
    assert v2.frequency_hz == pytest.approx(1765.0, rel=0.01)
    assert v2.modal_mass_kg == pytest.approx(0.862e-3, rel=0.01)
    assert v2.piezo_input_per_m == pytest.approx(205.0, rel=0.01)
    assert v2.participation_kg == pytest.approx(-0.336e-3, rel=0.01)


def test_nominal_static_foot_deflection_per_volt(nominal):
    r, _, v, h = nominal
    mp = r.piezo.blocked_moment_per_volt
    assert mp == pytest.approx(4.8e-6, rel=0.01)
    beta = r.leg.beta_rad
    assert beta == pytest.approx(math.radians(15.0))
    defl_v = mp * v.piezo_input_per_m * math.cos(beta) / v.modal_stiffness_n_m
    assert defl_v == pytest.approx(0.278e-6 * math.cos(math.radians(15.0)), rel=0.01)
    defl_h = mp * h.piezo_input_per_m * math.sin(beta) / h.modal_stiffness_n_m
    assert defl_h == pytest.approx(0.026e-6 * math.sin(math.radians(15.0)), rel=0.02)
    # the model (assemble.leg_modes) uses the same numbers: gain / K per volt
    modes = assemble.leg_modes(r)
    np.testing.assert_allclose(modes.gain_v_n_per_v / modes.stiff_v_n_m, defl_v, rtol=1e-9)
    np.testing.assert_allclose(modes.gain_h_n_per_v / modes.stiff_h_n_m, defl_h, rtol=1e-9)
    np.testing.assert_allclose(modes.freq_v_hz, v.frequency_hz, rtol=1e-10)
    np.testing.assert_allclose(modes.freq_h_hz, h.frequency_hz, rtol=1e-10)
    # spec 4.1: 27.8 um x cos(beta) at 100 V
    assert 100.0 * defl_v == pytest.approx(27.8e-6 * math.cos(beta), rel=0.01)


# ---- vectorised first mode -------------------------------------------------------------------------

def test_first_mode_batch_equals_modal_data():
    ei, mpl, L, x2 = 9.85e-3, 0.017, 0.035, 0.028
    mus = np.array([0.0, 1e-3, 0.05, 0.25, 0.7, 1.0, 2.0, 3.5, 6.0, 10.0])
    tip = mus * mpl * L
    om, M, K, G, B = beam.first_mode_batch(ei, mpl, L, tip, x2)
    assert om.shape == mus.shape
    for k, t in enumerate(tip):
        md = beam.modal_data(ei, mpl, L, float(t), 0.0, x2)
        for got, ref in ((om[k], md.omega_rad_s), (M[k], md.modal_mass_kg), (K[k], md.modal_stiffness_n_m),
                         (G[k], md.participation_kg), (B[k], md.piezo_input_per_m)):
            assert got == pytest.approx(ref, rel=1e-10, abs=0.0), (mus[k], got, ref)


def test_first_mode_batch_broadcasts():
    ei = np.array([[5e-3], [1e-2]])
    tip = np.array([0.0, 1e-4, 3e-4])
    om, M, K, G, B = beam.first_mode_batch(ei, 0.017, 0.035, tip, 0.028)
    assert om.shape == (2, 3) and B.shape == (2, 3)
    np.testing.assert_allclose(om[1] / om[0], math.sqrt(2.0), rtol=1e-12)
    np.testing.assert_allclose(M[1], M[0], rtol=1e-14)


# ---- scaling laws ----------------------------------------------------------------------------------

def test_frequency_scaling_with_length_and_stiffness():
    ei, mpl, L = 9.85e-3, 0.017, 0.035
    mu = 0.25
    f = lambda e, length: beam.modal_data(e, mpl, length, mu * mpl * length, 0.0, 0.8 * length).frequency_hz  # noqa: E731
    f0 = f(ei, L)
    # at fixed tip-mass ratio: exactly L^-2 and sqrt(EI)
    assert f(ei, 2 * L) == pytest.approx(f0 / 4, rel=1e-10)
    assert f(ei, 0.5 * L) == pytest.approx(4 * f0, rel=1e-10)
    assert f(4 * ei, L) == pytest.approx(2 * f0, rel=1e-10)
    assert f(0.81 * ei, L) == pytest.approx(0.9 * f0, rel=1e-10)
    # with a fixed foot mass, roughly L^-2 (the spec's "f ~ L^-2"): within 10 % over +/-20 % length
    tip = mu * mpl * L
    g = lambda length: beam.modal_data(ei, mpl, length, tip, 0.0, 0.8 * length).frequency_hz  # noqa: E731
    for s in (0.8, 1.2):
        assert g(s * L) == pytest.approx(f0 * s**-2, rel=0.1)


@pytest.mark.parametrize("b, h, length, tip, fv_ref, fh_ref", [
    (3.2e-3, 1.5e-3, 25e-3, 0.10e-3, 671.0, 1537.0),
    (3.2e-3, 1.0e-3, 32e-3, 0.10e-3, 296.0, 1001.0),   # foot mass 0.1 g carried over from the line above
    (6.0e-3, 1.5e-3, 40e-3, 0.15e-3, 316.0, 759.0),
])
def test_spec_alternative_leg_designs(b, h, length, tip, fv_ref, fh_ref):
    """Spec 2.2 'other leg designs computed with the same recipe'."""
    r = hexlib.nominal_robot()
    leg = r.leg.__class__(**{**r.leg.__dict__, "width_m": b, "thickness_m": h, "length_m": length,
                             "foot_mass_kg": tip, "bonded_length_m": min(r.leg.bonded_length_m, 0.8 * length)})
    sec = beam.composite_section(leg, r.piezo)
    args = (sec.mass_per_length_kg_m, leg.length_m, leg.foot_mass_kg, 0.0, leg.bonded_length_m)
    assert beam.modal_data(sec.ei_vertical_n_m2, *args).frequency_hz == pytest.approx(fv_ref, rel=0.01)
    assert beam.modal_data(sec.ei_horizontal_n_m2, *args).frequency_hz == pytest.approx(fh_ref, rel=0.01)


# ---- input validation ------------------------------------------------------------------------------

@pytest.mark.parametrize("mu", [-0.1, float("nan"), float("inf")])
def test_eigenvalues_rejects_bad_mu(mu):
    with pytest.raises(ValueError, match="mu"):
        beam.eigenvalues(mu)


@pytest.mark.parametrize("kwargs, name", [
    (dict(ei=-1e-2), "ei"), (dict(ei=float("nan")), "ei"), (dict(ei=0.0), "ei"),
    (dict(mass_per_length=-0.017), "mass_per_length"), (dict(mass_per_length=float("nan")), "mass_per_length"),
    (dict(length=-0.035), "length"), (dict(length=float("nan")), "length"),
    (dict(tip_mass=-1e-4), "tip_mass"), (dict(tip_mass=float("nan")), "tip_mass"),
    (dict(bonded_to=0.05), "bonded"), (dict(bonded_from=-0.001), "bonded"),
])
def test_modal_data_rejects_bad_inputs(kwargs, name):
    args = dict(ei=9.85e-3, mass_per_length=0.017, length=0.035, tip_mass=1.5e-4, bonded_from=0.0,
                bonded_to=0.028)
    args.update(kwargs)
    with pytest.raises(ValueError, match=name):
        beam.modal_data(**args)


@pytest.mark.parametrize("kwargs", [dict(tip_mass=-1e-4), dict(ei=-1e-2), dict(ei=0.0),
                                    dict(tip_mass=float("nan"))])
def test_first_mode_batch_rejects_bad_inputs(kwargs):
    args = dict(ei=9.85e-3, mass_per_length=0.017, length=0.035, tip_mass=1.5e-4, bonded_to=0.028)
    args.update(kwargs)
    with pytest.raises(ValueError):
        beam.first_mode_batch(**args)


@pytest.mark.filterwarnings("ignore::RuntimeWarning")
@pytest.mark.parametrize("kwargs", [dict(ei=float("nan")), dict(mass_per_length=-0.017, tip_mass=0.0),
                                    dict(bonded_to=0.05)])
def test_first_mode_batch_rejects_nan_ei_and_bad_span(kwargs):
    args = dict(ei=9.85e-3, mass_per_length=0.017, length=0.035, tip_mass=1.5e-4, bonded_to=0.028)
    args.update(kwargs)
    with pytest.raises(ValueError):
        beam.first_mode_batch(**args)
