"""noise.model = "fit": the noise level as a parameter (sampled, or foreground marginalised)."""

import dataclasses
import math
from fractions import Fraction

import numpy as np
import pytest
from scipy import integrate

from eorinfer.config import load_config
from eorinfer.errors import ConfigError
from eorinfer.inference.likelihood import GaussianLikelihood
from eorinfer.inference.measured import weights_of
from eorinfer.inference.model import ForegroundBasis, SkyModel
from eorinfer.inference.noisefit import (
    DEFAULT_NOISE_PRIORS,
    FittedNoiseLikelihood,
    NoiseMarginalLikelihood,
)
from eorinfer.inference.priors import Normal
from eorinfer.inference.synthetic import SyntheticTruth, bundled_path
from eorinfer.pipeline.measured_data import load_measured
from eorinfer.pipeline.problem import build_problem
from eorinfer.signal.flattened import FlattenedGaussianModel
from tests.conftest import lnl_rounding

TRUTH = SyntheticTruth()
PHI = np.array([TRUTH.signal[n] for n in ("A", "nu0", "w", "tau_flat")])


def _data():
    cfg = load_config(None, ['noise.model="fit"'])
    return load_measured(cfg, bundled_path())


def _sky(d, family="edges_physical", degree=4):
    fg = ForegroundBasis(d.freq_mhz, family, degree, 75.0, -2.5)
    return SkyModel(d.freq_mhz, fg, FlattenedGaussianModel())


@pytest.mark.parametrize("fit_index", [False, True])
def test_full_likelihood_is_the_gaussian_at_that_sigma(fit_index):
    d = _data()
    sky = _sky(d, "edges_poly", 4)
    w = weights_of(d)
    like = FittedNoiseLikelihood(d.freq_mhz, d.t_k, sky, w, 75.0, fit_index)
    a, _ = sky.foreground.least_squares(d.t_k, d.sigma_k)
    rng = np.random.default_rng(1)
    batch = []
    for _ in range(4):
        s0, idx = rng.uniform(0.01, 0.05), rng.uniform(-1, 1) if fit_index else 0.0
        th = np.concatenate([PHI + rng.normal(0, 1, 4), a, [s0] + ([idx] if fit_index else [])])
        sigma = s0 * (d.freq_mhz / 75.0) ** idx / np.sqrt(w)
        gauss = GaussianLikelihood(d.freq_mhz, d.t_k, sky, sigma_k=sigma)
        ref = gauss(th[:9])
        # two code paths (the fused compiled ln L against numpy's): equal up to the rounding
        # of the 6000 K foreground sums (tests/conftest.py: lnl_rounding, ~1e-7 here, while
        # the fixed 1e-9 was 2.5e-13 of |ln L| ~ 4e3, below that rounding)
        tol = lnl_rounding(sky.foreground.matrix, th[4:9], sky(th[:9]), d.t_k, sigma,
                           gauss._const)
        assert like(th) == pytest.approx(ref, rel=0, abs=tol)
        batch.append(th)
    assert np.allclose(like(np.array(batch)), [like(t) for t in batch], atol=1e-9)
    bad = batch[0].copy()
    bad[9] = -0.01
    assert like(bad) == -np.inf


def _exact_ln_z(basis, y, ninv, mu_a, sd_a):
    """ln of the integral of N(y | B a, N) N(a | mu, diag sd^2) da in exact rational arithmetic."""
    n, m = basis.shape
    fb = [[Fraction(float(v)) for v in row] for row in basis]
    fn = [Fraction(float(v)) for v in ninv]
    r = [Fraction(float(y[i])) - sum(fb[i][j] * Fraction(float(mu_a[j])) for j in range(m))
         for i in range(n)]
    prec = [[sum(fb[i][j] * fn[i] * fb[i][k] for i in range(n)) + (
        1 / Fraction(float(sd_a[j])) ** 2 if j == k else 0) for k in range(m)] for j in range(m)]
    b = [sum(fb[i][j] * fn[i] * r[i] for i in range(n)) for j in range(m)]
    # Gaussian elimination: det and P^-1 b, exactly
    a = [row[:] + [b[j]] for j, row in enumerate(prec)]
    det = Fraction(1)
    for c in range(m):
        det *= a[c][c]
        for rr in range(c + 1, m):
            f = a[rr][c] / a[c][c]
            a[rr] = [x - f * z for x, z in zip(a[rr], a[c])]
    sol = [Fraction(0)] * m
    for c in reversed(range(m)):
        sol[c] = (a[c][m] - sum(a[c][k] * sol[k] for k in range(c + 1, m))) / a[c][c]
    quad = sum(fn[i] * r[i] * r[i] for i in range(n)) - sum(b[j] * sol[j] for j in range(m))
    ln2pi = math.log(2 * math.pi)
    return (-0.5 * n * ln2pi + 0.5 * float(np.sum(np.log(ninv))) - 0.5 * float(quad)
            - 0.5 * math.log(det) - float(np.sum(np.log(sd_a))))


