"""A user's own signal model, foreground family and sampler, from modules outside the package,
through ``eorinfer fit`` (and ``eorinfer compare``) from TOML.

The plug-ins are written to the test's folder: once put on ``sys.path`` / ``PYTHONPATH`` and
named ``"module:Name"``, once registered by an entry point of a throwaway installed
distribution (a ``*.dist-info`` folder with ``entry_points.txt`` on ``sys.path``; no pip). The
fits must recover the injected parameters of the plug-in model within 3 posterior sd.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

import numpy as np
import pytest

from eorinfer.cli import main
from eorinfer.products.result_io import read_result

MODULE = '''
import time

import numpy as np
from numpy.polynomial import legendre

from eorinfer.foreground.base import FixedIndexLinearForeground
from eorinfer.products.result import Result
from eorinfer.samplers.base import Sampler
from eorinfer.signal import ParamSpec, SignalModel


class Dip(SignalModel):
    """A Gaussian absorption trough: amplitude (mK), centre and width (MHz)."""

    name = "dip"
    params = (ParamSpec("amp", -100.0, "mK", -300.0, 0.0),
              ParamSpec("centre", 75.0, "MHz", 60.0, 90.0),
              ParamSpec("width", 8.0, "MHz", 3.0, 20.0))

    def dtb(self, freq_mhz, theta):
        a, c, w = theta
        return a * np.exp(-0.5 * ((freq_mhz - c) / w) ** 2)


class LegendrePowerLaw(FixedIndexLinearForeground):
    """T = (nu/nu_0)^beta sum_i a_i P_i(x / ln 2), x = ln(nu/nu_0): linear in a."""

    name = "legendre_powerlaw"

    def basis(self, freq_mhz):
        f = np.asarray(freq_mhz, float)
        x = np.log(f / self.ref_freq_mhz) / np.log(2.0)
        return (f / self.ref_freq_mhz)[:, None] ** self.beta * legendre.legvander(
            x, self.degree)


class AdaptiveImportance(Sampler):
    """Adaptive importance sampling: prior draws, then Gaussians fitted to the weighted draws
    (widened by 1.5) for a few stages. A toy adapter for a few well-pinned parameters."""

    name = "adaptive_is"
    default_kwargs = {"n_draws": 20000, "stages": 3}

    def run(self, likelihood, priors, *, seed=0, outdir=None, resume=False, pool=None,
            progress=False, config_hash=""):
        t0 = time.perf_counter()
        rng = np.random.default_rng(seed)
        n = int(self.kwargs["n_draws"])
        x = priors.rescale(rng.random((n, priors.ndim)))
        lq = np.asarray(priors.ln_prob(x), float)
        for stage in range(int(self.kwargs["stages"]) + 1):
            lp = np.asarray(priors.ln_prob(x), float)
            ok = np.isfinite(lp)
            ll = np.full(n, -np.inf)
            ll[ok] = likelihood.log_likelihood(priors.full(x[ok]))
            lw = ll + lp - lq
            w = np.exp(lw - lw.max())
            if stage == int(self.kwargs["stages"]):
                break
            mean = np.average(x, axis=0, weights=w)
            cov = 1.5 ** 2 * np.atleast_2d(np.cov(x.T, aweights=w))
            x = rng.multivariate_normal(mean, cov, size=n)
            d = x - mean
            lq = (-0.5 * np.einsum("ij,jk,ik->i", d, np.linalg.inv(cov), d)
                  - 0.5 * np.linalg.slogdet(2 * np.pi * cov)[1])
        kish = w.sum() ** 2 / (w ** 2).sum()
        logz = float(np.log(w.mean()) + lw.max())
        conv = {"converged": bool(kish >= 400), "criteria": {"ess_min": 400},
                "reasons": [] if kish >= 400 else [f"Kish ESS = {kish:.0f} < 400"],
                "per_parameter": {}}
        return Result(samples=x, weights=w / w.sum(), log_likelihood=ll, log_prior=lp,
                      param_names=priors.free_names, sampler=self.name, logz=logz,
                      logzerr=float(np.sqrt(max(n / kish - 1.0, 0.0) / n)), seed=seed,
                      config_hash=config_hash,
                      meta={"convergence": conv, "wall_s": time.perf_counter() - t0,
                            "n_calls": n * (int(self.kwargs["stages"]) + 1),
                            "kish_ess": float(kish)})
'''

TRUTH = {"amp": -150.0, "centre": 72.0, "width": 9.0}
PRIOR_SD = {"amp": 300 / 12**0.5, "centre": 30 / 12**0.5, "width": 17 / 12**0.5}
"""sd of the default priors (uniform over the plug-in's bounds)."""


def toml_text(signal: str, *, foreground: str = "logpoly", sampler: str = "dynesty",
              extra: str = "") -> str:
    """A small, fast analysis: gaussian beam, nside 8, 2 MHz channels, marginalised fg."""
    return textwrap.dedent(f"""
        name = "plugin"
        [beam]
        kind = "gaussian"
        [sky]
        nside = 8
        [freqs]
        step_mhz = 2.0
        [noise]
        eta_max = 2.5
        [signal]
        model = "{signal}"
        params = {{amp = {TRUTH['amp']}, centre = {TRUTH['centre']}, width = {TRUTH['width']}}}
        [foreground]
        model = "{foreground}"
        degree = 5
        [likelihood]
        marginalise_foreground = true
        [priors.foreground]
        dist = "auto_foreground"
        width = 1000
        [sampler]
        name = "{sampler}"
        progress = false
        [sampler.dynesty]
        nlive = 60
        dlogz = 0.5
    """) + textwrap.dedent(extra)


def _unique(tmp_path: Path, stem: str) -> str:
    return f"{stem}_{tmp_path.name.replace('-', '_')}"


def _assert_recovered(result, truth: dict[str, float] = TRUTH) -> None:
    mean = dict(zip(result.param_names, result.mean(), strict=True))
    sd = dict(zip(result.param_names, result.std(), strict=True))
    for name, value in truth.items():
        assert abs(mean[name] - value) < 3 * sd[name], (name, mean[name], sd[name], value)
        assert sd[name] < 0.6 * PRIOR_SD[name], (name, sd[name])  # the data, not the prior


def test_plugin_signal_on_sys_path_is_recovered_by_fit(tmp_path, monkeypatch, capsys):
    mod = _unique(tmp_path, "usermodels")
    (tmp_path / f"{mod}.py").write_text(MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    cfg = tmp_path / "fit.toml"
    cfg.write_text(toml_text(f"{mod}:Dip"))
    out = tmp_path / "out"
    assert main(["fit", str(cfg), "--out", str(out), "--no-plots", "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["samplers"]["dynesty"]["params"] == ["amp", "centre", "width"]
    _assert_recovered(read_result(out / "dynesty.nc"))
    done = tomllib.loads((out / "config_complete.toml").read_text())
    assert done["signal"]["model"] == f"{mod}:Dip"
    # no [priors] for the plug-in's parameters: uniform over its declared bounds
    amp = done["meta"]["resolved_priors"]["amp"]
    assert (amp["dist"], amp["min"], amp["max"]) == ("uniform", -300.0, 0.0)


def _install_distribution(site: Path, mod: str, names: dict[str, str]) -> None:
    """A throwaway installed distribution: its module and a dist-info with entry points."""
    (site / f"{mod}.py").write_text(MODULE)
    info = site / f"{mod}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {mod}\nVersion: 0.1\n")
    groups = {"signal": "eorinfer.signal_models", "foreground": "eorinfer.foregrounds",
              "sampler": "eorinfer.samplers"}
    text = "".join(f"[{groups[k]}]\n{v}\n\n" for k, v in names.items())
    (info / "entry_points.txt").write_text(text)


def test_entry_point_plugins_signal_foreground_and_sampler_run_through_fit(
        tmp_path, monkeypatch, capsys):
    from eorinfer.utils.registry import foregrounds, samplers, signals

    mod = _unique(tmp_path, "userdist")
    sig, fg, smp = f"dip_{mod}", f"legpow_{mod}", f"prioris_{mod}"
    site = tmp_path / "site"
    site.mkdir()
    _install_distribution(site, mod, {"signal": f"{sig} = {mod}:Dip",
                                      "foreground": f"{fg} = {mod}:LegendrePowerLaw",
                                      "sampler": f"{smp} = {mod}:AdaptiveImportance"})
    monkeypatch.syspath_prepend(str(site))
    assert signals.plugins()[sig] == f"entry point {mod}:Dip (eorinfer.signal_models)"
    assert fg in foregrounds.names() and smp in samplers.plugin_names()
    cfg = tmp_path / "fit.toml"
    cfg.write_text(toml_text(sig, foreground=fg, sampler=smp, extra="""
        [compare]
        degrees = [5]
        signal_models = ["none"]
        seeds = [1]
        width_factors = []
        [compare.sampler.dynesty]
        nlive = 40
    """))
    out = tmp_path / "out"
    assert main(["fit", str(cfg), "--out", str(out), "--no-plots"]) == 0
    log = capsys.readouterr().err
    assert f"{smp}: converged" in log, log
    res = read_result(out / f"{smp}.nc")
    assert res.sampler == "adaptive_is" and res.param_names == ("amp", "centre", "width")
    _assert_recovered(res)
    verdicts = json.loads((out / "verdicts.json").read_text())
    assert verdicts["samplers"][smp]["converged"] is True
    # the entry-point names run the comparison too (dynesty's evidences: the plug-in sampler
    # gives none), from the same TOML: the injected trough beats no signal by far
    assert main(["compare", str(cfg), "--out", str(tmp_path / "cmp")]) == 0
    rows = {r["model"]: r for r in json.loads((tmp_path / "cmp" / "compare.json")
                                              .read_text())["rows"]}
    assert rows[f"{sig}, degree 5"]["verdict"] == "reference"
    assert rows["none, degree 5"]["ln_bayes_vs_reference"] < -20


def test_plugin_sampler_returning_no_result_is_refused(tmp_path, monkeypatch):
    from eorinfer.errors import ConfigError

    mod = _unique(tmp_path, "badsampler")
    (tmp_path / f"{mod}.py").write_text(MODULE + textwrap.dedent('''
        class ReturnsDict(AdaptiveImportance):
            def run(self, likelihood, priors, **kwargs):
                return {"samples": []}
    '''))
    monkeypatch.syspath_prepend(str(tmp_path))
    cfg = tmp_path / "fit.toml"
    cfg.write_text(toml_text(f"{mod}:Dip", sampler=f"{mod}:ReturnsDict"))
    from eorinfer.config import load_config
    from eorinfer.pipeline.fit import fit

    with pytest.raises(ConfigError, match=r"sampler.name = .*returns an eorinfer Result "
                                          r"\(got dict\)"):
        fit(load_config(cfg), sampler=f"{mod}:ReturnsDict", outdir=tmp_path / "out",
            plots=False)


@pytest.mark.slow
def test_plugin_on_pythonpath_through_the_cli_fit_and_compare(tmp_path):
    mod = _unique(tmp_path, "climodels")
    plug = tmp_path / "plug"
    plug.mkdir()
    (plug / f"{mod}.py").write_text(MODULE)
    cfg = tmp_path / "fit.toml"
    cfg.write_text(toml_text(f"{mod}:Dip", extra="""
        [compare]
        degrees = [5, 6]
        signal_models = ["none"]
        seeds = [1, 2]
        width_factors = []
        [compare.sampler.dynesty]
        nlive = 60
    """))
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(plug),
                                                         os.environ.get("PYTHONPATH", "")])}

    def cli(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "eorinfer", *args], env=env, cwd=tmp_path,
                              capture_output=True, text=True, timeout=600)

    fit = cli("fit", str(cfg), "--out", str(tmp_path / "fit"))
    assert fit.returncode == 0, fit.stderr
    _assert_recovered(read_result(tmp_path / "fit" / "dynesty.nc"))
    assert (tmp_path / "fit" / "corner_dynesty.png").is_file()
    cmp_ = cli("compare", str(cfg), "--out", str(tmp_path / "cmp"), "--json")
    assert cmp_.returncode == 0, cmp_.stderr
    rows = json.loads((tmp_path / "cmp" / "compare.json").read_text())["rows"]
    by_model = {r["model"]: r for r in rows}
    ref = by_model[f"{mod}:Dip, degree 5"]
    assert ref["signal_model"] == f"{mod}:Dip" and ref["verdict"] == "reference"
    assert ref["k"] == 3 + 6  # the plug-in's three parameters and six coefficients
    # the injected 150 mK trough is far above the noise: no signal loses by far
    assert by_model["none, degree 5"]["ln_bayes_vs_reference"] < -20


