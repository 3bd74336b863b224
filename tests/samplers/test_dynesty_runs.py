"""dynesty as K independent runs merged: exact posterior, between-run errors, resume, input."""

from __future__ import annotations

import numpy as np
import pytest
from test_samplers_interrupt import _problem

from eorinfer.errors import ConfigError
from eorinfer.inference.analytic import linear_gaussian_posterior
from eorinfer.samplers.dynesty import DynestySampler


class Forbidden:
    """A likelihood that must not be called (a resumed fit that has every run finished)."""

    param_names = ("a0", "a1")

    def log_likelihood(self, theta):
        raise AssertionError("a finished run was sampled again")


def _exact():
    like, plain, priors = _problem(10**9, KeyboardInterrupt())
    exact = linear_gaussian_posterior(plain.design, plain.y, plain.sigma, np.zeros(2),
                                      np.full(2, 5.0))
    return plain, priors, exact


def test_merged_runs_recover_the_exact_posterior_and_evidence(tmp_path):
    plain, priors, exact = _exact()
    res = DynestySampler(nlive=160, runs=4, sample="unif", dlogz=0.1).run(
        plain, priors, seed=2, outdir=tmp_path)
    assert res.meta["runs"] == 4 and len(res.meta["logz_runs"]) == 4
    assert abs(res.logz - exact.logz) < 4 * res.logzerr
    # the evidence error is at least the spread of the four runs / 2
    assert res.logzerr >= np.std(res.meta["logz_runs"], ddof=1) / 2 - 1e-12
    for j, name in enumerate(priors.free_names):
        err = res.meta["mcse"][name]
        assert abs(res.mean()[j] - exact.mean[j]) < 4 * err["mean"], name
        assert abs(res.std()[j] / np.sqrt(exact.cov[j, j]) - 1) < 4 * err["sd"] / res.std()[j]
    assert "spread of the 4 independent runs" in res.meta["mcse_method"]
    assert sorted(p.name for p in tmp_path.glob("dynesty_run*.done.pkl")) == [
        f"dynesty_run{k}.done.pkl" for k in range(4)]


def test_a_resumed_fit_reuses_every_finished_run(tmp_path):
    plain, priors, _ = _exact()
    sampler = DynestySampler(nlive=60, runs=3, sample="unif", dlogz=0.5)
    first = sampler.run(plain, priors, seed=4, outdir=tmp_path)
    again = sampler.run(Forbidden(), priors, seed=4, outdir=tmp_path, resume=True)
    np.testing.assert_array_equal(first.samples, again.samples)
    assert again.meta["resumed"]
    # without resume the finished runs are removed and the fit starts over
    with pytest.raises(AssertionError, match="sampled again"):
        sampler.run(Forbidden(), priors, seed=4, outdir=tmp_path)
    assert not list(tmp_path.glob("dynesty_run*.done.pkl"))


def test_too_many_runs_for_the_live_points_is_refused_before_sampling():
    plain, priors, _ = _exact()
    with pytest.raises(ConfigError, match="sampler.dynesty.runs"):
        DynestySampler(nlive=20, runs=4).run(Forbidden(), priors, seed=1)
    with pytest.raises(ConfigError, match="dynamic"):
        DynestySampler(nlive=200, runs=2, dynamic=True).run(Forbidden(), priors, seed=1)


def test_the_fit_preflight_refuses_too_many_runs_before_any_work():
    from pathlib import Path

    from eorinfer.config import load_config
    from eorinfer.pipeline.checks import check_sampling

    model = Path(__file__).resolve().parents[2] / "models" / "paper_example.toml"
    check_sampling(load_config(model), warn=False)  # 8 runs of 200: allowed
    with pytest.raises(ConfigError, match="sampler.dynesty.runs = 200"):
        check_sampling(load_config(model, ["sampler.dynesty.runs=200"]), warn=False)


def test_the_fit_preflight_refuses_too_many_referee_runs_before_any_work():
    from pathlib import Path

    from eorinfer.config import load_config
    from eorinfer.pipeline.checks import check_sampling

    model = Path(__file__).resolve().parents[2] / "models" / "paper_example.toml"
    with pytest.raises(ConfigError, match="sampler.referee.runs = 5000"):
        check_sampling(load_config(model, ["sampler.referee.runs=5000"]), warn=False)
    # the same rule with the referee off is not checked (it never runs)
    check_sampling(load_config(model, ["sampler.referee.runs=5000",
                                       "sampler.referee.run=false"]), warn=False)
