"""models/default.toml is the built-in default analysis; bad run configurations are refused."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from eorinfer.config import config_to_dict, load_config
from eorinfer.errors import ConfigError, InputError
from eorinfer.pipeline.defaults import default_config, default_toml, load_run_config

REPO = Path(__file__).resolve().parents[2]


def test_default_toml_equals_builtin_default():
    from_file = load_config(REPO / "models" / "default.toml")
    assert dataclasses.replace(from_file, source=None) == default_config()
    assert load_run_config(None) == default_config()
    # and the file is exactly what the generator writes (no hand edits drift away)
    assert (REPO / "models" / "default.toml").read_text() == default_toml()


def test_default_is_data_free_and_fast():
    cfg = default_config()
    # no data file: the analytic sky, and an element computed locally (NEC, no download)
    assert cfg.sky.map is None and cfg.beam.file is None and cfg.design.file is None
    assert cfg.beam.element in ("lpda", "dipole", "halfwave_dipole", "gaussian")
    assert cfg.array.size <= 9 and cfg.likelihood.marginalise_foreground
    assert config_to_dict(cfg)["run"]["stages"][-1] == "report"


def test_stage_order_is_checked():
    with pytest.raises(ConfigError, match="run.stages"):
        default_config(["run.stages=['design', 'fit']"])


def test_missing_design_file_is_named(tmp_path):
    from eorinfer.pipeline.run import run_pipeline

    cfg = default_config([f"design.file={tmp_path / 'nope.nc'}"])
    with pytest.raises(InputError, match="design.file"):
        run_pipeline(cfg, tmp_path / "out", progress=False)
    assert not (tmp_path / "out").exists()


def test_foreign_folder_is_refused(tmp_path):
    from eorinfer.pipeline.run import run_pipeline

    (tmp_path / "notes.txt").write_text("mine")
    with pytest.raises(InputError, match="holds no eorinfer run"):
        run_pipeline(default_config(), tmp_path, progress=False)
    assert (tmp_path / "notes.txt").read_text() == "mine"
