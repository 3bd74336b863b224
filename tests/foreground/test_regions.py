"""The REACH-style regions foreground (issue #25 item 3): templates, exactness, noise-level fits."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from eorinfer.beam import GaussianBeam
from eorinfer.config import config_from_dict
from eorinfer.config.simulate import SkyConfig
from eorinfer.drift import drift_average, drift_lst
from eorinfer.errors import ConfigError
from eorinfer.foreground.factory import foreground_family
from eorinfer.foreground.regions import (
    BETA_PRIOR,
    RegionsBasis,
    RegionsForeground,
    RegionTemplates,
)
from eorinfer.pipeline.assemble_regions import (
    region_templates,
    split_regions,
    templates_from_sky,
)
from eorinfer.sky import make_sky

FREQ = np.arange(50.0, 100.1, 1.0)
LAT = -30.0
BEAM = GaussianBeam(20.0, 75.0, 0.5)  # chromatic: the templates must carry the beam


def _tpl(beam, sky, labels, freq=FREQ, **kw) -> RegionTemplates:
    base, off = templates_from_sky(beam, sky, labels, freq, LAT, **kw)
    return RegionTemplates(freq, base, off, sky.ref_freq_mhz, sky.curvature)


def _two_index_sky(nside: int = 16):
    """The analytic sky with beta = 2.5 on its brighter half of pixels, 2.6 on the rest."""
    sky = make_sky(SkyConfig(nside=nside))
    order = np.argsort(sky.t_ref_k, kind="stable")
    alpha = np.full(sky.npix, -2.6)
    alpha[order[sky.npix // 2:]] = -2.5
    return dataclasses.replace(sky, index=alpha), alpha


@pytest.mark.parametrize("cmb", ["subtract", "include"])
@pytest.mark.parametrize("curvature", [0.0, -0.05])
def test_one_region_on_a_uniform_sky_is_the_beam_weighted_power_law(cmb, curvature):
    """N = 1, uniform index: T_fg(beta) equals the drift-scan simulator's spectrum to 1e-10 at the
    sky's index and, at another index, the simulator run on a sky of that index."""
    sky = make_sky(SkyConfig(nside=16, spectral_index=-2.55, cmb_handling=cmb,
                             index_curvature=curvature))
    labels, edges = split_regions(sky.index, 1, sky.npix)
    assert np.all(labels == 0) and np.allclose(edges, 2.55)
    fg = RegionsBasis(_tpl(BEAM, sky, labels))
    for beta in (2.55, 2.7):
        want = drift_average(BEAM, dataclasses.replace(sky, index=-beta), FREQ, LAT)
        got = fg(np.array([beta]))
        assert np.max(np.abs(got / want - 1.0)) < 1e-10


def test_the_configuration_templates_reproduce_the_simulator():
    """Through the configuration (analytic sky, chromatic Gaussian beam, 24 h): the one-region
    model at the sky's index is the simulated spectrum to 1e-10."""
    from eorinfer.pipeline.assemble_simulate import simulate

    cfg = config_from_dict({"sky": {"nside": 16, "spectral_index": -2.6},
                            "beam": {"kind": "gaussian", "width_index": 0.5},
                            "freqs": {"step_mhz": 2.0},
                            "foreground": {"model": "regions", "regions": 1}})
    spec = simulate(cfg)
    tpl = region_templates(cfg, spec.freq_mhz)
    assert tpl is region_templates(cfg, spec.freq_mhz)  # computed once, then cached
    assert tpl.n_regions == 1 and tpl.ref_freq_mhz == 408.0
    got = RegionsForeground.from_templates(tpl)(spec.freq_mhz, np.array([2.6]))
    assert np.max(np.abs(got / spec.t_ant_k - 1.0)) < 1e-10