@pytest.fixture
def plugin_problem(tmp_path, monkeypatch):
    """The plug-in module on sys.path, its configuration (linlog, marginalised), mock data."""
    import eorinfer
    from eorinfer.config import load_config
    from eorinfer.pipeline.observed_data import mock_data

    mod = _unique(tmp_path, "apimodels")
    (tmp_path / f"{mod}.py").write_text(MODULE)
    monkeypatch.syspath_prepend(str(tmp_path))
    (tmp_path / "fit.toml").write_text(toml_text(f"{mod}:Dip", foreground="linlog"))
    cfg = load_config(tmp_path / "fit.toml", ["priors.foreground.dist=smooth_foreground",
                                              "priors.foreground.width=1.0"])
    data = mock_data(cfg)
    return mod, cfg, data, eorinfer.Problem.from_config(cfg, data)


def test_problem_from_objects_equals_problem_from_config_bitwise(plugin_problem):
    import importlib

    import eorinfer
    from eorinfer.inference.model import ForegroundBasis
    from eorinfer.inference.priors import Uniform

    mod, cfg, data, from_cfg = plugin_problem
    dip = importlib.import_module(mod).Dip()
    fg = ForegroundBasis(data.freq_mhz, "linlog", 5, 75.0, -2.5)
    by_hand = eorinfer.Problem.from_objects(
        data, fg, dip, priors={"amp": Uniform(-300.0, 0.0), "centre": Uniform(60.0, 90.0),
                               "width": Uniform(3.0, 20.0)},
        sigma_k=data.t_k * data.rel_noise)  # what [noise] temperature = "data" gives
    assert by_hand.param_names == from_cfg.param_names == ("amp", "centre", "width")
    assert by_hand.resolved_priors == from_cfg.resolved_priors
    theta = np.random.default_rng(5).uniform([-300, 60, 3], [0, 90, 20], size=(16, 3))
    np.testing.assert_array_equal(by_hand.likelihood.log_likelihood(theta),
                                  from_cfg.likelihood.log_likelihood(theta))


