"""LST-resolved joint fits: one 21 cm signal, the foreground of each LST bin its own (#25.1).

K = 1 is the 24 h fit bit for bit (likelihood values, a dynesty run's samples, the
configuration's problem); K > 1 on an exact linear-Gaussian toy is the analytic posterior
(density to round-off, a sampler's moments within MC errors); K = 4 bins whose spectral index
changes with LST are recovered by the joint fit where the 24 h fit of the same degree is
biased; the bin noise follows the radiometer equation with tau / K and each bin's sky.
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from toymodels import Amplitude, Trough  # noqa: E402

from eorinfer.config import config_from_dict  # noqa: E402
from eorinfer.errors import ConfigError, InputError  # noqa: E402
from eorinfer.inference.analytic import linear_gaussian_posterior  # noqa: E402
from eorinfer.inference.joint_lst import JointLSTLikelihood  # noqa: E402
from eorinfer.inference.likelihood import GaussianLikelihood  # noqa: E402
from eorinfer.inference.marginal import MarginalLikelihood  # noqa: E402
from eorinfer.inference.model import ForegroundBasis, SkyModel  # noqa: E402
from eorinfer.inference.priors import Normal, PriorSet, Uniform  # noqa: E402
from eorinfer.pipeline.observed_data import (  # noqa: E402
    lst_relative_noise,
    mock_data,
    read_spectrum_data,
)
from eorinfer.pipeline.problem import build_problem  # noqa: E402
from eorinfer.products.observed import LSTSpectra, write_observed_spectrum  # noqa: E402
from eorinfer.samplers.dynesty import DynestySampler  # noqa: E402

FREQ = np.arange(50.0, 101.0, 1.0)
X = np.log(FREQ / 75.0)
# the spectral index of each of 4 LST bins (skewed: the galactic plane up in one bin)
BETA = np.array([-2.45, -2.50, -2.55, -2.95])


def _roundoff(data, sigmas) -> float:
    """The round-off of chi^2 / 2 (nats): 10 eps sum (y / sigma)^2 over every bin."""
    return 10 * np.finfo(float).eps * sum(float(np.sum((y / s) ** 2))
                                          for y, s in zip(data, sigmas, strict=True))


def _linear_toy(n_bins: int, rng: np.random.Generator, degree: int = 2):
    """Linear signal template (A, mK) + a linlog foreground per bin + Gaussian noise."""
    fg = ForegroundBasis(FREQ, "linlog", degree, 75.0, -2.5)
    sky = SkyModel(FREQ, fg, Amplitude())
    fg_pri = [Normal(3000.0, 3000.0), Normal(0.0, 1500.0), Normal(0.0, 800.0)][: degree + 1]
    bins, data, sigmas = [], [], []
    for k in range(n_bins):
        a = np.r_[2500.0 + 300.0 * k, 40.0 * (k - 1), -30.0 + 20.0 * k][: degree + 1]
        t = sky(np.r_[-120.0, a])
        sigma = 0.02 * (1.0 + 0.2 * k) * np.ones_like(FREQ)
        y = t + sigma * rng.standard_normal(FREQ.size)
        bins.append(MarginalLikelihood(y, sky, sigma, fg_pri))
        data.append(y)
        sigmas.append(sigma)
    return sky, fg, fg_pri, bins, data, sigmas


def test_one_bin_is_the_bin_bitwise(rng):
    sky, _, _, bins, _, _ = _linear_toy(1, rng)
    joint = JointLSTLikelihood(bins, shared=sky.signal_names)
    theta = rng.uniform(-300.0, 0.0, size=(64, 1))
    assert joint.param_names == bins[0].param_names == ("A",)
    assert np.array_equal(joint.log_likelihood(theta), bins[0].log_likelihood(theta))
    for row in theta[:8]:
        assert joint.log_likelihood(row) == bins[0].log_likelihood(row)


def test_one_bin_dynesty_samples_bitwise(rng):
    sky, _, _, bins, _, _ = _linear_toy(1, rng)
    joint = JointLSTLikelihood(bins, shared=sky.signal_names)
    priors = PriorSet(("A",), {"A": Uniform(-400.0, 0.0)})
    sampler = DynestySampler(nlive=40, dlogz=1.0, mcse_replicates=4)
    one = sampler.run(bins[0], priors, seed=3)
    both = sampler.run(joint, priors, seed=3)
    assert np.array_equal(one.samples, both.samples)
    assert np.array_equal(one.weights, both.weights)
    assert np.array_equal(one.log_likelihood, both.log_likelihood)
    assert one.logz == both.logz


def test_sum_of_bins_batch_and_one_vector(rng):
    sky, _, _, bins, data, sigmas = _linear_toy(3, rng)
    joint = JointLSTLikelihood(bins, shared=sky.signal_names)
    theta = rng.uniform(-300.0, 0.0, size=(16, 1))
    want = sum(b.log_likelihood(theta) for b in bins)
    assert np.array_equal(joint.log_likelihood(theta), want)  # the same sum, in bin order
    one = sum(b.log_likelihood(theta[5]) for b in bins)
    assert joint.log_likelihood(theta[5]) == one
    # a one-vector call differs from the batch row by the round-off of chi^2 only
    assert abs(one - want[5]) < _roundoff(data, sigmas)
    assert joint.bin_log_likelihoods(theta).shape == (16, 3)


def _analytic(fg, data, sigmas, fg_pri, mu_a, sd_a):
    """The joint linear-Gaussian posterior of (A, a_bin0, a_bin1, ...) in closed form."""
    n_bins, n_f, m = len(data), FREQ.size, fg.degree + 1
    template = 1e-3 * Amplitude()(FREQ, np.array([1.0]))
    design = np.zeros((n_bins * n_f, 1 + n_bins * m))
    for k in range(n_bins):
        rows = slice(k * n_f, (k + 1) * n_f)
        design[rows, 0] = template
        design[rows, 1 + k * m: 1 + (k + 1) * m] = fg.matrix
    mean0 = np.r_[mu_a, np.tile([p.mean for p in fg_pri], n_bins)]
    sd0 = np.r_[sd_a, np.tile([p.sd for p in fg_pri], n_bins)]
    return linear_gaussian_posterior(design, np.concatenate(data), np.concatenate(sigmas),
                                     mean0, sd0)


def test_three_bins_density_is_the_analytic_posterior(rng):
    """ln Z_joint(A) + ln pi(A) - ln Z = the analytic posterior density (round-off only)."""
    sky, fg, fg_pri, bins, data, sigmas = _linear_toy(3, rng)
    joint = JointLSTLikelihood(bins, shared=sky.signal_names)
    mu_a, sd_a = -100.0, 60.0
    post = _analytic(fg, data, sigmas, fg_pri, mu_a, sd_a)
    mean, sd = post.mean[0], math.sqrt(post.cov[0, 0])
    grid = mean + sd * np.linspace(-4, 4, 9)[:, None]
    ln_prior = Normal(mu_a, sd_a).ln_prob(grid[:, 0])
    ln_post = joint.log_likelihood(grid) + ln_prior - post.logz
    want = -0.5 * ((grid[:, 0] - mean) / sd) ** 2 - math.log(sd * math.sqrt(2 * math.pi))
    assert np.allclose(ln_post, want, rtol=0, atol=_roundoff(data, sigmas))


@pytest.mark.slow  # ~5 s of dynesty; the exact density check above is the fast one
def test_three_bins_sampled_posterior_within_mc_errors(rng):
    sky, fg, fg_pri, bins, data, sigmas = _linear_toy(3, rng)
    joint = JointLSTLikelihood(bins, shared=sky.signal_names)
    mu_a, sd_a = -100.0, 60.0
    post = _analytic(fg, data, sigmas, fg_pri, mu_a, sd_a)
    res = DynestySampler(nlive=150, dlogz=0.1, mcse_replicates=4).run(
        joint, PriorSet(("A",), {"A": Normal(mu_a, sd_a)}), seed=5)
    draws = res.equal_weight(np.random.default_rng(1))[:, 0]
    sd = math.sqrt(post.cov[0, 0])
    ess = float(res.meta.get("ess", draws.size)) if np.isfinite(
        res.meta.get("ess", np.nan)) else draws.size / 2
    assert abs(draws.mean() - post.mean[0]) < 4 * sd / math.sqrt(ess)
    assert abs(draws.std() / sd - 1) < 4 / math.sqrt(2 * ess)
    assert abs(res.logz - post.logz) < 4 * max(res.logzerr, 0.1)


def _lst_sky() -> np.ndarray:
    """4 log-quadratic bin skies whose index changes with LST (their mean is not one)."""
    return np.array([3000.0 * np.exp(b * X + 0.05 * X**2) for b in BETA])


def _grid_posterior(like, lo=-400.0, hi=100.0, n=2001):
    """Posterior mean and sd of A under a uniform prior, by quadrature on a grid."""
    grid = np.linspace(lo, hi, n)[:, None]
    lnl = np.asarray(like.log_likelihood(grid))
    w = np.exp(lnl - lnl.max())
    w /= w.sum()
    mean = float(w @ grid[:, 0])
    return mean, float(math.sqrt(w @ (grid[:, 0] - mean) ** 2))


def test_lst_varying_foreground_recovered_jointly_not_in_24h(rng):
    """K = 4, index -2.45..-2.95 with LST: joint logpoly-2 unbiased, 24 h logpoly-2 biased.

    Measured (the default test seed): A = -145.2 +- 3.9 mK joint, -55.1 +- 3.9 mK from the
    24 h average with the same degree (24 sd off); the 24 h fit needs degree 3-4 (-146.5 +- 5.9,
    -152.4 +- 7.7) and then is 1.5-2 times wider than the joint degree-2 fit. Over four seeds
    the joint fit is within 1.7 sd of -150, the 24 h degree-2 fit 22-24 sd off.
    """
    sky_k = _lst_sky()
    fg = ForegroundBasis(FREQ, "logpoly", 2, 75.0)
    model = SkyModel(FREQ, fg, Amplitude())
    sig = 1e-3 * Amplitude()(FREQ, np.array([-150.0]))
    rel = 2e-6 * math.sqrt(4)  # each bin has a quarter of the time
    pri = [Normal(8.0, 2.0), Normal(-2.5, 0.5), Normal(0.0, 1.0)]
    bins = []
    for k in range(4):
        t = sky_k[k] + sig
        sigma = t * rel
        bins.append(MarginalLikelihood(t + sigma * rng.standard_normal(FREQ.size), model,
                                       sigma, pri, importance_samples=0))
    t24 = sky_k.mean(axis=0) + sig
    s24 = t24 * 2e-6
    day = MarginalLikelihood(t24 + s24 * rng.standard_normal(FREQ.size), model, s24, pri,
                             importance_samples=0)
    m_joint, sd_joint = _grid_posterior(JointLSTLikelihood(bins, shared=("A",)))
    m_day, sd_day = _grid_posterior(day, -2000.0, 2000.0, 8001)
    assert abs(m_joint + 150.0) < 3 * sd_joint
    assert abs(m_day + 150.0) > 10 * sd_day


def _cfg(**sections):
    base = {"beam": {"kind": "gaussian"}, "sky": {"nside": 8},
            "signal": {"model": "gaussian", "params": {"A": -150.0, "nu0": 75.0,
                                                       "sigma": 10.0, "b": 0.0}},
            "foreground": {"model": "logpoly", "degree": 3},
            "likelihood": {"marginalise_foreground": True, "importance_samples": 0},
            "priors": {"A": {"dist": "uniform", "min": -400.0, "max": 0.0},
                       "nu0": {"dist": "uniform", "min": 55.0, "max": 95.0},
                       "sigma": {"dist": "uniform", "min": 3.0, "max": 30.0},
                       "b": {"dist": "fixed", "value": 0.0}}}
    for name, values in sections.items():
        base[name] = {**base.get(name, {}), **values}
    return config_from_dict(base)


def test_config_k1_problem_equals_24h_bitwise():
    sky = 3000.0 * (FREQ / 75.0) ** -2.5
    cfg0 = _cfg(freqs={"start_mhz": 50.0, "stop_mhz": 100.0, "step_mhz": 1.0})
    cfg1 = dataclasses.replace(cfg0, likelihood=dataclasses.replace(cfg0.likelihood,
                                                                    lst_bins=1))
    p0 = build_problem(cfg0, mock_data(cfg0, sky, FREQ))
    d1 = mock_data(cfg1, sky, FREQ)
    p1 = build_problem(cfg1, d1)
    assert isinstance(d1, LSTSpectra) and d1.n_bins == 1
    assert p1.param_names == p0.param_names and p1.resolved_priors == p0.resolved_priors
    theta = np.random.default_rng(2).uniform([-300, 60, 5, 0], [-10, 90, 25, 0], (32, 4))
    assert np.array_equal(p1.likelihood.log_likelihood(theta),
                          p0.likelihood.log_likelihood(theta))
    assert p1.likelihood.log_likelihood(theta[0]) == p0.likelihood.log_likelihood(theta[0])


def test_config_k4_problem_is_the_sum_of_its_bins(tmp_path):
    cfg = _cfg(freqs={"start_mhz": 50.0, "stop_mhz": 100.0, "step_mhz": 1.0},
               likelihood={"lst_bins": 4}, noise={"eta_max": 2.5})
    data = mock_data(cfg, _lst_sky(), FREQ)
    prob = build_problem(cfg, data)
    assert prob.param_names == ("A", "nu0", "sigma")
    theta = np.array([[-150.0, 75.0, 10.0, 0.0], [-100.0, 70.0, 12.0, 0.0]])
    fg = ForegroundBasis(FREQ, "logpoly", 3, 75.0)
    sky_model = SkyModel(FREQ, fg, prob.sky_model.signal)
    want = 0.0
    for k in range(4):
        b = data.bin(k)
        sigma = b.t_k * b.rel_noise  # noise.temperature = "data"
        want = want + MarginalLikelihood(b.t_k, sky_model, sigma, list(prob.fg_priors),
                                         importance_samples=0).log_likelihood(theta)
    assert np.allclose(prob.likelihood.log_likelihood(theta), want, rtol=0, atol=1e-8)
    # the netCDF cube (lst, freq) reads back the same spectra and problem
    path = write_observed_spectrum(data, tmp_path / "observed.nc")
    back = read_spectrum_data(path, cfg)
    assert isinstance(back, LSTSpectra)
    assert np.array_equal(back.t_k, data.t_k) and np.array_equal(back.sigma_k, data.sigma_k)
    assert back.truth == data.truth and np.array_equal(back.lst_hours, data.lst_hours)
    assert np.array_equal(build_problem(cfg, back).likelihood.log_likelihood(theta),
                          prob.likelihood.log_likelihood(theta))


def test_sampled_coefficients_are_named_per_bin():
    cfg = _cfg(freqs={"start_mhz": 50.0, "stop_mhz": 100.0, "step_mhz": 1.0},
               likelihood={"lst_bins": 2, "marginalise_foreground": False},
               noise={"eta_max": 2.5}, priors={"foreground": {"dist": "smooth_foreground"}})
    data = mock_data(cfg, _lst_sky()[:2], FREQ)
    prob = build_problem(cfg, data)
    assert prob.param_names == ("A", "nu0", "sigma", *[f"a{i}_lst{k}" for k in range(2)
                                                       for i in range(4)])
    assert isinstance(prob.likelihood.bins[0], GaussianLikelihood)
    theta = np.array([data.truth[n] if n in data.truth else 0.0 for n in prob.priors.names])
    got = prob.likelihood.log_likelihood(theta)
    want = sum(b.log_likelihood(prob.likelihood.bin_theta(theta, k))
               for k, b in enumerate(prob.likelihood.bins))
    assert got == pytest.approx(want, abs=1e-9)


def test_bin_noise_is_the_radiometer_equation_with_tau_over_k():
    """A single element: sigma_k = T_k (1 + T_rcv / T_k) sqrt(K) / sqrt(dnu tau)."""
    cfg = _cfg(freqs={"start_mhz": 50.0, "stop_mhz": 100.0, "step_mhz": 1.0},
               likelihood={"lst_bins": 4}, noise={"receiver_temperature_k": 250.0})
    sky_k = _lst_sky()
    rel = lst_relative_noise(cfg, FREQ, sky_k.mean(axis=0), sky_k)
    dnu_tau = 1e6 * cfg.observation.integration_days * 86400.0
    want = (1.0 + 250.0 / sky_k) * math.sqrt(4) / math.sqrt(dnu_tau)
    assert np.allclose(rel, want, rtol=1e-12, atol=0)
    day = dataclasses.replace(cfg, likelihood=dataclasses.replace(cfg.likelihood,
                                                                  lst_noise="day"))
    f24 = 1.0 + 250.0 / sky_k.mean(axis=0)
    assert np.allclose(lst_relative_noise(day, FREQ, sky_k.mean(axis=0), sky_k),
                       np.broadcast_to(f24 * 2 / math.sqrt(dnu_tau), sky_k.shape), rtol=1e-12)


def _design_case(size: int):
    from eorinfer.pipeline.tolerance_inputs import gaussian_taper_design

    cfg = _cfg(freqs={"start_mhz": 50.0, "stop_mhz": 100.0, "step_mhz": 10.0},
               likelihood={"lst_bins": 4}, design={"nside": 8})
    return cfg, gaussian_taper_design(size, 2.0, cfg.freqs.grid())


def test_design_bin_noise_of_one_antenna_is_the_element_formula():
    """One antenna's exact per-bin factor is 1 + T_rcv / T_ant,k, and sigma_k scales with it."""
    from eorinfer.pipeline.observed_data import design_lst_noise

    cfg, design = _design_case(1)
    parts = design_lst_noise(cfg, design, 4)
    t_ant = np.array([p.t_ant_k for p in parts])
    f_k = np.array([p.noise_factor for p in parts])
    assert np.allclose(f_k, 1.0 + 250.0 / t_ant, rtol=1e-12, atol=0)
    assert np.ptp(f_k, axis=0).max() > 0.01  # the factor changes with LST by > 1 %
    freq = design.freq_mhz
    with_24h = dataclasses.replace(design, noise_factor=f_k.mean(axis=0))
    rel = lst_relative_noise(cfg, freq, t_ant.mean(axis=0), t_ant, with_24h)
    dnu_tau = 10e6 * cfg.observation.integration_days * 86400.0
    assert np.allclose(rel, f_k * 2.0 / math.sqrt(dnu_tau), rtol=1e-12, atol=0)


