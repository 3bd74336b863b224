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


# The SBC defaults of [sbc.sampler]; dynesty with 100 live points and 20 MC-error replicates
# (its replicate runs are 40 % of a fit here and play no part in the ranks) to halve the cost.
FAST = {"dynesty": {"nlive": 100, "advanced": {"mcse_replicates": 20}}}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["ultranest", "eorinfer.samplers.ultranest:UltraNestSampler"])
def test_plugin_adapter_runs_through_sbc(name, tmp_path):
    """A plug-in adapter, by registered name and by import path, through the SBC study: its
    weighted samples resampled within their ESS, ranks in 0..n_post, files by its stem."""
    pytest.importorskip("ultranest")
    cfg = _cfg(samplers=[name], n_post=50)
    out = sbc_study(toy(), {name: sbc_sampler(name, cfg)}, 3, 7, tmp_path, n_post=50,
                    plots=False)
    res = out["results"][0]
    assert res.sampler == "ultranest" and res.n_draws + res.n_skipped == 3
    assert res.n_draws >= 1 and res.ranks.max() <= 50
    assert (tmp_path / "sbc.json").is_file() and "ultranest" in (tmp_path / "sbc.md").read_text()


def _through(name: str, sigma_fit: float, seed: int) -> dict[str, Any]:
    cfg = _cfg(sampler=FAST)
    return sbc_study(toy(sigma_fit), {name: sbc_sampler(name, cfg)}, N_SBC, seed, None)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["dynesty", "emcee"])
def test_sbc_through_the_sampler_passes(name):
    """The true likelihood: only converged fits ranked, thinned draws, verdict pass."""
    ok = _through(name, SIGMA, 2026)
    res = ok["results"][0]
    print(f"\nSBC through {name}, {N_SBC} draws: {res.n_draws} ranked, {res.n_skipped} skipped,"
          f" {res.wall_s:.0f} s; verdict {ok['verdict']['verdict']}")
    assert res.n_draws + res.n_skipped == N_SBC and res.n_draws >= 0.9 * N_SBC
    assert res.ranks.min() >= 0 and res.ranks.max() <= 100
    assert ok["verdict"]["verdict"] == "pass", ok["verdict"]["flagged"]


@pytest.mark.slow
@pytest.mark.parametrize("name", ["dynesty", "emcee"])
def test_sbc_through_the_sampler_catches_a_narrow_likelihood(name):
    """The power: a likelihood whose sigma is 0.7 x the simulator's fails the verdict."""
    bad = _through(name, 0.7 * SIGMA, 2026)
    res = bad["results"][0]
    print(f"\nSBC through {name}, likelihood sigma 0.7 x, {res.n_draws} ranked, "
          f"{res.wall_s:.0f} s: {bad['verdict']['flagged']}")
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


# --------------------------------------------------------------------------- a Python Problem


def _python_problem(noise_k: float = 0.03):
    """A Problem from objects: Gaussian trough with free amplitude A (nu0, sigma, b fixed) on a
    linlog foreground marginalised with its normal priors: the posterior of A is Gaussian."""
    from eorinfer.inference.build import Problem
    from eorinfer.inference.model import ForegroundBasis
    from eorinfer.inference.priors import Fixed
    from eorinfer.products.observed import ObservedSpectrum
    from eorinfer.signal.registry import get_signal_model

    freq = np.arange(50.0, 111.0, 2.0)
    fg = ForegroundBasis(freq, "linlog", 2)
    data = ObservedSpectrum(freq, 3000.0 * (freq / 75.0) ** -2.5, np.full(freq.size, noise_k))
    priors = {"A": Normal(-150.0, 40.0), "nu0": Fixed(75.0), "sigma": Fixed(10.0),
              "b": Fixed(0.0)}
    fg_priors = [Normal(3000.0, 100.0), Normal(0.0, 100.0), Normal(0.0, 30.0)]  # T > 0
    return Problem.from_objects(data, fg, get_signal_model("gaussian"), priors=priors,
                                foreground_priors=fg_priors, marginalise=True)


