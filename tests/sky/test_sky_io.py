"""Sky maps: reading HEALPix FITS (orderings, frames, bad pixels), rotation, power-law scaling."""

from __future__ import annotations

import healpy as hp
import numpy as np
import pytest
from astropy.io import fits

from eorinfer.config import load_config
from eorinfer.errors import ConfigError, InputError
from eorinfer.sky import make_sky, read_healpix_map
from eorinfer.sky.analytic import LABEL, analytic_sky_408
from eorinfer.sky.rotate import to_equatorial

# North Galactic Pole in equatorial (ICRS/J2000) coordinates, deg.
NGP_RA, NGP_DEC = 192.85948, 27.12825


def _sky(**kw):
    return make_sky(load_config(None, [f"sky.{k}={v}" for k, v in kw.items()]).sky)


def test_haslam_reads_as_documented(haslam_path):
    m = read_healpix_map(haslam_path)
    assert m.nside == 64 and m.values.shape == (1, 49152)
    assert m.frame == "galactic"
    # README: median high-latitude brightness about 20 K at the survey zero level
    theta, _ = hp.pix2ang(64, np.arange(49152))
    high = np.abs(90 - np.degrees(theta)) > 60
    assert 15 < np.median(m.values[0, high]) < 25
    # Galactic-centre maximum
    assert hp.ang2pix(64, np.pi / 2, 0.0) in np.argsort(m.values[0])[-200:]


def test_nested_file_equals_ring_file(haslam_path, tmp_path):
    ring = read_healpix_map(haslam_path).values[0]
    path = tmp_path / "nested.fits"
    hp.write_map(str(path), hp.reorder(ring, r2n=True), nest=True, coord="G", dtype=np.float64)
    assert np.array_equal(read_healpix_map(path).values[0], ring)
    # the setting overrides a header: reading NESTED pixels as RING scrambles them
    assert not np.array_equal(read_healpix_map(path, ordering="RING").values[0], ring)


def test_header_without_ordering_needs_the_setting(tmp_path):
    m = np.arange(hp.nside2npix(2), dtype=float) + 10
    path = tmp_path / "noorder.fits"
    hp.write_map(str(path), m, dtype=np.float64)
    with fits.open(path, mode="update") as hdul:
        del hdul[1].header["ORDERING"]
    with pytest.raises(InputError, match="ORDERING"):
        read_healpix_map(path)
    assert np.array_equal(read_healpix_map(path, ordering="RING").values[0], m)


def test_not_healpix_and_missing_files(tmp_path):
    image = tmp_path / "image.fits"
    fits.PrimaryHDU(np.zeros((8, 8))).writeto(image)
    with pytest.raises(InputError, match="not a HEALPix map"):
        read_healpix_map(image)
    table = tmp_path / "table.fits"
    fits.BinTableHDU.from_columns([fits.Column(name="X", format="E", array=np.ones(100))]
                                  ).writeto(table)
    with pytest.raises(InputError, match="not a HEALPix map"):
        read_healpix_map(table)
    with pytest.raises(InputError, match="does not exist"):
        read_healpix_map(tmp_path / "nope.fits")
    text = tmp_path / "text.fits"
    text.write_text("not fits at all")
    with pytest.raises(InputError):
        read_healpix_map(text)


def test_unseen_pixels_error_or_fill(tmp_path):
    nside = 8
    m = np.full(hp.nside2npix(nside), 30.0)
    m[100] = hp.UNSEEN
    m[200] = np.nan
    m[201] = 50.0
    path = tmp_path / "holes.fits"
    hp.write_map(str(path), m, dtype=np.float64, coord="G")
    with pytest.raises(InputError, match="2 UNSEEN/NaN"):
        read_healpix_map(path)
    filled = read_healpix_map(path, fill="mean").values[0]
    good = np.ones(m.size, bool)
    good[[100, 200]] = False
    assert filled[100] == pytest.approx(np.mean(m[good]))
    near = read_healpix_map(path, fill="neighbours").values[0]
    assert near[100] == pytest.approx(30.0)
    neigh = hp.get_all_neighbours(nside, 200)
    assert near[200] == pytest.approx(np.mean(m[neigh[neigh >= 0]]))
    with pytest.raises(InputError, match="UNSEEN"):
        make_sky(load_config(None, [f"sky.map={path}"]).sky)


