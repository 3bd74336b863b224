"""Exact noise of the array output: Monte Carlo against the formulas, and the limits."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.design import exact_noise as xn
from eorinfer.design.baselines import grid_indices
from eorinfer.design.correlation import correlation_power, correlation_weights, dbf_power
from eorinfer.design.noise import eta_max
from eorinfer.design.pruning import prune
from eorinfer.errors import ConfigError, InputError
from eorinfer.geometry import hemisphere, wavelength_m
from eorinfer.pipeline.assemble_design import noise_inputs

FREQ = np.array([50.0])
SPACING = 1.5  # lambda / 4 at 50 MHz: a dense array


def _sky(nside: int = 8, seed: int = 3):
    hemi = hemisphere(nside)
    rng = np.random.default_rng(seed)
    g2 = np.clip(hemi.n[:, 2], 0, None)[None, :] ** 2
    t = 1000.0 * np.exp(0.5 * rng.standard_normal((1, hemi.n.shape[0])))
    return hemi, g2, t


@pytest.fixture(scope="module")
def toy():
    p, q = grid_indices(5)
    hemi, g2, t = _sky()
    lag = xn.lag_covariance(p, q, SPACING, FREQ, hemi.n, g2, t, hemi.domega_sr)
    r = xn.position_covariance(SPACING * p, SPACING * q, FREQ, hemi.n, g2, t, hemi.domega_sr)
    kept = np.asarray(prune(p, q, "greedy").kept, bool)
    benign = np.exp(-(p**2 + q**2) / 8.0)[None, :]
    # alternating signs steer the beam to |k| = pi / d, outside the visible region at
    # d = lambda / 4: the weights cancel on the sky (a superdirective / reactive toy)
    superdirective = benign * (-1.0) ** (p + q)
    return {"p": p, "q": q, "lag": lag, "r": r, "kept": kept, "benign": benign,
            "superdirective": superdirective}


def test_lag_covariance_equals_the_direct_sum(toy):
    kp, kq = toy["p"][:, None] - toy["p"][None, :] + 4, toy["q"][:, None] - toy["q"][None, :] + 4
    assert np.allclose(toy["lag"][0][kp, kq], toy["r"][0], rtol=1e-10, atol=1e-9)
    assert np.allclose(np.diag(toy["r"][0]).real, toy["lag"][0, 4, 4].real)


@pytest.mark.parametrize("which", ["benign", "superdirective"])
@pytest.mark.parametrize("t_rcv", [0.0, 300.0])
def test_grid_formula_equals_brute_force_matrices(toy, which, t_rcv):
    w = toy[which]
    fast = xn.exact_noise_grid(toy["p"], toy["q"], w, toy["lag"], t_rcv, toy["kept"])
    q_mat = correlation_weights(toy["p"], toy["q"], w[0], toy["kept"])[None]
    brute = xn.exact_noise_matrix(w, toy["r"], t_rcv, q_mat)
    assert np.allclose(fast.e_sky, brute.e_sky, rtol=1e-10)
    assert np.allclose(fast.variance, brute.variance, rtol=1e-10)
    assert np.allclose(fast.eta_max, eta_max(toy["p"], toy["q"], w, toy["kept"]))
    # the Appendix's diagonal approximation in the brute-force path is eta_max itself
    assert np.allclose(brute.eta_max, fast.eta_max, rtol=1e-10)


def _draw(r_total: np.ndarray, n: int, rng: np.random.Generator) -> np.ndarray:
    chol = np.linalg.cholesky(r_total)
    z = (rng.standard_normal((n, r_total.shape[0]))
         + 1j * rng.standard_normal((n, r_total.shape[0]))) / np.sqrt(2)
    return z @ chol.T


@pytest.mark.parametrize("which", ["benign", "superdirective"])
@pytest.mark.parametrize("t_rcv", [0.0, 300.0])
def test_monte_carlo_matches_mean_and_variance(toy, which, t_rcv):
    """Blocks of T samples: S from the kept correlations (pruned) and from the beamformed
    voltage (DBF); their mean and variance against tr(Q R_sky) and tr(QRQR) / T."""
    rng = np.random.default_rng(11 if which == "benign" else 12)
    w = toy[which][0]
    r_total = toy["r"][0] + t_rcv * np.eye(25)
    n_blocks, t_per = 1500, 40
    v = _draw(r_total, n_blocks * t_per, rng).reshape(n_blocks, t_per, 25)
    bias = t_rcv * float(w @ w)
    corr = np.array([correlation_power(toy["p"], toy["q"], w, toy["kept"],
                                       (b.T @ b.conj()) / t_per) for b in v]) - bias
    dbf = np.array([dbf_power(w, (b.T @ b.conj()) / t_per) for b in v]) - bias
    for paradigm, s in (("correlation", corr), ("dbf", dbf)):
        ex = xn.exact_noise_grid(toy["p"], toy["q"], toy[which], toy["lag"], t_rcv,
                                 toy["kept"], paradigm)
        var = float(ex.variance[0]) / t_per
        # MC error of the mean and of the sample variance (4th moment of the block means)
        assert abs(s.mean() - ex.e_sky[0]) < 5 * np.sqrt(var / n_blocks), paradigm
        dev = s - s.mean()
        se_var = np.sqrt(max(np.mean(dev**4) - np.var(s) ** 2, 0.0) / n_blocks)
        assert abs(np.var(s, ddof=1) - var) < 5 * se_var, paradigm
        assert se_var < 0.1 * var  # the check has teeth


def test_superdirective_toy_has_a_tiny_sky_efficiency(toy):
    good = xn.exact_noise_grid(toy["p"], toy["q"], toy["benign"], toy["lag"], 0, toy["kept"])
    bad = xn.exact_noise_grid(toy["p"], toy["q"], toy["superdirective"], toy["lag"], 0,
                              toy["kept"])
    assert good.sky_efficiency[0] > 1.0  # a dense array collects more than its autos
    assert bad.sky_efficiency[0] < 1e-2
    # the Appendix sees the same eta_max for both (it only looks at |w|), the truth does not
    assert np.allclose(good.eta_max, bad.eta_max)
    assert bad.noise_factor[0] > 50 * bad.eta_max[0]


def test_appendix_fails_by_the_predicted_factor(toy):
    """With the receiver noise dominant, R ~ (T_ant + T_rcv) I and the exact noise factor is
    eta_max (1 + T_rcv / T_ant) / epsilon: the Appendix is off by 1 / epsilon."""
    t_rcv = 1e6
    ex = xn.exact_noise_grid(toy["p"], toy["q"], toy["superdirective"], toy["lag"], t_rcv,
                             toy["kept"])
    predicted = ex.eta_max * (1 + t_rcv / ex.t_ant_k) / ex.sky_efficiency
    assert np.allclose(ex.noise_factor, predicted, rtol=2e-2)
    assert 1 / ex.sky_efficiency[0] > 100
    # sky-dominated: still off by about 1 / epsilon (within the sky-correlation factor)
    sky = xn.exact_noise_grid(toy["p"], toy["q"], toy["superdirective"], toy["lag"], 0.0,
                              toy["kept"])
    ratio = sky.noise_factor[0] / sky.eta_max[0]
    assert 0.05 / sky.sky_efficiency[0] < ratio < 1 / sky.sky_efficiency[0]


@pytest.mark.parametrize("t_rcv", [0.0, 250.0])
def test_single_antenna(t_rcv):
    one = xn.single_antenna([800.0, 400.0], t_rcv)
    assert np.allclose(one.sky_efficiency, 1.0)
    assert np.allclose(one.noise_factor, 1 + t_rcv / np.array([800.0, 400.0]))
    assert np.allclose(one.eta_max, 1.0)
    # the same through the grid path with a 1-antenna "grid"
    hemi, g2, t = _sky()
    lag = xn.lag_covariance([0], [0], 1.0, FREQ, hemi.n, g2, t, hemi.domega_sr)
    g = xn.exact_noise_grid([0], [0], [[1.0]], lag, t_rcv)
    assert np.allclose(g.sky_efficiency, 1.0)
    assert np.allclose(g.noise_factor, 1 + t_rcv / g.t_ant_k)


def test_sparse_uniform_array_approaches_eta_max():
    """Spacing >> lambda: antenna correlations vanish, R -> T_ant I, noise_factor -> eta_max
    and epsilon -> 1 (the Appendix's assumptions hold)."""
    p, q = grid_indices(5)
    hemi = hemisphere(64)  # pixels fine enough for the 40-lambda baselines
    g2 = np.clip(hemi.n[:, 2], 0, None)[None, :] ** 2
    t = np.full((1, hemi.n.shape[0]), 1000.0)
    kept = np.asarray(prune(p, q, "greedy").kept, bool)
    w = np.exp(-(p**2 + q**2) / 8.0)[None, :]
    dev = {}
    for m in (0.5, 10.0):
        lag = xn.lag_covariance(p, q, m * float(wavelength_m(FREQ[0])), FREQ, hemi.n, g2, t,
                                hemi.domega_sr)
        ex = xn.exact_noise_grid(p, q, w, lag, 0.0, kept)
        dev[m] = (abs(ex.noise_factor[0] / ex.eta_max[0] - 1), abs(ex.sky_efficiency[0] - 1))
    assert dev[10.0][0] < 0.03 and dev[10.0][1] < 0.03
    assert dev[0.5][1] > 0.3  # dense: the auto-correlations do not dominate


def test_positions_layout_equals_grid_path(toy):
    ex = xn.exact_noise_positions(SPACING * toy["p"], SPACING * toy["q"], toy["benign"],
                                  toy["r"], 100.0)
    grid = xn.exact_noise_grid(toy["p"], toy["q"], toy["benign"], toy["lag"], 100.0)
    assert np.allclose(ex.noise_factor, grid.noise_factor, rtol=1e-9)
    assert np.allclose(ex.eta_max, grid.eta_max, rtol=1e-9)


def test_horizon_mean_sky_is_the_ring_mean():
    import healpy as hp

    nside = 16
    npix = hp.nside2npix(nside)
    theta, _ = hp.pix2ang(nside, np.arange(npix))
    t_eq = (100 + 50 * np.cos(theta))[None, :]  # depends on declination only
    n = np.array([[0.0, 0.0, 1.0], [0.0, 1.0, 1e-9]])
    out = xn.horizon_mean_sky(t_eq, nside, n, 45.0)
    # zenith at 45 N sees dec = 45 deg; due north on the horizon sees dec = 45 deg too
    assert np.allclose(out, 100 + 50 * np.sin(np.deg2rad(45.0)), rtol=2e-3)


def test_receiver_temperature_setting():
    f = np.array([50.0, 80.0, 120.0])
    assert np.allclose(xn.receiver_temperature(200, f), 200.0)
    assert np.allclose(xn.receiver_temperature([[50, 300], [110, 150]], f), [300, 225, 150])
    with pytest.raises(ConfigError, match="noise.receiver_temperature_k"):
        xn.receiver_temperature(-1.0, f)
    with pytest.raises(ConfigError, match="increasing"):
        xn.receiver_temperature([[80, 1], [50, 2]], f)


def test_bad_inputs(toy):
    with pytest.raises(InputError, match="baseline vector"):
        xn.exact_noise_grid(toy["p"], toy["q"], toy["benign"], toy["lag"], 0.0,
                            np.arange(25) < 3)
    with pytest.raises(ConfigError, match="paradigm"):
        xn.exact_noise_grid(toy["p"], toy["q"], toy["benign"], toy["lag"], paradigm="x")
    with pytest.raises(InputError, match="lag covariance"):
        xn.exact_noise_grid(toy["p"], toy["q"], toy["benign"], toy["lag"][:, :3])


def test_lst_bins_average_the_variance(monkeypatch):
    """A declination-only sky looks the same at every LST: the per-LST variance equals the
    24 h mean-sky one. A sky with a bright spot: the DBF variance of the day is the day mean
    of (w^T R_t w)^2, above (w^T R_mean w)^2 (Jensen), computed independently here."""
    import healpy as hp

    import eorinfer.sky.factory as factory
    from eorinfer.config import load_config
    from eorinfer.design.layouts import make_layout
    from eorinfer.sky.model import SkyModel

    cfg = load_config(None, ["array.size=5", "design.nside=16", "sky.nside=16",
                             "beam.element='dipole'", "beam.height_m=1.0"])
    layout = make_layout(cfg.array)
    f = np.array([60.0])
    w = np.exp(-(layout.p**2 + layout.q**2) / 8.0)[None, :]
    nside = 16
    theta, phi = hp.pix2ang(nside, np.arange(hp.nside2npix(nside)))

    def covariances(t_eq):
        sky = SkyModel(t_ref_k=t_eq, index=0.0, ref_freq_mhz=60.0, offset_k=0.0, nside=nside,
                       label="test sky")
        monkeypatch.setattr(factory, "make_sky", lambda _cfg: sky)
        inputs = noise_inputs(cfg)
        return xn.sky_covariance_for(inputs, layout, f), xn.sky_covariance_for(inputs, layout, f,
                                                                               n_lst=48)

    flat, flat_lst = covariances(1000.0 + 300.0 * np.cos(theta))
    a = xn.exact_noise_for(layout, w, None, flat, 0.0, "dbf")
    b = xn.exact_noise_for(layout, w, None, flat_lst, 0.0, "dbf")
    assert np.allclose(a.noise_factor, b.noise_factor, rtol=1e-3)
    assert np.allclose(a.e_sky, b.e_sky, rtol=1e-2)
    spot = 1000.0 + 2e4 * np.exp(-((theta - 1.0) ** 2 + (phi - 2.0) ** 2) / 0.05)
    mean, per = covariances(spot)
    c = xn.exact_noise_for(layout, w, None, per, 0.0, "dbf")
    s_t = np.array([xn.exact_noise_grid(layout.p, layout.q, w, x, 0.0, None, "dbf").e_sky[0]
                    for x in per])
    assert np.isclose(c.noise_factor[0], np.sqrt(np.mean(s_t**2)) / np.mean(s_t), rtol=1e-10)
    assert c.noise_factor[0] > 1.01  # the spot's daily swing adds noise to the 24 h mean
    d = xn.exact_noise_for(layout, w, None, mean, 0.0, "dbf")
    assert np.isclose(d.noise_factor[0], 1.0)  # the mean-sky figure misses it
    assert np.isclose(d.e_sky[0], c.e_sky[0], rtol=2e-2)  # the same mean power either way
