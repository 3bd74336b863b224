"""The worked plug-in examples of examples/ and notebook 05 (issue #22 item 5).

The physical-model emulator (examples/plugins/physical_emulator.py, a stand-in for globalemu)
must reproduce eorinfer's physical model within the error its training script stated, and
``eorinfer fit`` / ``eorinfer compare`` of examples/physical_emulator_fit.toml must recover the
injection and rank the models as the README says. Notebook 05 carries the outputs of a full run.
"""

from __future__ import annotations

import importlib
import json
import os
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from eorinfer.errors import ConfigError, InputError
from eorinfer.products.result_io import read_result
from eorinfer.signal.physical import PhysicalModel

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"
PLUGINS = EXAMPLES / "plugins"
NOTEBOOK = ROOT / "notebooks" / "05_plugins.ipynb"


@pytest.fixture
def plugins_on_path(monkeypatch):
    """examples/plugins on sys.path (what PYTHONPATH=examples/plugins does)."""
    monkeypatch.syspath_prepend(str(PLUGINS))
    return importlib.import_module("physical_emulator")


def _draws(module, n: int, seed: int) -> np.ndarray:
    """n parameter vectors log-uniform over the training box, shape (n, 4)."""
    box = np.array([module.BOX[name] for name in module.FREE])
    rng = np.random.default_rng(seed)
    return 10.0 ** rng.uniform(np.log10(box[:, 0]), np.log10(box[:, 1]), (n, len(box)))


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(PLUGINS),
                                                         os.environ.get("PYTHONPATH", "")])}


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "eorinfer", *args], env=_env(), cwd=cwd,
                          capture_output=True, text=True, timeout=900)


def test_physical_emulator_reproduces_the_physical_model_within_its_stated_error(
        plugins_on_path):
    pe = plugins_on_path
    stated = pe.training_summary()
    assert stated["n_train"] == 30000 and stated["n_test"] == 2000
    assert stated["test_rms_mk"] < 0.1 and stated["test_max_mk"] < 2.0  # what README says
    theta = _draws(pe, 1000, seed=11)  # not the training seed (2026)
    nu = np.arange(50.0, 110.0 + 0.1, 0.25)  # grid nodes and half-way between them
    exact = PhysicalModel(parameterisation="xi")(nu, theta)
    err = pe.PhysicalEmulator()(nu, theta) - exact
    assert np.abs(exact).max() > 150.0  # deep troughs: the comparison is not trivial
    assert np.sqrt(np.mean(err**2)) < 1.5 * stated["test_rms_mk"]
    assert np.quantile(np.abs(err), 0.999) < stated["test_max_mk"]
    assert np.abs(err).max() < 2.0 * stated["test_max_mk"]
    # the default injection of the example, channel by channel on its 2 MHz grid
    chans = np.arange(50.0, 110.0 + 1.0, 2.0)
    default = np.array([pe.DEFAULTS[n] for n in pe.FREE])
    np.testing.assert_allclose(pe.PhysicalEmulator()(chans, default),
                               PhysicalModel(parameterisation="xi")(chans, default), atol=0.3)


def test_physical_emulator_refuses_what_it_was_not_trained_on(plugins_on_path):
    emu = plugins_on_path.PhysicalEmulator()
    theta = np.array([plugins_on_path.DEFAULTS[n] for n in plugins_on_path.FREE])
    with pytest.raises(InputError, match="covers 50-110 MHz; got 40-100 MHz"):
        emu(np.array([40.0, 100.0]), theta)
    with pytest.raises(ConfigError, match="T_min"):
        emu(np.array([60.0, 70.0]), theta * np.array([100.0, 1.0, 1.0, 1.0]))


def _loguniform_sd(lo: float, hi: float) -> float:
    """sd of a log-uniform distribution on [lo, hi]."""
    ln = np.log(hi / lo)
    mean = (hi - lo) / ln
    return float(np.sqrt((hi**2 - lo**2) / (2.0 * ln) - mean**2))


