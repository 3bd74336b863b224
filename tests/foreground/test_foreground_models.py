"""Foreground families: exact recovery, conditioning to degree 8, weighted-fit statistics."""

import numpy as np
import pytest

from eorinfer.config.models import ForegroundConfig
from eorinfer.errors import ConfigError, InputError
from eorinfer.foreground import (
    LinLogForeground,
    LogPolyForeground,
    fit_logpoly,
    make_foreground,
)

NU_WIDE = np.arange(40.0, 200.5, 1.0)
TRUE8 = np.array([np.log(1500.0), -2.55, 0.08, -0.05, 0.03, -0.02, 0.01, -0.005, 0.002])


@pytest.mark.parametrize("degree", range(0, 9))
def test_logpoly_recovers_its_own_coefficients_to_degree_8(degree):
    fg = LogPolyForeground(degree, 75.0)
    a = TRUE8[: degree + 1]
    t = fg(NU_WIDE, a)
    np.testing.assert_allclose(fg.fit(NU_WIDE, t), a, rtol=0, atol=1e-9)
    # weighting with sigma proportional to T is uniform in ln T: same answer
    np.testing.assert_allclose(fg.fit(NU_WIDE, t, 1e-3 * t), a, rtol=0, atol=1e-9)


def test_degree_8_conditioning_over_40_200_mhz():
    fg = LogPolyForeground(8, 75.0)
    raw = fg.condition(NU_WIDE)
    q, r = fg.conditioned_basis(NU_WIDE)
    assert np.linalg.cond(q) == pytest.approx(1.0, abs=1e-10)
    np.testing.assert_allclose(q @ r, fg.basis(NU_WIDE), atol=1e-12)
    # the raw monomial basis is ill- but not hopelessly conditioned; QR keeps the fit exact
    assert 1e2 < raw < 1e8
    # perturbing T by 1 part in 1e12 moves the coefficients by at most cond * 1e-12
    t = fg(NU_WIDE, TRUE8)
    a = fg.fit(NU_WIDE, t * (1 + 1e-12 * np.sin(NU_WIDE)))
    assert np.max(np.abs(a - TRUE8)) < raw * 1e-11


def test_logpoly_matches_legacy_fit_logpoly(rng):
    fg = LogPolyForeground(5, 80.0)
    t = fg(NU_WIDE, TRUE8[:6]) * (1 + 1e-3 * rng.standard_normal(NU_WIDE.size))
    legacy = fit_logpoly(NU_WIDE, t, 5, ref_freq_mhz=80.0)
    np.testing.assert_allclose(fg.fit(NU_WIDE, t), legacy.coeffs, rtol=1e-10, atol=1e-12)


def test_logpoly_power_law_is_a0_a1():
    fg = LogPolyForeground(3, 75.0)
    t = 1000.0 * (NU_WIDE / 75.0) ** -2.5
    np.testing.assert_allclose(fg.fit(NU_WIDE, t), [np.log(1000.0), -2.5, 0.0, 0.0], atol=1e-10)


def test_batch_evaluation_matches_rows():
    fg = LogPolyForeground(2, 75.0)
    coeffs = np.array([[7.0, -2.5, 0.1], [6.5, -2.6, -0.05]])
    batch = fg(NU_WIDE, coeffs)
    assert batch.shape == (2, NU_WIDE.size)
    for row, c in zip(batch, coeffs):
        np.testing.assert_allclose(row, fg(NU_WIDE, c), rtol=1e-14)


def test_linlog_basis_formula_and_linearity():
    fg = LinLogForeground(3, 75.0, beta=-2.5)
    a = np.array([1200.0, 30.0, -5.0, 2.0])
    x = np.log(NU_WIDE / 75.0)
    direct = (NU_WIDE / 75.0) ** -2.5 * sum(ai * x**i for i, ai in enumerate(a))
    np.testing.assert_allclose(fg(NU_WIDE, a), direct, rtol=1e-13)
    np.testing.assert_allclose(fg(NU_WIDE, 2 * a), 2 * fg(NU_WIDE, a), rtol=1e-13)
    assert fg.is_linear and not LogPolyForeground(3, 75.0).is_linear
    np.testing.assert_allclose(fg.fit(NU_WIDE, direct), a, rtol=1e-9)