@pytest.mark.slow  # the 3 x 3 sky covariance at 4 LSTs, twice (4-8 s at load ~7)
def test_design_bins_combine_into_the_24h_factor():
    """A 3 x 3 design's bins combine (day-mean variance over day-mean E[S_sky]) into its 24 h
    factor with design.noise_lst_bins = K (the same LST centres)."""
    from eorinfer.design.pruned import design_noise
    from eorinfer.design.sky_covariance import ExactNoiseInputs
    from eorinfer.pipeline.observed_data import design_lst_noise

    cfg, design = _design_case(3)
    parts = design_lst_noise(cfg, design, 4)
    inputs = dataclasses.replace(ExactNoiseInputs.from_sections(
        cfg.sky, cfg.site, cfg.beam, cfg.noise, cfg.design, cfg.array), noise_lst_bins=4)
    f_24 = design_noise(inputs, design, design.weights, design.kept,
                        design.freq_mhz)["noise_factor"]
    combined = (np.sqrt(np.mean([p.variance for p in parts], axis=0))
                / np.mean([p.e_sky for p in parts], axis=0))
    assert np.allclose(combined, f_24, rtol=1e-12, atol=0)


def test_refusals():
    from eorinfer.pipeline.tolerance import run_tolerance

    cfg = _cfg(likelihood={"lst_bins": 4})
    with pytest.raises(ConfigError, match="observation.lst_bins = 4"):
        mock_data(cfg)
    with pytest.raises(ConfigError, match="observation.lst_bins = 4 for eorinfer tolerance"):
        run_tolerance(cfg)  # it fits 24 h spectra
    day = mock_data(_cfg(freqs={"start_mhz": 50.0, "stop_mhz": 100.0, "step_mhz": 1.0}),
                    3000.0 * (FREQ / 75.0) ** -2.5, FREQ)
    with pytest.raises(ConfigError, match="data with 4 LST bins"):
        build_problem(cfg, day)
    with pytest.raises(InputError, match="shape"):
        LSTSpectra(FREQ, np.array([1.0, 2.0]), np.ones((3, FREQ.size)), 0.1)
    sky, *_ = _linear_toy(1, np.random.default_rng(0))
    with pytest.raises(ConfigError):
        JointLSTLikelihood([GaussianLikelihood(FREQ, np.ones(FREQ.size), SkyModel(
            FREQ, ForegroundBasis(FREQ, "linlog", 1, 75.0, -2.5), Trough()), sigma_k=1.0)],
            shared=("nope",))