def test_rotation_moves_the_galactic_pole_to_its_equatorial_position():
    nside = 64
    vec = np.array(hp.pix2vec(nside, np.arange(hp.nside2npix(nside))))
    gal_z = vec[2]  # T = cos(angle from the NGP), in Galactic coordinates
    eq = to_equatorial(gal_z, "galactic")
    ngp = hp.ang2vec(NGP_RA, NGP_DEC, lonlat=True)
    expected = ngp @ vec
    assert np.max(np.abs(eq - expected)) < 2 * hp.nside2resol(nside)  # pixel-scale smoothing
    assert np.argmax(eq) in hp.query_disc(nside, ngp, np.radians(1.5))
    assert np.array_equal(to_equatorial(gal_z, "equatorial"), gal_z)
    with pytest.raises(ConfigError):
        to_equatorial(gal_z, "horizon")


def test_analytic_sky_is_labelled_and_plausible():
    t = analytic_sky_408(32)
    north = hp.ang2pix(32, 0.0, 0.0)
    anti = hp.ang2pix(32, np.pi / 2, np.pi)
    assert 18 < t[north] < 22 and 250 < t.max() < 400 and 40 < t[anti] < 100
    gc_dir = hp.pix2vec(32, int(np.argmax(t)))
    assert np.degrees(np.arccos(gc_dir[0])) < 3  # the maximum is at (l, b) = (0, 0)
    sky = _sky()
    assert sky.is_approximation and LABEL in sky.label


def test_power_law_scaling_and_cmb_handling(haslam_path):
    inc = _sky(map=str(haslam_path), cmb_handling="include", spectral_index=-2.5)
    sub = _sky(map=str(haslam_path), cmb_handling="subtract", spectral_index=-2.5)
    t408 = inc.t_ref_k
    t_inc = inc.temperature([50.0, 408.0])
    t_sub = sub.temperature([50.0, 408.0])
    np.testing.assert_allclose(t_inc[1], t408, rtol=1e-12)
    np.testing.assert_allclose(t_sub[1], t408, rtol=1e-12)
    np.testing.assert_allclose(t_inc[0], t408 * (50 / 408) ** -2.5, rtol=1e-12)
    np.testing.assert_allclose(t_sub[0], (t408 - 2.725) * (50 / 408) ** -2.5 + 2.725,
                               rtol=1e-12)
    with pytest.raises(ConfigError):
        inc.temperature([0.0])


def test_index_map_equal_to_uniform_index(haslam_path, tmp_path):
    idx = tmp_path / "index.fits"
    hp.write_map(str(idx), np.full(hp.nside2npix(16), -2.6), coord="G", dtype=np.float64)
    a = _sky(map=str(haslam_path), index_map=str(idx)).temperature([70.0])
    b = _sky(map=str(haslam_path), spectral_index=-2.6).temperature([70.0])
    np.testing.assert_allclose(a, b, rtol=1e-10)


def test_partial_sky_file_counts_missing_pixels(tmp_path):
    """A cut-sky (explicitly indexed) HEALPix file: absent pixels are UNSEEN."""
    nside = 8
    m = np.full(hp.nside2npix(nside), hp.UNSEEN)
    m[: m.size // 2] = 40.0
    path = tmp_path / "partial.fits"
    hp.write_map(str(path), m, partial=True, dtype=np.float64, coord="C")
    with pytest.raises(InputError, match=f"{m.size // 2} UNSEEN"):
        read_healpix_map(path)
    filled = read_healpix_map(path, fill="mean")
    assert filled.frame == "equatorial" and np.all(filled.values == 40.0)
