"""The constructed spectral-index map ``sky.index_map = "brightness_latitude"`` (issue #25 item 2).

Checks the construction's range and trends, that a constant index map takes the general drift
path and equals the uniform fast path, the curvature term, the one-line error for an unknown
name, and the size and sign of the effect on a simulated 24 h spectrum.
"""

from __future__ import annotations

import dataclasses

import healpy as hp
import numpy as np
import pytest

from eorinfer.beam.analytic import DipoleBeam, GaussianBeam
from eorinfer.config import load_config
from eorinfer.config.simulate import SkyConfig
from eorinfer.drift import drift_average
from eorinfer.errors import ConfigError
from eorinfer.foreground.chromaticity import residual_rms
from eorinfer.sky import make_sky
from eorinfer.sky.index_map import (
    BETA_HALO,
    BETA_PLANE,
    brightness_latitude_beta,
    construction_name,
    galactic_latitude_equatorial,
)

FREQ = np.arange(50.0, 111.0, 1.0)


def _sky(**kw: object) -> SkyConfig:
    return dataclasses.replace(SkyConfig(), **kw)


def test_beta_limits_and_trends() -> None:
    """beta is 2.45 on the plane or a bright pixel, BETA_HALO for the coldest polar sky."""
    deg = np.deg2rad
    assert brightness_latitude_beta(np.array([15.0]), np.array([deg(90.0)]))[0] == \
        pytest.approx(BETA_HALO, abs=1e-4)  # w_b = e^-9 at the pole
    assert brightness_latitude_beta(np.array([15.0, 300.0]), np.zeros(2)) == \
        pytest.approx([BETA_PLANE, BETA_PLANE])
    assert brightness_latitude_beta(np.array([500.0]), np.array([deg(60.0)]))[0] == \
        pytest.approx(BETA_PLANE)
    # Steeper (larger beta) away from the plane at fixed brightness ...
    b = deg(np.linspace(0.0, 90.0, 31))
    beta_b = brightness_latitude_beta(np.full(b.size, 20.0), b)
    assert np.all(np.diff(beta_b) > 0)
    # ... and flatter towards bright sky at fixed latitude.
    t = np.geomspace(15.0, 150.0, 31)
    beta_t = brightness_latitude_beta(t, np.full(t.size, deg(45.0)))
    assert np.all(np.diff(beta_t) < 0)
    assert BETA_PLANE == 2.45 and 2.6 <= BETA_HALO <= 2.65


def test_galactic_latitude_of_equatorial_grid() -> None:
    """The north Galactic pole (RA 192.86, Dec 27.13 deg) has b = 90 deg."""
    nside = 64
    pix = hp.ang2pix(nside, 192.859, 27.128, lonlat=True)
    b = np.rad2deg(galactic_latitude_equatorial(nside))
    assert b[pix] > 89.0
    assert -90.0 <= b.min() and b.max() <= 90.0


def test_haslam_construction_range_and_latitude(haslam_path) -> None:
    """On Haslam: alpha = -beta in [-2.63, -2.45]; halo near 2.6, the plane flatter than 2.5."""
    sky = make_sky(_sky(map=str(haslam_path), index_map="brightness_latitude"))
    beta = -np.asarray(sky.index)
    assert beta.shape == (sky.npix,)
    assert BETA_PLANE - 1e-12 <= beta.min() and beta.max() <= BETA_HALO + 1e-12
    b = np.abs(np.rad2deg(galactic_latitude_equatorial(sky.nside)))
    halo, plane = np.median(beta[b > 30]), np.median(beta[b < 5])
    assert 2.55 <= halo <= 2.63
    assert plane < 2.5
    bright = sky.t_ref_k > np.percentile(sky.t_ref_k, 95)
    assert np.median(beta[bright]) < np.median(beta[~bright])
    assert "approximation" in sky.label and "Guzman" in sky.label


def test_name_or_path_or_one_line_error(tmp_path) -> None:
    """A path keeps working; a config-resolved /dir/NAME is the construction; else ConfigError."""
    assert construction_name("brightness_latitude") == "brightness_latitude"
    assert construction_name(str(tmp_path / "brightness_latitude")) == "brightness_latitude"
    f = tmp_path / "brightness_latitude"
    hp.write_map(str(f), np.full(hp.nside2npix(8), -2.5), dtype=np.float64)
    assert construction_name(str(f)) is None  # an existing file wins
    with pytest.raises(ConfigError, match=r"^sky\.index_map = .*brightness_latitude") as err:
        make_sky(_sky(nside=8, index_map="no_such_construction"))
    assert "\n" not in str(err.value)


def _constant_pair(curvature: float) -> tuple:
    uni = make_sky(_sky(nside=16, spectral_index=-2.55, index_curvature=curvature))
    const = dataclasses.replace(uni, index=np.full(uni.npix, -2.55))
    return uni, const


@pytest.mark.parametrize("curvature", [0.0, 0.05])
def test_constant_index_map_equals_uniform_path(curvature: float) -> None:
    """The general (cube) drift path with a constant map equals the fast path to 1e-12."""
    uni, const = _constant_pair(curvature)
    assert np.array_equal(uni.temperature(FREQ), const.temperature(FREQ))
    beam = DipoleBeam(length_m=None, height_m=1.0)
    a = drift_average(beam, uni, FREQ, 45.0)
    b = drift_average(beam, const, FREQ, 45.0)
    np.testing.assert_allclose(b, a, rtol=1e-12, atol=0)


