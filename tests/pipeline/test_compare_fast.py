"""compare_from_config on a fast configuration: the evidences behave as they must."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from eorinfer.config import config_from_dict
from eorinfer.pipeline.compare import compare_from_config

sys.path.insert(0, str(Path(__file__).resolve().parent))
from test_sbc_pipeline import FAST  # noqa: E402


@pytest.mark.slow
def test_signal_and_degree_scans(tmp_path):
    raw = json.loads(json.dumps(FAST))
    raw["signal"]["params"] = {"A": -150.0, "nu0": 75.0, "sigma": 8.0, "b": 0.0}
    raw["sampler"] = {"dynesty": {"sample": "unif"}}
    raw["compare"] = {"degrees": [2, 4], "signal_models": ["none", "gaussian"], "seeds": [1],
                      "sampler": {"dynesty": {"nlive": 50, "dlogz": 1.0}}}
    out = compare_from_config(config_from_dict(raw), tmp_path, progress=False)
    rows = {r["model"]: r for r in out["rows"]}
    ref, none, low = rows["gaussian, degree 4"], rows["none, degree 4"], rows["gaussian, degree 2"]
    # a 150 mK trough in ~10 mK noise: no-signal is rejected decisively, by evidence and BIC
    assert none["ln_bayes_vs_reference"] < -20 and none["dBIC_vs_reference"] > 20
    # with nothing left to sample the marginal likelihood is the evidence (no sampler error)
    assert none["logzerr_mean"] == 0.0 and none["k"] == 5
    # a too-low foreground degree cannot fit the sky: rejected
    assert low["ln_bayes_vs_reference"] < -20
    # BIC and AIC agree that the true model is best
    assert min(rows, key=lambda m: rows[m]["BIC"]) == "gaussian, degree 4"
    assert min(rows, key=lambda m: rows[m]["AIC"]) == "gaussian, degree 4"
    assert np.isfinite(ref["max_logl"]) and ref["max_logl"] >= ref["logz_mean"]
    assert (tmp_path / "compare.md").is_file() and (tmp_path / "compare.csv").is_file()
    # ln B at W/10 and 10 W: the decisive no-signal rejection does not depend on the width
    for key in ("ln_bayes_width_x0.1", "ln_bayes_width_x10"):
        assert none[key] < -20, (key, none[key])
    assert "posterior_stable_degree" in ref and "W x 0.1" in (tmp_path / "compare.md").read_text()
