"""The referee's tail rule: a quantile resting on too few effective draws fails the verdict."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from eorinfer.inference.priors import PriorSet, Uniform
from eorinfer.results.convergence import one_line
from eorinfer.results.mcse import point_statistics, tail_ess
from eorinfer.samplers.referee import TAIL_ESS_MIN, ImportanceReferee, thin_tails

DF, LO, HI = 2.0, -3.0, 40.0  # a: Student t (df 2) truncated to [-3, 40]; b: unit Gaussian


class HeavyTail:
    """A heavy upper tail running into the prior edge at 40 (benchmarks/calibrate_referee_tails)."""

    param_names = ("a", "b")

    def log_likelihood(self, theta):
        th = np.atleast_2d(np.asarray(theta, float))
        v = stats.t.logpdf(th[:, 0], DF) + stats.norm.logpdf(th[:, 1])
        return float(v[0]) if np.ndim(theta) == 1 else v


PRIORS = PriorSet(("a", "b"), {"a": Uniform(LO, HI), "b": Uniform(-10.0, 10.0)})


def _exact(name: str, p: float) -> float:
    if name == "b":
        return float(stats.norm.ppf(p))
    c0, c1 = stats.t.cdf(LO, DF), stats.t.cdf(HI, DF)
    return float(stats.t.ppf(c0 + p * (c1 - c0), DF))


def _tail_z(res) -> dict[str, float]:
    """(estimate - exact) / quoted error of each parameter's 5 % and 95 % quantile."""
    out = {}
    for j, name in enumerate(res.param_names):
        st = point_statistics(res.samples[:, j], res.weights)
        for key, p in (("q05", 0.05), ("q95", 0.95)):
            out[f"{name}.{key}"] = (st[key] - _exact(name, p)) / res.meta["mcse"][name][key]
    return out


def _moments_a() -> tuple[float, float]:
    """Exact mean and sd of the truncated Student t (quadrature of its density)."""
    from scipy import integrate

    mass = stats.t.cdf(HI, DF) - stats.t.cdf(LO, DF)
    m1 = integrate.quad(lambda x: x * stats.t.pdf(x, DF), LO, HI, limit=200)[0] / mass
    m2 = integrate.quad(lambda x: (x - m1) ** 2 * stats.t.pdf(x, DF), LO, HI, limit=200)[0]
    return m1, float(np.sqrt(m2 / mass))


def test_tail_ess_counts_the_draws_beyond_each_quantile():
    x = np.arange(1000.0)
    lo, hi = tail_ess(x, np.ones(1000))
    assert lo == pytest.approx(50.5, abs=1.0) and hi == pytest.approx(50.5, abs=1.0)
    w = np.ones(1000)
    w[-1] = 40.0  # one heavy draw in the upper tail
    lo, hi = tail_ess(x, w)
    assert hi < 8.0 and lo == pytest.approx(0.05 * 1039, abs=1.5)  # 5 % of the weight
    assert thin_tails({"a": (60.0, 7.5), "b": (30.0, 99.0)}, 40.0) == ["a q95 (7.5)",
                                                                         "b q05 (30.0)"]


def test_a_thin_proposal_on_a_heavy_tail_fails_though_pareto_k_is_below_0_7():
    ref = ImportanceReferee(n_draws=2000, prior_share=0.02, widen=0.6, n_stages=1,
                            n_search=2000, ess_min=100.0)
    res = ref.run(HeavyTail(), PRIORS, seed=22)  # k 0.18; q05(a) 8.7 errors off, tail ESS 10
    ver = res.meta["convergence"]
    k = res.meta["pareto_k"]
    assert k < 0.7, f"Pareto k = {k:.2f}"
    assert res.meta["kish_ess"] >= 100.0  # the global Kish ESS is fine too
    assert not res.meta["converged"], f"k = {k:.2f}: {ver['reasons']}"
    assert ver["thin_tails"] and "tail ESS" in ver["reasons"][-1], ver["reasons"]
    assert ver["criteria"]["tail_ess_min"] == TAIL_ESS_MIN
    per = ver["per_parameter"]["a"]
    assert per["tail_ess_q05"] < TAIL_ESS_MIN
    z = _tail_z(res)["a.q05"]
    assert abs(z) > 3.0, z  # what the rule stops: a quantile far off in its own errors
    line = one_line("referee", ver)
    assert line.startswith("referee: NOT CONVERGED") and "tail ESS <" in line, line


@pytest.mark.slow
def test_on_the_heavy_tail_the_errors_cover_the_truth_or_the_verdict_fails():
    """12 seeds in three settings: the runs the verdict passes have calibrated errors.

    Settings of benchmarks/calibrate_referee_tails.py: 300 draws (tail ESS 7-12), 1000 draws
    (25-45), a thin proposal of 2000 draws (2-9). The seeds (100-111) are outside the
    calibration's (0-24). A review found that on fresh seeds about 1 certified run in 12 has one
    of its six statistics beyond 3.5 of its error (the delta-method quantile error is itself
    noisy: rms z 1.1 on exact iid draws), so the test asks for at most a quarter of the passed
    runs beyond 3.5 and none beyond 6, not for every one within 3.5.
    """
    settings = [{"n_draws": 300}, {"n_draws": 1000},
                {"n_draws": 2000, "prior_share": 0.02, "widen": 0.6, "n_stages": 1}]
    passed_by_tails_alone, passed = [], []
    mean_a, sd_a = _moments_a()
    for kw in settings:
        for seed in range(100, 112):
            res = ImportanceReferee(n_search=2000, ess_min=100.0, **kw).run(
                HeavyTail(), PRIORS, seed=seed)
            z = _tail_z(res)
            err = res.meta["mcse"]["a"]
            z.update({"a.mean": (res.mean()[0] - mean_a) / err["mean"],
                      "a.sd": (res.std()[0] - sd_a) / err["sd"]})
            ver = res.meta["convergence"]
            if res.meta["converged"]:
                passed.append(max(abs(v) for v in z.values()))
            elif len(ver["reasons"]) == 1 and ver["thin_tails"]:
                passed_by_tails_alone.append(max(abs(v) for v in z.values()))
    assert len(passed) >= 6, passed
    assert sum(z > 3.5 for z in passed) <= len(passed) / 4 and max(passed) < 6.0, passed
    # the rule is what fails them: without it some of those runs would pass off by > 3 errors
    assert passed_by_tails_alone and max(passed_by_tails_alone) > 3.0, passed_by_tails_alone


def test_the_tail_rule_fails_the_old_referee_that_certified_a_wrong_posterior():
    """tests/samplers/test_samplers_referee.py: one t per stage, untempered fits, passes
    Pareto k (0.32) and Kish ESS (635) with a weak sd 6 errors off; its tails do not."""
    from test_samplers_referee import _problem, _z_scores

    like, priors = _problem(3)
    old = ImportanceReferee(n_draws=40000, n_stages=3, components=1, anneal_ess=1e-6,
                            widen_fit=1.5).run(like, priors, seed=1)
    assert np.max(np.abs(_z_scores(old, 3))) > 6
    ver = old.meta["convergence"]
    assert old.meta["pareto_k"] < 0.7 and old.meta["kish_ess"] > 400, ver
    assert not old.meta["converged"] and ver["reasons"] == [ver["reasons"][0]], ver["reasons"]
    assert ver["thin_tails"][0].startswith("p2 q95"), ver["thin_tails"]
