"""Each export format read back by its own library; complete nested samples (#24 items 1-3).

A real dynesty run on a 2-D Gaussian (static, dynamic, three merged runs) becomes a
:class:`Result` with birth contours through the adapter's own :func:`dead_point_table`; the
exported files, read by getdist, anesthetic, bilby and numpy, give the same weighted means to
1e-10. The slow test fits the package's small problem end to end and checks ``az.ess`` on
the file and anesthetic's ln Z against eorinfer's.
"""

from __future__ import annotations

import re
import warnings
from pathlib import Path

import numpy as np
import pytest

from eorinfer.cli import main
from eorinfer.products.result import Result
from eorinfer.products.result_io import read_result, write_result
from eorinfer.results.export import export_result, export_run

MU, SD = np.array([0.3, 0.6]), np.array([0.05, 0.1])
PRIORS = {"J0": {"dist": "uniform", "min": 0.0, "max": 1.0},
          "zJ": {"dist": "uniform", "min": 0.0, "max": 1.0}}


def _nested(dynamic: bool = False, runs: int = 1, nlive: int = 40) -> Result:
    import dynesty
    from dynesty import utils as dyfunc

    from eorinfer.samplers.dynesty import dead_point_table

    def loglike(x):
        return -0.5 * float(np.sum(((x - MU) / SD) ** 2))

    out = []
    for k in range(runs):
        cls = dynesty.DynamicNestedSampler if dynamic else dynesty.NestedSampler
        s = cls(loglike, lambda u: u, 2, nlive=nlive, rstate=np.random.default_rng([7, k]))
        kw = {"maxbatch": 1, "nlive_init": nlive} if dynamic else {"dlogz": 0.1}
        s.run_nested(print_progress=False, **kw)
        out.append(s.results)
    res = out[0] if runs == 1 else dyfunc.merge_runs(out, print_progress=False)
    birth, nl, rid, _ = dead_point_table(res, out, dynamic)
    logwt = np.asarray(res["logwt"])
    w = np.exp(logwt - logwt.max())
    w /= w.sum()
    x = np.asarray(res["samples"])
    return Result(samples=x, weights=w, log_likelihood=np.asarray(res["logl"]),
                  log_prior=np.zeros(len(w)), param_names=("J0", "zJ"), sampler="dynesty",
                  logz=float(res["logz"][-1]), logzerr=float(res["logzerr"][-1]), seed=7,
                  meta={"resolved_priors": PRIORS}, logl_birth=birth, nlive=nl, run_id=rid)


@pytest.fixture(scope="module")
def nested() -> Result:
    return _nested()


@pytest.mark.parametrize("dynamic,runs", [(False, 1), (True, 1), (False, 3)])
def test_birth_contours_rebuild_dynesty_live_counts_and_evidence(dynamic, runs):
    anesthetic = pytest.importorskip("anesthetic")
    res = _nested(dynamic, runs)
    assert np.all(res.logl_birth < res.log_likelihood)
    assert np.bincount(res.run_id).size == runs
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ns = anesthetic.NestedSamples(data=np.asarray(res.samples), columns=["J0", "zJ"],
                                      logL=np.asarray(res.log_likelihood),
                                      logL_birth=np.asarray(res.logl_birth))
        assert np.array_equal(ns["nlive"].to_numpy(), res.nlive)
        assert float(ns.logZ()) == pytest.approx(res.logz, abs=max(0.1, res.logzerr))
        mean = ns[["J0", "zJ"]].mean().to_numpy()
    assert np.all(np.abs(mean - res.mean()) < 3 * SD / np.sqrt(res.ess()))


def test_nested_samples_survive_the_file(nested, tmp_path):
    back = read_result(write_result(nested, tmp_path / "dynesty.nc"))
    for name in ("samples", "weights", "log_likelihood", "logl_birth", "nlive", "run_id"):
        assert np.array_equal(getattr(back, name), getattr(nested, name)), name


def test_arviz_reads_the_run_ess_not_the_number_of_points(nested, tmp_path):
    az = pytest.importorskip("arviz")
    write_result(nested, tmp_path / "dynesty.nc")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        idata = az.from_netcdf(str(tmp_path / "dynesty.nc"))
        ess = az.ess(idata)
    draws = idata.posterior.sizes["draw"]
    assert draws == round(nested.reported_ess()) < nested.samples.shape[0]
    for name in nested.param_names:
        assert float(ess[name]) == pytest.approx(nested.reported_ess(), rel=0.2)
    assert idata.posterior.attrs["weighted_group"] == "nested"
    assert idata.posterior["J0"].attrs == {"units": "J21", "long_name": "$J_0$"}


def test_getdist_reads_the_weighted_chain_and_ranges(nested, tmp_path):
    getdist = pytest.importorskip("getdist")
    export_result(nested, "getdist", tmp_path)
    samples = getdist.loadMCSamples(str(tmp_path / "dynesty"), settings={"ignore_rows": 0})
    assert np.allclose(samples.getMeans()[:2], nested.mean(), rtol=0, atol=1e-10)
    assert samples.getParamNames().list() == ["J0", "zJ"]
    assert samples.getParamNames().parWithName("J0").label == "J_0"
    assert (samples.ranges.getLower("J0"), samples.ranges.getUpper("zJ")) == (0.0, 1.0)


