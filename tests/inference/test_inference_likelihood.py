import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from scipy.special import logsumexp

sys.path.insert(0, str(Path(__file__).parent))
from toymodels import Trough  # noqa: E402

from eorinfer.errors import InputError  # noqa: E402
from eorinfer.inference.analytic import linear_gaussian_posterior  # noqa: E402
from eorinfer.inference.likelihood import GaussianLikelihood  # noqa: E402
from eorinfer.inference.marginal import MarginalLikelihood  # noqa: E402
from eorinfer.inference.model import ForegroundBasis, SkyModel  # noqa: E402
from eorinfer.inference.priors import Normal  # noqa: E402

FREQ = np.arange(50.0, 111.0)


def _sky(family, degree):
    return SkyModel(FREQ, ForegroundBasis(FREQ, family, degree, 75.0), Trough())


def _data(model, theta, rel, rng):
    t = model(theta)
    return t + t * rel * rng.standard_normal(FREQ.size), t * rel


def test_gaussian_likelihood_is_the_normal_log_density(rng):
    sky = _sky("logpoly", 3)
    theta = np.array([-150.0, 72.0, 8.0, np.log(2000.0), -2.5, 0.05, 0.01])
    d, sig = _data(sky, theta, 1e-4, rng)
    like = GaussianLikelihood(FREQ, d, sky, sigma_k=sig)
    assert like(theta) == pytest.approx(stats.norm.logpdf(d, sky(theta), sig).sum(), rel=1e-12)
    batch = theta + np.outer(np.linspace(0, 1, 5), np.r_[10.0, 0, 0, 1e-4, 0, 0, 0])
    assert np.allclose(like(batch), [like(b) for b in batch], rtol=1e-12)
    # sigma from the model temperature: sigma(theta) = T(theta) Delta_rel, with -sum ln sigma
    rel = np.full(FREQ.size, 1e-4)
    lm = GaussianLikelihood(FREQ, d, sky, rel_noise=rel, temperature="model")
    ref = stats.norm.logpdf(d, sky(batch[2]), sky(batch[2]) * rel).sum()
    assert lm(batch[2]) == pytest.approx(ref, rel=1e-12)


def test_linear_marginal_is_the_analytic_evidence(rng):
    sky = _sky("linlog", 3)
    theta = np.array([-150.0, 72.0, 8.0, 1500.0, -40.0, 20.0, 5.0])
    d, sig = _data(sky, theta, 1e-4, rng)
    pri = [Normal(m, s) for m, s in zip([1500, -40, 20, 5], [10, 10, 10, 10])]
    ml = MarginalLikelihood(d, sky, sig, pri)
    for phi in ([-150.0, 72.0, 8.0], [-100.0, 65.0, 12.0]):
        y = d - 1e-3 * Trough()(FREQ, np.array(phi))
        exact = linear_gaussian_posterior(sky.foreground.matrix, y, sig,
                                          np.array([p.mean for p in pri]),
                                          np.array([p.sd for p in pri])).logz
        assert ml(np.array(phi)) == pytest.approx(exact, abs=1e-8)


def test_logpoly_marginal_matches_brute_force_integration(rng):
    """Degree 1 (two coefficients): integrate L(a) pi(a) on a fine grid around the mode."""
    sky = _sky("logpoly", 1)
    theta = np.array([-150.0, 72.0, 8.0, np.log(2000.0), -2.5])
    d, sig = _data(sky, theta, 3e-4, rng)
    fg = sky.foreground
    a_ls, cov = fg.least_squares(d, sig)
    pri = [Normal(a_ls[i] + 2 * np.sqrt(cov[i, i]), 30 * np.sqrt(cov[i, i])) for i in range(2)]
    phi = np.array([-120.0, 70.0, 9.0])
    ml = MarginalLikelihood(d, sky, sig, pri, importance_samples=256, seed=3)
    ml0 = MarginalLikelihood(d, sky, sig, pri, importance_samples=0)
    y = d - 1e-3 * Trough()(FREQ, phi)
    mean, c = ml.conditional_foreground(phi)
    sd = np.sqrt(np.diag(c))
    n = 401
    g0 = mean[0] + np.linspace(-8, 8, n) * sd[0]
    g1 = mean[1] + np.linspace(-8, 8, n) * sd[1]
    a0, a1 = np.meshgrid(g0, g1, indexing="ij")
    coeffs = np.stack([a0.ravel(), a1.ravel()], axis=1)
    t = fg(coeffs)
    lnl = stats.norm.logpdf(y[None, :], t, sig).sum(axis=1)
    lnp = pri[0].ln_prob(coeffs[:, 0]) + pri[1].ln_prob(coeffs[:, 1])
    brute = logsumexp(lnl + lnp) + np.log((g0[1] - g0[0]) * (g1[1] - g1[0]))
    assert ml(phi) == pytest.approx(brute, abs=2e-3)
    assert ml0(phi) == pytest.approx(brute, abs=2e-2)  # Laplace alone: linearisation error


@pytest.mark.parametrize("bad", [np.nan, 0.0, -5.0])
def test_bad_temperatures_are_rejected(bad):
    sky = _sky("logpoly", 2)
    d = np.full(FREQ.size, 1000.0)
    d[10] = bad
    with pytest.raises(InputError, match="MHz"):
        GaussianLikelihood(FREQ, d, sky, sigma_k=np.ones(FREQ.size))
