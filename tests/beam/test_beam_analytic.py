"""Analytic element beams: Gaussian widths, dipole limits and directivities, ground factor."""

from __future__ import annotations

import healpy as hp
import numpy as np
import pytest

from eorinfer.beam.analytic import (
    DipoleBeam,
    GaussianBeam,
    IsotropicBeam,
    dipole_pattern,
    ground_factor,
)
from eorinfer.errors import ConfigError
from eorinfer.geometry import hemisphere, wavelength_m


def _dir(theta_deg, az_deg=0.0):
    th, az = np.radians(theta_deg), np.radians(az_deg)
    return np.stack([np.sin(th) * np.cos(az), np.sin(th) * np.sin(az),
                     np.cos(th) * np.ones_like(az)], axis=-1).reshape(-1, 3)


def test_gaussian_width_and_chromaticity():
    beam = GaussianBeam(15.0, 75.0, width_index=1.0)
    p = beam.power([75.0, 150.0], _dir(np.array([0.0, 15.0, 7.5]), 30.0))
    np.testing.assert_allclose(p[0], [1.0, np.exp(-0.5), np.exp(-0.125)], rtol=1e-12)
    # theta_b(2 nu_ref) = theta_b / 2: at 7.5 deg the 150 MHz beam is down by exp(-1/2)
    assert p[1, 2] == pytest.approx(np.exp(-0.5), rel=1e-12)
    assert beam.power([75.0], _dir(np.array([95.0])))[0, 0] == 0.0
    with pytest.raises(ConfigError, match="theta_b_deg"):
        GaussianBeam(-1.0)


def test_isotropic_is_one_above_the_horizon():
    v = np.array(hp.pix2vec(8, np.arange(hp.nside2npix(8)))).T
    p = IsotropicBeam().power([50.0, 60.0], v)
    assert p.shape == (2, v.shape[0])
    assert np.all(p[:, v[:, 2] > 0] == 1.0) and np.all(p[:, v[:, 2] <= 0] == 0.0)


def _directivity(pattern_fn, nside=64):
    v = np.array(hp.pix2vec(nside, np.arange(hp.nside2npix(nside)))).T
    p = pattern_fn(v)
    return p.max() / p.mean()


def test_free_space_dipole_directivities():
    """Half-wave dipole: D = 1.641 (2.15 dBi); short dipole: D = 1.5 (Balanis)."""
    freq = np.array([75.0])
    lam = wavelength_m(freq)[0]
    half = _directivity(lambda v: dipole_pattern(freq, v[:, 0], lam / 2)[0])
    short = _directivity(lambda v: dipole_pattern(freq, v[:, 0], lam / 1000)[0])
    assert half == pytest.approx(1.6409, rel=2e-3)
    assert short == pytest.approx(1.5, rel=2e-3)


def test_dipole_limits_and_nulls():
    freq = np.array([60.0, 100.0])
    n = _dir(np.array([0.0, 30.0, 60.0, 89.0]), 0.0)  # E-plane (along the dipole)
    lam = wavelength_m(freq)
    half = DipoleBeam(None, height_m=0.0).power(freq, n)
    cospsi = n[:, 0]
    free = np.cos(np.pi / 2 * cospsi) ** 2 / (1 - cospsi**2)
    ground = 4 * np.sin(np.pi / 2 * n[:, 2]) ** 2  # h = lambda/4
    np.testing.assert_allclose(half, np.broadcast_to(free * ground, half.shape), rtol=1e-9)
    short = DipoleBeam(1e-3).power(freq, n)
    np.testing.assert_allclose(short, np.broadcast_to((1 - cospsi**2) * ground, short.shape),
                               rtol=1e-6)
    # the H-plane of a free dipole is omnidirectional: only the ground factor shapes it
    nh = _dir(np.array([0.0, 40.0, 80.0]), 90.0)
    h = DipoleBeam(1.5, height_m=1.2).power(freq, nh)
    np.testing.assert_allclose(h, ground_factor(freq, nh[:, 2], 1.2), rtol=1e-12)
    np.testing.assert_allclose(ground_factor(freq, np.array([1.0]), 1.0)[:, 0],
                               4 * np.sin(2 * np.pi * 1.0 / lam) ** 2, rtol=1e-12)


def test_ground_plane_height_makes_the_beam_chromatic():
    hemi = hemisphere(16)
    fixed = DipoleBeam(None, height_m=0.0).power([50.0, 100.0], hemi.n)
    np.testing.assert_allclose(fixed[0], fixed[1], rtol=1e-12)  # lambda/4 and lambda/2 scale
    raised = DipoleBeam(None, height_m=1.0).power([50.0, 100.0], hemi.n)
    assert np.max(np.abs(raised[0] / raised[0].max() - raised[1] / raised[1].max())) > 0.1