def test_sample_runs_dynesty_and_a_plugin_adapter_on_a_problem(plugin_problem):
    import eorinfer
    from eorinfer.errors import ConfigError
    from eorinfer.products.result import Result

    mod, cfg, data, problem = plugin_problem
    first = eorinfer.sample(problem, "dynesty", seed=3, nlive=40)
    assert isinstance(first, Result) and first.sampler == "dynesty"
    assert first.meta["marginalised_foreground"] is True
    _assert_recovered(first)
    plug = eorinfer.sample(problem, f"{mod}:AdaptiveImportance", seed=1, n_draws=4000)
    again = eorinfer.sample(problem, f"{mod}:AdaptiveImportance", seed=1, n_draws=4000)
    np.testing.assert_array_equal(plug.samples, again.samples)  # same seed, same run
    assert plug.sampler == "adaptive_is" and plug.meta["convergence"]["converged"]
    _assert_recovered(plug)
    with pytest.raises(ConfigError, match="sampler.dynesty.nlivee"):
        eorinfer.sample(problem, "dynesty", nlivee=50)
    with pytest.raises(ConfigError, match="sampler.name = 'dynestyy'"):
        eorinfer.sample(problem, "dynestyy")


EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


@pytest.mark.slow
@pytest.mark.parametrize("toml", ["emulator_fit.toml", "foreground_fit.toml"])
def test_examples_fit_from_their_toml_and_recover_the_injection(toml, tmp_path):
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(EXAMPLES / "plugins"),
                                                         os.environ.get("PYTHONPATH", "")])}
    out = tmp_path / "fit"
    proc = subprocess.run([sys.executable, "-m", "eorinfer", "fit", str(EXAMPLES / toml),
                           "--out", str(out), "--no-plots", "--set", "sampler.progress=false",
                           "--set", "sampler.dynesty.nlive=100"],
                          env=env, cwd=tmp_path, capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    done = tomllib.loads((out / "config_complete.toml").read_text())
    truth = {k: v for k, v in done["signal"]["params"].items()}
    res = read_result(out / "dynesty.nc")
    free = {n: truth[n] for n in res.param_names}
    mean = dict(zip(res.param_names, res.mean(), strict=True))
    sd = dict(zip(res.param_names, res.std(), strict=True))
    for name, value in free.items():
        assert abs(mean[name] - value) < 3 * sd[name], (name, mean[name], sd[name], value)


def test_tanh_emulator_reproduces_the_tanh_model():
    """The shipped emulator weights: within 2 mK of the tanh model across its training box."""
    sys.path.insert(0, str(EXAMPLES / "plugins"))
    try:
        import tanh_emulator
    finally:
        sys.path.remove(str(EXAMPLES / "plugins"))
    from eorinfer.signal import get_signal_model

    tanh = get_signal_model("tanh")
    emu = tanh_emulator.TanhEmulator()
    rng = np.random.default_rng(3)
    lo = np.array([tanh_emulator.BOX[n][0] for n in tanh_emulator.FREE])
    hi = np.array([tanh_emulator.BOX[n][1] for n in tanh_emulator.FREE])
    theta = lo + (hi - lo) * rng.random((200, 4))
    full = np.tile([tanh.defaults[n] for n in tanh.param_names], (200, 1))
    for j, name in enumerate(tanh_emulator.FREE):
        full[:, tanh.param_names.index(name)] = theta[:, j]
    freq = np.arange(51.0, 110.0, 2.0)  # between the training channels: interpolated
    err = emu(freq, theta) - tanh(freq, full)
    assert np.sqrt(np.mean(err**2)) < 0.5  # mK
    assert np.abs(err).max() < 5.0
    assert np.abs(tanh(freq, full)).max() > 100.0  # the spectra are not trivially small
