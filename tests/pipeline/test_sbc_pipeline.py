"""SBC of the package's own inference (prior draws -> mock data -> both samplers -> ranks)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from scipy import stats

from eorinfer.config import config_from_dict
from eorinfer.config.core import deep_merge
from eorinfer.errors import ConfigError
from eorinfer.pipeline.sbc import run_sbc, sbc_from_config, sbc_problem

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
    "sbc": {"sampler": {"emcee": {"walkers": 8, "steps": 3000},
                        "dynesty": {"nlive": 60, "dlogz": 1.0}}},
}


def _cfg(**sbc):
    raw = json.loads(json.dumps(FAST))
    raw["sbc"] = deep_merge(raw["sbc"], sbc)
    return config_from_dict(raw)


def _grid_posterior(problem, rng, n_grid=40, n_draws=400):
    """Exact posterior on a grid over the prior box (a sampler-free reference)."""
    lo, hi = problem.priors.bounds().T
    axes = [np.linspace(a, b, n_grid) for a, b in zip(lo, hi, strict=True)]
    g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(axes))
    lp = np.asarray(problem.likelihood.log_likelihood(problem.priors.full(g)))
    lp = lp + problem.priors.ln_prob(g)
    w = np.exp(lp - lp.max())
    idx = rng.choice(len(g), size=n_draws, p=w / w.sum())
    return g[idx] + (rng.uniform(size=(n_draws, len(axes))) - 0.5) * (hi - lo) / (n_grid - 1)


@pytest.mark.slow
def test_likelihood_is_calibrated_with_an_exact_grid_posterior():
    # The package's simulation, noise, foreground marginalisation and priors, with the
    # posterior computed exactly on a grid: SBC must pass, so the samplers can be judged
    # against it (a failure of the slow test below then points at the sampler).
    n = 120
    prob = sbc_problem(_cfg())
    res = run_sbc(prob.draw_prior, prob.simulate, _grid_posterior, n, 2024,
                  param_names=prob.param_names, n_post=100, sampler="grid")
    for j, name in enumerate(prob.param_names):
        for lv in (0.68, 0.95):
            k = int(res.hits[lv][:, j].sum())
            assert stats.binomtest(k, n, lv).pvalue > 0.002, (name, lv, k)
    assert np.all(res.uniformity_pvalues() > 0.002)


@pytest.mark.slow
def test_small_sbc_files(tmp_path):
    out = sbc_from_config(_cfg(n=3, samplers=["dynesty"]), tmp_path, progress=False)
    rows = {r["parameter"]: r for r in out["rows"]}
    assert set(rows) == {"A", "nu0", "sigma"}
    body = json.loads((tmp_path / "sbc.json").read_text())
    ranks = np.array(body["ranks"]["dynesty"]["ranks"])
    # every converged fit is ranked, every other one counted as skipped
    assert ranks.shape[0] + body["n_skipped"]["dynesty"] == 3
    assert ranks.min(initial=0) >= 0 and ranks.max(initial=0) <= 100
    assert body["verdict"]["verdict"] in ("pass", "fail")
    assert (tmp_path / "sbc_ranks_dynesty.png").is_file()
    assert (tmp_path / "sbc_coverage_dynesty.png").is_file()
    text = (tmp_path / "sbc.md").read_text()
    assert "binomial" in text and "SBC verdict" in text and "drawn from their prior" in text


def test_sbc_needs_marginalised_foreground(tmp_path):
    raw = json.loads(json.dumps(FAST))
    raw["likelihood"]["marginalise_foreground"] = False
    with pytest.raises(ConfigError, match="marginalise_foreground"):
        sbc_from_config(config_from_dict(raw), tmp_path, progress=False)


@pytest.mark.slow
def test_sbc_100_draws_dynesty(tmp_path):
    # dynesty only: emcee run to convergence costs ~20 s per fit here, too much for CI
    n = 100
    cfg = _cfg(n=n, samplers=["dynesty"], sampler={"dynesty": {"nlive": 150}})
    out = sbc_from_config(cfg, tmp_path, progress=False)
    assert out["verdict"]["verdict"] == "pass", out["verdict"]["flagged"]
    n = n - out["n_skipped"]["dynesty"]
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
