"""The third-party nested samplers (UltraNest, nautilus) against analytic truth.

The problem is a product of independent 1-D Gaussian likelihoods under wide uniform priors:
the posterior of x_j is N(mu_j, sd_j) (the prior truncates it at > 10 sd, negligibly) and
Z = prod_j 1 / (max_j - min_j). Each adapter's mean, sd and ln Z must lie within 4 of its own
quoted MC errors, and its verdict must be ``converged``.
"""

from __future__ import annotations

import os
import sys
from types import SimpleNamespace

import numpy as np
import pytest

import eorinfer
from eorinfer.errors import ConfigError
from eorinfer.inference.priors import PriorSet, Uniform
from eorinfer.products.result import Result
from eorinfer.samplers.factory import get_sampler, result_stem
from eorinfer.utils.registry import samplers

MU = np.array([0.5, -1.0])
SD = np.array([0.3, 0.5])
LO, HI = -5.0, 5.0


class GaussianProduct:
    """ln L(x) = sum_j ln N(x_j; mu_j, sd_j): batch ``log_likelihood`` (n, P) -> (n,)."""

    def __init__(self, mu: np.ndarray, sd: np.ndarray) -> None:
        self.mu, self.sd = np.asarray(mu, float), np.asarray(sd, float)
        self.param_names = tuple(f"x{j}" for j in range(self.mu.size))

    def log_likelihood(self, theta: np.ndarray) -> np.ndarray:
        z = (np.asarray(theta, float) - self.mu) / self.sd
        return np.sum(-0.5 * z**2 - np.log(self.sd * np.sqrt(2.0 * np.pi)), axis=-1)


def gaussian_problem() -> SimpleNamespace:
    """What :func:`eorinfer.sample` reads of a Problem, on the Gaussian product."""
    like = GaussianProduct(MU, SD)
    priors = PriorSet(like.param_names, {n: Uniform(LO, HI) for n in like.param_names})
    return SimpleNamespace(likelihood=like, priors=priors, marginalised=False,
                           resolved_priors={})


LOGZ_EXACT = -MU.size * np.log(HI - LO)


def check_against_truth(res: Result) -> None:
    """Mean, sd and ln Z within 4 of the run's own MC errors; the verdict converged."""
    mean, sd = res.mean(), res.std()
    for j, name in enumerate(res.param_names):
        err = res.meta["mcse"][name]
        assert abs(mean[j] - MU[j]) < 4 * err["mean"], (name, mean[j], MU[j], err)
        assert abs(sd[j] - SD[j]) < 4 * err["sd"], (name, sd[j], SD[j], err)
        assert 0 < err["mean"] < 0.1 * SD[j]  # a real, small error, not a placeholder
    assert 0 < res.logzerr < 0.5
    assert abs(res.logz - LOGZ_EXACT) < 4 * res.logzerr, (res.logz, LOGZ_EXACT, res.logzerr)
    assert res.meta["convergence"]["converged"], res.meta["convergence"]["reasons"]
    assert np.isclose(np.sum(res.weights), 1.0)


def test_ultranest_recovers_gaussian_product():
    pytest.importorskip("ultranest")
    state = np.random.get_state()[1].copy()  # noqa: NPY002 - UltraNest uses the global state
    res = eorinfer.sample(gaussian_problem(), "ultranest", seed=3, min_num_live_points=150,
                          min_ess=200, ess_min=200)
    assert res.sampler == "ultranest"
    check_against_truth(res)
    # numpy's global generator, which UltraNest draws from, is as it was
    assert np.array_equal(np.random.get_state()[1], state)  # noqa: NPY002
    # birth contours from UltraNest's tree: 150 points drawn from the prior, and the counts
    # of live points they give are UltraNest's (150 until the run widens or ends)
    assert res.has_birth_contours
    assert int(np.sum(np.isneginf(res.logl_birth))) >= 150
    assert res.nlive[0] >= 150 and res.nlive[-1] == 1
    assert np.all(res.logl_birth < res.log_likelihood)


@pytest.mark.slow
def test_ultranest_same_seed_same_result():
    pytest.importorskip("ultranest")
    kw = {"seed": 5, "min_num_live_points": 100, "min_ess": 100, "ess_min": 100}
    a = eorinfer.sample(gaussian_problem(), "ultranest", **kw)
    b = eorinfer.sample(gaussian_problem(), "ultranest", **kw)
    assert np.array_equal(a.samples, b.samples) and a.logz == b.logz


@pytest.mark.slow
def test_nautilus_recovers_gaussian_product():
    pytest.importorskip("nautilus")
    res = eorinfer.sample(gaussian_problem(), "nautilus", seed=3, n_live=500, n_eff=2000,
                          n_networks=1)
    assert res.sampler == "nautilus"
    check_against_truth(res)
    assert res.meta["n_calls"] > 0 and res.meta["success"]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "module", "settings"), [
    ("ultranest", "ultranest", {"min_num_live_points": 100, "min_ess": 100, "ess_min": 100}),
    ("nautilus", "nautilus", {"n_live": 300, "n_eff": 1000, "n_networks": 1})])
