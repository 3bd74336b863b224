"""Drift scan: ring reduction and per-ring FFT against the brute-force LST loop (Eq. T_sta)."""

from __future__ import annotations

import healpy as hp
import numpy as np
import pytest

from eorinfer.beam.analytic import DipoleBeam, GaussianBeam, IsotropicBeam
from eorinfer.config import load_config
from eorinfer.drift import (
    brute_force_average,
    brute_force_spectrum,
    drift_average,
    drift_lst,
    lst_bin_centres,
    rings,
)
from eorinfer.errors import ConfigError
from eorinfer.sky import SkyModel, make_sky

FREQS = np.array([50.0, 75.0, 110.0])




def _haslam(path, **kw):
    over = [f"sky.map={path}"] + [f"sky.{k}={v}" for k, v in kw.items()]
    return make_sky(load_config(None, over).sky)


def test_brute_force_geometry_matches_equatorial_to_topocentric(rng):
    from eorinfer.drift.brute import _rot_z, topocentric_matrix
    from eorinfer.geometry import equatorial_to_topocentric

    dec = rng.uniform(-np.pi / 2, np.pi / 2, 50)
    ra = rng.uniform(0, 2 * np.pi, 50)
    lat, lst = np.radians(-33.0), 1.7
    vec = np.array([np.cos(dec) * np.cos(ra), np.cos(dec) * np.sin(ra), np.sin(dec)])
    a = (topocentric_matrix(lat) @ _rot_z(-lst) @ vec).T
    np.testing.assert_allclose(a, equatorial_to_topocentric(dec, lst - ra, lat), atol=1e-12)
    # the north celestial pole stands at elevation = latitude, due north
    pole = equatorial_to_topocentric(np.pi / 2, 0.0, np.radians(45.0))
    np.testing.assert_allclose(pole, [0.0, np.cos(np.radians(45)), np.sin(np.radians(45))],
                               atol=1e-12)


def test_rings_partition_the_sphere():
    grid = rings(16)
    assert grid.count.sum() == hp.nside2npix(16)
    assert np.all(np.diff(grid.start) == grid.count[:-1])
    theta, phi = hp.pix2ang(16, grid.start)
    np.testing.assert_allclose(np.pi / 2 - theta, grid.dec_rad, atol=1e-12)
    np.testing.assert_allclose(phi, grid.ra0_rad, atol=1e-12)


def test_ring_reduction_equals_brute_force_360_lsts(haslam_path):
    """The issue's check: chromatic Gaussian, Haslam nside 64, 45 N, 1e-6 relative."""
    sky = _haslam(haslam_path)
    beam = GaussianBeam(15.0, 75.0, width_index=1.0)
    ring = drift_average(beam, sky, FREQS, 45.0)
    brute = brute_force_average(beam, sky, FREQS, 45.0, n_lst=360)
    np.testing.assert_allclose(ring, brute, rtol=1e-6)
    # finer hour-angle sampling changes nothing that matters (the horizon cut of this wide
    # beam, exp(-8) of the peak at 50 MHz, limits the agreement to ~1e-8)
    np.testing.assert_allclose(drift_average(beam, sky, FREQS, 45.0, ra_oversample=3), ring,
                               rtol=1e-7)


def test_24h_average_does_not_depend_on_the_starting_lst(haslam_path):
    sky = _haslam(haslam_path, nside=16)
    beam = GaussianBeam(12.0, 75.0, width_index=0.5)
    ring = drift_average(beam, sky, FREQS, 45.0)
    for lst0 in (0.0, 7.123, 19.9):
        brute = brute_force_average(beam, sky, FREQS, 45.0, n_lst=360, lst0_hours=lst0)
        np.testing.assert_allclose(brute, ring, rtol=1e-6)
        _, t_lst = drift_lst(beam, sky, FREQS, 45.0, 96, lst0_hours=lst0)
        np.testing.assert_allclose(t_lst.mean(axis=0), ring, rtol=1e-6)


def test_fft_lst_spectra_equal_brute_force_at_every_bin(haslam_path):
    sky = _haslam(haslam_path)
    beam = GaussianBeam(15.0, 75.0, width_index=1.0)
    lst, t_lst = drift_lst(beam, sky, FREQS, 45.0, 24)
    np.testing.assert_allclose(lst, lst_bin_centres(24))
    brute = brute_force_spectrum(beam, sky, FREQS, 45.0, lst)
    np.testing.assert_allclose(t_lst, brute, rtol=1e-10)
    assert np.ptp(t_lst[:, 0]) / t_lst[:, 0].mean() > 0.3  # the Galaxy transits: real LST signal