@pytest.mark.slow
def test_physical_emulator_fit_from_its_toml_recovers_the_injection(tmp_path):
    toml = EXAMPLES / "physical_emulator_fit.toml"
    proc = _cli("fit", str(toml), "--out", str(tmp_path / "fit"), "--no-plots",
                "--set", "sampler.progress=false", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    done = tomllib.loads((tmp_path / "fit" / "config_complete.toml").read_text())
    assert done["signal"]["model"] == "physical_emulator:PhysicalEmulator"
    truth = done["signal"]["params"]
    res = read_result(tmp_path / "fit" / "dynesty.nc")
    assert res.param_names == ("T_min", "xi_LW", "xi_X", "xi_UV")
    mean = dict(zip(res.param_names, res.mean(), strict=True))
    sd = dict(zip(res.param_names, res.std(), strict=True))
    for name in res.param_names:
        assert abs(mean[name] - truth[name]) < 3 * sd[name], (name, mean[name], sd[name])
    priors = tomllib.loads(toml.read_text())["priors"]
    for name in ("T_min", "xi_X"):  # pinned by the data, not by the prior
        prior_sd = _loguniform_sd(priors[name]["min"], priors[name]["max"])
        assert sd[name] < 0.3 * prior_sd, (name, sd[name], prior_sd)


@pytest.mark.slow
def test_physical_emulator_compare_against_no_signal_and_the_physical_model(tmp_path):
    proc = _cli("compare", str(EXAMPLES / "physical_emulator_fit.toml"), "--out",
                str(tmp_path / "cmp"), cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    rows = json.loads((tmp_path / "cmp" / "compare.json").read_text())["rows"]
    by_model = {r["signal_model"]: r for r in rows}
    assert by_model["physical_emulator:PhysicalEmulator"]["verdict"] == "reference"
    assert by_model["physical"]["k"] == by_model["physical_emulator:PhysicalEmulator"]["k"]
    # the emulator is as good as the model it emulates for these data; no signal loses by far
    assert abs(by_model["physical"]["ln_bayes_vs_reference"]) < 1.0
    assert by_model["none"]["ln_bayes_vs_reference"] < -50.0


@pytest.mark.slow
def test_training_script_reproduces_the_shipped_weights(plugins_on_path, monkeypatch):
    monkeypatch.syspath_prepend(str(PLUGINS))
    train = importlib.import_module("train_physical_emulator")
    fresh = train.train()
    shipped = plugins_on_path.load_weights()
    np.testing.assert_allclose(fresh["test_rms_mk"], shipped["test_rms_mk"], rtol=1e-6)
    theta = _draws(plugins_on_path, 50, seed=3)
    z = plugins_on_path.features(plugins_on_path.unit_inputs(theta))
    again = fresh["mean"] + z @ fresh["coef"] @ fresh["components"]
    np.testing.assert_allclose(again, plugins_on_path.emulate_on_grid(theta), atol=1e-6)


def _code_cells(nb) -> list:
    return [c for c in nb.cells if c.cell_type == "code"]


def test_notebook_05_is_stored_with_the_outputs_of_a_full_run():
    import eorinfer

    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(NOTEBOOK, as_version=4)
    code = _code_cells(nb)
    assert code and all(c.execution_count is not None for c in code)
    assert nb.metadata.get("eorinfer_version") == eorinfer.__version__, (
        "rerun python notebooks/make_notebooks.py --execute 05")
    text = "".join(o.get("text", "") for o in code[0].outputs)
    assert f"eorinfer {eorinfer.__version__}" in text and "small settings: False" in text
    outputs = [o for c in code for o in c.outputs]
    assert not [o for o in outputs if o.output_type == "error"]
    assert sum("image/png" in o.get("data", {}) for o in outputs) >= 3
    printed = "".join(o.get("text", "") for o in outputs)
    for needle in ("physical, degree 5", "none, degree 5", "A ", "xi_X"):
        assert needle in printed
    assert not any(line.lstrip().startswith(("def ", "class ")) for c in code
                   for line in c.source.splitlines())


@pytest.mark.slow
def test_notebook_05_executes_with_small_settings(tmp_path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    monkeypatch.setenv("EORINFER_NB_SMALL", "1")
    monkeypatch.setenv("EORINFER_NB_OUT", str(tmp_path))
    nb = nbformat.read(NOTEBOOK, as_version=4)
    nbclient.NotebookClient(nb, timeout=900, kernel_name="python3",
                            resources={"metadata": {"path": str(tmp_path)}}).execute()
    assert not [o for c in _code_cells(nb) for o in c.outputs if o.output_type == "error"]
    assert (tmp_path / "compare" / "compare.json").is_file()
    assert (tmp_path / "fg" / "summary.csv").is_file()
