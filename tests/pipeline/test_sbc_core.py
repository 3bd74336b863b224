"""SBC kernel on a conjugate Gaussian model with an exact posterior (fast, statistical)."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.pipeline.sbc import LEVELS, covered, ranks_of, run_sbc, write_sbc

PRIOR_SD = np.array([1.0, 3.0])
NOISE_SD = 0.7
N_OBS = 5


def _draw_prior(rng):
    return rng.normal(0.0, PRIOR_SD)


def _simulate(theta, rng):
    return theta[None, :] + NOISE_SD * rng.standard_normal((N_OBS, theta.size))


def _posterior(scale):
    def post(y, rng):
        prec = 1 / PRIOR_SD**2 + N_OBS / NOISE_SD**2
        mean = (y.sum(axis=0) / NOISE_SD**2) / prec
        return mean + scale * np.sqrt(1 / prec) * rng.standard_normal((400, mean.size))
    return post


def test_ranks_and_coverage_helpers():
    draws = np.arange(100.0)[:, None]
    assert ranks_of(np.array([10.5]), draws)[0] == 11
    assert covered(np.array([50.0]), draws, 0.68)[0]
    assert not covered(np.array([99.0]), draws, 0.68)[0]


def test_exact_posterior_is_calibrated(rng):
    res = run_sbc(_draw_prior, _simulate, _posterior(1.0), 300, rng, param_names=("a", "b"),
                  n_post=99, sampler="exact")
    assert res.ranks.shape == (300, 2) and res.ranks.max() <= 99
    for lv in LEVELS:
        err = res.coverage_error(lv)
        assert np.all(np.abs(res.coverage(lv) - lv) < 3.5 * err), (lv, res.coverage(lv))
    assert np.all(res.uniformity_pvalues() > 1e-3)


def test_overconfident_posterior_is_caught(rng):
    # Intervals half as wide as they should be: 68 % nominal covers only ~38 %.
    res = run_sbc(_draw_prior, _simulate, _posterior(0.5), 300, rng, param_names=("a", "b"),
                  n_post=99, sampler="narrow")
    assert np.all(res.coverage(0.68) < 0.68 - 5 * res.coverage_error(0.68))
    assert np.all(res.uniformity_pvalues() < 1e-3)


def test_write_sbc_files(tmp_path, rng):
    res = run_sbc(_draw_prior, _simulate, _posterior(1.0), 20, rng, param_names=("a", "b"),
                  n_post=50, sampler="exact")
    files = write_sbc([res], tmp_path)
    for key in ("json", "csv", "md", "ranks_exact", "coverage_exact"):
        assert files[key].is_file() and files[key].stat().st_size > 0
    assert "coverage" in (tmp_path / "sbc.md").read_text() or "cov 68" in (
        tmp_path / "sbc.md").read_text()


def test_bad_n_is_an_error(rng):
    from eorinfer.errors import ConfigError

    with pytest.raises(ConfigError, match="sbc.n"):
        run_sbc(_draw_prior, _simulate, _posterior(1.0), 0, rng, param_names=("a", "b"))
