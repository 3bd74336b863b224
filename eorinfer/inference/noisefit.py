"""Unknown noise: the noise level as a parameter (``noise.model = "fit"``).

sigma_i = sigma0_k (nu_i / nu_0)^sigma_index / sqrt(w_i)  [K]

with w_i the channel weights of the data (1 without a weight column), nu_0 =
``foreground.ref_freq_mhz`` and ``sigma_index`` fitted only with ``noise.fit_index = true``
(else 0). The parameters are appended after the others: theta = (21 cm, a0..an, sigma0_k
[, sigma_index]) sampled in full, or (21 cm, sigma0_k [, sigma_index]) with the foreground
marginalised.

ln L = -1/2 sum_i w_i r_i^2 / s_i^2 - sum_i ln s_i + 1/2 sum_i ln w_i - n/2 ln(2 pi),
s_i = sigma0 x_i^index, x_i = nu_i / nu_0.

Default priors (override with ``[priors.sigma0_k]`` / ``[priors.sigma_index]`` like any
parameter): sigma0_k log-uniform on [1e-5, 10] K, sigma_index uniform on [-4, 4].

Foreground marginalisation (linear families only): for each noise level the Gaussian integral
over the coefficients is closed form as in :mod:`eorinfer.inference.marginal`. With a
constant level the foreground precision is G / s^2 + C^-1 (G = Q^T W Q); G and C^-1 are
diagonalised together once (T^T G T = 1, T^T C^-1 T = diag(lambda)), so a call costs O(n m)
with no matrix factorisation. With a power law the precision is refactorised per call. The
quadratic form is evaluated as |weighted least-squares residual|^2 plus a positive
correction, not as the difference r^T N r - b^T P^-1 b of two large numbers (which loses
~1e-4 in ln L when the prior mean of a ~1e3 K foreground is far from the data and sigma is
~1e-2 K).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import scipy.linalg

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError
from eorinfer.inference.likelihood import LN2PI
from eorinfer.inference.marginal import MarginalLikelihood
from eorinfer.inference.model import SkyModel
from eorinfer.inference.priors import LogUniform, Prior, Uniform
from eorinfer.products.observed import check_spectrum

NOISE_PARAMS = ("sigma0_k", "sigma_index")
#: Default priors of the noise parameters (see the module docstring).
DEFAULT_NOISE_PRIORS: dict[str, Prior] = {"sigma0_k": LogUniform(1e-5, 10.0),
                                          "sigma_index": Uniform(-4.0, 4.0)}
_F8 = np.dtype(np.float64)


def noise_param_names(fit_index: bool) -> tuple[str, ...]:
    """``("sigma0_k",)`` or ``("sigma0_k", "sigma_index")``."""
    return NOISE_PARAMS if fit_index else NOISE_PARAMS[:1]


def noise_sigma(freq_mhz: FloatArray, weights: FloatArray, ref_freq_mhz: float,
                sigma0_k: float, sigma_index: float = 0.0) -> FloatArray:
    """sigma_i in K for given noise parameters, shape (n_freq,)."""
    x = np.asarray(freq_mhz, float) / float(ref_freq_mhz)
    return sigma0_k * x**sigma_index / np.sqrt(np.asarray(weights, float))


def _check_weights(weights: FloatArray, n: int) -> FloatArray:
    w = np.broadcast_to(np.asarray(weights, float), (n,)).copy()
    if not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise ConfigError("data weights", "non-positive", "weights > 0 in every channel that "
                          "enters the likelihood (flagged channels are dropped before)")
    return w


class FittedNoiseLikelihood:
    """ln L of the full model with the noise level as extra parameters.

    Parameters
    ----------
    freq_mhz, t_obs_k : ndarray, shape (n_freq,)
        Frequencies (MHz) and measured temperatures (K).
    model : SkyModel
        Foreground + signal; its ``param_names`` come first.
    weights : ndarray, shape (n_freq,)
        Channel weights (> 0; they scale the inverse variance).
    ref_freq_mhz : float
        nu_0 of the power law.
    fit_index : bool
        Fit ``sigma_index`` too.
    """

    def __init__(self, freq_mhz: FloatArray, t_obs_k: FloatArray, model: SkyModel,
                 weights: FloatArray, ref_freq_mhz: float, fit_index: bool = False) -> None:
        check_spectrum(freq_mhz, t_obs_k)
        self.freq_mhz = np.asarray(freq_mhz, float)
        self.t_obs_k = np.asarray(t_obs_k, float)
        self.model = model
        n = self.t_obs_k.size
        self.weights = _check_weights(weights, n)
        self.fit_index = bool(fit_index)
        self.noise_names = noise_param_names(self.fit_index)
        self.param_names = tuple(model.param_names) + self.noise_names
        self._n_model = len(model.param_names)
        self._lnx = np.log(self.freq_mhz / float(ref_freq_mhz))
        self._sum_lnx = float(self._lnx.sum())
        self._const = -0.5 * n * LN2PI + 0.5 * float(np.sum(np.log(self.weights)))
        self._n = n

    def log_likelihood(self, theta: FloatArray) -> FloatArray | float:
        """ln L, theta (n_param,) -> float or (B, n_param) -> (B,)."""
        th = theta if type(theta) is np.ndarray and theta.dtype is _F8 else np.asarray(
            theta, dtype=float)
        k = self._n_model
        if th.ndim == 1:
            s0 = float(th[k])
            if not s0 > 0:
                return -math.inf
            r = self.t_obs_k - self.model(th[:k])
            if self.fit_index:
                idx = float(th[k + 1])
                wr = r * np.exp(-idx * self._lnx)
                chi2 = float(np.dot(wr * self.weights, wr)) / (s0 * s0)
                v = self._const - 0.5 * chi2 - self._n * math.log(s0) - idx * self._sum_lnx
            else:
                chi2 = float(np.dot(r * self.weights, r)) / (s0 * s0)
                v = self._const - 0.5 * chi2 - self._n * math.log(s0)
            return v if math.isfinite(v) else -math.inf
        s0 = th[:, k]
        idx = th[:, k + 1] if self.fit_index else np.zeros(th.shape[0])
        with np.errstate(divide="ignore", invalid="ignore"):
            r = (self.t_obs_k - self.model(th[:, :k])) * np.exp(-idx[:, None] * self._lnx)
            chi2 = np.einsum("bf,f,bf->b", r, self.weights, r) / s0**2
            out = self._const - 0.5 * chi2 - self._n * np.log(s0) - idx * self._sum_lnx
        out = np.where(s0 > 0, out, -np.inf)
        return np.where(np.isfinite(out), out, -np.inf)

    __call__ = log_likelihood


class NoiseMarginalLikelihood(MarginalLikelihood):
    """Foreground-marginalised ln Z(phi, sigma0[, index]) for a linear foreground family.

    Parameters
    ----------
    t_obs_k : ndarray, shape (n_freq,)
        Measured temperatures in K.
    sky_model : SkyModel
        Foreground (linear family) + signal.
    weights : ndarray, shape (n_freq,)
        Channel weights (> 0).
    fg_priors : sequence of Prior
        Normal or Uniform prior of each coefficient.
    ref_freq_mhz : float
        nu_0 of the noise power law.
    fit_index : bool
        Fit ``sigma_index`` too.
    """

    def __init__(self, t_obs_k: FloatArray, sky_model: SkyModel, weights: FloatArray,
                 fg_priors: Sequence[Prior], ref_freq_mhz: float,
                 fit_index: bool = False) -> None:
        if not sky_model.foreground.is_linear:
            raise ConfigError("likelihood.marginalise_foreground", True,
                              "a linear foreground family (linlog, edges_poly, edges_physical) "
                              "with noise.model = 'fit', or marginalise_foreground = false for "
                              "logpoly")
        n = np.size(t_obs_k)
        w = _check_weights(weights, n)
        super().__init__(t_obs_k, sky_model, 1.0 / np.sqrt(w), fg_priors, 0)
        self.weights = w
        self.fit_index = bool(fit_index)
        self.noise_names = noise_param_names(self.fit_index)
        self.signal_names = tuple(sky_model.signal_names)
        self.param_names = self.signal_names + self.noise_names
        self._ns = len(self.signal_names)
        self._lnx = np.log(self.freq_mhz / float(ref_freq_mhz))
        self._sum_lnx = float(self._lnx.sum())
        q = self.q
        g = q.T @ (q * w[:, None])
        lam, tmat = scipy.linalg.eigh(self.cinv_c, g)
        self._lam = np.clip(lam, 0.0, None)
        self._b_half = np.ascontiguousarray((q @ tmat) * np.sqrt(w)[:, None])  # W^1/2 Q T
        self._mt_half = np.ascontiguousarray((q @ tmat).T * np.sqrt(w)[None, :])
        self._sqrt_w = np.sqrt(w)
        self._lam_list = [float(v) for v in self._lam]
        self._m_n = float(self.m - n)
        self._ld_t = float(np.linalg.slogdet(tmat)[1])
        self._t_shift = self.t_obs_k - self._qmu
        self._c0 = (self.lnorm + 0.5 * self.m * LN2PI - 0.5 * n * LN2PI
                    + 0.5 * float(np.sum(np.log(w))) - self.logdet_r + self._ld_t)
        self._c0_general = (self.lnorm + 0.5 * self.m * LN2PI - 0.5 * n * LN2PI
                            + 0.5 * float(np.sum(np.log(w))) - self.logdet_r)
        self._n = n

    def _resid(self, phi: FloatArray) -> FloatArray:
        """r = T_obs - Q mu_c - T_21(phi), shape (B, n_freq)."""
        return self._t_shift - self.sky_model.signal_k(phi)

    def _constant_level(self, r: FloatArray, s0: FloatArray) -> FloatArray:
        s2 = s0 * s0
        rh = r * self._sqrt_w
        v = rh @ self._mt_half.T  # (B, m): T^T Q^T W r
        perp = rh - v @ self._b_half.T  # W^1/2 times the weighted least-squares residual
        sl = s2[:, None] * self._lam
        # r^T W r - sum v^2 / d = |perp|^2 + sum v^2 s2 lambda / d, without cancellation
        quad = (np.einsum("bf,bf->b", perp, perp) + np.sum(v * v * sl / (1.0 + sl), axis=1)) / s2
        # -1/2 ln det P = ld_T + m ln s0 - 1/2 sum ln d ; ln det N^-1 / 2 -> -n ln s0
        return (self._c0 - 0.5 * quad + (self.m - self._n) * np.log(s0)
                - 0.5 * np.sum(np.log1p(sl), axis=1))

    def _power_law(self, r: FloatArray, s0: FloatArray, idx: FloatArray) -> FloatArray:
        q = self.q
        ninv = self.weights[None, :] * np.exp(-2.0 * idx[:, None] * self._lnx) / (s0 * s0)[:,
                                                                                            None]
        g = np.einsum("fi,bf,fj->bij", q, ninv, q)
        prec = g + self.cinv_c
        b = (r * ninv) @ q
        c_hat = np.linalg.solve(g, b[..., None])[..., 0]
        perp = r - c_hat @ q.T
        e = np.linalg.solve(prec, b[..., None])[..., 0]
        # b^T G^-1 b - b^T P^-1 b = e^T C^-1 c_hat (no cancellation)
        quad = (np.einsum("bf,bf,bf->b", perp, ninv, perp)
                + np.einsum("bi,ij,bj->b", e, self.cinv_c, c_hat))
        chol = np.linalg.cholesky(prec)
        logdet = 2.0 * np.sum(np.log(np.diagonal(chol, axis1=1, axis2=2)), axis=1)
        half_ln_ninv = 0.5 * np.sum(np.log(ninv), axis=1) - 0.5 * float(np.sum(np.log(
            self.weights)))
        return self._c0_general - 0.5 * quad - 0.5 * logdet + half_ln_ninv

    def log_likelihood(self, theta: FloatArray) -> FloatArray | float:
        """ln Z(phi, noise), theta (n_param,) -> float or (B, n_param) -> (B,)."""
        th = theta if type(theta) is np.ndarray and theta.dtype is _F8 else np.asarray(
            theta, dtype=float)
        ns = self._ns
        if th.ndim == 1 and not self.fit_index:
            s0 = float(th[ns])
            if not s0 > 0:
                return -math.inf
            r = self._t_shift.copy()
            if ns:
                adder = self.sky_model._adder
                if adder is not None:
                    adder(r, th[:ns], -1e-3)
                else:
                    r -= self.sky_model.signal_k(th[None, :ns])[0]
            r *= self._sqrt_w
            v = np.dot(self._mt_half, r)
            r -= np.dot(self._b_half, v)  # the weighted least-squares residual (stable)
            s2 = s0 * s0
            quad = float(np.dot(r, r))
            logd = 0.0
            for vk, lk in zip(v.tolist(), self._lam_list, strict=True):
                sl = s2 * lk
                quad += vk * vk * sl / (1.0 + sl)
                logd += math.log1p(sl)
            out = self._c0 - 0.5 * quad / s2 + self._m_n * math.log(s0) - 0.5 * logd
            return out if math.isfinite(out) else -math.inf
        single = th.ndim == 1
        th2 = th[None, :] if single else th
        s0 = th2[:, ns]
        ok = s0 > 0
        s0s = np.where(ok, s0, 1.0)
        r = self._resid(th2[:, :ns])
        if self.fit_index:
            out = self._power_law(r, s0s, th2[:, ns + 1])
        else:
            out = self._constant_level(r, s0s)
        out = np.where(ok & np.isfinite(out), out, -np.inf)
        return float(out[0]) if single else out

    __call__ = log_likelihood

    def noise_sigma(self, theta: FloatArray) -> FloatArray:
        """sigma_i in K for one theta (21 cm, noise), shape (n_freq,)."""
        th = np.asarray(theta, float)
        idx = float(th[self._ns + 1]) if self.fit_index else 0.0
        return float(th[self._ns]) * np.exp(idx * self._lnx) / np.sqrt(self.weights)

    def conditional_foreground(self, phi: FloatArray) -> tuple[FloatArray, FloatArray]:
        """a*(phi, noise) and its conditional covariance, for theta = (21 cm, noise).

        Parameters
        ----------
        phi : ndarray, shape (n_param,)
            21 cm parameters followed by the noise parameters.

        Returns
        -------
        mean : ndarray, shape (m,)
        cov : ndarray, shape (m, m)
        """
        th = np.asarray(phi, float)
        ninv = 1.0 / self.noise_sigma(th) ** 2
        y = self.t_obs_k - self.sky_model.signal_k(th[None, :self._ns])[0]
        q = self.q
        prec = q.T @ (q * ninv[:, None]) + self.cinv_c
        c = np.linalg.solve(prec, q.T @ (ninv * y) + self.cinv_c @ self.mu_c)
        cov_c = np.linalg.inv(prec)
        return self.r_inv @ c, self.r_inv @ cov_c @ self.r_inv.T
