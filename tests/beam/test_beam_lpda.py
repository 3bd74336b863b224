"""LPDA element: geometry, LPDA physics in its design band, cache, and the 24 h chromaticity."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import healpy as hp
import numpy as np
import pytest

import eorinfer.beam.lpda as lpda_mod
from eorinfer.beam.lpda import LPDABeam, LPDAGeometry, default_cache_dir, lpda_pattern
from eorinfer.beam.nec import compute_pattern
from eorinfer.config import load_config
from eorinfer.errors import ConfigError
from eorinfer.foreground.logpoly import fit_logpoly
from eorinfer.geometry import hemisphere

FREQ = np.arange(50.0, 110.0 + 0.5, 1.0)


def test_geometry_is_log_periodic_with_boom_to_zenith():
    g = LPDAGeometry()
    lengths, heights = g.lengths_m, g.heights_m
    assert lengths[0] == pytest.approx(1.236)
    assert np.allclose(lengths[1:] / lengths[:-1], 0.88)
    assert np.allclose(np.diff(heights), 2 * 0.07 * lengths[:-1])
    assert heights[0] == pytest.approx(1.0) and np.all(np.diff(heights) > 0)
    model = g.nec_model()
    assert model.feed_tag == g.n_elements  # fed at the shortest (top) dipole
    assert all(ln.crossed for ln in model.lines) and len(model.lines) == g.n_elements - 1
    assert all(w.n_segments % 2 == 1 for w in model.wires)
    assert all(w.start_m[1] == w.end_m[1] == 0.0 for w in model.wires)  # along east-west


def test_in_its_design_band_the_lpda_fires_towards_its_apex():
    # The 1.236 m LPDA is active where the dipoles are half-wave: ~ 120-380 MHz. There the
    # crossed feed must give an end-fire beam towards the short end (zenith): gain ~ 7 dBi and
    # a front-to-back ratio above 10 dB in free space.
    g = LPDAGeometry(ground="none")
    theta = np.linspace(0.0, 180.0, 7)
    pat = compute_pattern(g.nec_model(), [200.0], theta, np.array([0.0, 90.0]))
    front, back = pat.gain[0, 0, 0], pat.gain[0, -1, 0]
    assert 6.0 < 10 * np.log10(front) < 9.5
    assert 10 * np.log10(front / back) > 10.0
    assert 40.0 < pat.impedance_ohm[0].real < 110.0  # near the feeder impedance region


def test_beam_is_zero_below_horizon_and_e_plane_is_narrower(tmp_path):
    beam = LPDABeam(cache_dir=tmp_path, theta_step_deg=2.0, phi_step_deg=6.0)
    th = np.radians(45.0)
    n = np.array([[np.sin(th), 0.0, np.cos(th)],   # E-plane (along the dipoles)
                  [0.0, np.sin(th), np.cos(th)],   # H-plane
                  [0.0, 0.0, 1.0],
                  [0.6, 0.0, -0.8]])               # below the horizon
    p = beam.power([60.0, 100.0], n)
    assert p.shape == (2, 4)
    assert np.all(p[:, 3] == 0.0)
    assert np.all(p[:, 0] < p[:, 1])
    assert np.all(p[:, 2] == p.max(axis=1))  # maximum at the zenith


def test_cache_is_reused_and_keyed_on_geometry(tmp_path, monkeypatch):
    g = LPDAGeometry(n_elements=4)
    first = lpda_pattern(g, [70.0, 90.0], tmp_path, theta_step_deg=5.0, phi_step_deg=10.0)
    assert len(list(Path(tmp_path).glob("nec-*.npz"))) == 2

    def _no_nec(*args, **kwargs):
        raise AssertionError("NEC was called although the pattern is cached")

    monkeypatch.setattr(lpda_mod, "compute_pattern", _no_nec)
    again = lpda_pattern(g, [90.0, 70.0], tmp_path, theta_step_deg=5.0, phi_step_deg=10.0)
    assert np.array_equal(again.gain[::-1], first.gain)
    with pytest.raises(AssertionError, match="NEC was called"):
        lpda_pattern(dataclasses.replace(g, tau=0.9), [70.0], tmp_path, 5.0, 10.0)


def test_from_config_and_validation(tmp_path, monkeypatch):
    cfg = load_config(None, ["beam.kind=lpda", "beam.lpda_n_elements=6",
                             "beam.lpda_height_m=0.8", f"beam.cache_dir={tmp_path}"])
    beam = LPDABeam.from_config(cfg.beam)
    assert beam.geometry.n_elements == 6 and beam.geometry.height_m == 0.8
    assert str(beam.cache_dir) == str(tmp_path)
    with pytest.raises(ConfigError, match="lpda_phi_step_deg"):
        LPDABeam.from_config(load_config(None, ["beam.lpda_phi_step_deg=7"]).beam)
    with pytest.raises(ConfigError, match="lpda_tau"):
        LPDAGeometry(tau=1.2)
    monkeypatch.setenv("EORINFER_CACHE", str(tmp_path))
    assert default_cache_dir() == tmp_path / "nec"


def _lst_mean_sky(map_gal, n_topo, latitude_deg, n_ra=128):
    lat = np.radians(latitude_deg)
    dec = np.arcsin(np.clip(np.sin(lat) * n_topo[:, 2] + np.cos(lat) * n_topo[:, 1], -1, 1))
    ra = np.linspace(0.0, 2 * np.pi, n_ra, endpoint=False)
    th_g, ph_g = hp.Rotator(coord=["C", "G"])(np.repeat(np.pi / 2 - dec, n_ra),
                                              np.tile(ra, dec.size))
    return hp.get_interp_val(map_gal, th_g, ph_g).reshape(dec.size, n_ra).mean(axis=1)


@pytest.mark.slow
def test_single_element_24h_spectrum_residuals(haslam_path, tmp_path):
    """The element's own chromaticity on the Haslam sky (45 N, 24 h, alpha = -2.7).

    The paper reports K-level residuals for its shortened 21CMA LPDA; this NEC model of a
    10-dipole LPDA (tau 0.88, sigma 0.07, 1.236 m, 1 m over a perfect ground) gives tens of mK
    at degree 3 and a few mK at degree 7 (docs/element.md). We assert what is robust: the
    residual is far above the floor of an achromatic beam on the same sky, and degree 7
    absorbs much more than degree 3. The spectrum comes from the simulator and is
    cross-checked against an independent LST-mean-sky calculation with the same beam.
    """
    from eorinfer.pipeline.assemble_simulate import simulate

    cfg = load_config(None, [f"sky.map={haslam_path}", "sky.nside=16", "beam.kind=lpda",
                             f"beam.cache_dir={tmp_path}", "beam.lpda_theta_step_deg=2",
                             "beam.lpda_phi_step_deg=6"])
    t_elem = simulate(cfg).t_ant_k
    flat = load_config(None, [f"sky.map={haslam_path}", "sky.nside=16", "beam.kind=isotropic"])
    t_flat = simulate(flat).t_ant_k
    rms = {d: fit_logpoly(FREQ, t_elem, d).rms_k for d in (3, 7)}
    floor7 = fit_logpoly(FREQ, t_flat, 7).rms_k
    print(f"\nLPDA element 24 h residual rms (simulate, nside 16): degree 3 "
          f"{1e3 * rms[3]:.1f} mK, degree 7 {1e3 * rms[7]:.2f} mK; isotropic-beam floor "
          f"(degree 7) {1e3 * floor7:.1e} mK")
    assert 1000 < t_elem[0] < 20000 and t_elem[-1] < t_elem[0]
    assert rms[3] > 3 * rms[7]
    assert rms[7] > 1e-3            # > 1 mK ...
    assert rms[7] > 100 * floor7    # ... and far above what the polynomial leaves of the sky
    assert rms[7] < 1.0             # the paper's "K level" is NOT reproduced by this model

    # independent check: T = sum_n P(n) Tbar(n) / sum_n P(n) with the 24 h mean sky Tbar
    hemi = hemisphere(16)
    power = LPDABeam.from_config(cfg.beam).power(FREQ, hemi.n)  # from the cache
    tbar = _lst_mean_sky(hp.read_map(haslam_path), hemi.n, 45.0)
    w = power / power.sum(axis=1, keepdims=True)
    t_own = (w @ (tbar - 2.725)) * (FREQ / 408.0) ** -2.7 + 2.725
    assert np.allclose(t_own, t_elem, rtol=0.03)
    own7 = fit_logpoly(FREQ, t_own, 7).rms_k
    assert own7 == pytest.approx(rms[7], rel=0.3)


def test_element_figures_and_half_power_width(tmp_path):
    from eorinfer.report.element_plots import (
        half_power_width_deg,
        plot_element_profiles,
        plot_element_spectrum,
    )

    theta = np.linspace(0.0, 90.0, 91)
    gauss = np.exp(-0.5 * (theta / 20.0) ** 2)[None, :]
    assert half_power_width_deg(theta, gauss)[0] == pytest.approx(2.3548 * 20.0, rel=2e-3)
    beam = LPDABeam(LPDAGeometry(n_elements=4), cache_dir=tmp_path, theta_step_deg=5.0,
                    phi_step_deg=10.0)
    p1 = plot_element_profiles(beam, [50.0, 80.0, 110.0], tmp_path / "profiles.png")
    p2 = plot_element_spectrum(beam.pattern([50.0, 80.0, 110.0]), tmp_path / "spectrum.png")
    for p in (p1, p2):
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the LPDA's E-plane (along the dipoles) is narrower than its H-plane at every frequency
    pat = beam.pattern([50.0, 80.0, 110.0])
    e = half_power_width_deg(pat.theta_deg, pat.gain[:, :, 0])
    h = half_power_width_deg(pat.theta_deg, pat.gain[:, :, 9])
    assert np.all(e < h)
