"""The emcee independence Metropolis-Hastings move: exact target, faster mixing, resume, config."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats
from test_samplers_convergence import PeakPlateauLikelihood
from test_samplers_interrupt import _problem

from eorinfer.errors import ConfigError
from eorinfer.inference.priors import PriorSet, Uniform
from eorinfer.results.agreement import quantile_mcse
from eorinfer.samplers.emcee import EmceeSampler
from eorinfer.samplers.moves import Independence, Stretch

BOX = 8.0  # the prior: uniform on [-8, 8]^2
PEAK = (0.8, 0.0, 0.05)  # weight, centre, sd per coordinate
PLATEAU = (0.2, 1.0, 2.0)


def _priors():
    return PriorSet(("x", "y"), {"x": Uniform(-BOX, BOX), "y": Uniform(-BOX, BOX)})


def _box_mass(c, s):
    return stats.norm.cdf(BOX, c, s) - stats.norm.cdf(-BOX, c, s)


def _component_weights():
    """Posterior weights of peak and plateau inside the box (the 2-d mass of each)."""
    w = np.array([w * _box_mass(c, s) ** 2 for w, c, s in (PEAK, PLATEAU)])
    return w / w.sum()


def exact_cdf(x):
    """The exact marginal CDF of x of the peak + plateau posterior on the box."""
    out = 0.0
    for wk, (_, c, s) in zip(_component_weights(), (PEAK, PLATEAU), strict=True):
        out = out + wk * (stats.norm.cdf(x, c, s) - stats.norm.cdf(-BOX, c, s)) / _box_mass(c, s)
    return out


def exact_draws(n, rng):
    """Exact independent draws of the posterior: the mixture's draws that fall in the box."""
    out = np.empty((0, 2))
    while out.shape[0] < n:
        plat = rng.random(4 * n) < PLATEAU[0]
        c = np.where(plat, PLATEAU[1], PEAK[1])[:, None]
        s = np.where(plat, PLATEAU[2], PEAK[2])[:, None]
        x = c + s * rng.standard_normal((4 * n, 2))
        out = np.vstack([out, x[np.all(np.abs(x) <= BOX, axis=1)]])
    return out[:n]


def _exact_quantile(p):
    from scipy.optimize import brentq

    return brentq(lambda x: exact_cdf(x) - p, -BOX, BOX)


def test_exact_draws_follow_the_exact_marginal():
    x = exact_draws(20000, np.random.default_rng(0))[:, 0]
    assert stats.kstest(x, exact_cdf).pvalue > 1e-3


def test_frozen_move_keeps_the_exact_target_from_exact_draws():
    """Stationarity: walkers drawn from the exact posterior stay exactly distributed.

    The proposal is deliberately poor (fitted to the peak only, so the plateau is proposed by
    the prior share alone): a wrong acceptance ratio would move mass between peak and plateau.
    """
    import emcee

    like, priors = PeakPlateauLikelihood(), _priors()
    n_ens, nwalk = 2, 4000
    rng = np.random.default_rng(1)
    start = exact_draws(n_ens * nwalk, rng)

    def logp(y):
        return like.log_likelihood(y) + np.asarray(priors.ln_prob(y), float)

    move = Independence(n_ens, Stretch(n_ens), priors.rescale,
                        lambda y: np.asarray(priors.ln_prob(y), float), prior_share=0.3)
    peak = PEAK[1] + PEAK[2] * rng.standard_normal((50, n_ens * nwalk, 2))
    move.freeze(peak)
    sampler = emcee.EnsembleSampler(n_ens * nwalk, 2, logp, vectorize=True, moves=[(move, 1.0)])
    sampler.random_state = np.random.RandomState(3).get_state()  # noqa: NPY002
    sampler.run_mcmc(start, 30)
    chain = sampler.get_chain()
    assert 0.05 < np.mean(sampler.acceptance_fraction) < 0.9  # it does move
    for step in (9, 19, 29):
        for j in (0, 1):
            assert stats.kstest(chain[step, :, j], exact_cdf).pvalue > 1e-3, (step, j)
    # the plateau's share (|x| > 0.3 catches it, never the peak) stays the exact one
    far = np.mean(np.abs(chain[-1, :, 0]) > 0.3)
    exact_far = 1 - (exact_cdf(0.3) - exact_cdf(-0.3))
    assert abs(far - exact_far) < 4 * np.sqrt(exact_far * (1 - exact_far) / chain.shape[1])


