import dataclasses

import numpy as np
import pytest
from scipy import stats

from eorinfer._version import __version__
from eorinfer.products.result import RESULT_SCHEMA, Result
from eorinfer.products.result_io import read_inference_data, read_result, write_result
from eorinfer.results.compare import compare_results
from eorinfer.results.diagnostics import summarise


def _mcmc(rng, n_chain=4, n_draw=500, shift=0.0):
    x = rng.standard_normal((n_chain * n_draw, 2)) * [1.0, 3.0] + [shift, 5.0]
    n = x.shape[0]
    return Result(samples=x, weights=np.full(n, 1 / n), log_likelihood=-0.5 * (x**2).sum(1),
                  log_prior=np.zeros(n), param_names=("a", "b"), sampler="emcee",
                  n_chains=n_chain, seed=3, config_hash="abc", meta={"tau": [1.0, 1.0]})


def _nested(rng, n=4000):
    x = rng.uniform([-8.0, -19.0], [8.0, 29.0], size=(n, 2))  # 8 sd either side
    logw = stats.norm.logpdf(x[:, 0]) + stats.norm.logpdf(x[:, 1], 5.0, 3.0)
    w = np.exp(logw - logw.max())
    w /= w.sum()
    return Result(samples=x, weights=w, log_likelihood=logw, log_prior=np.full(n, -np.log(400)),
                  param_names=("a", "b"), sampler="dynesty", logz=-6.0, logzerr=0.1, seed=4)


def test_result_is_immutable_and_documented(rng):
    res = _mcmc(rng)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.sampler = "x"
    with pytest.raises(ValueError):
        res.samples[0, 0] = 1.0
    for name, *_ in RESULT_SCHEMA:
        assert name in Result.__doc__


@pytest.mark.parametrize("kind", ["mcmc", "nested"])
def test_netcdf_round_trip_keeps_everything(kind, rng, tmp_path):
    res = _mcmc(rng) if kind == "mcmc" else _nested(rng)
    path = write_result(res, tmp_path / f"{res.sampler}.nc")
    back = read_result(path)
    assert np.allclose(back.samples, res.samples) and np.allclose(back.weights, res.weights)
    assert np.allclose(back.log_likelihood, res.log_likelihood)
    assert back.param_names == res.param_names and back.sampler == res.sampler
    assert back.seed == res.seed and back.config_hash == res.config_hash
    idata = read_inference_data(path)
    assert {"posterior", "sample_stats", "log_likelihood"} <= set(idata.groups())
    assert idata.posterior.attrs["eorinfer_version"] == __version__
    if kind == "nested":
        assert "nested" in idata.groups()
        assert back.logz == res.logz and back.logzerr == res.logzerr
    assert [p.name for p in tmp_path.iterdir()] == [path.name]


def test_summary_matches_numpy_and_weighted_moments(rng):
    res = _mcmc(rng)
    rows = {r["param"]: r for r in summarise([res], {"a": 0.0})}
    assert rows["a"]["mean"] == pytest.approx(res.samples[:, 0].mean())
    assert rows["b"]["sd"] == pytest.approx(res.samples[:, 1].std(ddof=1), rel=1e-3)
    assert 0.99 < rows["a"]["r_hat"] < 1.01  # independent draws
    assert rows["a"]["ess_bulk"] > 1000
    assert rows["b"]["hdi_low"] == pytest.approx(5.0 - 1.88 * 3.0, abs=0.5)
    nest = _nested(rng, n=20000)
    err = np.array([1.0, 3.0]) / np.sqrt(nest.ess())
    assert np.all(np.abs(nest.mean() - [0.0, 5.0]) < 4 * err)
    assert np.allclose(nest.std(), [1.0, 3.0], rtol=0.1)
    eq = nest.equal_weight()
    assert np.all(np.abs(eq.mean(0) - nest.mean()) < 4 * err)


def test_comparison_detects_a_shift(rng):
    a = _mcmc(rng)
    same = dataclasses.replace(_mcmc(rng), sampler="dynesty")
    comp = compare_results(a, same)
    assert comp["max_dmean_over_sd"] < 0.1
    assert all(r["ks_distance"] < 0.05 for r in comp["params"])
    shifted = dataclasses.replace(_mcmc(rng, shift=0.5), sampler="dynesty")
    row = compare_results(a, shifted)["params"][0]
    assert row["dmean_over_sd"] == pytest.approx(-0.5, abs=0.1)
    assert row["ecdf_pvalue"] < 1e-6
    assert compare_results(a, shifted)["agreement"]["verdict"] == "fail"
