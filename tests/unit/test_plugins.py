"""Plug-ins named in a configuration: validated when the configuration is read.

Each broken plug-in below lives in a module written to the test's folder (outside the package)
and put on ``sys.path`` (Python) or ``PYTHONPATH`` (the CLI in a subprocess). Every failure is a
:class:`ConfigError` naming the key, and exit status 2 with one line from the CLI.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from eorinfer.config import config_from_dict
from eorinfer.errors import ConfigError
from eorinfer.utils.registry import beams, foregrounds, samplers, signals

PLUGINS = '''
import numpy as np
from eorinfer.beam.base import Beam
from eorinfer.foreground.base import FixedIndexLinearForeground
from eorinfer.samplers.base import Sampler
from eorinfer.signal import ParamSpec, SignalModel


class Dip(SignalModel):
    name = "dip"
    params = (ParamSpec("amp", -100.0, "mK", -300.0, 0.0),
              ParamSpec("centre", 75.0, "MHz", 60.0, 90.0),
              ParamSpec("width", 8.0, "MHz", 3.0, 20.0))

    def dtb(self, freq_mhz, theta):
        a, c, w = theta
        return a * np.exp(-0.5 * ((freq_mhz - c) / w) ** 2)


class NoDtb(SignalModel):
    params = (ParamSpec("amp", -100.0, "mK", -300.0, 0.0),)


class WrongShape(Dip):
    def dtb(self, freq_mhz, theta):
        return np.zeros(3)


class NotAModel:
    def dtb(self, freq_mhz, theta):
        return freq_mhz


class NoBasis(FixedIndexLinearForeground):
    pass


class BadBasis(FixedIndexLinearForeground):
    def basis(self, freq_mhz):
        return np.ones((len(freq_mhz), 1))


class FlatBeam(Beam):
    def power(self, freq_mhz, n):
        return np.ones((len(freq_mhz), len(n)))   # not zero below the horizon


class TransposedBeam(Beam):
    def power(self, freq_mhz, n):
        return np.ones((len(n), len(freq_mhz)))   # (n_dir, n_freq): the wrong way round


class NoRun(Sampler):
    name = "norun"
'''


@pytest.fixture
def plugdir(tmp_path, monkeypatch):
    """A folder on sys.path holding the module ``plugmod_<id>`` (unique: no import cache)."""
    mod = f"plugmod_{tmp_path.name.replace('-', '_')}"
    (tmp_path / f"{mod}.py").write_text(PLUGINS)
    (tmp_path / "broken_import.py").write_text("raise RuntimeError('boom at import')\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    return tmp_path, mod


CASES = [  # (key set, value "<mod>:Name" or literal, fragment of the message)
    ("signal.model", "{mod}:NoDtb", "dtb(freq_mhz, theta) (missing)"),
    ("signal.model", "{mod}:WrongShape", "(got shape (3,))"),
    ("signal.model", "{mod}:NotAModel", "a subclass of eorinfer.signal.SignalModel"),
    ("signal.model", "{mod}:Absent", "has no 'Absent'"),
    ("signal.model", "broken_import:Dip", "RuntimeError: boom at import"),
    ("signal.model", "no_such_module_xyz:Dip", "No module named 'no_such_module_xyz'"),
    ("signal.model", "tahn", "did you mean 'tanh'?"),
    ("foreground.model", "{mod}:NoBasis", "the method(s) basis (missing)"),
    ("foreground.model", "{mod}:BadBasis", "(got shape (8, 1))"),
    ("foreground.model", "linlgo", "did you mean 'linlog'?"),
    ("beam.kind", "{mod}:FlatBeam", "zero below the horizon"),
    ("beam.kind", "{mod}:Dip", "a subclass of eorinfer.beam.base.Beam"),
    ("beam.kind", "{mod}:TransposedBeam", "(n_freq, n_dir) = (3, 4) (got (4, 3))"),
    ("sampler.name", "{mod}:NoRun", "run(likelihood, priors, ...) (missing)"),
    ("sampler.name", "dynesti", "did you mean 'dynesty'?"),
]


def _nested(key: str, value: str) -> dict:
    section, name = key.split(".")
    return {section: {name: value}}


@pytest.mark.parametrize(("key", "value", "fragment"), CASES,
                         ids=[f"{k}={v}" for k, v, _ in CASES])
def test_broken_plugin_is_a_config_error_naming_the_key(plugdir, key, value, fragment):
    _, mod = plugdir
    value = value.format(mod=mod)
    with pytest.raises(ConfigError) as info:
        config_from_dict(_nested(key, value))
    assert info.value.field == key
    assert fragment in str(info.value)
    assert "\n" not in str(info.value)


def test_station_element_plugin_is_checked_under_its_own_key(plugdir):
    _, mod = plugdir
    with pytest.raises(ConfigError) as info:
        config_from_dict({"beam": {"kind": "station", "element": f"{mod}:FlatBeam"}})
    assert info.value.field == "beam.element"
    with pytest.raises(ConfigError, match="beam.element = 'station'"):
        config_from_dict({"beam": {"kind": "station", "element": "station"}})


def test_good_plugin_is_accepted_and_its_parameters_are_its_own(plugdir):
    _, mod = plugdir
    cfg = config_from_dict({"signal": {"model": f"{mod}:Dip", "params": {"amp": -150.0}}})
    from eorinfer.signal import signal_from_config

    model, theta = signal_from_config(cfg.signal)
    assert model.param_names == ("amp", "centre", "width")
    np.testing.assert_array_equal(theta, [-150.0, 75.0, 8.0])  # the rest take the defaults
    freq = np.array([70.0, 75.0, 80.0])
    np.testing.assert_allclose(model(freq, theta), -150.0 * np.exp(-0.5 * ((freq - 75) / 8)**2))
    with pytest.raises(ConfigError, match="signal.params.amp"):
        signal_from_config(config_from_dict(
            {"signal": {"model": f"{mod}:Dip", "params": {"amp": 5.0}}}).signal)


def test_builtin_names_are_validated_without_importing_the_models():
    code = ("import sys\nfrom eorinfer.config import config_from_dict\n"
            "config_from_dict({'signal': {'model': 'physical'}, 'foreground': {'model': "
            "'linlog'}, 'beam': {'kind': 'station', 'element': 'dipole'}, "
            "'sampler': {'name': 'emcee'}})\n"
            "bad = [m for m in sys.modules if m.startswith(('eorinfer.signal', "
            "'eorinfer.foreground', 'eorinfer.beam', 'eorinfer.samplers', 'scipy'))]\n"
            "print(','.join(bad))\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == ""


def test_registries_list_builtins_first_and_plugins_by_origin(plugdir):
    _, mod = plugdir
    assert signals.builtin_names()[:2] == ("physical", "tanh")
    assert "logpoly" in foregrounds.names() and "station" in beams.names()
    assert samplers.builtin_names() == ("emcee", "dynesty")
    signals.register("test_dip_registered", f"{mod}:Dip")
    try:
        assert signals.plugins()["test_dip_registered"] == f"registered {mod}:Dip"
        cfg = config_from_dict({"signal": {"model": "test_dip_registered"}})
        assert cfg.signal.model == "test_dip_registered"
    finally:
        signals._entries.pop("test_dip_registered")
        signals._loaded.pop("test_dip_registered", None)


def _cli(args: list[str], pythonpath: Path, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(pythonpath), os.environ.get("PYTHONPATH", "")])}
    return subprocess.run([sys.executable, "-m", "eorinfer", *args], capture_output=True,
                          text=True, env=env, cwd=cwd, timeout=120)


@pytest.mark.parametrize(("key", "name", "fragment"), [
    ("signal.model", "NoDtb", "signal.model = "),
    ("sampler.name", "NoRun", "sampler.name = "),
])
def test_cli_refuses_a_broken_plugin_with_exit_2_and_one_line(plugdir, key, name, fragment):
    folder, mod = plugdir
    proc = _cli(["config", "--set", f"{key}={mod}:{name}"], folder, folder)
    assert proc.returncode == 2, proc.stderr
    assert "Traceback" not in proc.stderr
    lines = [ln for ln in proc.stderr.strip().splitlines() if ln.strip()]
    assert len(lines) == 1 and fragment in lines[0] and "(missing)" in lines[0], proc.stderr


def test_cli_refuses_a_wrong_shape_from_toml(plugdir):
    folder, mod = plugdir
    (folder / "bad.toml").write_text(textwrap.dedent(f"""
        [signal]
        model = "{mod}:WrongShape"
    """))
    proc = _cli(["config", "bad.toml"], folder, folder)
    assert proc.returncode == 2, proc.stderr
    assert "signal.model" in proc.stderr and "shape (6,)" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_config_plugins_and_signal_describe_list_entry_point_plugins(tmp_path, monkeypatch,
                                                                     capsys):
    import json

    from eorinfer.cli import main

    mod = f"epdist_{tmp_path.name.replace('-', '_')}"
    (tmp_path / f"{mod}.py").write_text(PLUGINS)
    info = tmp_path / f"{mod}-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {mod}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[eorinfer.signal_models]\ndip_{mod} = {mod}:Dip\n"
                                           f"\n[eorinfer.beams]\nflat_{mod} = {mod}:FlatBeam\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    assert main(["config", "--plugins"]) == 0
    text = capsys.readouterr().out
    assert f"  plug-in dip_{mod}: entry point {mod}:Dip (eorinfer.signal_models)" in text
    assert f"  plug-in flat_{mod}: entry point {mod}:FlatBeam (eorinfer.beams)" in text
    assert "  built-in: emcee, dynesty, both" in text
    assert f"{mod}" not in sys.modules  # listed without importing the distribution
    assert main(["signal", "--set", f"signal.model=dip_{mod}", "--describe", "--json"]) == 0
    body = json.loads(capsys.readouterr().out)
    assert list(body["params"]) == ["amp", "centre", "width"]
    assert body["available"]["plugins"] == {
        f"dip_{mod}": f"entry point {mod}:Dip (eorinfer.signal_models)"}
    assert body["available"]["builtin"][:2] == ["physical", "tanh"]
    with pytest.raises(ConfigError, match=f"beam.kind = 'flat_{mod}'.*zero below the horizon"):
        config_from_dict({"beam": {"kind": f"flat_{mod}"}})


def test_the_names_validated_without_imports_are_the_registered_builtins():
    """Each registry's static list (checked at configuration time, no import) and the names its
    home module registers as built-in are the same set: the two cannot drift apart."""
    from eorinfer.utils.registry import FAMILIES

    for key, reg in FAMILIES.items():
        registered = set(reg.builtin_names())
        # samplers also register the optional third-party adapters as built-ins
        optional = {"ultranest", "nautilus"} if key == "sampler.name" else set()
        assert set(reg.builtins) == registered - optional, key