@pytest.mark.slow
def test_emcee_with_the_move_gets_the_exact_tail_quantiles():
    res = EmceeSampler(walkers=8, steps=30000, check_every=1000, independence=0.3,
                       independence_pilot=1000).run(PeakPlateauLikelihood(), _priors(), seed=5)
    conv = res.meta["convergence"]
    assert res.meta["converged"], conv["reasons"]
    assert res.meta["burn"] >= 1000  # the pilot is never kept
    ind = res.meta["independence"]
    assert ind["proposed"] > 0 and 0 < ind["acceptance"] < 1
    ess = conv["per_parameter"]["x"]["ess_tail"]
    for p in (0.05, 0.5, 0.95):
        q, err = quantile_mcse(res.samples[:, 0], res.weights, p, ess)
        true = _exact_quantile(p)
        assert abs(q - true) < 4 * err, (p, q, true, err)


@pytest.mark.slow
def test_the_move_shortens_the_autocorrelation_time_on_peak_plus_plateau():
    like, priors = PeakPlateauLikelihood(), _priors()
    kw = {"walkers": 8, "steps": 6000, "until_converged": False, "moves": "stretch"}
    plain = EmceeSampler(**kw).run(like, priors, seed=2)
    mixed = EmceeSampler(**kw, independence=0.2, independence_pilot=1000).run(
        like, priors, seed=2)
    # measured: tau 172 / 171 without, 58 / 50 with
    assert np.max(mixed.meta["tau"]) < 0.6 * np.min(plain.meta["tau"])


@pytest.mark.parametrize("calls, lo, hi", [pytest.param(40, 0, 60, marks=pytest.mark.slow),
                                           pytest.param(150, 60, 120, marks=pytest.mark.slow),
                                           pytest.param(300, 120, 400, marks=pytest.mark.slow)],
                         ids=["in_pilot", "in_refit", "after_refit"])
def test_interrupted_run_with_the_move_resumes_bitwise(calls, lo, hi, tmp_path):
    like, plain, priors = _problem(calls, KeyboardInterrupt())
    sampler = EmceeSampler(walkers=8, steps=400, checkpoint_every=3600.0, independence=0.3,
                           independence_pilot=60, independence_refits=1)
    with pytest.raises(KeyboardInterrupt):
        sampler.run(like, priors, seed=3, outdir=tmp_path)
    res = sampler.run(plain, priors, seed=3, outdir=tmp_path, resume=True)
    done = res.meta["resumed_from_step"]
    assert lo < done < hi  # pilot 60 steps, one refit stage to 120
    assert res.meta["independence"]["adaptive_steps"] == 120 and res.meta["burn"] >= 120
    whole = sampler.run(plain, priors, seed=3, outdir=tmp_path / "whole")
    np.testing.assert_array_equal(res.samples, whole.samples)
    again = sampler.run(plain, priors, seed=3)
    np.testing.assert_array_equal(again.samples, whole.samples)


@pytest.mark.parametrize("kw, field", [
    ({"independence": 1.0}, "independence"),
    ({"independence": -0.1}, "independence"),
    ({"independence": 0.2, "independence_pilot": 3000}, "independence_pilot"),
    ({"independence": 0.2, "independence_prior_share": 0.0}, "independence_prior_share"),
    ({"independence": 0.2, "independence_pilot": 1500, "independence_refits": 1},
     "independence_refits"),
    ({"independence": 0.2, "independence_refits": -1}, "independence_refits"),
    ({"independence": 0.2, "independence_components": 0}, "independence_components")])
def test_bad_independence_settings_are_one_line_config_errors(kw, field):
    where = "" if field == "independence" else "advanced."  # the tuning keys are advanced
    with pytest.raises(ConfigError, match=f"sampler.emcee.{where}{field}") as info:
        EmceeSampler(walkers=8, steps=3000, **kw).run(PeakPlateauLikelihood(), _priors())
    assert "\n" not in str(info.value)
