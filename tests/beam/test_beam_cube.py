"""Beam cubes from HEALPix FITS: round trip, frequency interpolation, coverage errors."""

from __future__ import annotations

import healpy as hp
import numpy as np
import pytest
from astropy.io import fits

from eorinfer.beam.analytic import GaussianBeam
from eorinfer.beam.cube import CubeBeam, write_beam_cube
from eorinfer.config import load_config
from eorinfer.drift import drift_average
from eorinfer.errors import InputError
from eorinfer.geometry import hemisphere
from eorinfer.pipeline.assemble_design import make_beam
from eorinfer.sky import make_sky

TAB = np.array([50.0, 70.0, 90.0, 110.0])


def _cube(tmp_path, nside=32, nest=False):
    g = GaussianBeam(15.0, 75.0, 1.0)
    v = np.array(hp.pix2vec(nside, np.arange(hp.nside2npix(nside)))).T
    maps = g.power(TAB, v)
    if nest:
        maps = np.stack([hp.reorder(m, r2n=True) for m in maps])
    return g, write_beam_cube(tmp_path / "cube.fits", TAB, maps, nest=nest), maps


@pytest.mark.parametrize("nest", [False, True])
def test_round_trip_and_linear_frequency_interpolation(tmp_path, nest):
    g, path, _ = _cube(tmp_path, nest=nest)
    cube = CubeBeam.from_fits(path)
    np.testing.assert_allclose(cube.freq_mhz, TAB)
    pix_dirs = np.array(hp.pix2vec(32, np.arange(0, 6000, 7))).T
    pix_dirs = pix_dirs[pix_dirs[:, 2] > 0]
    np.testing.assert_allclose(cube.power(TAB, pix_dirs), g.power(TAB, pix_dirs), atol=1e-12)
    mid = cube.power([80.0], pix_dirs)[0]
    np.testing.assert_allclose(mid, 0.5 * (g.power([70.0], pix_dirs)[0]
                                           + g.power([90.0], pix_dirs)[0]), atol=1e-12)


def test_frequencies_outside_the_cube_are_an_error(tmp_path):
    _, path, _ = _cube(tmp_path)
    cube = CubeBeam.from_fits(path)
    with pytest.raises(InputError, match=r"covers 50-110 MHz.*\[45.0, 120.0\]"):
        cube.power([45.0, 60.0, 120.0], np.array([[0.0, 0.0, 1.0]]))


def test_freqs_extension_and_missing_frequencies(tmp_path):
    nside = 8
    maps = np.ones((2, hp.nside2npix(nside)))
    bare = tmp_path / "bare.fits"
    hp.write_map(str(bare), list(maps), dtype=np.float64)
    with pytest.raises(InputError, match="gives no frequencies"):
        CubeBeam.from_fits(bare)
    with fits.open(bare) as hdul:
        col = fits.Column(name="FREQ_MHZ", format="D", array=np.array([60.0, 80.0]))
        ext = fits.BinTableHDU.from_columns([col], name="FREQS")
        fits.HDUList([hdul[0], hdul[1], ext]).writeto(tmp_path / "ext.fits")
    cube = CubeBeam.from_fits(tmp_path / "ext.fits")
    np.testing.assert_allclose(cube.freq_mhz, [60.0, 80.0])
    with pytest.raises(InputError, match="does not exist"):
        CubeBeam.from_fits(tmp_path / "absent.fits")


def test_cube_drift_matches_the_analytic_beam(tmp_path, haslam_path):
    g, path, _ = _cube(tmp_path, nside=64)
    cfg = load_config(None, ["beam.kind=file", f"beam.file={path}",
                             f"sky.map={haslam_path}", "sky.nside=32"])
    beam = make_beam(cfg)
    sky = make_sky(cfg.sky)
    freq = np.array([50.0, 70.0, 110.0])  # tabulated channels: only direction interpolation
    t_cube = drift_average(beam, sky, freq, 45.0)
    t_true = drift_average(g, sky, freq, 45.0)
    np.testing.assert_allclose(t_cube, t_true, rtol=2e-3)
    assert isinstance(beam, CubeBeam) and hemisphere(4).n.shape[1] == 3