def _simulator(problem, noise_k: float):
    """Foreground coefficients from the problem's own priors, the trough, noise of sd noise_k."""
    from eorinfer.inference.model import SkyModel

    sky = SkyModel(problem.data.freq_mhz, problem.sky_model.foreground, problem.sky_model.signal)

    def simulate(params, rng):
        coeffs = [p.sample(1, rng)[0] for p in problem.fg_priors]
        theta = np.array([params[n] for n in problem.sky_model.signal_names] + coeffs)
        t = np.asarray(sky(theta[None, :]), float).reshape(-1)
        return t + noise_k * rng.standard_normal(t.size)

    return simulate


def _quadratic_posterior(problem, rng, m: int = 100):
    """Exact Gaussian posterior of the one free parameter from three ln-posterior values."""
    def lp(a):
        x = np.array([[a]])
        return float(np.asarray(problem.likelihood.log_likelihood(problem.priors.full(x)))[0]
                     + np.asarray(problem.priors.ln_prob(x)).reshape(-1)[0])

    a0, d = -150.0, 20.0
    f0, fm, fp = lp(a0), lp(a0 - d), lp(a0 + d)
    curv = (fp - 2 * f0 + fm) / d**2  # = -1 / s^2
    mean = a0 - (fp - fm) / (2 * d) / curv
    return rng.normal(mean, np.sqrt(-1 / curv), size=(m, 1))


def test_python_problem_route_is_calibrated_and_catches_wrong_noise():
    """problem_sbc rebuilds a Python-built Problem on each simulated spectrum (priors,
    foreground, signal and marginalisation kept): with the right noise the exact posterior
    passes; data noisier (0.06 K) than the problem's sigma (0.03 K) fails."""
    from eorinfer.pipeline.sbc import problem_sbc

    problem = _python_problem(0.03)
    results = {}
    for noise in (0.03, 0.06):
        prob = problem_sbc(problem, _simulator(problem, noise))
        assert prob.param_names == ("A",)
        # seed 3: one of the ~97 % of seeds where a calibrated study passes (seed 8 is one
        # of the ~3 % false alarms of a 5 % family-wise test)
        # (the wrong noise, twice the problem's sigma, is caught with half the draws)
        results[noise] = run_sbc(prob.draw_prior, prob.simulate, _quadratic_posterior,
                                 N_SBC if noise == 0.03 else N_SBC // 2, 3,
                                 param_names=prob.param_names, n_post=100)
    ok, bad = sbc_verdict([results[0.03]]), sbc_verdict([results[0.06]])
    assert ok["verdict"] == "pass", ok["flagged"]
    assert bad["verdict"] == "fail" and results[0.06].coverage(0.95)[0] < 0.85


def test_python_problem_simulator_must_return_the_channels():
    from eorinfer.errors import InputError
    from eorinfer.pipeline.sbc import problem_sbc

    problem = _python_problem()
    prob = problem_sbc(problem, lambda params, rng: np.zeros(3))
    with pytest.raises(InputError, match="shape"):
        prob.simulate(prob.draw_prior(np.random.default_rng(1)), np.random.default_rng(2))


@pytest.mark.slow
def test_sbc_of_problem_through_dynesty():
    """The Python route end to end: sbc_of_problem fits each draw with the real adapter."""
    from eorinfer.pipeline.sbc import sbc_of_problem

    problem = _python_problem()
    out = sbc_of_problem(problem, _simulator(problem, 0.03), ["dynesty"], n=N_SBC, seed=4,
                         settings=FAST)
    res = out["results"][0]
    print(f"\nsbc_of_problem, dynesty: {res.n_draws} ranked, {res.wall_s:.0f} s, "
          f"{out['verdict']['verdict']}")
    assert res.n_draws >= 0.9 * N_SBC and out["verdict"]["verdict"] == "pass", out["verdict"]
