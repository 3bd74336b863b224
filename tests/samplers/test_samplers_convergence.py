"""Convergence verdicts, the agreement verdict and the referee, against analytic posteriors."""

import numpy as np
import pytest
from scipy import stats

from eorinfer.inference.priors import PriorSet, Uniform
from eorinfer.results.agreement import agreement, compare_pair, quantile_mcse
from eorinfer.samplers.emcee import EmceeSampler
from eorinfer.samplers.referee import ImportanceReferee


class SkewedLikelihood:
    """x ~ Gamma(shape 2, scale 1), y | x ~ N(x, 0.5): skewed 2-D, known x marginal."""

    param_names = ("x", "y")

    def log_likelihood(self, theta):
        th = np.atleast_2d(np.asarray(theta, float))
        with np.errstate(divide="ignore", invalid="ignore"):
            v = stats.gamma.logpdf(th[:, 0], 2.0) + stats.norm.logpdf(th[:, 1], th[:, 0], 0.5)
        return float(v[0]) if np.ndim(theta) == 1 else v


class PeakPlateauLikelihood:
    """80 % of the mass in a narrow peak (sd 0.05), 20 % on a broad plateau (sd 2)."""

    param_names = ("x", "y")

    def log_likelihood(self, theta):
        th = np.atleast_2d(np.asarray(theta, float))
        peak = np.log(0.8) + stats.norm.logpdf(th, 0.0, 0.05).sum(1)
        plateau = np.log(0.2) + stats.norm.logpdf(th, 1.0, 2.0).sum(1)
        v = np.logaddexp(peak, plateau)
        return float(v[0]) if np.ndim(theta) == 1 else v


def _skewed():
    return SkewedLikelihood(), PriorSet(("x", "y"), {"x": Uniform(0.0, 30.0),
                                                     "y": Uniform(-10.0, 40.0)})


@pytest.mark.slow
def test_converged_emcee_gets_the_tails_of_a_skewed_posterior():
    like, priors = _skewed()
    res = EmceeSampler(walkers=12, steps=20000, check_every=400).run(like, priors, seed=3)
    conv = res.meta["convergence"]
    assert res.meta["converged"], conv["reasons"]
    assert conv["stopped_by"] == "converged" and res.meta["ensembles"] == 4
    per = conv["per_parameter"]["x"]
    for p in (0.05, 0.5, 0.95):
        q, err = quantile_mcse(res.samples[:, 0], res.weights, p, per["ess_tail"])
        true = stats.gamma.ppf(p, 2.0)
        assert abs(q - true) < 4 * err, (p, q, true, err)
    # the referee explores on its own and agrees with it
    ref = ImportanceReferee(n_draws=20000).run(like, priors, seed=5)
    assert ref.meta["pareto_k"] < 0.7
    assert abs(ref.mean()[0] - 2.0) < 4 * np.sqrt(2.0 / ref.meta["kish_ess"])
    assert compare_pair(res, ref)["verdict"] == "pass"


def test_short_emcee_run_is_not_converged_and_disagrees_with_the_referee():
    like = PeakPlateauLikelihood()
    priors = PriorSet(("x", "y"), {"x": Uniform(-8.0, 8.0), "y": Uniform(-8.0, 8.0)})
    short = EmceeSampler(walkers=8, steps=150, until_converged=False, start="optimum").run(
        like, priors, seed=2)
    conv = short.meta["convergence"]
    assert short.meta["converged"] is False and conv["reasons"]
    assert any("tau_max" in r for r in conv["reasons"])
    ref = ImportanceReferee(n_draws=20000).run(like, priors, seed=1)
    assert ref.meta["pareto_k"] < 0.7
    # the referee finds the plateau: its sd is that of the exact mixture
    exact_var = 0.8 * 0.05**2 + 0.2 * (4.0 + 1.0) - (0.2 * 1.0) ** 2
    assert abs(ref.std()[0] / np.sqrt(exact_var) - 1) < 0.1
    verdict = agreement([short, ref])
    assert verdict["verdict"] == "fail"
    assert verdict["better"] == "referee"


def test_agreement_passes_on_two_exact_samples_and_scales_with_ess():
    rng = np.random.default_rng(4)
    from eorinfer.products.result import Result

    def res(x, name):
        n = x.shape[0]
        return Result(samples=x, weights=np.full(n, 1 / n), log_likelihood=np.zeros(n),
                      log_prior=np.zeros(n), param_names=("a", "b"), sampler=name,
                      meta={"tau": [1.0, 1.0]})

    falses = 0
    for _ in range(40):
        a = res(rng.standard_normal((2000, 2)), "a")
        b = res(rng.standard_normal((2000, 2)), "b")
        falses += agreement([a, b])["verdict"] == "fail"
    assert falses <= 3  # family-wise alpha 0.01
    # the same 5 % sd difference: invisible at ESS 2000 per chain... detected at 200000
    a = res(rng.standard_normal((200000, 2)), "a")
    b = res(1.05 * rng.standard_normal((200000, 2)), "b")
    out = agreement([a, b])
    assert out["verdict"] == "fail" and "sd" in out["per_parameter"]["a"]["failed"]
    # declared autocorrelation (tau = 100) shrinks the ESS and the same draws pass
    a100 = res(a.samples, "a")
    object.__setattr__(a100, "meta", {"tau": [100.0, 100.0]})
    b100 = res(b.samples, "b")
    object.__setattr__(b100, "meta", {"tau": [100.0, 100.0]})
    assert agreement([a100, b100])["verdict"] == "pass"