@pytest.mark.parametrize("fit_index", [False, True])
def test_marginal_matches_exact_rational_arithmetic(fit_index):
    d = _data()
    sky = _sky(d)
    w = weights_of(d)
    a_ls, _ = sky.foreground.least_squares(d.t_k, d.sigma_k)
    mu = a_ls * (1 + 1e-4)  # prior centred off the data: the hard, cancelling case
    sd = np.abs(a_ls) * 0.1 + 1.0
    pri = [Normal(float(m_), float(s_)) for m_, s_ in zip(mu, sd)]
    like = NoiseMarginalLikelihood(d.t_k, sky, w, pri, 75.0, fit_index)
    for s0, idx in ((0.025, 0.3), (0.05, -0.5)):
        th = np.concatenate([PHI, [s0] + ([idx] if fit_index else [])])
        y = d.t_k - sky.signal_k(PHI[None])[0]
        ninv = w / (s0 * (d.freq_mhz / 75.0) ** (idx if fit_index else 0.0)) ** 2
        ref = _exact_ln_z(sky.foreground.matrix, y, ninv, mu, sd)
        assert like(th) == pytest.approx(ref, abs=1e-6)
        assert like(th[None])[0] == pytest.approx(like(th), abs=1e-9)


def test_marginal_is_the_integral_of_the_full_likelihood():
    """One coefficient: quadrature of L(a) pi(a) against the closed form, at a fitted level."""
    d = _data()
    sky = _sky(d, "linlog", 0)
    w = weights_of(d)
    prior = Normal(1750.0, 50.0)
    full = FittedNoiseLikelihood(d.freq_mhz, d.t_k, sky, w, 75.0)
    marg = NoiseMarginalLikelihood(d.t_k, sky, w, [prior], 75.0)
    s0 = 40.0  # a degree-0 foreground leaves a big residual: a large fitted level
    peak = max(float(full(np.concatenate([PHI, [a], [s0]]))) for a in np.linspace(1600, 1900,
                                                                                     301))

    def f(a):
        return math.exp(full(np.concatenate([PHI, [a], [s0]])) + float(prior.ln_prob(a)) - peak)

    val, _ = integrate.quad(f, 1400.0, 2100.0, points=[1750.0], limit=200, epsabs=0,
                            epsrel=1e-11)
    assert marg(np.append(PHI, s0)) == pytest.approx(peak + math.log(val), abs=1e-6)


def test_noise_level_posterior_on_the_synthetic_file_covers_the_truth():
    """1-D posterior of sigma0 (log-uniform prior) at the true trough, marginal foreground."""
    cfg = load_config("models/measured_example.toml")
    d = load_measured(cfg)
    like = build_problem(cfg, d).likelihood
    s = np.geomspace(0.015, 0.04, 2001)
    lp = np.array([like(np.append(PHI, v)) for v in s]) - np.log(s)  # + log-uniform prior
    p = np.exp(lp - lp.max())
    p /= np.trapezoid(p, s)
    mean = np.trapezoid(p * s, s)
    sd = math.sqrt(np.trapezoid(p * (s - mean) ** 2, s))
    assert abs(mean - TRUTH.sigma0_k) < 2 * sd
    assert 0.001 < sd < 0.004  # ~ sigma0 / sqrt(2 n): 112 channels


