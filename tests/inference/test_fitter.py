"""The shared spectrum fitter against independent paths: lstsq, a numerical Hessian, a profile."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest

from eorinfer.config.models import ForegroundConfig
from eorinfer.foreground.factory import foreground_family
from eorinfer.inference.fitter import SpectrumFitter, detectability, max_full_loglike
from eorinfer.signal.registry import get_signal_model

FREQ = np.arange(50.0, 110.5, 1.0)
GAUSS = get_signal_model("gaussian")  # A (mK, linear), nu0, sigma, b (offset, mK)


def _amplitude_column() -> np.ndarray:
    """d T / d A of the gaussian model in K per mK (it is linear in A)."""
    theta = GAUSS.theta_from({})
    minus, zero = theta.copy(), theta.copy()
    minus[0], zero[0] = -1.0, 0.0
    return 1e-3 * (GAUSS(FREQ, zero) - GAUSS(FREQ, minus))


def test_linear_least_squares_fit_is_the_lstsq_solution(rng):
    # linlog foreground and the gaussian amplitude: the model is linear in (a, A), so the
    # maximum-likelihood fit is the weighted linear least-squares solution
    fam = foreground_family("linlog", 3, 75.0, -2.5)
    basis = fam.basis(FREQ)
    a_true = np.array([1500.0, -20.0, 4.0, -1.0])
    theta = GAUSS.theta_from({})
    truth = theta.copy()
    truth[0] = -80.0
    sigma = np.full(FREQ.size, 0.02)
    data = basis @ a_true + 1e-3 * GAUSS(FREQ, truth) + sigma * rng.standard_normal(FREQ.size)
    fitter = SpectrumFitter(FREQ, sigma, GAUSS, theta, ("A",), 3, 75.0, family="linlog")
    out = fitter.fit(data)
    design = np.column_stack([basis, _amplitude_column()])
    offset = data - 1e-3 * GAUSS(FREQ, np.r_[0.0, theta[1:]])  # the A-independent part
    brute, *_ = np.linalg.lstsq(design / sigma[:, None], offset / sigma, rcond=None)
    assert out.success
    assert np.allclose(out.fg_coeffs, brute[:4], rtol=1e-8, atol=1e-9)
    assert out.signal_theta[0] == pytest.approx(brute[4], rel=1e-8)
    chi2 = float(np.sum(((offset - design @ brute) / sigma) ** 2))
    assert out.chi2 == pytest.approx(chi2, rel=1e-9)


def _neg_loglike(x: np.ndarray, fitter: SpectrumFitter, data: np.ndarray) -> float:
    """-ln L + const of the log-polynomial + gaussian model, written out independently."""
    basis = np.vander(np.log(FREQ / 75.0), fitter.n_fg, increasing=True)
    theta = fitter.theta_true.copy()
    theta[fitter.fit_idx] = x[fitter.n_fg:]
    model = np.exp(basis @ x[:fitter.n_fg]) + 1e-3 * GAUSS(FREQ, theta)
    return 0.5 * float(np.sum(((data - model) / fitter.sigma) ** 2))


def test_fisher_is_the_hessian_of_the_log_likelihood():
    # noiseless data at the truth: the Hessian of -ln L there is exactly J^T J
    theta = GAUSS.theta_from({})
    a_true = np.array([np.log(1500.0), -2.5, 0.05, -0.02])
    data = np.exp(np.vander(np.log(FREQ / 75.0), 4, increasing=True) @ a_true) \
        + 1e-3 * GAUSS(FREQ, theta)
    sigma = 1e-5 * data
    fitter = SpectrumFitter(FREQ, sigma, GAUSS, theta, ("A", "nu0", "sigma"), 3, 75.0)
    point = fitter.fit_foreground(data)
    assert np.allclose(point.fg_coeffs, a_true, rtol=0, atol=1e-9)
    fisher = fitter.fisher(point, data)
    x0 = np.concatenate([point.fg_coeffs, theta[fitter.fit_idx]])
    h = 1e-4 / np.sqrt(np.diag(fisher))  # 1e-4 of each parameter's sd
    n = x0.size
    steps = np.diag(h)

    def f(i: int, j: int, di: float, dj: float) -> float:
        return _neg_loglike(x0 + di * steps[i] + dj * steps[j], fitter, data)

    hess = np.array([[(f(i, j, 1, 1) - f(i, j, 1, -1) - f(i, j, -1, 1) + f(i, j, -1, -1))
                      / (4 * h[i] * h[j]) for j in range(n)] for i in range(n)])
    scale = np.sqrt(np.outer(np.diag(fisher), np.diag(fisher)))
    assert np.max(np.abs(hess - fisher) / scale) < 1e-5
    sd_sig, _ = fitter.posterior_sd(point, data)
    cov = np.linalg.inv(hess)
    assert np.allclose(sd_sig, np.sqrt(np.diag(cov))[4:], rtol=1e-4)


def test_detectability_is_the_linearised_foreground_fit():
    # a nonlinear (Levenberg-Marquardt) log-polynomial fit of sky + small signal leaves the
    # same residual as the linear projection onto the tangent space, to O(signal / sky)
    t_fg = np.exp(np.vander(np.log(FREQ / 75.0), 5, increasing=True)
                  @ [np.log(3000.0), -2.5, 0.02, 0.01, -0.01])  # in the model's span
    sig = -1e-3 * np.exp(-0.5 * ((FREQ - 72.0) / 6.0) ** 2)
    sigma = 1e-7 * t_fg
    det = detectability(FREQ, t_fg, sig, sigma, ForegroundConfig(degree=4))
    theta = GAUSS.theta_from({})
    theta[0] = 0.0  # no 21 cm model in the fit: the foreground absorbs what it can
    fitter = SpectrumFitter(FREQ, sigma, GAUSS, theta, ("nu0",), 4, 75.0)
    fit = fitter.fit_foreground(t_fg + sig)
    left = t_fg + sig - np.exp(fitter.basis @ fit.fg_coeffs)
    assert np.sqrt(np.sum((left / sigma) ** 2)) == pytest.approx(det["snr_after_foreground"],
                                                                 rel=1e-5)
    assert 1e3 * np.std(left) == pytest.approx(det["rms_after_foreground_mk"], rel=1e-5)


def test_max_full_loglike_is_a_maximum_of_the_full_likelihood():
    from eorinfer.config import config_from_dict
    from eorinfer.pipeline.observed_data import mock_data
    from eorinfer.pipeline.problem import build_problem

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "pipeline"))
    from test_sbc_pipeline import FAST

    raw = json.loads(json.dumps(FAST))
    raw["signal"]["params"] = {"A": -150.0, "nu0": 75.0, "sigma": 8.0, "b": 0.0}
    cfg = config_from_dict(raw)  # linlog foreground, marginalised, fixed sigma(nu)
    data = mock_data(cfg)
    problem = build_problem(cfg, data)
    best = np.array([data.truth[n] for n in problem.priors.free_names]) * 1.001
    full_problem = build_problem(config_from_dict({**raw, "likelihood": {
        "marginalise_foreground": False}}), data)
    value, theta = max_full_loglike(full_problem, problem, best, return_theta=True)
    full = full_problem.likelihood
    assert value == pytest.approx(float(full.log_likelihood(theta)), rel=0, abs=1e-9)
    # independent path: at the maximiser's nu0 and sigma the model is linear in (A, a); its
    # weighted least-squares solution is the profile maximum, which Nelder-Mead must reach
    names = list(full.param_names)
    fam = foreground_family("linlog", 4, cfg.foreground.ref_freq_mhz, cfg.foreground.beta)
    shape = theta[:4].copy()
    shape[0], shape[3] = -1.0, 0.0  # b is fixed at 0
    col = -1e-3 * GAUSS(data.freq_mhz, shape)
    design = np.column_stack([col, fam.basis(data.freq_mhz)])
    s = np.asarray(data.sigma_k, float)
    coef, *_ = np.linalg.lstsq(design / s[:, None], data.t_k / s, rcond=None)
    profile = theta.copy()
    profile[names.index("A")] = coef[0]
    profile[names.index("a0"):names.index("a0") + 5] = coef[1:]
    best_linear = float(full.log_likelihood(profile))
    assert value >= best_linear - 1e-4
    truth = np.array([data.truth[n] for n in names])
    assert value >= float(full.log_likelihood(truth))
