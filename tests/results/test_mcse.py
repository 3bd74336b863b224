"""Monte Carlo errors of posterior summaries, against repeated experiments with known truth."""

import numpy as np
import pytest
from scipy import stats

from eorinfer.products.result import Result
from eorinfer.results.agreement import compare_pair, errors_of
from eorinfer.results.mcse import (
    STATISTICS,
    ensemble_batch_mcse,
    equivalent_ess,
    ess_mcse,
    importance_mcse,
    mcmc_mcse,
    point_statistics,
    replicate_mcse,
)

TRUTH = {"mean": 0.0, "sd": 1.0, "q05": stats.norm.ppf(0.05), "q95": stats.norm.ppf(0.95)}


def _z_spread(estimates, errors):
    """sd over repeats of (estimate - truth) / error, per statistic."""
    return {k: float(np.std([(e[k] - TRUTH[k]) / s[k] for e, s in zip(estimates, errors,
                                                                       strict=True)], ddof=1))
            for k in STATISTICS}


def test_importance_errors_are_calibrated_where_kish_is_not():
    """Target N(0, 1), proposal N(1, 2^2): 400 repeats of 4000 draws.

    The delta-method errors give sd(z) = 1 within its sampling error (1/sqrt(2 x 400) = 0.035,
    a 4.5-sigma band); the Kish-ESS errors treat every weighted draw alike and are off.
    """
    rng = np.random.default_rng(11)
    est, dm, kish = [], [], []
    for _ in range(400):
        x = rng.normal(1.0, 2.0, 4000)
        w = np.exp(stats.norm.logpdf(x) - stats.norm.logpdf(x, 1.0, 2.0))
        est.append(point_statistics(x, w))
        dm.append(importance_mcse(x, w))
        e = 1.0 / np.sum((w / w.sum()) ** 2)
        kish.append(ess_mcse(x, w, e, e))
    spread = _z_spread(est, dm)
    for k, v in spread.items():
        assert abs(v - 1.0) < 0.16, (k, v)
    off = _z_spread(est, kish)
    assert max(abs(v - 1.0) for v in off.values()) > 0.2, off


def test_half_ensemble_errors_match_the_iid_error_of_independent_draws():
    rng = np.random.default_rng(3)
    n_ens, n_walk, n_draw = 4, 8, 500
    ratios = []
    for _ in range(200):
        x = rng.standard_normal(n_ens * n_walk * n_draw)
        ratios.append(ensemble_batch_mcse(x, n_ens, n_walk)["mean"] * np.sqrt(x.size))
    # 8 half-ensembles: sd / sqrt(8) has 7 degrees of freedom; its median is 0.96 x the truth
    assert abs(np.median(ratios) / stats.chi2.median(7) ** 0.5 * 7**0.5 - 1) < 0.06
    assert ensemble_batch_mcse(x, 1, n_walk) is None
    assert ensemble_batch_mcse(x[:n_ens * n_walk], n_ens, n_walk) is None


def _switching_chains(rng, n_ens=4, n_walk=8, n_draw=400, dwell=150.0):
    """Walkers that share a slowly switching mode (+-1, mean dwell ``dwell`` draws) plus noise.

    The walkers of one ensemble switch together (as an ensemble's walkers do), so their
    draws look plentiful while the mode's mass is set by a handful of switches.
    """
    flips = rng.random((n_ens, n_draw)) < 1.0 / dwell
    start = rng.choice([-1.0, 1.0], size=(n_ens, 1))
    mode = start * np.where(np.cumsum(flips, axis=1) % 2 == 0, 1.0, -1.0)
    chains = mode[:, None, :] + 0.3 * rng.standard_normal((n_ens, n_walk, n_draw))
    return chains.ravel()


def test_half_ensemble_spread_catches_errors_the_ess_formula_misses():
    """With a nominal ESS of every draw, the ESS formula is 5x too small; the max is not."""
    rng = np.random.default_rng(8)
    z_ess, z_max = [], []
    for _ in range(100):
        x = _switching_chains(rng)
        m = float(np.mean(x))  # the truth is 0 by symmetry
        nominal = ess_mcse(x, np.ones(x.size), x.size, x.size)
        z_ess.append(m / nominal["mean"])
        err = mcmc_mcse(x, x.size, x.size, 4, 8)
        assert all(err[k] >= nominal[k] for k in STATISTICS)
        z_max.append(m / err["mean"])
    assert np.std(z_ess) > 3.0
    assert 0.7 < np.std(z_max) < 1.6


