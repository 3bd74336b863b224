"""The annealed referee: weighted EM, the tempering schedule, and posteriors it must not miss."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from eorinfer.errors import ConfigError
from eorinfer.inference.priors import PriorSet, Uniform
from eorinfer.results.convergence import kish_ess
from eorinfer.samplers.mixture import fit_t_mixture
from eorinfer.samplers.referee import ImportanceReferee, tempered_beta

BOX = 10.0
PEAK_SD = 0.3
RIDGE_SD = (0.02, 0.05)
RIDGE_RHO = 0.9
RIDGE_AT = np.array([1.0, -2.0])


class PeaksOnPlateausAndRidge:
    """``n_weak`` directions of 80 % peak (sd 0.3) + 20 % plateau over the +-10 box, and a
    narrow correlated pair (sd 0.02 and 0.05, correlation 0.9) at (1, -2).

    Under uniform priors on the box the posterior factorises and its summaries are exact: a
    weak direction has mean 0 and variance 0.8 x 0.3^2 + 0.2 x 20^2 / 12; the pair is the
    Gaussian. The combinations of peak and plateau across the weak directions (2^3 of them)
    sit on the narrow ridge, which the prior alone hits once in ~10^4 draws: the shape of the
    paper example's posterior on the station beam, harder.
    """

    def __init__(self, n_weak: int = 3) -> None:
        self.n_weak = n_weak
        self.param_names = tuple(f"p{i}" for i in range(n_weak + 2))
        s0, s1 = RIDGE_SD
        self.cov = np.array([[s0**2, RIDGE_RHO * s0 * s1], [RIDGE_RHO * s0 * s1, s1**2]])
        self._icov = np.linalg.inv(self.cov)

    def log_likelihood(self, theta):
        th = np.atleast_2d(np.asarray(theta, float))
        k = self.n_weak
        peak = np.log(0.8) + stats.norm.logpdf(th[:, :k], 0.0, PEAK_SD)
        plateau = np.log(0.2 / (2 * BOX))
        y = th[:, k:] - RIDGE_AT
        v = (np.sum(np.logaddexp(peak, plateau), axis=1)
             - 0.5 * np.einsum("ni,ij,nj->n", y, self._icov, y))
        return float(v[0]) if np.ndim(theta) == 1 else v

    def exact_log_evidence(self) -> float:
        """ln Z under the uniform box priors (the peaks' mass outside the box is < 1e-200)."""
        ridge = np.log(2 * np.pi * np.sqrt(np.linalg.det(self.cov)))
        return self.n_weak * np.log(1 / (2 * BOX)) + ridge + 2 * np.log(1 / (2 * BOX))


def _problem(n_weak: int = 3):
    like = PeaksOnPlateausAndRidge(n_weak)
    return like, PriorSet(like.param_names, {n: Uniform(-BOX, BOX) for n in like.param_names})


WEAK_SD = np.sqrt(0.8 * PEAK_SD**2 + 0.2 * (2 * BOX) ** 2 / 12)


def _z_scores(res, n_weak):
    """(estimate - exact) / MC error of every weak sd and mean, and of the ridge's means."""
    mc = res.meta["mcse"]
    names = res.param_names
    z = [(res.std()[j] - WEAK_SD) / mc[names[j]]["sd"] for j in range(n_weak)]
    z += [res.mean()[j] / mc[names[j]]["mean"] for j in range(n_weak)]
    z += [(res.mean()[n_weak + i] - RIDGE_AT[i]) / mc[names[n_weak + i]]["mean"]
          for i in range(2)]
    return np.array(z)


@pytest.mark.slow
def test_the_annealed_referee_finds_every_combination_of_peak_and_plateau():
    like, priors = _problem(3)
    res = ImportanceReferee().run(like, priors, seed=1)
    assert res.meta["converged"], res.meta["convergence"]["reasons"]
    assert res.meta["pareto_k"] < 0.5 and res.meta["kish_ess"] > 1000  # seeds 1-6: k <= 0.05,
    # Kish ESS 1500-3000, every |z| below 2.5
    z = _z_scores(res, 3)
    assert np.all(np.abs(z) < 4), z
    assert abs(res.logz - like.exact_log_evidence()) < 4 * res.logzerr
    stages = res.meta["stages"]
    betas = [st["fit_beta"] for st in stages]
    assert len(stages) == 8 and betas[0] == 0.0 and np.all(np.diff(betas) >= 0)
    assert betas[1] < 0.1 < betas[-1]  # tempered fits, led towards L (the first stage's ESS
    assert stages[0]["kish_ess"] < 50  # is a handful of draws: the case the schedule is for)


def test_a_referee_without_mixture_or_annealing_certifies_a_wrong_posterior_here():
    """The power of the check above: one t per stage, fitted to the untempered weights (the
    referee's design before this round), passes its own verdict with a weak sd 12 MC errors
    away from the exact one. Only the exact answer exposes it."""
    like, priors = _problem(3)
    old = ImportanceReferee(n_draws=40000, n_stages=3, components=1, anneal_ess=1e-6,
                            widen_fit=1.5, tail_ess_min=0.0).run(like, priors, seed=1)
    assert old.meta["converged"]  # its own check passes ...
    assert np.max(np.abs(_z_scores(old, 3))) > 6  # ... on a wrong answer


@pytest.mark.slow
def test_independent_runs_merge_and_their_spread_bounds_the_errors():
    like, priors = _problem(2)
    one = ImportanceReferee(n_draws=40000).run(like, priors, seed=3)
    four = ImportanceReferee(n_draws=40000, runs=4).run(like, priors, seed=3)
    assert four.meta["runs"] == 4 and len(four.meta["logz_runs"]) == 4
    assert four.samples.shape[0] == 40000
    assert {s["run"] for s in four.meta["stages"]} == {1, 2, 3, 4}
    assert four.meta["converged"]
    assert np.all(np.abs(_z_scores(four, 2)) < 4)
    spread = np.std(four.meta["logz_runs"], ddof=1) / 2
    assert four.logzerr >= spread - 1e-12
    assert abs(four.logz - like.exact_log_evidence()) < 4 * four.logzerr
    assert "spread of the 4 independent runs" in four.meta["mcse_method"]
    assert "runs" not in one.meta  # one run: the delta method alone, as before


def test_runs_without_enough_draws_are_refused():
    with pytest.raises(ConfigError, match="sampler.referee.runs"):
        ImportanceReferee(n_draws=1000, runs=20)


def test_weighted_em_is_em_on_repeated_points():
    rng = np.random.default_rng(0)
    x = np.vstack([rng.normal([-2, 0], 0.5, (300, 2)), rng.normal([2, 1], 0.7, (300, 2))])
    counts = rng.integers(1, 4, x.shape[0])
    w_rep, m_rep, s_rep = fit_t_mixture(np.repeat(x, counts, axis=0), 2, widen=1.0,
                                        max_points=10**6, tol=1e-10, iters=1000)
    w_wt, m_wt, s_wt = fit_t_mixture(x, 2, widen=1.0, weights=counts.astype(float),
                                     tol=1e-10, iters=1000)
    order_rep, order_wt = np.argsort(m_rep[:, 0]), np.argsort(m_wt[:, 0])
    np.testing.assert_allclose(w_wt[order_wt], w_rep[order_rep], rtol=1e-6)
    np.testing.assert_allclose(m_wt[order_wt], m_rep[order_rep], rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(s_wt[order_wt], s_rep[order_rep], rtol=1e-6)


def test_weighted_em_recovers_a_target_from_importance_weights():
    """Draws from a broad Gaussian, weighted by target / proposal, fit the target mixture."""
    rng = np.random.default_rng(1)
    x = rng.normal(0.0, 3.0, (40000, 2))
    target = np.logaddexp(np.log(0.3) + stats.multivariate_normal([-2, 0], 0.25).logpdf(x),
                          np.log(0.7) + stats.multivariate_normal([2, 1], 0.49).logpdf(x))
    log_w = target - stats.multivariate_normal([0, 0], 9.0).logpdf(x)
    w, m, s = fit_t_mixture(x, 2, widen=1.0, weights=np.exp(log_w - log_w.max()))
    order = np.argsort(m[:, 0])
    np.testing.assert_allclose(w[order], [0.3, 0.7], atol=0.02)
    np.testing.assert_allclose(m[order], [[-2, 0], [2, 1]], atol=0.05)
    np.testing.assert_allclose(np.sqrt(s[order][:, [0, 1], [0, 1]]),
                               [[0.5, 0.5], [0.7, 0.7]], rtol=0.05)


def test_weighted_em_ignores_points_without_weight():
    rng = np.random.default_rng(2)
    x = rng.normal(0.0, 1.0, (2000, 2))
    wt = np.where(x[:, 0] > 0, 1.0, 0.0)
    w, m, s = fit_t_mixture(x, 1, widen=1.0, weights=wt)
    np.testing.assert_allclose(m[0], x[x[:, 0] > 0].mean(axis=0), atol=1e-9)


def test_tempered_beta_keeps_the_target_ess_exactly():
    rng = np.random.default_rng(3)
    ll = 40.0 * rng.standard_normal(5000)  # wildly varying likelihoods
    base = np.zeros(5000)

    def ess(b):
        return kish_ess(np.exp(b * ll - np.max(b * ll)))

    beta = tempered_beta(ll, base, 500.0)
    assert 0 < beta < 1
    assert ess(beta) >= 500.0 > ess(beta + 1e-5)
    assert tempered_beta(np.zeros(5000), base, 500.0) == 1.0  # flat: L itself is fine
    with_minus_inf = np.where(np.arange(5000) < 10, -np.inf, ll)
    assert 0 < tempered_beta(with_minus_inf, base, 500.0) < 1