def test_true_index_map_and_true_n_fit_the_simulated_foreground_to_the_noise():
    """nside 16, Gaussian beam: a sky whose index is 2.5 on half the pixels and 2.6 on the other
    half, simulated through the drift scan, plus seeded noise of 0.01 % of T. Two regions cut
    from that index map fit it to the noise (chi^2/dof within 3 sigma of 1) and recover both
    indices within 4 sd; one region does not (chi^2/dof > 10)."""
    sky, alpha = _two_index_sky()
    t_sim = drift_average(BEAM, sky, FREQ, LAT)
    sigma = 1e-4 * t_sim
    data = t_sim + sigma * np.random.default_rng(20251225).standard_normal(FREQ.size)
    labels, _ = split_regions(alpha, 2, sky.npix)
    assert np.array_equal(np.bincount(labels), [sky.npix // 2] * 2)
    fit = RegionsForeground.from_templates(_tpl(BEAM, sky, labels)).fit_result(FREQ, data, sigma)
    assert fit.dof == FREQ.size - 2
    assert abs(fit.chi2 / fit.dof - 1.0) < 3.0 * np.sqrt(2.0 / fit.dof)
    sd = np.sqrt(np.diag(fit.cov))
    assert np.all(np.abs(fit.coeffs - [2.5, 2.6]) < 4.0 * sd)
    one, _ = split_regions(alpha, 1, sky.npix)
    worse = RegionsForeground.from_templates(_tpl(BEAM, sky, one)).fit_result(FREQ, data, sigma)
    assert worse.chi2 / worse.dof > 10.0


def test_lst_bin_templates_equal_the_lst_simulator():
    """K = 3 LST bins: each bin's templates at the true indices give drift_lst of the sky."""
    sky, alpha = _two_index_sky(nside=8)
    labels, _ = split_regions(alpha, 2, sky.npix)
    freq = FREQ[::5]
    base, off = templates_from_sky(BEAM, sky, labels, freq, LAT, n_lst=3)
    assert base.shape == (3, 2, freq.size)
    _, want = drift_lst(BEAM, sky, freq, LAT, 3)
    for k in range(3):
        got = RegionTemplates(freq, base[k], off, 408.0).temperature(np.array([2.5, 2.6]))
        assert np.max(np.abs(got / want[k] - 1.0)) < 1e-10


def test_evaluation_is_batched_and_the_jacobian_is_the_derivative():
    """The grid form agrees with the family, row by row in a batch, and dT/dbeta matches a
    central difference."""
    sky, alpha = _two_index_sky(nside=8)
    labels, _ = split_regions(alpha, 2, sky.npix)
    tpl = _tpl(BEAM, sky, labels)
    fg = RegionsBasis(tpl)
    betas = np.array([[2.5, 2.6], [2.4, 2.7], [2.55, 2.55]])
    batch = fg(betas)
    assert batch.shape == (3, FREQ.size)
    for row, b in zip(batch, betas, strict=True):
        np.testing.assert_allclose(row, tpl.temperature(b), rtol=1e-14)
    h = 1e-6
    num = np.stack([(tpl.temperature(betas[1] + h * e) - tpl.temperature(betas[1] - h * e))
                    / (2 * h) for e in np.eye(2)], axis=1)
    np.testing.assert_allclose(fg.jacobian(betas[1]), num, rtol=1e-6)


def test_split_regions_by_quantiles_and_refuses_empty_regions():
    """Quantile intervals: 4 regions of a linear ramp hold a quarter of the pixels each, the
    lowest index first; a uniform map cannot make two regions."""
    alpha = -np.linspace(2.4, 2.8, 400)
    labels, edges = split_regions(alpha, 4, 400)
    assert np.array_equal(np.bincount(labels), [100] * 4)
    assert np.all(np.diff(labels) >= 0) and np.allclose(edges[[0, -1]], [2.4, 2.8])
    with pytest.raises(ConfigError, match="foreground.regions = 2 is not allowed.*1 distinct"):
        split_regions(-2.7, 2, 48)


def test_the_registered_family_needs_templates():
    """Built by name like every family (N = degree + 1 parameters beta_1..), it refuses to be
    evaluated without the instrument's templates."""
    fg = foreground_family("regions", 2, 408.0)
    assert isinstance(fg, RegionsForeground) and fg.param_names == ("beta_1", "beta_2",
                                                                     "beta_3")
    with pytest.raises(ConfigError, match="foreground.model = 'regions'.*templates"):
        fg.basis(FREQ)


def _cfg(extra: dict | None = None, **fg):
    data = {"sky": {"nside": 8, "index_map": "brightness_latitude"},
            "beam": {"kind": "gaussian"}, "freqs": {"step_mhz": 5.0},
            "noise": {"eta_max": 2.5}, "signal": {"model": "none"},
            "foreground": {"model": "regions", **fg}}
    for key, value in (extra or {}).items():
        data[key] = {**data.get(key, {}), **value}
    return config_from_dict(data)


def test_the_configuration_problem_samples_the_indices():
    """build_problem: theta = beta_1..beta_N with uniform BETA_PRIOR priors (an explicit
    [priors.beta_2] wins), the mock truth is the best fit, where ln L is largest."""
    from eorinfer.pipeline.problem import Problem

    prob = Problem.from_config(_cfg({"priors": {"beta_2": {"dist": "uniform", "min": 2.5,
                                                           "max": 2.7}}}, regions=2))
    assert prob.param_names == ("beta_1", "beta_2") and not prob.marginalised
    assert prob.resolved_priors["beta_1"] == {"dist": "uniform", "min": BETA_PRIOR[0],
                                              "max": BETA_PRIOR[1]}
    assert prob.resolved_priors["beta_2"]["min"] == 2.5
    best = np.array([prob.data.truth[n] for n in prob.param_names])
    assert 2.45 <= best[0] < best[1] <= 2.63  # flatter plane region first
    lnl = prob.likelihood.log_likelihood
    for step in np.eye(2) * 0.002:
        assert lnl(best) > max(lnl(best + step), lnl(best - step))


@pytest.mark.parametrize(("extra", "fg", "message"), [
    ({"noise": {"model": "fit"}}, {}, "foreground.model = 'regions' is not allowed"),
    ({"priors": {"a0": {"dist": "normal", "mean": 0.0, "sd": 1.0}}}, {}, "priors.a0"),
    ({"sky": {"index_map": None}}, {"regions": 3}, "foreground.regions = 3 is not allowed"),
    ({}, {"regions_index_map": "brightness_latitud"},
     "foreground.regions_index_map = 'brightness_latitud' is not allowed"),
])
def test_the_configuration_problem_refuses_what_it_cannot_fit(extra, fg, message):
    """Fitted noise, a coefficient prior of another family, more regions than index values, an
    unknown index map: one ConfigError naming the key."""
    from eorinfer.pipeline.problem import Problem

    with pytest.raises(ConfigError, match=message):
        Problem.from_config(_cfg(extra, **fg))


E2E_TOML = """
name = "regionsfit"
[beam]
kind = "gaussian"
width_index = 0.5
[sky]
nside = 8
index_map = "two_index.fits"
[freqs]
step_mhz = 5.0
[noise]
sigma_k = 0.01
[signal]
model = "gaussian"
params = {A = -150.0, nu0 = 75.0, sigma = 10.0, b = 0.0}
[foreground]
model = "regions"
regions = 2
[priors]
A = {dist = "uniform", min = -400.0, max = 0.0}
nu0 = {dist = "fixed", value = 75.0}
sigma = {dist = "fixed", value = 10.0}
b = {dist = "fixed", value = 0.0}
[sampler]
name = "dynesty"
progress = false
[sampler.dynesty]
nlive = 50
dlogz = 0.5
sample = "rslice"
"""


@pytest.mark.slow
def test_eorinfer_fit_end_to_end_with_the_true_regions(tmp_path):
    """`eorinfer fit` on a sky with two index values (an equatorial FITS index map), the 21 cm
    amplitude and both region indices sampled by dynesty: each posterior holds its true
    value (A = -150 mK, beta = 2.5 and 2.6) within 4 sd, ln Z is finite."""
    import healpy as hp

    from eorinfer.cli import main
    from eorinfer.products.result_io import read_result

    sky = make_sky(SkyConfig(nside=8))
    order = np.argsort(sky.t_ref_k, kind="stable")
    alpha = np.full(sky.npix, -2.6)
    alpha[order[sky.npix // 2:]] = -2.5
    hp.write_map(str(tmp_path / "two_index.fits"), alpha, coord="C", dtype=np.float64)
    (tmp_path / "fit.toml").write_text(E2E_TOML)
    out = tmp_path / "out"
    assert main(["fit", str(tmp_path / "fit.toml"), "--out", str(out), "--no-plots"]) == 0
    res = read_result(out / "dynesty.nc")
    assert tuple(res.param_names) == ("A", "beta_1", "beta_2")
    mean, sd = res.mean(), np.sqrt(np.diag(res.cov()))
    assert np.all(np.abs(mean - [-150.0, 2.5, 2.6]) < 4.0 * sd), (mean, sd)
    assert np.isfinite(res.logz)


def test_lst_resolved_problem_uses_each_bins_templates(tmp_path):
    """likelihood.lst_bins = 2 on a two-index sky: the joint problem has beta_r per bin, and
    each bin's model at the true indices is that bin's simulated (noiseless) foreground."""
    import healpy as hp

    from eorinfer.pipeline.problem import Problem

    sky, alpha = _two_index_sky(nside=8)
    path = tmp_path / "two.fits"
    hp.write_map(str(path), alpha, coord="C", dtype=np.float64)
    cfg = _cfg({"sky": {"index_map": str(path)}, "observation": {"lst_bins": 2},
                "likelihood": {"lst_bins": 2}}, regions=2)
    prob = Problem.from_config(cfg)
    assert prob.param_names == ("beta_1_lst0", "beta_2_lst0", "beta_1_lst1", "beta_2_lst1")
    t_fg = np.asarray(prob.data.meta["t_fg_k"], float)
    for k, part in enumerate(prob.likelihood.bins):
        got = part.model.foreground(np.array([2.5, 2.6]))
        assert np.max(np.abs(got / t_fg[k] - 1.0)) < 1e-10
    assert not np.allclose(t_fg[0], t_fg[1], rtol=1e-3)  # the bins do differ


def test_one_lst_bin_is_the_24h_problem():
    """likelihood.lst_bins = 1 takes the 24 h templates: ln L equals the 24 h problem's."""
    from eorinfer.pipeline.problem import Problem

    day = Problem.from_config(_cfg(regions=2))
    one = Problem.from_config(_cfg({"likelihood": {"lst_bins": 1}}, regions=2))
    assert one.param_names == day.param_names
    for beta in ([2.5, 2.6], [2.45, 2.62]):
        assert one.likelihood.log_likelihood(np.array(beta)) == day.likelihood.log_likelihood(
            np.array(beta))
