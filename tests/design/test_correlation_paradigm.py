"""Correlation paradigm on the pruned array == DBF paradigm on the full array (Section 2.3)."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.design.baselines import grid_indices
from eorinfer.design.correlation import (
    SkySources,
    correlation_power,
    correlation_weights,
    dbf_power,
    dbf_power_voltages,
    diffuse_sky,
    model_correlation,
    point_sources,
    quadratic_form_variance,
    sample_correlation,
    simulate_voltages,
)
from eorinfer.design.noise import eta_max
from eorinfer.design.pruning import prune
from eorinfer.errors import InputError
from tests.conftest import get_rng

D_M = 1.5


def _grid(s):
    p, q = grid_indices(s)
    return p, q, D_M * p.astype(float), D_M * q.astype(float)


@pytest.mark.parametrize("freq_mhz", [50.0, 80.0, 110.0])
@pytest.mark.parametrize("sky_kind", ["diffuse", "points"])
def test_pruned_correlation_equals_full_dbf_on_model_correlations(freq_mhz, sky_kind):
    rng = get_rng(10)
    p, q, x, y = _grid(13)
    kept = prune(p, q, "greedy", order="paper").kept  # 37 antennas
    sky = diffuse_sky(8, rng) if sky_kind == "diffuse" else point_sources(30, rng)
    r = model_correlation(x, y, freq_mhz, sky)
    for w in (rng.normal(size=p.size), np.exp(-(p**2 + q**2) / 18.0)):
        s_dbf = dbf_power(w, r)
        s_corr = correlation_power(p, q, w, kept, r)
        assert abs(s_corr - s_dbf) <= 1e-10 * abs(s_dbf)
        q_mat = correlation_weights(p, q, w, kept)
        assert np.real(np.sum(q_mat * r)) == pytest.approx(s_dbf, rel=1e-10)


def test_only_kept_antennas_are_read_and_averaging_matters():
    rng = get_rng(11)
    p, q, x, y = _grid(7)
    kept = prune(p, q, "search", seed=0, search_kwargs={"attempts": 1, "iterations": 300}).kept
    r = model_correlation(x, y, 70.0, diffuse_sky(4, rng))
    w = rng.normal(size=p.size)
    scrambled = r.copy()
    gone = ~kept
    scrambled[gone, :] = 1e6 * rng.normal(size=(gone.sum(), p.size))
    scrambled[:, gone] = 1e6
    assert correlation_power(p, q, w, kept, scrambled) == pytest.approx(dbf_power(w, r),
                                                                        rel=1e-10)
    # a naive estimator that drops the removed pairs instead of replacing them is biased
    naive = np.real(w[kept] @ r[np.ix_(kept, kept)] @ w[kept])
    assert abs(naive / dbf_power(w, r) - 1) > 1e-2
    with pytest.raises(InputError, match="miss"):
        correlation_power(p, q, w, np.arange(49) < 10, r)


def test_dbf_from_voltages_is_the_sample_quadratic_form():
    rng = get_rng(12)
    p, q, x, y = _grid(5)
    v = simulate_voltages(x, y, 60.0, point_sources(5, rng), 300, rng, noise_power=0.3)
    w = rng.normal(size=p.size)
    assert dbf_power_voltages(w, v) == pytest.approx(dbf_power(w, sample_correlation(v)),
                                                     rel=1e-12)


def test_sample_correlation_converges_to_model():
    rng = get_rng(13)
    p, q, x, y = _grid(3)
    sky = point_sources(4, rng)
    r = model_correlation(x, y, 90.0, sky, noise_power=0.5)
    v = simulate_voltages(x, y, 90.0, sky, 40000, rng, noise_power=0.5)
    err = np.abs(sample_correlation(v) - r)
    scale = np.sqrt(np.real(np.outer(np.diag(r), np.diag(r))) / 40000)
    assert np.all(err < 5 * scale)


def test_finite_samples_agree_within_the_exact_noise():
    """S_corr(pruned) - S_DBF(full) on the same voltages has mean 0 and the predicted scatter."""
    rng = get_rng(14)
    p, q, x, y = _grid(7)
    kept = prune(p, q, "greedy").kept
    w = np.exp(-(p**2 + q**2) / 8.0)
    sky = diffuse_sky(4, rng)
    r = model_correlation(x, y, 75.0, sky, noise_power=0.2)
    q_mat = correlation_weights(p, q, w, kept)
    diff_var = quadratic_form_variance(q_mat - np.outer(w, w), r)
    n_t, n_real = 128, 200
    v = simulate_voltages(x, y, 75.0, sky, n_t * n_real, rng, noise_power=0.2)
    v = v.reshape(n_real, n_t, p.size)
    s_corr = np.real(np.sum((v.conj() @ q_mat) * v, axis=(1, 2))) / n_t
    s_dbf = np.mean(np.abs(v @ w) ** 2, axis=1)
    # the batched quadratic form is the estimator of correlation_power / dbf_power_voltages
    assert s_corr[0] == pytest.approx(
        correlation_power(p, q, w, kept, sample_correlation(v[0])), rel=1e-10)
    assert s_dbf[0] == pytest.approx(dbf_power_voltages(w, v[0]), rel=1e-12)
    z = (s_corr - s_dbf) / np.sqrt(diff_var / n_t)
    assert abs(z.mean()) < 4 / np.sqrt(n_real)
    assert abs(z.std(ddof=1) - 1) < 4 / np.sqrt(2 * n_real)


def test_scatter_equals_eta_max_for_uncorrelated_antennas():
    """R = sigma^2 I (rho = 0): relative scatter of S_corr is eta_max / sqrt(T) exactly."""
    rng = get_rng(15)
    p, q, _, _ = _grid(7)
    kept = prune(p, q, "greedy").kept
    w = np.exp(-(p**2 + q**2) / 8.0)
    eta = eta_max(p, q, w, kept)
    q_mat = correlation_weights(p, q, w, kept)[np.ix_(kept, kept)]
    assert np.sqrt(quadratic_form_variance(q_mat, np.eye(kept.sum()))) / np.trace(q_mat) \
        == pytest.approx(eta, rel=1e-12)
    n_t, n_real = 128, 2000
    v = (rng.standard_normal((n_real, n_t, kept.sum()))
         + 1j * rng.standard_normal((n_real, n_t, kept.sum()))) / np.sqrt(2)
    s = np.real(np.sum((v.conj() @ q_mat) * v, axis=(1, 2))) / n_t
    rel = s.std(ddof=1) / s.mean()
    assert s.mean() == pytest.approx(np.sum(w**2), rel=5 * eta / np.sqrt(n_t * n_real))
    assert rel * np.sqrt(n_t) == pytest.approx(eta, rel=4 / np.sqrt(2 * n_real))


def test_scatter_on_a_correlated_sky_matches_the_exact_variance():
    """Diffuse sky: the Monte Carlo scatter follows tr(QRQR); eta_max is recovered only as the
    receiver noise dominates (the paper's rho = 1 'worst case' is not a strict bound)."""
    rng = get_rng(16)
    p, q, x, y = _grid(5)
    kept = prune(p, q, "greedy").kept
    w = np.exp(-(p**2 + q**2) / 6.0)
    sky = diffuse_sky(4, rng)
    r = model_correlation(x, y, 100.0, sky, noise_power=0.1)
    q_mat = correlation_weights(p, q, w, kept)
    sd_exact = np.sqrt(quadratic_form_variance(q_mat, r))
    n_t, n_real = 64, 600
    v = simulate_voltages(x, y, 100.0, sky, n_t * n_real, rng, noise_power=0.1)
    v = v.reshape(n_real, n_t, p.size)
    s = np.real(np.sum((v.conj() @ q_mat) * v, axis=(1, 2))) / n_t
    assert s.mean() == pytest.approx(dbf_power(w, r), abs=5 * sd_exact / np.sqrt(n_t * n_real))
    assert s.std(ddof=1) * np.sqrt(n_t) == pytest.approx(sd_exact, rel=5 / np.sqrt(2 * n_real))
    # receiver-noise dominated: relative scatter -> eta_max
    r_noisy = model_correlation(x, y, 100.0, sky, noise_power=1e4)
    rel = np.sqrt(quadratic_form_variance(q_mat, r_noisy)) / dbf_power(w, r_noisy)
    assert rel == pytest.approx(eta_max(p, q, w, kept), rel=1e-2)


def test_sky_inputs_are_validated():
    rng = get_rng(17)
    with pytest.raises(Exception, match="n_src"):
        point_sources(0, rng)
    sky = SkySources(n=np.array([[0.0, 0.0, 1.0]]), power=np.array([1.0]))
    with pytest.raises(Exception, match="freq_mhz"):
        model_correlation([0.0], [0.0], -5.0, sky)
    with pytest.raises(Exception, match="n_samples"):
        simulate_voltages([0.0], [0.0], 50.0, sky, 0, rng)
