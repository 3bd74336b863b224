"""A TOML file means "the quick-start analysis plus these keys", whichever entry point reads it."""

from __future__ import annotations

import dataclasses
import tomllib
from typing import Any

import pytest

from eorinfer.config import (
    QUICK_START,
    config_from_dict,
    config_to_dict,
    load_config,
    read_config_complete,
    write_config_complete,
)
from eorinfer.pipeline.defaults import default_config, load_run_config


def _flat(tree: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in tree.items():
        if isinstance(value, dict) and value:
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _resolved(cfg) -> dict[str, Any]:
    return _flat(config_to_dict(dataclasses.replace(cfg, source=None)))


@pytest.fixture
def size5(tmp_path):
    path = tmp_path / "size5.toml"
    path.write_text("[array]\nsize = 5\n")
    return path


def _expected_size5() -> dict[str, Any]:
    expected = _resolved(default_config())
    assert expected["array.size"] == 7  # the quick start's grid, so the change below is one key
    expected["array.size"] = 5
    return expected


def _assert_same(got: dict[str, Any], expected: dict[str, Any]) -> None:
    assert sorted(got) == sorted(expected)
    wrong = {k: (got[k], expected[k]) for k in expected if got[k] != expected[k]}
    assert wrong == {}


def test_python_loaders_give_the_quick_start_with_the_one_key(size5):
    expected = _expected_size5()
    _assert_same(_resolved(load_config(size5)), expected)
    _assert_same(_resolved(load_run_config(size5)), expected)
    # the keys the issue measured: marginalised, four free tanh parameters, 12 walkers
    cfg = load_config(size5)
    assert cfg.likelihood.marginalise_foreground is True
    assert cfg.sampler.emcee.walkers == 12
    free = [k for k, p in cfg.priors.items() if p.dist != "fixed" and k != "foreground"]
    assert sorted(free) == ["J0", "T0", "zJ", "zT"]


def test_eorinfer_config_prints_what_runs(size5, capsys):
    from eorinfer.cli import main

    assert main(["config", str(size5)]) == 0
    printed = tomllib.loads(capsys.readouterr().out)
    printed.pop("source", None)
    _assert_same(_flat(printed), _expected_size5())
    # and the printed TOML, read back as a file, is the same configuration again
    again = size5.parent / "printed.toml"
    assert main(["config", str(size5)]) == 0
    again.write_text(capsys.readouterr().out)
    _assert_same(_resolved(load_config(again)), _expected_size5())


def test_overrides_apply_after_the_merge(size5):
    cfg = load_config(size5, ["array.size=9", "sampler.emcee.walkers=16"])
    assert (cfg.array.size, cfg.array.spacing_m, cfg.sampler.emcee.walkers) == (9, 1.5, 16)
    assert cfg.sampler.emcee.steps == QUICK_START["sampler"]["emcee"]["steps"]


def test_a_prior_in_the_file_replaces_the_quick_starts_whole(tmp_path):
    path = tmp_path / "fixed.toml"
    path.write_text('[priors.J0]\ndist = "fixed"\nvalue = 3.0\n'
                    '[compare.priors.gaussian.A]\ndist = "normal"\nmean = -100.0\nsd = 20.0\n')
    cfg = load_config(path)
    assert cfg.priors["J0"].dist == "fixed" and cfg.priors["J0"].value == 3.0
    assert cfg.priors["J0"].min is None and cfg.priors["J0"].max is None  # nothing inherited
    assert (cfg.priors["zJ"].min, cfg.priors["zJ"].max) == (14.0, 26.0)  # the others stay
    gauss = cfg.compare.priors["gaussian"]
    assert (gauss["A"].dist, gauss["A"].min) == ("normal", None)
    assert (gauss["nu0"].min, gauss["nu0"].max) == (55.0, 100.0)


def test_another_signal_model_keeps_only_its_own_priors(tmp_path):
    path = tmp_path / "gauss.toml"
    path.write_text('[signal]\nmodel = "gaussian"\n'
                    '[priors.A]\ndist = "uniform"\nmin = -300.0\nmax = 0.0\n')
    cfg = load_config(path)
    assert sorted(cfg.priors) == ["A", "foreground"]  # no tanh J0, zJ, ... left behind
    assert cfg.likelihood.marginalise_foreground is True  # the rest is still the quick start


def test_dict_and_complete_file_keep_the_library_defaults(tmp_path, size5):
    lib = config_from_dict({"array": {"size": 5}})
    assert lib.likelihood.marginalise_foreground is False and lib.beam.kind == "gaussian"
    assert config_from_dict({"array": {"size": 5}}, defaults="quick_start") == \
        dataclasses.replace(load_config(size5), source=None)
    cfg = load_config(size5)
    write_config_complete(cfg, tmp_path / "out")
    back, _ = read_config_complete(tmp_path / "out")
    assert back == dataclasses.replace(cfg, source=back.source)
