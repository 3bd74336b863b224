"""SBC of the package's own inference (prior draws -> mock data -> both samplers -> ranks)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from eorinfer.config import config_from_dict
from eorinfer.errors import ConfigError
from eorinfer.pipeline.sbc import sbc_from_config

# A fast configuration: Gaussian trough, linear (linlog) foreground marginalised in closed
# form, Gaussian beam on the analytic sky, 31 channels, one day.
FAST = {
    "name": "sbc_fast",
    "freqs": {"start_mhz": 50.0, "stop_mhz": 110.0, "step_mhz": 2.0},
    "sky": {"nside": 16},
    "beam": {"kind": "gaussian", "theta_b_deg": 20.0},
    "signal": {"model": "gaussian"},
    "foreground": {"model": "linlog", "degree": 4},
    "likelihood": {"marginalise_foreground": True},
    "noise": {"eta_max": 1.0},
    "observation": {"integration_days": 1.0},
    "priors": {"A": {"dist": "uniform", "min": -300.0, "max": -20.0},
               "nu0": {"dist": "uniform", "min": 60.0, "max": 95.0},
               "sigma": {"dist": "uniform", "min": 4.0, "max": 15.0},
               "b": {"dist": "fixed", "value": 0.0},
               "foreground": {"dist": "auto_foreground", "width": 1000.0}},
    "sbc": {"walkers": 16, "steps": 600, "burn": 200, "nlive": 60, "dlogz": 1.0},
}


def _cfg(**sbc):
    raw = json.loads(json.dumps(FAST))
    raw["sbc"].update(sbc)
    return config_from_dict(raw)


def test_small_sbc_emcee(tmp_path):
    out = sbc_from_config(_cfg(n=6, samplers=["emcee"]), tmp_path, progress=False)
    rows = {r["parameter"]: r for r in out["rows"]}
    assert set(rows) == {"A", "nu0", "sigma"}
    # With 6 draws a calibrated 95 % interval misses the truth >= 3 times with p < 0.003.
    for r in rows.values():
        assert r["coverage_95"] >= 4 / 6 - 1e-9
    body = json.loads((tmp_path / "sbc.json").read_text())
    ranks = np.array(body["ranks"]["emcee"]["ranks"])
    assert ranks.shape == (6, 3) and ranks.min() >= 0 and ranks.max() <= 100
    assert (tmp_path / "sbc_ranks_emcee.png").is_file()
    assert (tmp_path / "sbc_coverage_emcee.png").is_file()


def test_sbc_needs_marginalised_foreground(tmp_path):
    raw = json.loads(json.dumps(FAST))
    raw["likelihood"]["marginalise_foreground"] = False
    with pytest.raises(ConfigError, match="marginalise_foreground"):
        sbc_from_config(config_from_dict(raw), tmp_path, progress=False)


@pytest.mark.slow
def test_sbc_100_draws_both_samplers(tmp_path):
    n = 100
    out = sbc_from_config(_cfg(n=n), tmp_path, progress=False)
    print("\nSBC, 100 draws:")
    for r in out["rows"]:
        print(f"  {r['sampler']:8s} {r['parameter']:6s} 68 %: {r['coverage_68']:.2f} +- "
              f"{r['err_68']:.2f}   95 %: {r['coverage_95']:.2f} +- {r['err_95']:.2f}   "
              f"rank p = {r['rank_uniform_p']:.3f}")
    for r in out["rows"]:
        for lv, key in ((0.68, "coverage_68"), (0.95, "coverage_95")):
            # two-sided binomial test at the 1 % level for each of the 12 coverages
            k = round(r[key] * n)
            assert stats.binomtest(k, n, lv).pvalue > 0.01, (r["sampler"], r["parameter"], lv)
