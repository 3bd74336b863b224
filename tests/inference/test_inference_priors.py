import numpy as np
import pytest
from scipy import integrate, stats

from eorinfer.config import load_config
from eorinfer.errors import ConfigError
from eorinfer.inference.priors import Fixed, LogUniform, Normal, PriorSet, Uniform, prior_from_spec

PRIORS = [Uniform(-2.0, 5.0), LogUniform(0.01, 100.0), Normal(3.0, 0.5)]


@pytest.mark.parametrize("prior", PRIORS, ids=lambda p: type(p).__name__)
def test_density_is_normalised_and_matches_rescale(prior, rng):
    lo, hi = prior.bounds
    lo, hi = (max(lo, 3.0 - 10 * 0.5), min(hi, 3.0 + 10 * 0.5)) if isinstance(prior, Normal) \
        else (lo, hi)
    total, _ = integrate.quad(lambda x: np.exp(prior.ln_prob(x)), lo, hi, limit=200,
                              points=None if not isinstance(prior, LogUniform) else [0.1, 1, 10])
    assert total == pytest.approx(1.0, abs=1e-6)
    # rescale(u) is the inverse CDF: its draws follow exp(ln_prob) (KS against the CDF)
    x = prior.rescale(rng.uniform(size=4000))
    cdf = np.vectorize(lambda v: integrate.quad(lambda t: np.exp(prior.ln_prob(t)), lo, v,
                                                limit=200)[0])
    grid = np.quantile(x, np.linspace(0.05, 0.95, 19))
    emp = np.searchsorted(np.sort(x), grid) / x.size
    assert np.max(np.abs(cdf(grid) - emp)) < 0.03
    assert stats.ks_2samp(x, prior.sample(4000, rng)).pvalue > 1e-3


def test_priorset_removes_fixed_and_orders_like_the_likelihood(rng):
    ps = PriorSet(("a", "b", "c"), {"c": Uniform(0, 1), "b": Fixed(2.0), "a": Normal(0, 1)})
    assert ps.free_names == ("a", "c")
    full = ps.full(np.array([[0.3, 0.7]]))
    assert np.allclose(full, [[0.3, 2.0, 0.7]])
    # one prior set, two views: ln_prob of rescale(u) agrees with the sum of the marginals
    u = rng.uniform(size=(5, 2))
    x = ps.rescale(u)
    assert np.allclose(ps.ln_prob(x), stats.norm.logpdf(x[:, 0]) + 0.0)


def test_missing_prior_names_the_parameter():
    with pytest.raises(ConfigError, match="priors.b"):
        PriorSet(("a", "b"), {"a": Uniform(0, 1)})


def test_bad_prior_ranges_are_config_errors():
    with pytest.raises(ConfigError, match="priors.zJ.min"):
        load_config(None, ['priors.zJ={dist="uniform", min=5.0, max=5.0}'])
    with pytest.raises(ConfigError, match="min"):
        load_config(None, ['priors.J0={dist="loguniform", min=0.0, max=5.0}'])
    with pytest.raises(ConfigError, match="sd"):
        load_config(None, ['priors.a0={dist="normal", mean=1.0}'])
    with pytest.raises(ConfigError, match="auto_foreground"):
        load_config(None, ['priors.a0={dist="auto_foreground", width=3.0}'])
    cfg = load_config(None, ['priors.x={dist="normal", mean=1.0, sd=2.0}'])
    assert isinstance(prior_from_spec(cfg.priors["x"], "priors.x"), Normal)


@pytest.mark.parametrize("kinds", ["uuu", "lll", "nnn", "ulnfu", "nfl", "f"])
def test_vector_priors_equal_the_per_prior_reference(kinds, rng):
    """The vectorised rescale / ln_prob paths equal one call per prior, inside and outside."""
    make = {"u": lambda i: Uniform(-1.0 - i, 2.0 + i),
            "l": lambda i: LogUniform(0.1 * (i + 1), 50.0),
            "n": lambda i: Normal(0.5 * i, 1.0 + i), "f": lambda i: Fixed(3.0 + i)}
    names = [f"p{i}" for i in range(len(kinds))]
    ps = PriorSet(names, {n: make[k](i) for i, (n, k) in enumerate(zip(names, kinds))})
    u = rng.uniform(size=(257, ps.ndim))
    np.testing.assert_allclose(ps.rescale(u), ps.rescale_reference(u), rtol=1e-15, atol=0)
    np.testing.assert_allclose(ps.rescale(u[0]), ps.rescale_reference(u[0]), rtol=1e-15)
    x = np.concatenate([ps.rescale(u), rng.normal(0, 40, size=(257, ps.ndim))])
    x[::7] = 0.0
    np.testing.assert_allclose(ps.ln_prob(x), ps.ln_prob_reference(x), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(ps.ln_prob(x[3]), ps.ln_prob_reference(x[3]), rtol=1e-13)
    assert ps.has_fixed == ("f" in kinds)
    if not ps.has_fixed:
        assert ps.full(x) is x or np.shares_memory(ps.full(x), x)
