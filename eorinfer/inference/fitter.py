"""Fitting a spectrum without sampling: least squares, the Fisher matrix, maximum likelihood.

The one owner of every point estimate of a foreground + 21 cm fit:

- :class:`SpectrumFitter`: the maximum-likelihood (weighted least-squares) fit of
  T(nu) = T_fg(nu; a) + 1e-3 dT_b(nu; theta) with a fixed noise sigma(nu)
  (:func:`scipy.optimize.least_squares` from the truth), the Fisher-matrix sd of the fitted
  21 cm parameters and, by the delta method, of the trough (frequency and depth of the
  model's minimum in the band). Used by the tolerance study.
- :func:`max_full_loglike`: the maximum of a built problem's full likelihood (foreground
  coefficients free), polished from a sampler's best point (Nelder-Mead). Used by the model
  comparison for BIC and AIC.
- :func:`detectability`: the linearised fit: what is left of a signal after the
  noise-weighted least-squares projection onto the tangent space of the foreground model at
  the sky spectrum (:meth:`~eorinfer.foreground.grid.ForegroundBasis.tangent`). Used by the
  pipeline's inject stage.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.config.models import ForegroundConfig
from eorinfer.errors import ConfigError, InputError
from eorinfer.foreground.grid import ForegroundBasis

if TYPE_CHECKING:
    from eorinfer.inference.build import Problem


def weighted_lstsq(jac: FloatArray, y: FloatArray, w: FloatArray) -> FloatArray:
    """argmin_c sum (w (y - jac @ c))^2 by SVD (:func:`numpy.linalg.lstsq`).

    The SVD solution degrades gracefully where the columns are nearly degenerate (a tangent
    space that cannot tell two coefficients apart): the minimum-norm solution, not a failure.

    Parameters
    ----------
    jac : ndarray, shape (n_freq, n_coef)
    y : ndarray, shape (n_freq,)
    w : ndarray, shape (n_freq,)
        Weights, 1 / sd of ``y``.

    Returns
    -------
    ndarray, shape (n_coef,)
    """
    coef, *_ = np.linalg.lstsq(jac * w[:, None], y * w, rcond=None)
    return coef


@dataclass(frozen=True)
class FitOutcome:
    """The maximum-likelihood fit of one spectrum.

    Attributes
    ----------
    signal_theta : ndarray, shape (n_signal,)
        All signal parameters (fixed ones at their true values).
    fg_coeffs : ndarray, shape (degree + 1,)
        Foreground coefficients.
    trough : ndarray, shape (2,)
        (frequency in MHz, depth in mK) of the model's minimum in the band.
    chi2 : float
        Sum of squared normalised residuals at the optimum.
    success : bool
        Optimiser status.
    """

    signal_theta: FloatArray
    fg_coeffs: FloatArray
    trough: FloatArray
    chi2: float
    success: bool


class SpectrumFitter:
    """Least-squares fit of a foreground + 21 cm model with a fixed sigma(nu).

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
    sigma_k : ndarray, shape (n_freq,)
        Noise sd per channel, K.
    model : SignalModel
        21 cm model (mK).
    theta_true : ndarray, shape (n_signal,)
        True signal parameters (start of the fit, values of the fixed ones).
    fit_names : sequence of str
        Parameters that are fitted.
    degree : int
        Foreground polynomial degree.
    ref_freq_mhz : float
        nu_0 of the polynomial.
    family : str
        Foreground family (:class:`~eorinfer.foreground.grid.ForegroundBasis`).
    fit_field : str
        Configuration key named when ``fit_names`` holds an unknown parameter.
    """

    def __init__(self, freq_mhz: FloatArray, sigma_k: FloatArray, model: Any,
                 theta_true: FloatArray, fit_names: tuple[str, ...], degree: int,
                 ref_freq_mhz: float, family: str = "logpoly",
                 fit_field: str = "fit_params") -> None:
        self.freq = np.asarray(freq_mhz, float)
        self.sigma = np.asarray(sigma_k, float)
        if self.sigma.shape != self.freq.shape or np.any(~(self.sigma > 0)):
            raise InputError("spectrum fit: sigma must be > 0 for every channel")
        self.model = model
        self.theta_true = np.asarray(theta_true, float)
        names = tuple(model.param_names)
        unknown = [n for n in fit_names if n not in names]
        if unknown:
            raise ConfigError(fit_field, list(fit_names),
                              f"names among the {model.name!r} parameters {list(names)}")
        self.fit_idx = np.array([names.index(n) for n in fit_names], dtype=int)
        self.fit_names = tuple(fit_names)
        self.foreground = ForegroundBasis(self.freq, family, degree, ref_freq_mhz)
        self.basis = self.foreground.matrix
        self.n_fg = degree + 1
        lo = np.array([model.params[i].lower for i in self.fit_idx], float)
        hi = np.array([model.params[i].upper for i in self.fit_idx], float)
        span = np.maximum(np.abs(self.theta_true[self.fit_idx]), 1.0)
        self._lower = np.concatenate([np.full(self.n_fg, -np.inf), lo + 1e-9 * span])
        self._upper = np.concatenate([np.full(self.n_fg, np.inf), hi - 1e-9 * span])
        self._step = 1e-5 * span
        lo_f, hi_f = float(self.freq.min()), float(self.freq.max())
        self.fine = np.linspace(lo_f, hi_f, max(2, int(round((hi_f - lo_f) / 0.01)) + 1))

    def theta_full(self, theta_fit: FloatArray) -> FloatArray:
        """All signal parameters with the fitted ones replaced."""
        theta = self.theta_true.copy()
        theta[self.fit_idx] = theta_fit
        return theta

    def _signal_k(self, theta_fit: FloatArray) -> FloatArray:
        return 1e-3 * np.asarray(self.model(self.freq, self.theta_full(theta_fit)), float)

    def _fg_k(self, coeffs: FloatArray) -> FloatArray:
        lin = self.basis @ coeffs
        return lin if self.foreground.is_linear else np.exp(lin)

    def _residual(self, x: FloatArray, data: FloatArray) -> FloatArray:
        return (self._fg_k(x[:self.n_fg]) + self._signal_k(x[self.n_fg:]) - data) / self.sigma

    def _fg_jacobian(self, coeffs: FloatArray) -> FloatArray:
        return self.foreground.tangent(self._fg_k(coeffs)) / self.sigma[:, None]

    def _jacobian(self, x: FloatArray, data: FloatArray) -> FloatArray:
        # one row per residual (sigma's length: the channels here, K x channels in a subclass
        # that fits several spectra, eorinfer.pipeline.tolerance_joint)
        jac = np.empty((self.sigma.size, x.size))
        jac[:, :self.n_fg] = self._fg_jacobian(x[:self.n_fg])
        th = x[self.n_fg:]
        for j in range(th.size):
            up, dn = self._pair(th, j)
            jac[:, self.n_fg + j] = ((self._signal_k(up) - self._signal_k(dn))
                                     / ((up[j] - dn[j]) * self.sigma))
        return jac

    def _pair(self, th: FloatArray, j: int) -> tuple[FloatArray, FloatArray]:
        """Central-difference points, moved inside the physical domain near a boundary."""
        lo, hi = self._lower[self.n_fg + j], self._upper[self.n_fg + j]
        up, dn = th.copy(), th.copy()
        up[j] = min(th[j] + self._step[j], hi)
        dn[j] = max(th[j] - self._step[j], lo)
        return up, dn

    def trough(self, theta_full: FloatArray) -> FloatArray:
        """(nu_min in MHz, depth in mK) of the 21 cm model in the band (parabolic refinement)."""
        y = np.asarray(self.model(self.fine, theta_full), float)
        i = int(np.argmin(y))
        if 0 < i < y.size - 1:
            y0, y1, y2 = y[i - 1], y[i], y[i + 1]
            den = y0 - 2 * y1 + y2
            if den > 0:
                h = self.fine[1] - self.fine[0]
                t = 0.5 * (y0 - y2) / den
                return np.array([self.fine[i] + t * h, y1 - 0.25 * (y0 - y2) * t])
        return np.array([self.fine[i], y[i]])

    def _fittable(self, data: FloatArray) -> bool:
        """Finite, and (log-space families) a positive foreground part under the true signal."""
        if not np.all(np.isfinite(data)):
            return False
        return self.foreground.is_linear or bool(np.all(data - self._signal_k(
            self.theta_true[self.fit_idx]) > 0))

    def _start(self, data: FloatArray) -> FloatArray:
        """Foreground coefficients of the linear(ised) fit under the true signal."""
        fg_data = data - self._signal_k(self.theta_true[self.fit_idx])
        if self.foreground.is_linear:
            return weighted_lstsq(self.basis, fg_data, 1.0 / self.sigma)
        if np.any(fg_data <= 0):
            raise InputError("spectrum fit: the foreground part of the spectrum must be > 0 K")
        # ln T to first order: its sd is sigma / T
        return weighted_lstsq(self.basis, np.log(fg_data), fg_data / self.sigma)

    def _solve(self, fun: Callable[..., FloatArray], jac: Callable[..., FloatArray],
               x0: FloatArray, data: FloatArray, bounded: bool = True) -> Any:
        from scipy.optimize import least_squares

        if not bounded:
            return least_squares(fun, x0, jac=jac, args=(data,), method="lm", x_scale="jac",
                                 ftol=1e-14, xtol=1e-14, gtol=1e-14, max_nfev=100 * x0.size)
        x0 = np.clip(x0, self._lower, self._upper)
        return least_squares(fun, x0, jac=jac, args=(data,), method="trf", x_scale="jac",
                             bounds=(self._lower, self._upper), ftol=1e-13, xtol=1e-13,
                             gtol=1e-13, max_nfev=100 * x0.size)

    def fit(self, data_k: FloatArray) -> FitOutcome:
        """Maximum-likelihood fit of one spectrum (K), started from the truth.

        Trust-region reflective least squares within the physical domain of the signal
        parameters; ``success`` is False when the optimiser did not converge or the estimate
        sits on a domain boundary. A spectrum that cannot be fitted (not finite, or for
        ``logpoly`` a foreground part that is not positive, as from a perturbed beam whose
        integral cancels) gives NaN estimates and chi2 = inf.
        """
        data = np.asarray(data_k, float)
        if not self._fittable(data):
            nan = np.full(self.theta_true.size, np.nan)
            return FitOutcome(signal_theta=nan, fg_coeffs=np.full(self.n_fg, np.nan),
                              trough=np.full(2, np.nan), chi2=float("inf"), success=False)
        x0 = np.concatenate([self._start(data), self.theta_true[self.fit_idx]])
        res = self._solve(self._residual, self._jacobian, x0, data)
        theta = self.theta_full(res.x[self.n_fg:])
        on_edge = bool(np.any(res.active_mask != 0))
        return FitOutcome(signal_theta=theta, fg_coeffs=res.x[:self.n_fg],
                          trough=self.trough(theta), chi2=float(np.sum(res.fun**2)),
                          success=bool(res.success) and not on_edge)

    def fit_foreground(self, data_k: FloatArray) -> FitOutcome:
        """Foreground-only fit with the signal held at the truth (the Fisher point)."""
        data = np.asarray(data_k, float)
        signal = self.theta_true[self.fit_idx]

        def fun(a: FloatArray, d: FloatArray) -> FloatArray:
            return self._residual(np.concatenate([a, signal]), d)

        def jac(a: FloatArray, d: FloatArray) -> FloatArray:
            return self._fg_jacobian(a)

        res = self._solve(fun, jac, self._start(data), data, bounded=False)
        return FitOutcome(signal_theta=self.theta_true.copy(), fg_coeffs=res.x[:self.n_fg],
                          trough=self.trough(self.theta_true), chi2=float(np.sum(res.fun**2)),
                          success=bool(res.success))

    def fisher(self, outcome: FitOutcome, data_k: FloatArray) -> FloatArray:
        """Fisher matrix J^T J of (foreground coefficients, fitted 21 cm parameters) at a fit.

        Returns
        -------
        ndarray, shape (n_fg + n_fit, n_fg + n_fit)
        """
        x = np.concatenate([outcome.fg_coeffs, outcome.signal_theta[self.fit_idx]])
        jac = self._jacobian(x, np.asarray(data_k, float))
        return jac.T @ jac

    def posterior_sd(self, outcome: FitOutcome, data_k: FloatArray) -> tuple[FloatArray,
                                                                            FloatArray]:
        """Fisher-matrix sd of the fitted signal parameters and of the trough (delta method).

        Returns
        -------
        sd_signal : ndarray, shape (n_fit,)
        sd_trough : ndarray, shape (2,)
        """
        fisher = self.fisher(outcome, data_k)
        scale = np.sqrt(np.diag(fisher))
        cov = np.linalg.pinv(fisher / np.outer(scale, scale), rcond=1e-13) / np.outer(scale,
                                                                                    scale)
        cov_sig = cov[self.n_fg:, self.n_fg:]
        th = outcome.signal_theta[self.fit_idx]
        grad = np.empty((2, th.size))
        for j in range(th.size):
            up, dn = self._pair(th, j)
            grad[:, j] = (self.trough(self.theta_full(up)) - self.trough(self.theta_full(dn))) \
                / (up[j] - dn[j])
        cov_tr = grad @ cov_sig @ grad.T
        return np.sqrt(np.clip(np.diag(cov_sig), 0, None)), np.sqrt(np.clip(np.diag(cov_tr), 0,
                                                                            None))


# --------------------------------------------------------------------------- maximum likelihood
def _full_start(problem: Problem, best: FloatArray) -> FloatArray:
    """The full parameter vector at ``best``; marginalised coefficients at their best fit."""
    phi_full = problem.priors.full(best)  # fixed values included (e.g. a fixed sigma0_k)
    if not problem.marginalised:
        return phi_full
    coeffs, _ = problem.likelihood.conditional_foreground(phi_full)
    ns = problem.sky_model.n_signal  # fitted noise parameters follow the coefficients
    return np.concatenate([phi_full[:ns], coeffs, phi_full[ns:]])


def max_full_loglike(full: Problem, problem: Problem, best: FloatArray,
                     return_theta: bool = False) -> float | tuple[float, FloatArray]:
    """Maximum of the full likelihood (foreground coefficients free) near the best sample.

    With the foreground marginalised, the coefficients start at their conditional best fit
    given the best 21 cm parameters; all parameters are then polished by Nelder-Mead.

    Parameters
    ----------
    full : Problem
        The same problem with the foreground coefficients free (not marginalised), on the
        same data (the pipeline builds it with ``likelihood.marginalise_foreground = false``).
    problem : Problem
        The (possibly marginalised) problem the sampler ran on.
    best : ndarray, shape (n_free,)
        The best sample (free parameters of ``problem.priors``).
    return_theta : bool
        Also return the maximising full parameter vector.

    Returns
    -------
    float, or (float, ndarray of shape (n_full,))
    """
    from scipy.optimize import minimize

    x0_all = _full_start(problem, best)
    like = full.likelihood
    free = [i for i, n in enumerate(like.param_names) if not full.priors.priors[n].is_fixed]

    def neg(x: FloatArray) -> float:
        th = x0_all.copy()
        th[free] = x
        v = like.log_likelihood(th)
        return -float(v) if np.isfinite(v) else 1e300

    x0 = x0_all[free]
    step = np.where(np.abs(x0) > 0, 1e-3 * np.abs(x0), 1e-3)
    simplex = np.vstack([x0] + [x0 + np.eye(x0.size)[j] * step[j] for j in range(x0.size)])
    res = minimize(neg, x0, method="Nelder-Mead",
                   options={"initial_simplex": simplex, "maxiter": 4000 * max(1, x0.size),
                            "xatol": 1e-10, "fatol": 1e-6})
    best_logl = float(max(-res.fun, -neg(x0)))
    if not return_theta:
        return best_logl
    th = x0_all.copy()
    if -res.fun >= -neg(x0):
        th[free] = res.x
    return best_logl, th


# --------------------------------------------------------------------------- linearised fit
def detectability(freq_mhz: FloatArray, t_fg_k: FloatArray, signal_k: FloatArray,
                  sigma_k: FloatArray, fg_cfg: ForegroundConfig) -> dict[str, float]:
    """How much of the injected signal the foreground model cannot absorb.

    The signal is projected (noise-weighted least squares) onto the tangent space of the
    foreground model at the sky spectrum (the linearised log-polynomial, or the linear
    family itself); what is left is what any fit can detect. SNR = sqrt(sum (r / sigma)^2).

    Parameters
    ----------
    freq_mhz, t_fg_k, signal_k, sigma_k : ndarray, shape (n_freq,)
        Frequencies (MHz), noiseless sky (K), injected signal (K), noise sd (K).
    fg_cfg : ForegroundConfig

    Returns
    -------
    dict
        ``snr_raw``, ``snr_after_foreground``, ``rms_after_foreground_mk``.
    """
    jac = ForegroundBasis.from_config(freq_mhz, fg_cfg).tangent(t_fg_k)
    w = 1.0 / np.asarray(sigma_k, float)
    left = signal_k - jac @ weighted_lstsq(jac, signal_k, w)
    return {"snr_raw": float(np.sqrt(np.sum((signal_k * w) ** 2))),
            "snr_after_foreground": float(np.sqrt(np.sum((left * w) ** 2))),
            "rms_after_foreground_mk": float(np.std(left) * 1e3)}