def test_resume_from_the_checkpoint_redoes_nothing(tmp_path, name, module, settings):
    pytest.importorskip(module)
    pytest.importorskip("h5py")
    first = eorinfer.sample(gaussian_problem(), name, seed=2, outdir=tmp_path, **settings)
    again = eorinfer.sample(gaussian_problem(), name, seed=2, outdir=tmp_path, resume=True,
                            **settings)
    assert again.meta["resumed"] and again.logz == first.logz
    assert again.meta["n_calls"] == first.meta["n_calls"]  # the stored run, no new sampling
    assert np.array_equal(again.samples, first.samples)


@pytest.mark.parametrize(("name", "module", "dist"), [("ultranest", "ultranest", "ultranest"),
                                                      ("nautilus", "nautilus",
                                                       "nautilus-sampler")])
def test_missing_package_is_one_line(monkeypatch, name, module, dist):
    # None in sys.modules makes the package unimportable, as when it is not installed
    monkeypatch.setitem(sys.modules, module, None)
    monkeypatch.delitem(samplers._loaded, name, raising=False)
    with pytest.raises(ConfigError) as info:
        samplers.validate(name)  # what the configuration check of sampler.name does
    msg = str(info.value)
    assert msg.startswith(f"sampler.name = '{name}'") and f"pip install {dist}" in msg
    assert "\n" not in msg
    with pytest.raises(ConfigError, match=f"pip install {dist}"):
        eorinfer.sample(gaussian_problem(), name)


def test_registered_as_plugins():
    for name in ("ultranest", "nautilus"):
        assert name in samplers.plugins()
        assert name not in samplers.builtin_names()
        assert result_stem(name) == name
    pytest.importorskip("ultranest")
    cls = get_sampler("ultranest")
    assert cls.name == "ultranest" and "min_num_live_points" in cls.default_kwargs
    with pytest.raises(ConfigError, match="sampler.ultranest.nlive"):
        cls(nlive=10)  # dynesty's key is not UltraNest's


CONFIG = """
name = "thirdparty"
[beam]
kind = "gaussian"
[sky]
nside = 8
[freqs]
step_mhz = 2.0
[noise]
eta_max = 2.5
[signal]
model = "gaussian"
params = {A = -150.0, nu0 = 75.0, sigma = 10.0, b = 0.0}
[foreground]
model = "logpoly"
degree = 5
[likelihood]
marginalise_foreground = true
[priors.foreground]
dist = "auto_foreground"
width = 1000
[priors]
A = {dist = "uniform", min = -400.0, max = 0.0}
nu0 = {dist = "uniform", min = 55.0, max = 95.0}
sigma = {dist = "uniform", min = 3.0, max = 30.0}
b = {dist = "fixed", value = 0.0}
[sampler]
progress = false
[compare]
degrees = [5]
signal_models = ["none"]
seeds = [1, 2]
width_factors = []
"""
TRUTH = {"A": -150.0, "nu0": 75.0, "sigma": 10.0}
NAUTILUS_CLI = ("a fit runs a plug-in with its default_kwargs: nautilus' (2000 live points, "
                "n_eff 10000) make this fit + compare about 10 min on 2 shared cores, too "
                "long for CI: run it with EORINFER_NAUTILUS_CLI=1")


@pytest.mark.slow
@pytest.mark.parametrize(("name", "module"), [("ultranest", "ultranest"),
                                              pytest.param("nautilus", "nautilus",
                                                           marks=pytest.mark.skipif(
                                                               not os.environ.get(
                                                                   "EORINFER_NAUTILUS_CLI"),
                                                               reason=NAUTILUS_CLI))])
def test_fit_and_compare_through_the_cli(tmp_path, name, module):
    """``eorinfer fit --set sampler.name=<name>`` and ``eorinfer compare`` on a tiny config."""
    pytest.importorskip(module)
    import json

    from eorinfer.cli import main
    from eorinfer.products.result_io import read_result

    cfg = tmp_path / "fit.toml"
    cfg.write_text(CONFIG)
    out = tmp_path / "fit"
    assert main(["fit", str(cfg), "--out", str(out), "--no-plots", "--quiet",
                 "--set", f"sampler.name={name}"]) == 0
    res = read_result(out / f"{name}.nc")
    assert res.sampler == name and res.param_names == ("A", "nu0", "sigma")
    for j, p in enumerate(res.param_names):  # the injection, within 3 posterior sd
        assert abs(res.mean()[j] - TRUTH[p]) < 3 * res.std()[j], (p, res.mean()[j])
    verdicts = json.loads((out / "verdicts.json").read_text())
    assert verdicts["samplers"][name]["converged"] is True
    cmp_out = tmp_path / "cmp"
    assert main(["compare", str(cfg), "--out", str(cmp_out), "--quiet",
                 "--set", f"sampler.name={name}"]) == 0
    payload = json.loads((cmp_out / "compare.json").read_text())
    rows = {r["model"]: r for r in payload["rows"]}
    assert payload["meta"]["sampler"] == name
    # the 150 mK trough is far above the noise: no signal loses by far, by this sampler's ln Z
    assert rows["none, degree 5"]["ln_bayes_vs_reference"] < -20