def test_curvature_term() -> None:
    """T - c = (T_ref - c) (nu/nu_ref)^(alpha + k ln(nu/nu_ref)) per pixel."""
    sky = make_sky(_sky(nside=8, spectral_index=-2.5, index_curvature=-0.1))
    r = np.log(FREQ / sky.ref_freq_mhz)
    want = np.exp(r * (-2.5 - 0.1 * r))
    got = (sky.temperature(FREQ) - sky.offset_k) / (sky.t_ref_k - sky.offset_k)
    np.testing.assert_allclose(got, np.broadcast_to(want[:, None], got.shape), rtol=1e-13)
    np.testing.assert_allclose(sky.channel_scale(FREQ), want, rtol=1e-15)
    assert "curvature -0.1" in sky.label


def test_simulated_spectrum_varying_vs_uniform(haslam_path) -> None:
    """Varying index vs uniform -2.7: dimmer at low frequency by a smooth, bounded factor.

    Every pixel has 2.45 <= beta <= 2.63 < 2.7, so below 408 MHz each pixel of the varying sky
    is dimmer than under alpha = -2.7 by a factor between (nu/408)^0.07 and (nu/408)^0.25;
    the beam-weighted ratio of (T - T_CMB) lies between the two. The effective index of the
    varying sky, d ln(T - T_CMB) / d ln nu, stays inside [-2.63, -2.45].
    """
    base = ["beam.kind=gaussian", f"sky.map={haslam_path}", "sky.nside=32"]
    spectra = {}
    for name, extra in (("uniform", []), ("varying", ["sky.index_map=brightness_latitude"])):
        cfg = load_config(None, base + extra)
        sky = make_sky(cfg.sky)
        spectra[name] = drift_average(GaussianBeam(15.0, 75.0, 0.0), sky, FREQ, 45.0)
        print(f"{name}: degree-7 residual {residual_rms(FREQ, spectra[name], [7])[7] * 1e3:.3g}"
              f" mK, T(50 MHz) = {spectra[name][0]:.1f} K")
    c = 2.725
    ratio = (spectra["varying"] - c) / (spectra["uniform"] - c)
    x = FREQ / 408.0
    assert np.all(ratio < 1.0) and ratio[0] < ratio[-1]  # sign: dimmer, most at 50 MHz
    assert np.all(ratio >= x ** (2.7 - BETA_PLANE)) and np.all(ratio <= x ** (2.7 - BETA_HALO))
    slope = np.gradient(np.log(spectra["varying"] - c), np.log(FREQ))
    assert np.all((slope > -BETA_HALO) & (slope < -BETA_PLANE))
    # smooth: ln(ratio) is a quadratic in ln(nu) to 1e-4
    lr, ln_f = np.log(ratio), np.log(FREQ)
    fit = np.polyval(np.polyfit(ln_f, lr, 2), ln_f)
    assert np.max(np.abs(lr - fit)) < 1e-4


def test_temperature_with_constructed_index(haslam_path) -> None:
    """SkyModel.temperature, which the simulator and design/sky_covariance both call."""
    cfg = load_config(None, [f"sky.map={haslam_path}", "sky.nside=16",
                             "sky.index_map=brightness_latitude"])
    sky = make_sky(cfg.sky)
    t = sky.temperature(np.array([50.0]))[0]
    beta = -np.asarray(sky.index)
    want = (sky.t_ref_k - sky.offset_k) * (50.0 / 408.0) ** (-beta) + sky.offset_k
    np.testing.assert_allclose(t, want, rtol=1e-12)


def test_name_in_a_config_file(tmp_path) -> None:
    """In a TOML file the name is made an absolute path against its folder; it still works."""
    toml = tmp_path / "a.toml"
    toml.write_text('[sky]\nnside = 8\nindex_map = "brightness_latitude"\n')
    cfg = load_config(toml)
    assert cfg.sky.index_map == str(tmp_path / "brightness_latitude")
    sky = make_sky(cfg.sky)
    assert np.ndim(sky.index) == 1 and "brightness-latitude" in sky.label


def test_cli_paper_example_with_the_construction(tmp_path, capsys, haslam_path) -> None:
    """The documented command on the shared Haslam map: labelled, degree-7 residual < 1 uK."""
    import json
    from pathlib import Path

    from eorinfer.cli import main

    paper = Path(__file__).resolve().parents[2] / "models" / "paper_example.toml"
    rc = main(["simulate", str(paper), "--set", "sky.index_map=brightness_latitude",
               "--set", "beam.kind=gaussian", "--set", f"sky.map={haslam_path}",
               "--out", str(tmp_path / "sim"), "--no-plots", "--json", "--quiet"])
    assert rc in (0, None)
    payload = json.loads(capsys.readouterr().out)
    assert "brightness-latitude index (approximation" in payload["sky"]
    assert "haslam408_nside64.fits" in payload["sky"]
    t = np.array(payload["t_ant_k"])
    assert 5000.0 < t[0] < 7000.0  # 8364 K with alpha = -2.7 (docs/simulator.md)
    with capsys.disabled():
        print(f"\nbrightness_latitude, Gaussian 15 deg: degree-7 residual "
              f"{payload['residual_rms_k']['7'] * 1e6:.3g} uK")
    assert payload["residual_rms_k"]["7"] < 1e-6


def test_run_checks_accept_the_name() -> None:
    """`eorinfer run`'s early file check takes a construction name, and refuses a wrong one."""
    from eorinfer.pipeline.run import check_inputs

    check_inputs(load_config(None, ["sky.index_map=brightness_latitude"]))
    with pytest.raises(ConfigError, match=r"^sky\.index_map = 'brightness-latitude'"):
        check_inputs(load_config(None, ["sky.index_map=brightness-latitude"]))