def test_replicate_errors_are_the_spread_of_the_replicates():
    reps = [{"mean": m, "sd": 1.0 + m, "q05": -1.6 + m, "q95": 1.6} for m in (0.0, 0.1, 0.2)]
    err = replicate_mcse(reps)
    assert err["mean"] == pytest.approx(0.1) and err["sd"] == pytest.approx(0.1)
    assert err["q95"] == pytest.approx(0.0, abs=1e-12)
    with pytest.raises(ValueError):
        replicate_mcse(reps[:1])


def test_equivalent_ess_inverts_the_ess_formulas():
    rng = np.random.default_rng(5)
    x = rng.gamma(2.0, size=20000)
    w = np.ones(x.size)
    bulk, tail = equivalent_ess(x, w, ess_mcse(x, w, 1500.0, 700.0))
    assert bulk == pytest.approx(1500.0, rel=1e-6)
    assert tail == pytest.approx(700.0, rel=0.05)


def _weighted(x, w, name, mcse):
    n = x.size
    return Result(samples=x[:, None], weights=w / w.sum(), log_likelihood=np.zeros(n),
                  log_prior=np.zeros(n), param_names=("a",), sampler=name,
                  meta={"mcse": {"a": mcse}, "convergence": {
                      "converged": True, "reasons": [], "per_parameter": {
                          "a": {"rhat": np.nan, "ess_bulk": 1e4, "ess_tail": 1e4,
                                "tau": np.nan}}}})


def test_agreement_uses_each_runs_own_errors():
    """Two estimates 0.05 apart: a fail with errors of 0.01, a pass with errors of 0.05."""
    rng = np.random.default_rng(2)
    x = rng.standard_normal(20000)
    small = {"mean": 0.01, "sd": 0.01, "q05": 0.02, "q95": 0.02}
    large = {"mean": 0.05, "sd": 0.05, "q05": 0.1, "q95": 0.1}
    a = _weighted(x, np.ones(x.size), "dynesty", small)
    b = _weighted(x + 0.05, np.ones(x.size), "referee", small)
    assert errors_of(a)["a"] == small
    v = compare_pair(a, b)
    assert v["verdict"] == "fail" and "mean" in v["per_parameter"]["a"]["failed"]
    a2, b2 = (_weighted(x, np.ones(x.size), "dynesty", large),
              _weighted(x + 0.05, np.ones(x.size), "referee", large))
    assert compare_pair(a2, b2)["per_parameter"]["a"]["z_mean"] == pytest.approx(
        -0.05 / np.hypot(0.05, 0.05), rel=1e-3)


def test_mcmc_sizes_from_mc_errors_and_the_imprecise_statement():
    """ensemble_diagnostics gives the sizes equivalent to the MC errors (never above the ESS);
    a run that meets every criterion but whose MC-error sizes are below 400 stays 'converged'
    and is called IMPRECISE."""
    from eorinfer.results.convergence import ensemble_diagnostics, mcmc_verdict, one_line

    rng = np.random.default_rng(21)
    x = _switching_chains(rng, n_ens=4, n_walk=8, n_draw=400, dwell=150.0)
    chains = np.swapaxes(x.reshape(4, 8, 400), 1, 2)[..., None]  # (ens, step, walker, 1)
    d = ensemble_diagnostics(chains, np.array([1.0]), ("a",))["a"]
    assert d["ess_bulk_mc"] <= d["ess_bulk"] and d["ess_tail_mc"] <= d["ess_tail"]
    per = {"a": {"rhat": 1.0, "ess_bulk": 1000.0, "ess_tail": 900.0, "tau": 1.0,
                 "ess_bulk_mc": 150.0, "ess_tail_mc": 120.0}}
    v = mcmc_verdict(per, 400, 4, [[1.0], [1.0]])
    assert v["converged"] and len(v["precision"]) == 1
    assert "IMPRECISE" in one_line("emcee", v) and "ESS(a) = 120" in one_line("emcee", v)
    per["a"].update(ess_bulk_mc=800.0, ess_tail_mc=500.0)
    assert not mcmc_verdict(per, 400, 4, [[1.0], [1.0]])["precision"]