def test_anesthetic_reads_the_dead_birth_file(nested, tmp_path):
    anesthetic = pytest.importorskip("anesthetic")
    export_result(nested, "anesthetic", tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        ns = anesthetic.read_chains(str(tmp_path / "dynesty"))
    assert isinstance(ns, anesthetic.NestedSamples)
    order = np.argsort(ns.logL.to_numpy(), kind="stable")
    assert np.allclose(ns.logL.to_numpy()[order], nested.log_likelihood, atol=1e-10, rtol=0)
    assert np.array_equal(ns["nlive"].to_numpy()[order], nested.nlive)
    x = ns[["J0", "zJ"]].to_numpy()[order]
    assert np.allclose(nested.weights @ x, nested.mean(), atol=1e-10, rtol=0)


def test_bilby_json_follows_the_published_layout(nested, tmp_path):
    """Without bilby (it pins dynesty < 3.2, so it is not a test extra): the file read as
    bilby's JSON layout, data frames as ``{"__dataframe__": true, "content": {col: [...]}}``."""
    import json

    (path,) = export_result(nested, "bilby", tmp_path)
    raw = json.loads(path.read_text())
    ns = raw["nested_samples"]
    assert ns["__dataframe__"] is True
    w = np.asarray(ns["content"]["weights"])
    x = np.column_stack([ns["content"][n] for n in ("J0", "zJ")])
    assert np.allclose(w @ x, nested.mean(), atol=1e-10, rtol=0)
    assert raw["log_evidence"] == nested.logz and raw["search_parameter_keys"] == ["J0", "zJ"]
    post = raw["posterior"]["content"]
    assert len(post["J0"]) == round(nested.reported_ess())


def test_bilby_reads_the_result_json(nested, tmp_path):
    pytest.importorskip("bilby")
    from bilby.core.result import read_in_result

    (path,) = export_result(nested, "bilby", tmp_path)
    back = read_in_result(str(path))
    ns = back.nested_samples
    mean = np.asarray(ns["weights"]) @ ns[["J0", "zJ"]].to_numpy()
    assert np.allclose(mean, nested.mean(), atol=1e-10, rtol=0)
    assert back.log_evidence == nested.logz and back.search_parameter_keys == ["J0", "zJ"]
    assert len(back.posterior) == round(nested.reported_ess())


def test_csv_holds_weights_and_nested_columns(nested, tmp_path):
    (path,) = export_result(nested, "csv", tmp_path)
    table = np.genfromtxt(path, delimiter=",", names=True)
    assert table.dtype.names[:5] == ("weight", "log_likelihood", "log_prior", "J0", "zJ")
    mean = [table["weight"] @ table[n] / table["weight"].sum() for n in ("J0", "zJ")]
    assert np.allclose(mean, nested.mean(), atol=1e-10, rtol=0)
    assert np.array_equal(table["nlive"].astype(int), nested.nlive)


def test_export_of_an_mcmc_result_refuses_anesthetic(tmp_path, rng):
    from eorinfer.errors import InputError

    x = rng.standard_normal((200, 2))
    res = Result(samples=x, weights=np.full(200, 1 / 200), log_likelihood=np.zeros(200),
                 log_prior=np.zeros(200), param_names=("J0", "zJ"), sampler="emcee", n_chains=4)
    write_result(res, tmp_path / "emcee.nc")
    with pytest.raises(InputError, match="nested-sampling run"):
        export_run(tmp_path, "anesthetic", tmp_path / "export")
    files = export_run(tmp_path, "csv", tmp_path / "export")
    assert [f.name for f in files] == ["emcee.csv"]
    assert sorted(p.name for p in (tmp_path / "export").iterdir()) == ["emcee.csv"]


@pytest.mark.slow
def test_a_nested_fit_reads_the_same_in_arviz_and_anesthetic(tmp_path):
    """One small fit (~15 s): az.ess within 20 % of eorinfer's, anesthetic ln Z within 0.1."""
    az = pytest.importorskip("arviz")
    anesthetic = pytest.importorskip("anesthetic")
    src = (Path(__file__).parents[1] / "cli" / "test_cli_fit.py").read_text()
    cfg = tmp_path / "fit.toml"
    cfg.write_text(re.search(r'CONFIG = """(.*?)"""', src, re.S).group(1)
                   .replace("nlive = 60", "nlive = 100"))
    out = tmp_path / "out"
    assert main(["fit", str(cfg), "--set", "sampler.name=dynesty", "--out", str(out),
                 "--no-plots", "--quiet"]) == 0
    assert main(["export", str(out), "--to", "anesthetic", "--quiet"]) == 0
    res = read_result(out / "dynesty.nc")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        idata = az.from_netcdf(str(out / "dynesty.nc"))
        ess = az.ess(idata)
        ns = anesthetic.read_chains(str(out / "export" / "dynesty"))
        logz = float(ns.logZ())
    per = res.meta["convergence"]["per_parameter"]
    worst = min(per, key=lambda n: per[n]["ess_bulk"])
    assert float(ess[worst]) == pytest.approx(res.reported_ess(), rel=0.2)
    assert all(float(ess[n]) <= 1.2 * per[n]["ess_bulk"] for n in res.param_names)
    assert {"observed_data", "constant_data", "nested"} <= set(idata.groups())
    assert idata.posterior["A"].attrs["units"] == "mK"
    assert idata.constant_data["freq_mhz"].attrs["units"] == "MHz"
    assert abs(logz - res.logz) < 0.1
