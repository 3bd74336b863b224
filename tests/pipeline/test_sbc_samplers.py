"""SBC through the real sampler adapters on a linear-Gaussian toy whose posterior is exact.

The toy: y_i = a + b x_i + noise (sd ``SIGMA``) on 20 points, normal priors N(0, 1) on a and b,
so the posterior is the conjugate Gaussian. The slow tests run the whole machinery of
``eorinfer sbc`` (:func:`~eorinfer.pipeline.sbc.sbc_sampler` with the SBC defaults,
:func:`~eorinfer.pipeline.sbc.sampler_posterior`: the adapters' own convergence verdicts,
thinning by the autocorrelation time or resampling within the Kish ESS, the skipping of
unconverged fits) and must pass the verdict with the true likelihood and fail it with a
likelihood whose sigma is 0.7 x the simulator's (posteriors ~30 % too narrow).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from eorinfer.config import config_from_dict
from eorinfer.errors import ConfigError
from eorinfer.inference.priors import Normal, PriorSet
from eorinfer.pipeline.sbc import (
    SbcProblem,
    run_sbc,
    sampler_posterior,
    sbc_sampler,
    sbc_study,
)
from eorinfer.pipeline.sbc_verdict import sbc_verdict

X = np.linspace(-1.0, 1.0, 20)
SIGMA = 0.5
PRIOR_SD = 1.0
N_SBC = 100  # simulations per sampler in the slow tests (and bench_sbc_false_alarm.py)
PRIORS = PriorSet(("a", "b"), {"a": Normal(0.0, PRIOR_SD), "b": Normal(0.0, PRIOR_SD)})


class LineLikelihood:
    """Gaussian ln L of a straight line a + b x with noise sd ``sigma`` (batch or single)."""

    param_names = ("a", "b")

    def __init__(self, y: np.ndarray, sigma: float) -> None:
        self.y, self.sigma = np.asarray(y, float), float(sigma)

    def log_likelihood(self, theta: np.ndarray) -> Any:
        t = np.atleast_2d(np.asarray(theta, float))
        model = t[:, :1] + t[:, 1:2] * X[None, :]
        out = -0.5 * np.sum(((self.y[None, :] - model) / self.sigma) ** 2, axis=1)
        return float(out[0]) if np.ndim(theta) == 1 else out


@dataclass(frozen=True)
class ToyProblem:
    """What a sampler needs: ``likelihood`` and ``priors``, plus the data (for the exact fit)."""

    likelihood: LineLikelihood
    priors: PriorSet
    y: np.ndarray


def toy(sigma_fit: float = SIGMA) -> SbcProblem:
    """The SBC pieces: truths from N(0, 1), data with sd SIGMA, fitted with sd ``sigma_fit``."""
    def draw_prior(rng: np.random.Generator) -> np.ndarray:
        return PRIORS.sample(1, rng)[0]

    def simulate(theta: np.ndarray, rng: np.random.Generator) -> ToyProblem:
        y = theta[0] + theta[1] * X + SIGMA * rng.standard_normal(X.size)
        return ToyProblem(LineLikelihood(y, sigma_fit), PRIORS, y)

    return SbcProblem(draw_prior, simulate, ("a", "b"))


def exact_posterior(problem: ToyProblem, rng: np.random.Generator, m: int = 100) -> np.ndarray:
    """``m`` draws of the conjugate Gaussian posterior of the problem's own likelihood."""
    design = np.stack([np.ones_like(X), X], axis=1)
    prec = design.T @ design / problem.likelihood.sigma**2 + np.eye(2) / PRIOR_SD**2
    cov = np.linalg.inv(prec)
    mean = cov @ (design.T @ problem.y) / problem.likelihood.sigma**2
    return rng.multivariate_normal(mean, cov, size=m)


def _cfg(**sbc: Any):
    return config_from_dict({"name": "toy", "sbc": {"n_post": 100, **sbc}})


def test_toy_exact_posterior_passes_and_narrow_likelihood_fails():
    """The toy and its wrong likelihood as the samplers see them, judged on exact draws."""
    ok = run_sbc(toy().draw_prior, toy().simulate, exact_posterior, N_SBC, 5,
                 param_names=("a", "b"), n_post=100, sampler="exact")
    assert sbc_verdict([ok])["verdict"] == "pass", sbc_verdict([ok])["flagged"]
    narrow = toy(0.7 * SIGMA)
    bad = run_sbc(narrow.draw_prior, narrow.simulate, exact_posterior, N_SBC, 5,
                  param_names=("a", "b"), n_post=100, sampler="exact")
    verdict = sbc_verdict([bad])
    assert verdict["verdict"] == "fail"
    # the same truths and data in both runs (same seed), only the likelihood differs
    np.testing.assert_array_equal(ok.truths, bad.truths)
    # 95 % intervals 0.7 x too narrow cover ~ P(|z| < 1.37) = 0.83
    assert np.all(bad.coverage(0.95) < 0.9)


