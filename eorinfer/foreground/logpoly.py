"""The log-space polynomial ln T = sum_i a_i (ln(nu/nu_0))^i and its least-squares fit."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError
from eorinfer.foreground.base import Foreground, weighted_lstsq


def logpoly_design_matrix(freq_mhz: FloatArray, degree: int, ref_freq_mhz: float) -> FloatArray:
    """Columns (ln(nu/nu_0))^i for i = 0..degree.

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz (> 0).
    degree : int
        Polynomial degree n (>= 0).
    ref_freq_mhz : float
        Reference frequency nu_0 in MHz; choosing it inside the band keeps the columns
        well conditioned.

    Returns
    -------
    ndarray, shape (n_freq, degree + 1)
    """
    freq = np.asarray(freq_mhz, dtype=float)
    if degree < 0:
        raise ConfigError("foreground.degree", degree, "an integer >= 0")
    if ref_freq_mhz <= 0:
        raise ConfigError("foreground.ref_freq_mhz", ref_freq_mhz, "a value > 0 MHz")
    if np.any(freq <= 0):
        raise ConfigError("freq_mhz", float(freq.min()), "frequencies > 0 MHz")
    x = np.log(freq / ref_freq_mhz)
    return np.vander(x, degree + 1, increasing=True)


@dataclass(frozen=True)
class LogPolyFit:
    """Result of a log-polynomial fit.

    Attributes
    ----------
    coeffs : ndarray, shape (degree + 1,)
        a_0 ... a_n of ln(T/K).
    model_k : ndarray, shape (n_freq,)
        exp(sum_i a_i x^i) in K.
    residual_k : ndarray, shape (n_freq,)
        T - model in K.
    """

    coeffs: FloatArray
    model_k: FloatArray
    residual_k: FloatArray

    @property
    def rms_k(self) -> float:
        """Root-mean-square residual in K."""
        return float(np.sqrt(np.mean(self.residual_k**2)))


def fit_logpoly(freq_mhz: FloatArray, t_k: FloatArray, degree: int,
                ref_freq_mhz: float | None = None) -> LogPolyFit:
    """Least-squares fit of a degree-n polynomial to (ln(nu/nu_0), ln T).

    This is the chromaticity test of the paper: the residual T - exp(poly) shows the
    spectral structure a beam leaves that a smooth foreground model cannot absorb.

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    t_k : ndarray, shape (n_freq,)
        Temperatures in K (> 0).
    degree : int
        Polynomial degree.
    ref_freq_mhz : float, optional
        nu_0; default the geometric mean of the band.

    Returns
    -------
    LogPolyFit
    """
    freq = np.asarray(freq_mhz, dtype=float)
    t = np.asarray(t_k, dtype=float)
    if t.shape != freq.shape:
        raise InputError(f"t_k has shape {t.shape} but freq_mhz has shape {freq.shape}")
    if not np.all(np.isfinite(t)) or np.any(t <= 0):
        raise InputError("t_k must be finite and > 0 K for a log-space fit")
    if degree + 1 > freq.size:
        raise ConfigError("degree", degree, f"at most n_freq - 1 = {freq.size - 1}")
    nu0 = float(np.exp(np.mean(np.log(freq)))) if ref_freq_mhz is None else ref_freq_mhz
    a = logpoly_design_matrix(freq, degree, nu0)
    q, r = np.linalg.qr(a)
    coeffs = np.linalg.solve(r, q.T @ np.log(t))
    model = np.exp(a @ coeffs)
    return LogPolyFit(coeffs=coeffs, model_k=model, residual_k=t - model)


class LogPolyForeground(Foreground):
    """Log-space polynomial foreground ln(T/K) = sum_i a_i (ln(nu/nu_0))^i.

    Not linear in the coefficients (``is_linear`` is False): T = exp(basis @ a). With
    ``T = exp(a0)`` at nu_0 and ``a1`` the spectral index there, a0..a1 have direct
    meanings; higher terms describe curvature.

    Parameters
    ----------
    degree : int
        Polynomial degree n >= 0.
    ref_freq_mhz : float
        Reference frequency nu_0 in MHz.

    Examples
    --------
    >>> fg = LogPolyForeground(3, 75.0)
    >>> nu = np.linspace(50.0, 110.0, 61)
    >>> a = fg.fit(nu, 1000.0 * (nu / 75.0) ** -2.5)
    >>> bool(np.allclose(a, [np.log(1000.0), -2.5, 0.0, 0.0], atol=1e-9))
    True
    """

    name = "logpoly"
    is_linear = False

    def basis(self, freq_mhz: FloatArray) -> FloatArray:
        """Columns (ln(nu/nu_0))^i, shape (n_freq, degree + 1); ln T = basis @ a."""
        return self.powers(freq_mhz)

    def __call__(self, freq_mhz: FloatArray, coeffs: FloatArray) -> FloatArray:
        """T in K, shape (n_freq,) for coeffs (n_coef,) or (n_batch, n_freq) for a batch."""
        return np.exp(self.linear_part(freq_mhz, coeffs))

    def fit(self, freq_mhz: FloatArray, t_k: FloatArray,
            sigma_k: FloatArray | None = None) -> FloatArray:
        """Weighted least squares in log space.

        Minimises sum ((ln T - basis @ a) / (sigma / T))^2, the first-order propagation of
        sigma (in K) to ln T.

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Frequencies in MHz.
        t_k : ndarray, shape (n_freq,)
            Temperatures in K (> 0).
        sigma_k : ndarray, shape (n_freq,), optional
            Noise standard deviation in K (None: unweighted in ln T).

        Returns
        -------
        ndarray, shape (degree + 1,)
        """
        freq, t = self._check_fit_inputs(freq_mhz, t_k)
        if np.any(t <= 0):
            raise InputError("t_k must be > 0 K in every channel for a log-space fit")
        sig = None if sigma_k is None else np.broadcast_to(
            np.asarray(sigma_k, dtype=float), t.shape) / t
        return weighted_lstsq(self.basis(freq), np.log(t), sig)
