"""``eorinfer fit`` end to end on a small, fast problem, and its refusal rules."""

import json

import numpy as np
import pytest

from eorinfer.cli import main
from eorinfer.products.result_io import read_result

CONFIG = """
name = "clifit"
[beam]
kind = "gaussian"
[sky]
nside = 8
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
[sampler.emcee]
walkers = 12
steps = 400
[sampler.dynesty]
nlive = 60
dlogz = 0.5
"""


@pytest.fixture(scope="module")
def fitted(tmp_path_factory):
    d = tmp_path_factory.mktemp("clifit")
    cfg = d / "fit.toml"
    cfg.write_text(CONFIG)
    out = d / "out"
    code = main(["fit", str(cfg), "--set", "sampler.name=both", "--out", str(out), "--json"])
    return cfg, out, code


def test_fit_writes_every_product(fitted, capsys):
    cfg, out, code = fitted
    assert code == 0
    for name in ("emcee.nc", "dynesty.nc", "config_complete.toml", "summary.csv",
                 "comparison.csv", "comparison.json", "corner_emcee.png", "corner_dynesty.png",
                 "recovery.png", "observed.nc"):
        assert (out / name).is_file(), name
    text = (out / "config_complete.toml").read_text()
    assert "resolved_priors" in text and "a5" in text  # the auto foreground priors
    dyn, emc = read_result(out / "dynesty.nc"), read_result(out / "emcee.nc")
    assert np.isfinite(dyn.logz) and dyn.logzerr > 0
    assert emc.param_names == dyn.param_names == ("A", "nu0", "sigma")
    assert dyn.config_hash and dyn.config_hash == emc.config_hash
    # the injected trough is recovered within 3 posterior sd by both samplers
    for res in (dyn, emc):
        j = res.param_names.index("nu0")
        assert abs(res.mean()[j] - 75.0) < 3 * res.std()[j]
    comp = json.loads((out / "comparison.json").read_text())
    assert {r["param"] for r in comp["params"]} == {"A", "nu0", "sigma"}


def test_refuses_to_overwrite_and_resume_reuses(fitted, capsys):
    cfg, out, _ = fitted
    before = (out / "emcee.nc").stat().st_mtime_ns
    # sampler.name is part of the configuration: the same one as the finished run
    assert main(["fit", str(cfg), "--set", "sampler.name=both", "--out", str(out)]) == 2
    assert "--force" in capsys.readouterr().err
    assert main(["fit", str(cfg), "--set", "sampler.name=both", "--out", str(out), "--resume",
                 "--no-plots"]) == 0
    assert (out / "emcee.nc").stat().st_mtime_ns == before


def test_resume_with_another_config_is_refused(fitted, capsys):
    cfg, out, _ = fitted
    code = main(["fit", str(cfg), "--set", "sampler.name=both", "--out", str(out), "--resume",
                 "--set", "foreground.degree=4"])
    assert code == 2
    assert "configuration" in capsys.readouterr().err


def test_missing_prior_is_a_clear_error(tmp_path, capsys):
    cfg = tmp_path / "bad.toml"
    cfg.write_text(CONFIG.replace('nu0 = {dist = "uniform", min = 55.0, max = 95.0}\n', ""))
    assert main(["fit", str(cfg), "--out", str(tmp_path / "o")]) == 2
    assert "priors.nu0" in capsys.readouterr().err


def test_verdicts_everywhere(fitted, capsys):
    import csv

    from eorinfer.products.result_io import read_inference_data

    cfg, out, _ = fitted
    capsys.readouterr()
    assert main(["fit", str(cfg), "--set", "sampler.name=both", "--out", str(out), "--resume",
                 "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    for name in ("emcee", "dynesty"):
        entry = payload["samplers"][name]
        assert isinstance(entry["converged"], bool)
        assert entry["convergence"]["converged"] == entry["converged"]
        assert entry["converged"] == (not entry["convergence"]["reasons"])
    assert payload["agreement"]["verdict"] in ("pass", "fail")
    assert set(payload["agreement"]["per_parameter"]) == {"A", "nu0", "sigma"}
    assert payload["converged"] == all(e["converged"] for e in payload["samplers"].values())
    with open(out / "summary.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert {r["converged"] for r in rows} <= {"yes", "NO"} and all(r["convergence"] for r in rows)
    assert all(r["agreement"] for r in rows)
    attrs = read_inference_data(out / "emcee.nc").posterior.attrs
    assert attrs["converged"] in ("true", "false")
    assert json.loads(attrs["convergence"])["converged"] == (attrs["converged"] == "true")
    # the console (not --json) states every verdict plainly
    assert main(["fit", str(cfg), "--set", "sampler.name=both", "--out", str(out), "--resume"]) == 0
    err = capsys.readouterr().err
    assert "emcee: " in err and ("converged" in err or "NOT CONVERGED" in err)
    assert "agreement emcee vs dynesty" in err


def test_short_emcee_is_flagged_and_the_remedy_reruns_it(tmp_path, capsys):
    import tomllib

    from eorinfer.config import config_from_dict
    from eorinfer.pipeline.fit import fit

    # 20 steps from the optimum's ball: too narrow on every seed tried (42, 1-4; at 40 steps
    # the agreement verdict caught it on 3 seeds in 5)
    cfg = config_from_dict(tomllib.loads(CONFIG), ["sampler.emcee.until_converged=false",
                                                "sampler.emcee.steps=20",
                                                "sampler.emcee.start=\"optimum\"",
                                                "sampler.remedy=\"rerun\""])
    results = fit(cfg, "both", tmp_path, plots=False, progress=False)
    ver = json.loads((tmp_path / "verdicts.json").read_text())
    assert ver["samplers"]["emcee"]["converged"] is False
    assert ver["remedy"]["rerun"] == "emcee" and ver["remedy"]["first_agreement"] == "fail"
    assert (tmp_path / "emcee_first.nc").is_file()
    assert results["emcee"].meta["n_steps"] == 40 and "remedy" in results["emcee"].meta
    assert any(line.startswith("remedy: emcee rerun") for line in ver["lines"])
