"""``eorinfer compare`` on a measured spectrum: signal against none, families, bands."""

from __future__ import annotations

import json

import pytest

from eorinfer.cli import main
from eorinfer.config import load_config
from eorinfer.inference.synthetic import write_synthetic
from eorinfer.pipeline.compare import compare_from_config, spec_config
from eorinfer.pipeline.compare_data import foreground_specs

EXAMPLE = "models/measured_example.toml"
SMALL = ["compare.seeds=[1]", "compare.sampler.dynesty.nlive=100", 'compare.signal_models=["none"]',
         "compare.foreground_models=[]", "compare.bands_mhz=[]"]


def test_foreground_family_rows_and_their_configurations():
    cfg = load_config(EXAMPLE)
    specs = foreground_specs(cfg)
    labels = [s.label for s in specs]
    assert labels == ["flattened_gaussian, edges_poly degree 4", "none, edges_poly degree 4",
                      "flattened_gaussian, linlog degree 4", "none, linlog degree 4"]
    c = spec_config(cfg, specs[2])
    assert (c.foreground.model, c.foreground.degree, c.signal.model) == ("linlog", 4,
                                                                         "flattened_gaussian")
    assert spec_config(cfg, specs[3]).signal.model == "none"


@pytest.mark.slow
def test_signal_is_preferred_with_the_trough_and_not_without(tmp_path):
    cfg = load_config(EXAMPLE, SMALL + ["compare.bands_mhz=[[60.0, 99.0]]"])
    out = compare_from_config(cfg, tmp_path / "with", progress=False)
    rows = {r["model"]: r for r in out["rows"]}
    none = rows["none, degree 4"]
    assert -none["ln_bayes_vs_reference"] > 10  # ln B(signal vs none) on the trough file
    assert none["residual_rms_mk"] > 2 * rows["flattened_gaussian, degree 4"]["residual_rms_mk"]
    assert out["bands"][0]["ln_b_signal_vs_none"] > 10
    flat = write_synthetic(tmp_path / "flat.csv", trough=False)
    cfg_flat = load_config(EXAMPLE, SMALL + [f'data.file="{flat}"'])
    out = compare_from_config(cfg_flat, tmp_path / "without", progress=False)
    none = {r["model"]: r for r in out["rows"]}["none, degree 4"]
    ln_b = -none["ln_bayes_vs_reference"]
    assert ln_b < 1, ln_b


def test_noise_priors_are_shared_by_every_row():
    cfg = load_config(EXAMPLE)
    for spec in foreground_specs(cfg):
        assert spec_config(cfg, spec).priors["sigma0_k"] == cfg.priors["sigma0_k"]


NONE_TOML = """
name = "flat"
[data]
file = "{data}"
[foreground]
model = "edges_physical"
degree = 4
[signal]
model = "none"
[noise]
model = "fit"
[likelihood]
marginalise_foreground = true
[priors.foreground]
dist = "auto_foreground"
width = 1000
[priors]
sigma0_k = {{dist = "fixed", value = 0.025}}
[compare]
signal_models = []
degrees = []
foreground_models = ["linlog"]
seeds = [1]
"""


def test_cli_compare_on_data_file(tmp_path, capsys):
    """--set data.file overrides the file's data.file; a foreground-only grid (nothing to
    sample) is instant."""
    flat = write_synthetic(tmp_path / "flat.csv", trough=False)
    cfg = tmp_path / "flat.toml"
    cfg.write_text(NONE_TOML.format(data="no-such-file.csv"))
    code = main(["compare", str(cfg), "--set", f"data.file={flat}", "--out", str(tmp_path / "c"),
                 "--quiet", "--json"])
    assert code == 0
    out = json.loads(capsys.readouterr().out)
    rows = {r["model"]: r for r in out["rows"]}
    assert set(rows) == {"none, degree 4", "none, linlog degree 4"}
    assert all(r["residual_rms_mk"] > 0 for r in rows.values())
    # 25 mK noise, no trough: the edges_physical residual is the noise
    assert 20 < rows["none, degree 4"]["residual_rms_mk"] < 30
    meta = json.loads((tmp_path / "c" / "compare.json").read_text())["meta"]
    assert meta["data"].endswith("flat.csv")
