"""Both sampler adapters against analytic truth, in units of their own Monte Carlo error."""

import os

import numpy as np
import pytest
from scipy import stats

from eorinfer.inference.analytic import linear_gaussian_posterior
from eorinfer.inference.likelihood import LinearGaussianLikelihood, ZeroLikelihood
from eorinfer.inference.priors import Fixed, LogUniform, Normal, PriorSet, Uniform
from eorinfer.samplers.dynesty import DynestySampler
from eorinfer.samplers.emcee import EmceeSampler


def get_rng(offset: int = 0) -> np.random.Generator:
    """The suite's seeded Generator (tests/conftest.py's rule), defined here: ``from conftest
    import`` picks whichever conftest module Python imported first under that name, which
    depends on the files pytest is given."""
    return np.random.default_rng(int(os.environ.get("EORINFER_TEST_SEED", "20231213")) + offset)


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


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n == "dynesty"
                                  else n for n in sorted(FACTORIES)])
def test_recovers_linear_gaussian(name):  # dynesty's exact check in the default suite:
    # tests/samplers/test_dynesty_runs.py::test_merged_runs_recover_the_exact_posterior_and_evidence
    res, exact = check_recovers_linear_gaussian(FACTORIES[name])
    if name == "emcee":
        assert 0.1 < res.meta["acceptance"] < 0.9
        tau = np.asarray(res.meta["tau"])
        assert np.all(np.isfinite(tau)) and np.all(tau > 1)
        conv = res.meta["convergence"]
        assert res.meta["converged"] == conv["converged"] == (not conv["reasons"])
        if res.meta["converged"]:
            assert res.meta["n_steps"] > 50 * tau.max()
            assert all(d["rhat"] < 1.01 and d["ess_tail"] >= 400
                       for d in conv["per_parameter"].values())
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


class _LogNormalLikelihood:
    """ln L = -(ln x - mu)^2 / (2 s^2) in one parameter (posterior of ln x: N(mu, s) truncated
    to the log-uniform prior's range, far inside it here)."""

    param_names = ("x",)

    def __init__(self, mu=2.0, s=1.5):
        self.mu, self.s = mu, s

    def log_likelihood(self, theta):
        th = np.asarray(theta, float)
        v = -0.5 * ((np.log(th[..., 0]) - self.mu) / self.s) ** 2
        return float(v) if th.ndim == 1 else v


@pytest.mark.parametrize("log_space", [True, False])
def test_emcee_log_space_recovers_a_posterior_over_decades(log_space):
    like = _LogNormalLikelihood()
    priors = PriorSet(("x",), {"x": LogUniform(1e-4, 1e6)})
    res = EmceeSampler(walkers=16, steps=2000, log_space=log_space).run(like, priors, seed=4)
    tau = float(np.max(res.meta["tau"]))
    ln_x = np.log(res.samples[:, 0])
    ess = max(ln_x.size / tau, 20.0)
    # the walk is in ln x exactly when asked, and the result is reported in x
    assert res.meta["log_space"] == (["x"] if log_space else [])
    assert np.all(res.samples > 0)
    # the reported log likelihood is the likelihood of the reported (x) samples
    np.testing.assert_allclose(res.log_likelihood, like.log_likelihood(res.samples), atol=1e-9)
    np.testing.assert_allclose(res.log_prior, priors.ln_prob(res.samples), atol=1e-12)
    if log_space:
        assert abs(ln_x.mean() - like.mu) < 4 * like.s / np.sqrt(ess)
        assert abs(ln_x.std() / like.s - 1) < 4 / np.sqrt(2 * ess) + 0.02


@pytest.mark.slow
def test_emcee_log_space_mixes_faster_than_linear_coordinates():
    like = _LogNormalLikelihood(mu=1.0, s=3.0)  # spread over +-6 decades
    priors = PriorSet(("x",), {"x": LogUniform(1e-4, 1e6)})
    taus = {}
    for log_space in (True, False):  # measured: tau 24-27 in ln x, 54 in x (two seeds)
        taus[log_space] = np.mean([
            float(np.max(EmceeSampler(walkers=16, steps=2000, log_space=log_space)
                         .run(like, priors, seed=seed).meta["tau"])) for seed in (5, 6)])
    assert taus[True] < 0.7 * taus[False], taus
