"""Cantilever leg with a tip mass: composite section, frequency equation, modes and modal data.

A leg is smeared into a uniform Euler-Bernoulli beam (bending stiffness EI per bending plane, mass per
length m'), clamped at the chassis and carrying the foot as a point mass m_tip at x = L.  With
xi = x / L and the tip-mass ratio mu = m_tip / (m' L) the characteristic equation is

    1 + cos(lam) cosh(lam) + mu lam (cos(lam) sinh(lam) - sin(lam) cosh(lam)) = 0,

omega_n = lam_n^2 sqrt(EI / (m' L^4)), and the mode shape (zero tip moment) is

    phi(xi) = cosh(lam xi) - cos(lam xi) - s (sinh(lam xi) - sin(lam xi)),
    s = (cosh lam + cos lam) / (sinh lam + sin lam),

normalised here to phi(1) = 1 so that the modal coordinate is the foot deflection in metres.
Modal mass M = m' L int phi^2 + m_tip, stiffness K = omega^2 M, base participation
Gamma = m' L int phi + m_tip, piezo input B = phi'(x2) - phi'(x1) (1/m) for a uniform actuation moment
on [x1, x2].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import quad
from scipy.optimize import brentq


def characteristic(lam, mu):
    """Left side of the clamped / tip-mass frequency equation (zero at the eigenvalues)."""
    lam = np.asarray(lam, dtype=float)
    return (1.0 + np.cos(lam) * np.cosh(lam)
            + mu * lam * (np.cos(lam) * np.sinh(lam) - np.sin(lam) * np.cosh(lam)))


def eigenvalues(mu: float, n_modes: int = 2) -> np.ndarray:
    """First ``n_modes`` roots lam_n of the frequency equation for tip-mass ratio ``mu`` (>= 0).

    Roots are bracketed by scanning the equation divided by cosh(lam) (bounded, same zeros) on a fine
    grid and then polished with Brent's method, so no root is skipped.
    """
    if not np.isfinite(mu) or mu < 0:
        raise ValueError(f"mu={mu!r} is invalid: the tip-mass ratio must be in [0, inf)")
    if n_modes < 1:
        raise ValueError(f"n_modes={n_modes!r} must be >= 1")

    def g(x):
        return characteristic(x, mu) / np.cosh(x)

    roots = []
    grid = np.linspace(1e-6, np.pi * (n_modes + 1.5), 4000 * (n_modes + 1))
    vals = g(grid)
    for a, b, fa, fb in zip(grid[:-1], grid[1:], vals[:-1], vals[1:]):
        if fa == 0.0:
            roots.append(a)
        elif fa * fb < 0:
            roots.append(brentq(g, a, b, xtol=1e-14, rtol=1e-14, maxiter=200))
        if len(roots) == n_modes:
            break
    if len(roots) < n_modes:  # pragma: no cover - the grid spans n_modes + 1.5 half-waves
        raise RuntimeError(f"found only {len(roots)} roots for mu={mu}")
    return np.array(roots)


def _shape_coeff(lam: float) -> float:
    return (np.cosh(lam) + np.cos(lam)) / (np.sinh(lam) + np.sin(lam))


def mode_shape(lam: float, xi) -> np.ndarray:
    """Mode shape phi(xi), normalised to 1 at the tip (xi = 1)."""
    s = _shape_coeff(lam)
    xi = np.asarray(xi, dtype=float)

    def raw(z):
        return np.cosh(lam * z) - np.cos(lam * z) - s * (np.sinh(lam * z) - np.sin(lam * z))

    return raw(xi) / raw(1.0)


def mode_slope(lam: float, xi) -> np.ndarray:
    """d phi / d xi of the tip-normalised mode shape (divide by L for the slope per metre)."""
    s = _shape_coeff(lam)
    xi = np.asarray(xi, dtype=float)
    tip = np.cosh(lam) - np.cos(lam) - s * (np.sinh(lam) - np.sin(lam))
    return lam * (np.sinh(lam * xi) + np.sin(lam * xi) - s * (np.cosh(lam * xi) - np.cos(lam * xi))) / tip


@dataclass(frozen=True)
class CompositeSection:
    """Smeared section of PLA beam (width b, thickness h) with the strip bonded flat on top."""

    ei_vertical_n_m2: float
    ei_horizontal_n_m2: float
    mass_per_length_kg_m: float


def composite_section(leg, piezo) -> CompositeSection:
    """Transformed-section bending stiffness in the vertical and horizontal planes, and m'.

    Vertical bending: the strip sits on top of the PLA, so the neutral axis moves up (parallel-axis
    terms).  Horizontal bending: both layers are centred on the leg axis.
    """
    E1, b, h = leg.pla_youngs_modulus_pa, leg.width_m, leg.thickness_m
    E2, w, t = piezo.youngs_modulus_pa, piezo.width_m, piezo.thickness_m
    a1, a2 = b * h, w * t
    z1, z2 = 0.5 * h, h + 0.5 * t
    zn = (E1 * a1 * z1 + E2 * a2 * z2) / (E1 * a1 + E2 * a2)
    ei_v = E1 * (b * h**3 / 12 + a1 * (z1 - zn) ** 2) + E2 * (w * t**3 / 12 + a2 * (z2 - zn) ** 2)
    ei_h = E1 * h * b**3 / 12 + E2 * t * w**3 / 12
    m_per_l = leg.pla_density_kg_m3 * a1 + piezo.density_kg_m3 * a2
    return CompositeSection(ei_v, ei_h, m_per_l)


@dataclass(frozen=True)
class ModalData:
    """Modal data of one bending mode of one leg (tip-normalised: q = foot deflection in m)."""

    lam: float
    omega_rad_s: float
    modal_mass_kg: float
    modal_stiffness_n_m: float
    participation_kg: float
    piezo_input_per_m: float

    @property
    def frequency_hz(self) -> float:
        return self.omega_rad_s / (2 * np.pi)


def modal_data(ei: float, mass_per_length: float, length: float, tip_mass: float,
               bonded_from: float, bonded_to: float, mode: int = 1) -> ModalData:
    """Modal data of bending mode ``mode`` (1-based) of a uniform cantilever with a tip mass."""
    for name, v in (("ei", ei), ("mass_per_length", mass_per_length), ("length", length)):
        if not np.isfinite(v) or v <= 0:
            raise ValueError(f"{name}={v!r} is invalid: valid range is (0, inf)")
    if not np.isfinite(tip_mass) or tip_mass < 0:
        raise ValueError(f"tip_mass={tip_mass!r} is invalid: valid range is [0, inf)")
    if not 0 <= bonded_from < bonded_to <= length:
        raise ValueError(f"bonded span [{bonded_from}, {bonded_to}] must lie in [0, length={length}]")
    mu = tip_mass / (mass_per_length * length)
    lam = eigenvalues(mu, mode)[mode - 1]
    omega = lam**2 * np.sqrt(ei / (mass_per_length * length**4))
    beam_mass = mass_per_length * length
    int_phi2 = quad(lambda z: mode_shape(lam, z) ** 2, 0.0, 1.0, epsabs=1e-13, epsrel=1e-12)[0]
    int_phi = quad(lambda z: mode_shape(lam, z), 0.0, 1.0, epsabs=1e-13, epsrel=1e-12)[0]
    M = beam_mass * int_phi2 + tip_mass
    gamma = beam_mass * int_phi + tip_mass
    B = (mode_slope(lam, bonded_to / length) - mode_slope(lam, bonded_from / length)) / length
    return ModalData(float(lam), float(omega), float(M), float(omega**2 * M), float(gamma), float(B))


_GL_X, _GL_W = np.polynomial.legendre.leggauss(48)
_GL_X = 0.5 * (_GL_X + 1.0)  # nodes on [0, 1]
_GL_W = 0.5 * _GL_W


def first_mode_batch(ei, mass_per_length, length, tip_mass, bonded_to):
    """Vectorised first-mode modal data (omega, M, K, Gamma, B) for arrays of legs.

    The root is Newton-polished from the Rayleigh estimate lam^4 = 3 / (mu + 33/140) (exact within
    1 % for all mu >= 0); the integrals use 48-point Gauss-Legendre quadrature of the smooth mode
    shape, which is exact to round-off (tests compare with :func:`modal_data`).
    """
    ei = np.asarray(ei, float)
    shape = np.broadcast_shapes(ei.shape, np.shape(mass_per_length), np.shape(length), np.shape(tip_mass),
                                np.shape(bonded_to))
    ei = np.broadcast_to(ei, shape)
    mpl = np.broadcast_to(np.asarray(mass_per_length, float), shape)
    L = np.broadcast_to(np.asarray(length, float), shape)
    mt = np.broadcast_to(np.asarray(tip_mass, float), shape)
    x2 = np.broadcast_to(np.asarray(bonded_to, float), shape)
    for name, v, strict in (("ei", ei, True), ("mass_per_length", mpl, True), ("length", L, True),
                            ("tip_mass", mt, False)):
        bad = ~np.isfinite(v) | ((v <= 0) if strict else (v < 0))
        if np.any(bad):
            raise ValueError(f"{name} has invalid entries {v[bad][:5]}: valid range is "
                             f"{'(0' if strict else '[0'}, inf)")
    if np.any(~np.isfinite(x2)) or np.any(x2 <= 0) or np.any(x2 > L):
        raise ValueError("bonded_to must lie in (0, length]")
    mu = mt / (mpl * L)
    lam = (3.0 / (mu + 33.0 / 140.0)) ** 0.25
    for _ in range(8):
        c, ch, s, sh = np.cos(lam), np.cosh(lam), np.sin(lam), np.sinh(lam)
        f = 1 + c * ch + mu * lam * (c * sh - s * ch)
        df = -s * ch + c * sh + mu * (c * sh - s * ch) - 2.0 * mu * lam * s * sh
        lam = lam - f / df
    s_coef = (np.cosh(lam) + np.cos(lam)) / (np.sinh(lam) + np.sin(lam))
    z = lam[..., None] * _GL_X
    sc = s_coef[..., None]
    raw = np.cosh(z) - np.cos(z) - sc * (np.sinh(z) - np.sin(z))
    tip = np.cosh(lam) - np.cos(lam) - s_coef * (np.sinh(lam) - np.sin(lam))
    phi = raw / tip[..., None]
    i2 = (phi**2) @ _GL_W
    i1 = phi @ _GL_W
    omega = lam**2 * np.sqrt(ei / (mpl * L**4))
    M = mpl * L * i2 + mt
    gamma = mpl * L * i1 + mt
    xi = x2 / L
    slope = lam * (np.sinh(lam * xi) + np.sin(lam * xi) - s_coef * (np.cosh(lam * xi) - np.cos(lam * xi))) / tip
    B = slope / L  # phi'(0) = 0 at the clamped root
    return omega, M, omega**2 * M, gamma, B