def test_fft_exact_for_awkward_bins_and_a_beam_cut_at_the_horizon(haslam_path):
    """Odd bin count (lcm with ring lengths), shifted grid, southern site, dipole over ground."""
    sky = _haslam(haslam_path, nside=16)
    beam = DipoleBeam(None, height_m=1.0)
    lst, t_lst = drift_lst(beam, sky, FREQS, -30.0, 7, lst0_hours=1.234)
    np.testing.assert_allclose(t_lst, brute_force_spectrum(beam, sky, FREQS, -30.0, lst),
                               rtol=1e-10)


def test_bin_averaged_lst_spectra(haslam_path):
    sky = _haslam(haslam_path, nside=16)
    beam = GaussianBeam(15.0, 75.0, width_index=1.0)
    lst, t_avg = drift_lst(beam, sky, FREQS, 45.0, 5, samples_per_bin=3, lst0_hours=0.5)
    np.testing.assert_allclose(lst, lst_bin_centres(5, 0.5))
    inst = brute_force_spectrum(beam, sky, FREQS, 45.0, lst_bin_centres(15, 0.5))
    np.testing.assert_allclose(t_avg, inst.reshape(5, 3, -1).mean(axis=1), rtol=1e-10)
    # each bin's mean of 3 instants lies strictly inside 24/5 h around the centre
    assert np.all(np.abs(lst_bin_centres(15, 0.5).reshape(5, 3) - lst[:, None]) < 2.4)


def test_lst_bins_average_to_the_24h_average(haslam_path):
    sky = _haslam(haslam_path, nside=16)
    beam = GaussianBeam(12.0, 75.0, width_index=0.5)  # negligible at the horizon
    _, t_lst = drift_lst(beam, sky, FREQS, 45.0, 128)
    np.testing.assert_allclose(t_lst.mean(axis=0), drift_average(beam, sky, FREQS, 45.0),
                               rtol=1e-6)


def _power_law_sky(nside, alpha, rng):
    t408 = 20.0 + 300.0 * rng.random(hp.nside2npix(nside))
    return SkyModel(t_ref_k=t408, index=alpha, ref_freq_mhz=408.0, offset_k=0.0, nside=nside,
                    label="power law")


@pytest.mark.parametrize("beam", [GaussianBeam(15.0, 75.0, 0.0), IsotropicBeam()],
                         ids=["gaussian", "isotropic"])
def test_achromatic_beam_on_power_law_sky_returns_the_power_law(beam, rng):
    sky = _power_law_sky(16, -2.55, rng)
    freq = np.linspace(50.0, 110.0, 13)
    t = drift_average(beam, sky, freq, 45.0)
    np.testing.assert_allclose(t, t[0] * (freq / freq[0]) ** -2.55, rtol=1e-12)
    _, t_lst = drift_lst(beam, sky, freq, 45.0, 5)
    np.testing.assert_allclose(t_lst, t_lst[:, :1] * (freq / freq[0]) ** -2.55, rtol=1e-12)


def test_uniform_sky_gives_its_temperature_for_any_beam():
    sky = SkyModel(t_ref_k=np.full(hp.nside2npix(8), 123.0), index=0.0, ref_freq_mhz=408.0,
                   offset_k=0.0, nside=8, label="uniform")
    for beam in (GaussianBeam(10.0, 75.0, 1.0), DipoleBeam(1.0, 0.5)):
        np.testing.assert_allclose(drift_average(beam, sky, FREQS, 10.0), 123.0, rtol=1e-12)


def test_isotropic_beam_at_the_equator_sees_the_whole_sky_mean(rng):
    """At latitude 0 every declination spends half the day above the horizon."""
    sky = _power_law_sky(16, -2.5, rng)
    t = drift_average(IsotropicBeam(), sky, [100.0], 0.0, ra_oversample=4)
    grid = rings(16)
    # day-averaged visibility of a ring at dec: fraction of hour angles with n_z > 0 (1/2)
    expected = sky.temperature([100.0])[0].mean()
    assert t[0] == pytest.approx(expected, rel=2e-3)
    assert grid.visible(0.0)[[0, -1]].all()