def test_plugin_sampler_is_built_with_its_defaults_and_ess_min_n_post():
    pytest.importorskip("ultranest")
    s = sbc_sampler("ultranest", _cfg(samplers=["ultranest"], n_post=60))
    assert type(s).__name__ == "UltraNestSampler"
    assert s.kwargs["ess_min"] == 60.0
    assert s.kwargs["min_num_live_points"] == type(s).default_kwargs["min_num_live_points"]
    path = sbc_sampler("eorinfer.samplers.ultranest:UltraNestSampler", _cfg())
    assert type(path) is type(s)


def test_builtin_sbc_sampler_takes_sbc_settings():
    s = sbc_sampler("dynesty", _cfg(sampler={"dynesty": {"nlive": 77}}, n_post=50))
    assert s.kwargs["nlive"] == 77 and s.kwargs["ess_min"] == 50.0
    e = sbc_sampler("emcee", _cfg())
    assert e.kwargs["walkers"] == 12 and e.kwargs["ess_min"] == 100.0  # the SBC defaults


@pytest.mark.parametrize("bad, fragment", [
    (["polychord"], "sbc.samplers = 'polychord'"),
    (["both"], "sbc.samplers = 'both'"),
    ([], "at least one sampler"),
    (["dynesty", "dynesty"], "each sampler once"),
    (["eorinfer:NoSuchSampler"], "has no 'NoSuchSampler'"),
])
def test_unknown_sbc_sampler_is_a_config_error(bad, fragment):
    with pytest.raises(ConfigError, match=fragment.replace("(", r"\(")):
        _cfg(samplers=bad)


def test_same_stem_twice_is_refused_before_any_fit():
    cfg = _cfg(samplers=["ultranest", "eorinfer.samplers.ultranest:UltraNestSampler"]) \
        if _has("ultranest") else None
    if cfg is None:
        pytest.skip("ultranest not installed")
    adapters = {n: sbc_sampler(n, cfg) for n in cfg.sbc.samplers}
    with pytest.raises(ConfigError, match="file stems differ"):
        sbc_study(toy(), adapters, 3, 1, None)


def _has(module: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(module) is not None


@pytest.mark.slow
def test_unconverged_emcee_fits_are_skipped_not_ranked():
    """emcee stopped far short of convergence: every fit is counted as skipped, none ranked,
    and the verdict fails saying so (a capped sampler cannot pass SBC by luck)."""
    cfg = _cfg(sampler={"emcee": {"steps": 300, "check_every": 100}})
    out = sbc_study(toy(), {"emcee": sbc_sampler("emcee", cfg)}, 3, 1, None)
    assert out["n_skipped"] == {"emcee": 3} and out["results"][0].n_draws == 0
    assert out["verdict"]["verdict"] == "fail"
    assert "no converged fit to rank (3 skipped)" in out["verdict"]["flagged"][0]


def _through(name: str, sigma_fit: float, seed: int) -> dict[str, Any]:
    return sbc_study(toy(sigma_fit), {name: sbc_sampler(name, _cfg())}, N_SBC, seed, None)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["dynesty", "emcee"])
def test_sbc_through_the_sampler_passes_and_catches_a_narrow_likelihood(name):
    ok = _through(name, SIGMA, 2026)
    res = ok["results"][0]
    print(f"\nSBC through {name}, {N_SBC} draws: {res.n_draws} ranked, {res.n_skipped} skipped,"
          f" {res.wall_s:.0f} s; verdict {ok['verdict']['verdict']}")
    assert res.n_draws + res.n_skipped == N_SBC and res.n_draws >= 0.9 * N_SBC
    assert res.ranks.max() <= 100
    assert ok["verdict"]["verdict"] == "pass", ok["verdict"]["flagged"]
    bad = _through(name, 0.7 * SIGMA, 2026)
    print(f"  likelihood sigma 0.7 x: {bad['verdict']['flagged']}")
    assert bad["verdict"]["verdict"] == "fail"
    assert any(f.startswith(f"{name}/") for f in bad["verdict"]["flagged"])
    # too narrow: the 95 % rank intervals cover well below nominal for both parameters
    for row in bad["verdict"]["rows"]:
        assert row["coverage_95"] < row["nominal_95"] - 0.05, row


def test_sampler_posterior_runs_the_adapter_and_thins():
    """One real dynesty fit of the toy: at most n_post draws, near the exact posterior."""
    prob = toy().simulate(np.array([0.3, -0.5]), np.random.default_rng(3))
    post = sampler_posterior(sbc_sampler("dynesty", _cfg(sampler={"dynesty": {"nlive": 60}},
                                                         n_post=50)), 50, "dynesty")
    draws, converged = post(prob, np.random.default_rng(4))
    exact = exact_posterior(prob, np.random.default_rng(5), 20000)
    assert draws.shape[1] == 2 and draws.shape[0] <= 50
    z = (draws.mean(axis=0) - exact.mean(axis=0)) / (exact.std(axis=0) / np.sqrt(len(draws)))
    assert np.all(np.abs(z) < 4.5), z
    assert isinstance(converged, bool)
