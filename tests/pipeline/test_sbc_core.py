"""SBC kernel on a conjugate Gaussian model with an exact posterior (fast, statistical)."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.pipeline.sbc import run_sbc
from eorinfer.pipeline.sbc_files import write_sbc
from eorinfer.pipeline.sbc_ranks import LEVELS, covered, ranks_of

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
    # --no-plots: the same tables and verdict, no figures, and the Markdown says so
    bare = write_sbc([res], tmp_path / "bare", plots=False)
    assert set(bare) == {"json", "csv", "md"} and not list((tmp_path / "bare").glob("*.png"))
    assert (tmp_path / "bare" / "sbc.csv").read_text() == (tmp_path / "sbc.csv").read_text()
    assert "not drawn (--no-plots)" in (tmp_path / "bare" / "sbc.md").read_text()


def test_bad_n_is_an_error(rng):
    from eorinfer.errors import ConfigError

    with pytest.raises(ConfigError, match="sbc.n"):
        run_sbc(_draw_prior, _simulate, _posterior(1.0), 0, rng, param_names=("a", "b"))


def _shifted(shift):
    """The exact posterior with its mean moved by ``shift`` posterior sd."""
    def post(y, rng):
        prec = 1 / PRIOR_SD**2 + N_OBS / NOISE_SD**2
        mean = (y.sum(axis=0) / NOISE_SD**2) / prec + shift * np.sqrt(1 / prec)
        return mean + np.sqrt(1 / prec) * rng.standard_normal((400, mean.size))
    return post


def _flag_rate(posterior, n, repeats, seed):
    from eorinfer.pipeline.sbc_verdict import sbc_verdict

    flags = 0
    for r in range(repeats):
        res = run_sbc(_draw_prior, _simulate, posterior, n, seed + r, param_names=("a", "b"),
                      n_post=100, sampler="toy")
        flags += sbc_verdict([res])["verdict"] == "fail"
    return flags / repeats


def test_verdict_passes_exact_and_flags_overconfident(rng):
    from eorinfer.pipeline.sbc_verdict import sbc_verdict

    ok = run_sbc(_draw_prior, _simulate, _posterior(1.0), 300, 5, param_names=("a", "b"),
                 n_post=100, sampler="exact")
    v = sbc_verdict([ok])
    assert v["verdict"] == "pass", v["flagged"]
    assert all(r["ecdf_inside_band"] for r in v["rows"])
    bad = run_sbc(_draw_prior, _simulate, _posterior(0.5), 300, 5, param_names=("a", "b"),
                  n_post=100, sampler="narrow")
    v = sbc_verdict([bad])
    assert v["verdict"] == "fail" and any("coverage" in f for f in v["flagged"])


def test_unconverged_fits_are_not_ranked(rng):
    calls = {"n": 0}

    def post(y, r):
        calls["n"] += 1
        return _posterior(1.0)(y, r), calls["n"] % 3 != 0

    res = run_sbc(_draw_prior, _simulate, post, 30, 1, param_names=("a", "b"), n_post=100)
    assert res.n_skipped == 10 and res.n_draws == 20


def test_independent_draws_thin_mcmc_and_respect_kish_ess(rng):
    from eorinfer.pipeline.sbc_ranks import independent_draws
    from eorinfer.products.result import Result

    x = np.cumsum(rng.standard_normal((4 * 1000, 1)), axis=0)  # 4 chains of 1000
    mc = Result(samples=x, weights=np.full(4000, 1 / 4000), log_likelihood=np.zeros(4000),
                log_prior=np.zeros(4000), param_names=("a",), sampler="emcee", n_chains=4,
                meta={"tau": [50.0], "thin": 1})
    d, m = independent_draws(mc, 1000, rng)
    assert m == 80  # 4 chains x 1000 / 50
    w = np.zeros(4000)
    w[:30] = 1 / 30
    nest = Result(samples=x, weights=w, log_likelihood=np.zeros(4000),
                  log_prior=np.zeros(4000), param_names=("a",), sampler="dynesty")
    assert independent_draws(nest, 100, rng)[1] == 30  # Kish ESS


N_POWER = 1000  # the slow suite's SBC size on the cheap exact problem


@pytest.mark.slow
@pytest.mark.parametrize("case", ["exact", "narrow10", "bias03"])
def test_sbc_power_at_the_slow_n(case):
    post = {"exact": _posterior(1.0), "narrow10": _posterior(0.9),
            "bias03": _shifted(0.3)}[case]
    rate = _flag_rate(post, N_POWER, 40, {"exact": 100, "narrow10": 200, "bias03": 300}[case])
    print(f"\nSBC n = {N_POWER}, {case}: flagged in {100 * rate:.0f} % of 40 repeats")
    if case == "exact":
        assert rate <= 0.05
    else:
        assert rate >= 0.9


def test_no_ranked_fit_writes_an_empty_table_and_a_failing_verdict(tmp_path):
    """Every fit unconverged: the files are written (no division by zero) and the verdict fails
    saying why, instead of a crash after the whole study ran."""
    import json

    import numpy as np

    from eorinfer.pipeline.sbc_files import write_sbc
    from eorinfer.pipeline.sbc_ranks import LEVELS, SbcResult

    r = SbcResult(sampler="dynesty", param_names=("zJ",), ranks=np.zeros((0, 1), int), n_post=99,
                  hits={lv: np.zeros((0, 1), bool) for lv in LEVELS}, truths=np.zeros((0, 1)),
                  n_skipped=3)
    rows = r.table()
    assert rows[0]["n_draws"] == 0 and rows[0]["rank_uniform_p"] is None
    write_sbc([r], tmp_path, plots=False)
    body = json.loads((tmp_path / "sbc.json").read_text(),
                      parse_constant=lambda c: pytest.fail(f"non-strict JSON: {c}"))
    text = json.dumps(body["verdict"])
    assert "no converged fit to rank (3 skipped)" in text