def test_configuration_rules_and_default_priors():
    base = ['noise.model="fit"', 'signal.model="none"', 'foreground.model="logpoly"',
            "foreground.degree=3", 'priors.foreground={dist="auto_foreground", width=100}']
    d = _data()
    with pytest.raises(ConfigError, match="marginalise_foreground"):
        build_problem(load_config(None, base + ["likelihood.marginalise_foreground=true"]), d)
    prob = build_problem(load_config(None, base), d)
    assert prob.likelihood.param_names[-1] == "sigma0_k"
    assert prob.priors.priors["sigma0_k"] == DEFAULT_NOISE_PRIORS["sigma0_k"]
    assert prob.resolved_priors["sigma0_k"]["dist"] == "loguniform"
    with pytest.raises(ConfigError, match="priors.sigma_index"):
        build_problem(load_config(None, base + ['priors.sigma_index={dist="uniform", min=-1, '
                                                'max=1}']), d)
    idx = build_problem(load_config(None, base + [
        "noise.fit_index=true", 'priors.sigma_index={dist="normal", mean=0, sd=0.5}']), d)
    assert idx.likelihood.param_names[-2:] == ("sigma0_k", "sigma_index")
    assert idx.priors.priors["sigma_index"] == Normal(0.0, 0.5)


@pytest.mark.slow
def test_samplers_recover_trough_and_noise_and_agree_with_the_given_noise_posterior(tmp_path):
    """dynesty and emcee on the bundled file: the truth within 2 sd; fitted ~ given noise."""
    from eorinfer.pipeline.fit import fit

    cfg = load_config("models/measured_example.toml", [
        "sampler.progress=false", "sampler.dynesty.nlive=200", "sampler.emcee.steps=2500"])
    res = fit(cfg, "both", tmp_path / "fitted", plots=False)
    truth = {**TRUTH.signal, "sigma0_k": TRUTH.sigma0_k}
    def stats(r):
        return dict(zip(r.param_names, r.mean())), dict(zip(r.param_names, r.std()))

    for name, r in res.items():
        mean, sd = stats(r)
        for p in ("A", "nu0", "w", "sigma0_k"):
            assert abs(mean[p] - truth[p]) < 2 * sd[p], (name, p, mean[p], sd[p])
    given = load_config("models/measured_example.toml", [
        "sampler.progress=false", "sampler.dynesty.nlive=200", 'noise.model="given"',
        f"noise.sigma_k={TRUTH.sigma0_k}", "priors.foreground.width=1000"])
    given = dataclasses.replace(given, priors={k: v for k, v in given.priors.items()
                                               if k != "sigma0_k"})
    (gm, gs), (fm, fs) = stats(fit(given, "dynesty", tmp_path / "given", plots=False)[
        "dynesty"]), stats(res["dynesty"])
    for p in ("A", "nu0", "w", "tau_flat"):
        err = math.hypot(fs[p], gs[p])
        assert abs(fm[p] - gm[p]) < err, (p, fm[p], gm[p], err)
        assert 0.6 < fs[p] / gs[p] < 1.6


def test_fitted_noise_parameters_count_as_free_in_the_sampling_checks():
    """noise.model = "fit" samples sigma0_k (and sigma_index): the walker check counts them."""
    from pathlib import Path

    from eorinfer.config import load_config
    from eorinfer.errors import ConfigError
    from eorinfer.pipeline.checks import check_sampling, free_parameters

    path = Path(__file__).resolve().parents[2] / "models" / "measured_example.toml"
    base = free_parameters(load_config(path, ["noise.model=auto"]))
    fitted = free_parameters(load_config(path, ["noise.model=fit", "noise.fit_index=true"]))
    assert fitted == base + ["sigma0_k", "sigma_index"]
    n = len(fitted)
    cfg = load_config(path, ["noise.model=fit", "noise.fit_index=true", "sampler.name=emcee",
                             f"sampler.emcee.walkers={2 * n - 2}"])
    with pytest.raises(ConfigError, match=f"at least 2 x ndim = {2 * n}"):
        check_sampling(cfg, channels=False, warn=False)