def test_the_sky_does_not_move_at_the_pole(haslam_path):
    sky = _haslam(haslam_path, nside=16)
    _, t_lst = drift_lst(GaussianBeam(15.0, 75.0, 1.0), sky, FREQS, 90.0, 6)
    np.testing.assert_allclose(t_lst, np.broadcast_to(t_lst[0], t_lst.shape), rtol=1e-10)


def test_bad_inputs_name_the_problem(rng):
    sky = _power_law_sky(8, -2.5, rng)
    beam = IsotropicBeam()
    with pytest.raises(ConfigError, match="latitude_deg"):
        drift_average(beam, sky, FREQS, 95.0)
    with pytest.raises(ConfigError, match="freqs"):
        drift_average(beam, sky, [-5.0, 50.0], 45.0)
    with pytest.raises(ConfigError, match="lst_bins"):
        drift_lst(beam, sky, FREQS, 45.0, 0)


def test_rotating_the_sky_by_90_deg_in_ra_delays_the_spectra_by_6_hours(haslam_path):
    """Every ring's length is a multiple of 4, so a quarter turn is an exact pixel shift."""
    sky = _haslam(haslam_path, nside=16)
    grid = rings(16)
    t_rot = sky.t_ref_k.copy()
    for start, n in zip(grid.start, grid.count):
        t_rot[start:start + n] = np.roll(sky.t_ref_k[start:start + n], n // 4)
    rotated = SkyModel(t_ref_k=t_rot, index=sky.index, ref_freq_mhz=sky.ref_freq_mhz,
                       offset_k=sky.offset_k, nside=16, label="rotated")
    beam = DipoleBeam(None, height_m=1.0)
    np.testing.assert_allclose(drift_average(beam, rotated, FREQS, 45.0),
                               drift_average(beam, sky, FREQS, 45.0), rtol=1e-12)
    _, t0 = drift_lst(beam, sky, FREQS, 45.0, 8)
    _, t1 = drift_lst(beam, rotated, FREQS, 45.0, 8)
    np.testing.assert_allclose(t1, np.roll(t0, 2, axis=0), rtol=1e-10)  # 2 bins = 6 h later


def test_uniform_index_ring_sums_equal_the_summed_cube(haslam_path, rng):
    """The fast path (one ring sum scaled per channel) against summing the (F, N_pix) cube."""
    from eorinfer.drift.average import sky_ring_sums
    from eorinfer.drift.rings import ring_sums

    freq = np.linspace(40.0, 200.0, 33)
    for cmb in ("subtract", "include"):
        sky = _haslam(haslam_path, nside=32, cmb_handling=cmb)
        grid = rings(sky.nside)
        fast = sky_ring_sums(sky, grid, freq)
        np.testing.assert_allclose(fast, ring_sums(sky.temperature(freq), grid), rtol=1e-13)
    # a per-pixel index takes the cube path and still equals the direct sum
    sky = _haslam(haslam_path, nside=16)
    index = -2.5 - 0.2 * rng.random(sky.npix)
    varied = SkyModel(sky.t_ref_k, index, sky.ref_freq_mhz, sky.offset_k, sky.nside, "varied")
    np.testing.assert_allclose(sky_ring_sums(varied, rings(16), freq),
                               ring_sums(varied.temperature(freq), rings(16)), rtol=1e-13)


def test_horizon_culling_changes_nothing(haslam_path):
    """Only above-horizon hour angles are evaluated: Bbar equals the all-samples mean."""
    from eorinfer.drift.average import ring_mean_beam
    from eorinfer.geometry import equatorial_to_topocentric

    grid = rings(16)
    beam = DipoleBeam()
    freq = np.array([50.0, 110.0])
    lat = np.radians(-30.0)
    fast = ring_mean_beam(beam, grid, freq, lat)
    m = grid.count * np.ceil(4 * 16 / grid.count).astype(int)
    ref = np.zeros_like(fast)
    for r in range(grid.n_rings):
        ha = 2 * np.pi * np.arange(m[r]) / m[r]
        n = equatorial_to_topocentric(np.full(m[r], grid.dec_rad[r]), ha, lat)
        ref[:, r] = beam.power(freq, n).mean(axis=1)
    np.testing.assert_allclose(fast, ref, rtol=1e-13, atol=0)