FIT_TOML = """
name = "jointlst"
[beam]
kind = "gaussian"
[sky]
nside = 8
[freqs]
step_mhz = 2.0
[noise]
eta_max = 2.5
[signal]
model = "gaussian"
params = {A = -150.0, nu0 = 75.0, sigma = 10.0, b = 0.0}
[foreground]
model = "logpoly"
degree = 4
[likelihood]
marginalise_foreground = true
[priors.foreground]
dist = "smooth_foreground"
width = 1000
[priors]
A = {dist = "uniform", min = -400.0, max = 0.0}
nu0 = {dist = "uniform", min = 55.0, max = 95.0}
sigma = {dist = "uniform", min = 3.0, max = 30.0}
b = {dist = "fixed", value = 0.0}
[sampler]
progress = false
[sampler.dynesty]
nlive = 50
dlogz = 1.0
"""


@pytest.mark.slow  # three short dynesty fits through the pipeline (55 s at load ~7)
def test_fit_k1_equals_24h_fit_and_k4_files(tmp_path):
    from eorinfer.config import load_config
    from eorinfer.pipeline.fit import fit
    from eorinfer.products.result_io import read_result

    (tmp_path / "fit.toml").write_text(FIT_TOML)
    runs = {}
    for k, extra in ((0, []), (1, ["likelihood.lst_bins=1"]),
                     (4, ["likelihood.lst_bins=4", "observation.lst_bins=4"])):
        cfg = load_config(tmp_path / "fit.toml", extra)
        runs[k] = fit(cfg, "dynesty", tmp_path / f"k{k}", plots=k != 0)["dynesty"]
    assert np.array_equal(runs[0].samples, runs[1].samples)
    assert np.array_equal(runs[0].weights, runs[1].weights) and runs[0].logz == runs[1].logz
    back = read_result(tmp_path / "k4" / "dynesty.nc")
    assert back.meta["lst_bins"] == 4 and len(back.meta["lst_hours"]) == 4
    assert back.param_names == ("A", "nu0", "sigma")
    assert isinstance(read_spectrum_data(tmp_path / "k4" / "observed.nc"), LSTSpectra)
    assert (tmp_path / "k4" / "recovery.png").is_file()
    from eorinfer.pipeline.problem import problem_from_run

    again = problem_from_run(tmp_path / "k4")  # config_complete.toml on observed.nc
    assert again.likelihood.n_bins == 4 and again.param_names == ("A", "nu0", "sigma")


