"""The Student-t mixtures of the independence move: density, draws, EM fit, determinism."""

import numpy as np
import pytest
from scipy import stats

from eorinfer.samplers.mixture import TMixture, fit_t_mixture


def _two_blobs(rng, n=6000):
    a = rng.normal([0.0, 0.0, 0.0], [1.0, 0.5, 2.0], (2 * n // 3, 3))
    b = rng.normal([6.0, -3.0, 1.0], 0.3, (n // 3, 3))
    return np.vstack([a, b])


def test_logpdf_is_the_weighted_sum_of_scipy_t_densities():
    rng = np.random.default_rng(0)
    w, m = np.array([0.3, 0.7]), rng.normal(size=(2, 3))
    s = np.array([np.eye(3), np.diag([4, 1, 0.2])])
    mix = TMixture.stack([(w, m, s), (w[:1] / w[0], m[:1], s[:1])], 3, 3.0)
    y = rng.normal(0, 2, (2, 50, 3))
    want = np.log(sum(wk * stats.multivariate_t(m[k], s[k], df=3).pdf(y[0])
                      for k, wk in enumerate(w)))
    np.testing.assert_allclose(mix.logpdf(y)[0], want, rtol=0, atol=1e-12)
    one = stats.multivariate_t(m[0], s[0], df=3).logpdf(y[1])
    np.testing.assert_allclose(mix.logpdf(y)[1], one, rtol=0, atol=1e-12)


def test_an_empty_mixture_has_no_density():
    mix = TMixture.stack([(np.zeros(0), np.zeros((0, 2)), np.zeros((0, 2, 2)))], 2, 3.0)
    assert mix.empty.tolist() == [True]
    assert np.all(mix.logpdf(np.zeros((1, 4, 2))) == -np.inf)


def test_draws_follow_the_mixture():
    w, m = np.array([0.25, 0.75]), np.array([[-5.0, 0.0], [3.0, 1.0]])
    s = np.array([np.diag([1.0, 0.25]), np.array([[2.0, 0.5], [0.5, 1.0]])])
    mix = TMixture.stack([(w, m, s)], 2, 4.0)
    x = mix.rvs(40000, np.random.RandomState(1))[0]  # noqa: NPY002 - emcee's generator type
    # every 1-d projection a.x of a t mixture is the mixture of t (df 4) with loc a.m_k and
    # scale sqrt(a S_k a)
    for a in (np.array([1.0, 0.0]), np.array([0.0, 1.0]), np.array([0.6, -0.8])):
        comps = [stats.t(df=4, loc=a @ m[k], scale=np.sqrt(a @ s[k] @ a)) for k in (0, 1)]

        def cdf(v, comps=comps):
            return sum(wk * c.cdf(v) for wk, c in zip(w, comps, strict=True))

        assert stats.kstest(x @ a, cdf).pvalue > 1e-3, a


def test_em_recovers_two_separated_components_and_is_deterministic():
    x = _two_blobs(np.random.default_rng(2))
    w, m, s = fit_t_mixture(x, 2, widen=1.0)
    order = np.argsort(m[:, 0])
    np.testing.assert_allclose(w[order], [2 / 3, 1 / 3], atol=0.01)
    np.testing.assert_allclose(m[order], [[0, 0, 0], [6, -3, 1]], atol=0.1)
    np.testing.assert_allclose(np.diagonal(s[order[1]]), 0.09, rtol=0.1)
    again = fit_t_mixture(x, 2, widen=1.0)
    for a, b in zip((w, m, s), again, strict=True):
        np.testing.assert_array_equal(a, b)
    # widen scales the shapes only
    w2, m2, s2 = fit_t_mixture(x, 2, widen=1.5)
    np.testing.assert_array_equal(m2, m)
    np.testing.assert_allclose(s2, 2.25 * s, rtol=1e-12)


def test_more_components_fit_a_curved_target_better():
    """A banana: held-out ln likelihood of the mixture rises from 1 to 8 components."""
    rng = np.random.default_rng(3)
    u = rng.normal(size=(16000, 2))
    x = np.column_stack([u[:, 0], u[:, 1] * 0.3 + 0.8 * u[:, 0] ** 2])
    score = []
    for k in (1, 8):
        mix = TMixture.stack([fit_t_mixture(x[:8000], k, widen=1.0)], 2, 1e6)  # ~ Gaussian
        score.append(float(np.mean(mix.logpdf(x[None, 8000:])[0])))
    assert score[1] > score[0] + 0.2, score


@pytest.mark.parametrize("pts", [np.zeros((500, 3)), np.ones((2, 3))], ids=["singular", "few"])
def test_degenerate_points_give_no_component(pts):
    w, m, s = fit_t_mixture(pts, 4)
    assert w.size == 0 and m.shape == (0, 3) and s.shape == (0, 3, 3)
