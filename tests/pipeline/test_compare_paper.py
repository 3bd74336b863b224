"""Model comparison on the paper's example (slow: designs the 13 x 13 array first)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from eorinfer.config import load_config
from eorinfer.pipeline.compare import compare_from_config
from eorinfer.pipeline.observed_data import read_spectrum_data
from eorinfer.pipeline.run import detectability, run_pipeline
from eorinfer.signal.tanh import TanhModel

PAPER = Path(__file__).resolve().parents[2] / "models" / "paper_example.toml"
GAUSS = ['compare.priors.gaussian.A={dist="uniform",min=-400.0,max=0.0}',
         'compare.priors.gaussian.nu0={dist="uniform",min=55.0,max=100.0}',
         'compare.priors.gaussian.sigma={dist="uniform",min=2.0,max=30.0}',
         'compare.priors.gaussian.b={dist="fixed",value=0.0}']
FAST = ["compare.sampler.dynesty.nlive=100", "compare.sampler.dynesty.dlogz=0.5",
        "sampler.progress=false"]


@pytest.mark.slow
def test_paper_example_prefers_signal_decisively(tmp_path, haslam_path):
    over = [*FAST, *GAUSS, "compare.seeds=[1, 2]", "compare.degrees=[7]",
            "compare.signal_models=['none', 'tanh', 'gaussian']",
            "run.stages=['design', 'prune', 'simulate', 'inject']"]
    cfg = load_config(PAPER, over)
    run_pipeline(cfg, tmp_path / "run", progress=False)
    out = compare_from_config(cfg, tmp_path / "run" / "compare", progress=False)
    rows = {r["model"]: r for r in out["rows"]}
    none = rows["none, degree 7"]
    print("\n" + (tmp_path / "run" / "compare" / "compare.md").read_text())
    det = json.loads((tmp_path / "run" / "stages.json").read_text())["stages"][3]["summary"]
    print("signal S/N after foreground projection:", det.get("snr_after_foreground"))
    # decisive on Jeffreys' scale, and far beyond the seed scatter (measured: -24.4 +- 0.05)
    assert none["ln_bayes_vs_reference"] < -5
    assert abs(none["ln_bayes_vs_reference"]) > 5 * max(none["ln_bayes_err"], 0.1)
    # with the data-independent foreground prior ln B(signal : none) moves by < 1 nat between
    # W/10 and 10 W, or the table flags it (measured on the Gaussian stand-in beam: -5.58,
    # -5.58, -5.54 at W/10, W, 10 W)
    change = max(abs(none[k] - none["ln_bayes_vs_reference"])
                 for k in ("ln_bayes_width_x0.1", "ln_bayes_width_x10"))
    assert change < 1.0 or none["prior_sensitive"]
    # ... because the modified trough survives the degree-7 foreground (measured S/N 5.0),
    # while ARES's default tanh trough on the same data would not (measured S/N 0.35)
    data = read_spectrum_data(tmp_path / "run" / "data.nc")
    freq, sigma = np.asarray(data.freq_mhz, float), np.asarray(data.sigma_k, float)
    t_fg = np.asarray(data.meta["t_fg_k"], float)
    ares = TanhModel()
    ares_default = 1e-3 * ares(freq, ares.theta_from({}))
    left = detectability(freq, t_fg, ares_default, sigma, cfg.foreground)
    assert det["snr_after_foreground"] > 3
    assert left["snr_after_foreground"] < 1 < left["snr_raw"] / 10


@pytest.mark.slow
def test_single_element_degree_comparison_not_below_5(tmp_path, haslam_path):
    over = [*FAST, "beam.kind=lpda", "compare.seeds=[1]", "compare.degrees=[3, 4, 5, 6, 7, 8]",
            "compare.signal_models=['tanh']", "compare.width_factors=[]"]
    cfg = load_config(PAPER, over)
    out = compare_from_config(cfg, tmp_path / "compare", progress=False)
    print("\n" + (tmp_path / "compare" / "compare.md").read_text())
    best = max(out["rows"], key=lambda r: r["logz_mean"])
    assert best["degree"] >= 5