@pytest.mark.slow  # six short dynesty evidences (12-20 s at load ~7)
def test_compare_k1_equals_24h_and_k4_counts_every_bin(tmp_path):
    from eorinfer.pipeline.compare import compare_from_config

    study = {"degrees": [3], "signal_models": ["none"], "seeds": [1], "width_factors": [1.0],
             "sampler": {"dynesty": {"nlive": 50, "dlogz": 1.0}}}
    rows = {}
    for k in (0, 1, 4):
        cfg = _cfg(freqs={"step_mhz": 2.0}, noise={"eta_max": 2.5}, compare=study,
                   likelihood={"lst_bins": k}, observation={"lst_bins": k if k > 1 else 0},
                   sampler={"dynesty": {"sample": "unif"}})
        out = compare_from_config(cfg, tmp_path / f"k{k}", progress=False)
        rows[k] = {r["model"]: r for r in out["rows"]}
    def same(a, b):  # equal values, NaN equal to NaN
        return a == b or (isinstance(a, float) and isinstance(b, float) and math.isnan(a)
                          and math.isnan(b))

    for model, row in rows[0].items():
        assert row.keys() == rows[1][model].keys()
        assert all(same(v, rows[1][model][key]) for key, v in row.items() if key != "wall_s")
    ref, none = rows[4]["gaussian, degree 3"], rows[4]["none, degree 3"]
    assert ref["k"] == 3 + 4 * 4 and none["k"] == 4 * 4  # the coefficients of every bin
    assert none["ln_bayes_vs_reference"] < -20  # a 150 mK trough: decisively there


