"""Both sampler adapters against analytic truth, in units of their own Monte Carlo error."""

import numpy as np
import pytest
from conftest import get_rng
from scipy import stats

from eorinfer.inference.analytic import linear_gaussian_posterior
from eorinfer.inference.likelihood import LinearGaussianLikelihood, ZeroLikelihood
from eorinfer.inference.priors import Fixed, LogUniform, Normal, PriorSet, Uniform
from eorinfer.samplers.dynesty import DynestySampler
from eorinfer.samplers.emcee import EmceeSampler

FACTORIES = {
    "emcee": lambda: EmceeSampler(walkers=24, steps=1500),
    "dynesty": lambda: DynestySampler(nlive=300, dlogz=0.05),
}


def linear_gaussian_problem(rng):
    """ln T = a0 + a1 x + a2 x^2 (x = ln(nu/75 MHz)), Gaussian noise in ln T, normal priors."""
    freq = np.arange(50.0, 111.0, 2.0)
    x = np.log(freq / 75.0)
    design = np.vander(x, 3, increasing=True)
    truth = np.array([7.6, -2.55, 0.15])
    sigma = np.full(freq.size, 0.02)
    y = design @ truth + sigma * rng.standard_normal(freq.size)
    like = LinearGaussianLikelihood(design, y, sigma)
    mu, sd = np.array([7.5, -2.5, 0.0]), np.array([0.5, 0.5, 1.0])
    priors = PriorSet(like.param_names, {n: Normal(m, s) for n, m, s in
                                         zip(like.param_names, mu, sd)})
    return like, priors, linear_gaussian_posterior(design, y, sigma, mu, sd)


def check_recovers_linear_gaussian(factory, seed=1):
    like, priors, exact = linear_gaussian_problem(get_rng(5))
    res = factory().run(like, priors, seed=seed)
    sd_exact = np.sqrt(np.diag(exact.cov))
    ess = max(res.ess() if res.is_weighted else res.samples.shape[0]
              / max(1.0, float(np.max(res.meta["tau"]))), 50.0)
    # mean: within 4 Monte Carlo standard errors
    assert np.all(np.abs(res.mean() - exact.mean) < 4 * sd_exact / np.sqrt(ess)), \
        (res.mean(), exact.mean, ess)
    # sd: relative error of an sd estimate is ~ 1/sqrt(2 ESS)
    assert np.all(np.abs(res.std() / sd_exact - 1) < 4 / np.sqrt(2 * ess) + 0.02)
    # correlations, which are strong here
    corr = res.cov() / np.outer(res.std(), res.std())
    corr_exact = exact.cov / np.outer(sd_exact, sd_exact)
    assert np.max(np.abs(corr - corr_exact)) < 4 / np.sqrt(ess) + 0.02
    # KS against the analytic marginal of each parameter (thinned to about ESS points)
    eq = res.equal_weight()
    step = max(1, int(eq.shape[0] / ess))
    for j in range(3):
        p = stats.kstest(eq[::step, j], "norm", args=(exact.mean[j], sd_exact[j])).pvalue
        assert p > 1e-3
    return res, exact


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_recovers_linear_gaussian(name):
    res, exact = check_recovers_linear_gaussian(FACTORIES[name])
    if name == "emcee":
        assert 0.1 < res.meta["acceptance"] < 0.9
        tau = np.asarray(res.meta["tau"])
        assert np.all(np.isfinite(tau)) and np.all(tau > 1)
        assert res.meta["converged"] == (res.meta["n_steps"] > 50 * tau.max())
    else:
        assert abs(res.logz - exact.logz) < 4 * res.logzerr, (res.logz, exact.logz, res.logzerr)


def mixed_priors():
    names = ("u", "lu", "n", "f")
    return PriorSet(names, {"u": Uniform(-1.0, 3.0), "lu": LogUniform(0.1, 100.0),
                            "n": Normal(5.0, 2.0), "f": Fixed(1.5)})


@pytest.mark.parametrize("name", sorted(FACTORIES))
def test_zero_likelihood_returns_the_prior(name):
    priors = mixed_priors()
    like = ZeroLikelihood(priors.names)
    sampler = EmceeSampler(walkers=24, steps=1200) if name == "emcee" else \
        DynestySampler(nlive=300, dlogz=0.01)
    res = sampler.run(like, priors, seed=3)
    assert res.param_names == ("u", "lu", "n")
    ref = priors.sample(5000, get_rng(9))
    eq = res.equal_weight()
    if name == "emcee":
        tau = float(np.max(res.meta["tau"]))
        eq = eq[:: max(1, int(tau))]
    else:
        eq = eq[:: max(1, int(eq.shape[0] / res.ess()))]
    for j in range(3):
        p = stats.ks_2samp(eq[:, j], ref[:, j]).pvalue
        assert p > 1e-3, (priors.free_names[j], p)