def test_linlog_weighted_fit_statistics(rng):
    """Coefficient scatter over noise draws matches the analytic (B^T W B)^-1 covariance."""
    fg = LinLogForeground(2, 75.0, beta=-2.5)
    nu = np.arange(50.0, 111.0)
    a_true = np.array([1500.0, 20.0, -8.0])
    t = fg(nu, a_true)
    sigma = 0.01 * t  # 1 % radiometer-like noise
    b = fg.basis(nu) / sigma[:, None]
    cov = np.linalg.inv(b.T @ b)
    n_draw = 400
    fits = np.array([fg.fit(nu, t + sigma * rng.standard_normal(nu.size), sigma)
                     for _ in range(n_draw)])
    err = np.sqrt(np.diag(cov))
    # unbiased: the mean is within 4 standard errors of the truth
    assert np.all(np.abs(fits.mean(0) - a_true) < 4 * err / np.sqrt(n_draw))
    # the sample standard deviation matches the analytic one within sampling error (~3.5 %)
    np.testing.assert_allclose(fits.std(0, ddof=1), err, rtol=0.15)
    # reduced chi-square of one fit is ~1 (n - p degrees of freedom)
    d = t + sigma * rng.standard_normal(nu.size)
    chi2 = np.sum(((d - fg(nu, fg.fit(nu, d, sigma))) / sigma) ** 2)
    dof = nu.size - 3
    assert abs(chi2 - dof) < 5 * np.sqrt(2 * dof)


def test_linlog_is_first_order_logpoly():
    """exp(beta x + eps c(x)) ~ (nu/nu0)^beta (1 + eps c(x)) for small eps."""
    nu = np.arange(50.0, 111.0)
    x = np.log(nu / 75.0)
    eps = 1e-4
    t = 1000.0 * np.exp(-2.5 * x + eps * (x - x**2))
    lin = LinLogForeground(2, 75.0, beta=-2.5).fit(nu, t)
    np.testing.assert_allclose(lin / 1000.0, [1.0, eps, -eps], atol=5 * eps**2)


def test_factory_builds_both_families():
    fg = make_foreground(ForegroundConfig(model="linlog", degree=4, ref_freq_mhz=80.0, beta=-2.6))
    assert isinstance(fg, LinLogForeground) and fg.beta == -2.6 and fg.n_coef == 5
    fg = make_foreground(ForegroundConfig())
    assert isinstance(fg, LogPolyForeground) and fg.param_names[-1] == "a7"


def test_bad_inputs_name_the_field():
    with pytest.raises(ConfigError, match="foreground.degree"):
        LogPolyForeground(-1, 75.0)
    with pytest.raises(ConfigError, match="foreground.ref_freq_mhz"):
        LinLogForeground(3, 0.0)
    fg = LogPolyForeground(3, 75.0)
    with pytest.raises(ConfigError, match="freq_mhz"):
        fg(np.array([-1.0, 50.0]), np.zeros(4))
    with pytest.raises(InputError, match="shape"):
        fg(NU_WIDE, np.zeros(3))
    with pytest.raises(InputError, match="> 0 K"):
        fg.fit(NU_WIDE, -np.ones(NU_WIDE.size))
    with pytest.raises(ConfigError, match="n_freq - 1"):
        LogPolyForeground(5, 75.0).fit(NU_WIDE[:4], np.ones(4))
    with pytest.raises(InputError, match="sigma"):
        LinLogForeground(1, 75.0).fit(NU_WIDE, np.ones(NU_WIDE.size), np.zeros(NU_WIDE.size))


@pytest.mark.parametrize("family", ["linlog", "logpoly"])
def test_fit_result_covariance_matches_monte_carlo(family, rng):
    nu = np.arange(50.0, 111.0)
    if family == "linlog":
        fg = LinLogForeground(2, 75.0, beta=-2.5)
        a_true = np.array([1500.0, 20.0, -8.0])
    else:
        fg = LogPolyForeground(2, 75.0)
        a_true = np.array([np.log(1500.0), -2.5, 0.05])
    t = fg(nu, a_true)
    sigma = 1e-3 * t
    data = t + sigma * rng.standard_normal(nu.size)
    res = fg.fit_result(nu, data, sigma)
    assert res.dof == nu.size - 3
    assert abs(res.chi2 - res.dof) < 5 * np.sqrt(2 * res.dof)
    np.testing.assert_allclose(res.model_k + res.residual_k, data, rtol=1e-14)
    np.testing.assert_allclose(res.coeffs, fg.fit(nu, data, sigma), rtol=1e-14)
    draws = np.array([fg.fit(nu, t + sigma * rng.standard_normal(nu.size), sigma)
                      for _ in range(300)])
    mc = np.cov(draws.T)
    err = np.sqrt(np.diag(res.cov))
    np.testing.assert_allclose(np.sqrt(np.diag(mc)), err, rtol=0.15)
    corr = res.cov / np.outer(err, err)
    np.testing.assert_allclose(mc / np.outer(err, err), corr, atol=0.15)