def test_simulator_lst_file_as_data(tmp_path):
    """An `eorinfer simulate` file with t_lst_k is K noiseless bins; data.band_mhz cuts all."""
    from eorinfer.pipeline.measured_data import load_measured
    from eorinfer.products.spectrum import SimulatedSpectrum, write_spectrum

    sky_k = _lst_sky()
    path = write_spectrum(SimulatedSpectrum(FREQ, sky_k.mean(axis=0), np.arange(4) * 6.0 + 3.0,
                                            sky_k), tmp_path / "spectrum.nc")
    cfg = _cfg(freqs={"start_mhz": 50.0, "stop_mhz": 100.0, "step_mhz": 1.0},
               likelihood={"lst_bins": 4}, noise={"receiver_temperature_k": 250.0})
    data = read_spectrum_data(path, cfg)
    assert isinstance(data, LSTSpectra) and np.array_equal(data.t_k, sky_k)
    assert np.allclose(data.sigma_k, sky_k * lst_relative_noise(cfg, FREQ, sky_k.mean(axis=0),
                                                                sky_k), rtol=1e-14)
    day = read_spectrum_data(path, dataclasses.replace(
        cfg, likelihood=dataclasses.replace(cfg.likelihood, lst_bins=0)))
    assert not isinstance(day, LSTSpectra)  # K = 0: the 24 h average, as before
    banded = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, band_mhz=(60.0, 90.0)))
    cut = load_measured(banded, path)
    assert isinstance(cut, LSTSpectra) and cut.t_k.shape == (4, 31)
    assert np.array_equal(cut.t_k, sky_k[:, 10:41])
    assert build_problem(banded, cut).param_names == ("A", "nu0", "sigma")
