"""The tolerance study's fit of K LST bins: one 21 cm signal, each bin's own foreground.

With ``likelihood.lst_bins`` = K >= 2 every perturbed design's drift scan is simulated in K
LST bins (:func:`eorinfer.drift.drift_lst`, the simulator's bins) and the K spectra are fitted
jointly by maximum likelihood: the model of bin k is

    T_k(nu) = T_fg(nu; a_k) + 1e-3 dT_b(nu; theta),

with the coefficients a_k of each bin free and the 21 cm parameters theta shared, and the
noise sigma_k(nu) = T_k(nu) F_k(nu) sqrt(K) / sqrt(dnu tau) of each bin (each integrates
tau / K; F_k the exact noise factor of the bin's sky with ``likelihood.lst_noise = "exact"``,
:func:`eorinfer.pipeline.observed_data.design_lst_noise`, else the 24 h factor). The bins'
noises are independent, so the joint chi^2 is the sum of the bins' and the Fisher matrix of
theta that of the stacked residual vector (what :class:`JointSpectrumFitter` fits).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.config import AnalysisConfig
from eorinfer.errors import InputError
from eorinfer.inference.fitter import FitOutcome, SpectrumFitter, weighted_lstsq
from eorinfer.products.design import DesignProduct


class JointSpectrumFitter(SpectrumFitter):
    """Least-squares fit of K spectra sharing the 21 cm signal (each bin's own foreground).

    The stacked residual vector (bin 0's channels, then bin 1's, ...) is what
    :class:`~eorinfer.inference.fitter.SpectrumFitter` minimises, with the foreground
    coefficients of every bin (bin 0's ``degree + 1``, then bin 1's, ...) before the fitted
    21 cm parameters. Spectra are passed as (K, n_freq) arrays.

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
    sigma_k : ndarray, shape (K, n_freq)
        Noise sd of each bin and channel, K.
    model, theta_true, fit_names, degree, ref_freq_mhz, family, fit_field
        As for :class:`~eorinfer.inference.fitter.SpectrumFitter`.

    Attributes
    ----------
    n_bins : int
        K.
    n_fg : int
        K (degree + 1), every bin's coefficients.
    n_data : int
        K n_freq, the number of fitted temperatures.
    """

    def __init__(self, freq_mhz: FloatArray, sigma_k: FloatArray, model: Any,
                 theta_true: FloatArray, fit_names: tuple[str, ...], degree: int,
                 ref_freq_mhz: float, family: str = "logpoly",
                 fit_field: str = "fit_params") -> None:
        sig = np.atleast_2d(np.asarray(sigma_k, float))
        super().__init__(freq_mhz, sig[0], model, theta_true, fit_names, degree, ref_freq_mhz,
                         family, fit_field)
        if sig.ndim != 2 or sig.shape[1] != self.freq.size or np.any(~(sig > 0)):
            raise InputError("spectrum fit: sigma must be > 0 for every channel of every LST "
                             f"bin, shape (K, {self.freq.size}); got {sig.shape}")
        self.n_bins = int(sig.shape[0])
        self.n_bin_fg = self.n_fg
        self.n_fg = self.n_bins * self.n_bin_fg
        self.n_data = int(sig.size)
        self.sigma_bins = sig
        self.sigma = sig.ravel()
        extra = self.n_fg - self.n_bin_fg
        self._lower = np.concatenate([np.full(extra, -np.inf), self._lower])
        self._upper = np.concatenate([np.full(extra, np.inf), self._upper])

    def _signal_k(self, theta_fit: FloatArray) -> FloatArray:
        return np.tile(super()._signal_k(theta_fit), self.n_bins)

    def _fg_bins(self, coeffs: FloatArray) -> FloatArray:
        lin = np.reshape(coeffs, (self.n_bins, self.n_bin_fg)) @ self.basis.T
        return lin if self.foreground.is_linear else np.exp(lin)

    def _fg_k(self, coeffs: FloatArray) -> FloatArray:
        return self._fg_bins(coeffs).ravel()

    def _fg_jacobian(self, coeffs: FloatArray) -> FloatArray:
        n, m = self.freq.size, self.n_bin_fg
        jac = np.zeros((self.n_data, self.n_fg))
        for k, t_k in enumerate(self._fg_bins(coeffs)):
            jac[k * n:(k + 1) * n, k * m:(k + 1) * m] = (self.foreground.tangent(t_k)
                                                         / self.sigma_bins[k][:, None])
        return jac

    def _start(self, data: FloatArray) -> FloatArray:
        fg = np.reshape(data - self._signal_k(self.theta_true[self.fit_idx]),
                        (self.n_bins, self.freq.size))
        if self.foreground.is_linear:
            return np.concatenate([weighted_lstsq(self.basis, row, 1.0 / s)
                                   for row, s in zip(fg, self.sigma_bins, strict=True)])
        if np.any(fg <= 0):
            raise InputError("spectrum fit: the foreground part of the spectrum must be > 0 K")
        return np.concatenate([weighted_lstsq(self.basis, np.log(row), row / s)
                               for row, s in zip(fg, self.sigma_bins, strict=True)])

    def _stacked(self, data_k: FloatArray) -> FloatArray:
        data = np.asarray(data_k, float)
        if data.shape != self.sigma_bins.shape:
            raise InputError(f"spectrum fit: LST-binned data of shape {self.sigma_bins.shape} "
                             f"expected, got {data.shape}")
        return data.ravel()

    def fit(self, data_k: FloatArray) -> FitOutcome:
        """Joint maximum-likelihood fit of the K spectra ``data_k`` (K, n_freq), K."""
        return super().fit(self._stacked(data_k))

    def fit_foreground(self, data_k: FloatArray) -> FitOutcome:
        """Every bin's foreground fit with the signal at the truth (the Fisher point)."""
        return super().fit_foreground(self._stacked(data_k))

    def fisher(self, outcome: FitOutcome, data_k: FloatArray) -> FloatArray:
        """Fisher matrix of (every bin's coefficients, the fitted 21 cm parameters)."""
        return super().fisher(outcome, self._stacked(data_k))


def lst_noise_factors(cfg: AnalysisConfig, design: DesignProduct, idx: np.ndarray,
                      eta_24: FloatArray, n_bins: int) -> FloatArray:
    """The noise factor of each of K LST bins on the analysed channels, shape (K, n_freq).

    ``likelihood.lst_noise = "exact"`` with the exact radiometer (no ``noise.eta_max``): each
    bin's exact factor from the design's weights and kept antennas with the sky at the bin
    (:func:`~eorinfer.pipeline.observed_data.design_lst_noise`); otherwise the 24 h factor
    ``eta_24`` in every bin (the rule of :func:`~eorinfer.pipeline.observed_data.
    lst_relative_noise`).

    Parameters
    ----------
    cfg : AnalysisConfig
    design : DesignProduct
    idx : ndarray of int, shape (n_freq,)
        The analysed channels' indices in the design's grid.
    eta_24 : ndarray, shape (n_freq,)
        The study's 24 h noise factor on the analysed channels.
    n_bins : int
        K.

    Returns
    -------
    ndarray, shape (K, n_freq)
    """
    exact = cfg.noise.eta_max is None and cfg.noise.radiometer == "exact"
    if cfg.likelihood.lst_noise == "day" or not exact:
        return np.broadcast_to(np.asarray(eta_24, float), (n_bins, len(idx))).copy()
    from eorinfer.pipeline.observed_data import design_lst_noise

    return np.array([np.asarray(n.noise_factor, float)[idx]
                     for n in design_lst_noise(cfg, design, n_bins)])
