"""Gaussian likelihood of a measured spectrum, and the zero likelihood for prior checks.

ln L(theta) = -1/2 sum_nu [(T_obs - T(nu; theta)) / sigma(nu)]^2 - sum_nu ln sigma(nu)
              - n_freq/2 ln(2 pi)

Noise, from the radiometer equation, sigma(nu) = T(nu) Delta_rel(nu) with
Delta_rel = eta_max(nu) / sqrt(dnu tau):

- ``temperature="data"``: T = T_obs, so sigma is fixed and the ``-sum ln sigma`` term is a
  constant;
- ``temperature="model"``: T = T(nu; theta), so sigma depends on theta and the
  ``-sum ln sigma(theta)`` term matters (it penalises models that are brighter than the data);
- a user-given ``sigma`` (K) overrides both.

Likelihoods are stateless: theta is passed on every call and never stored. A call accepts
one vector (n_param,) -> float or a batch (B, n_param) -> (B,).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError
from eorinfer.products.observed import check_spectrum
from eorinfer.signal import fused

LN2PI = math.log(2.0 * math.pi)
_F8 = np.dtype(np.float64)


class Likelihood(Protocol):
    """What the samplers need: parameter names and a batch-capable log-likelihood."""

    param_names: tuple[str, ...]

    def log_likelihood(self, theta: FloatArray) -> FloatArray | float:
        """ln L for theta of shape (n_param,) or (B, n_param)."""
        ...


class GaussianLikelihood:
    """Gaussian likelihood in T with radiometer (or user-given) noise.

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    t_obs_k : ndarray, shape (n_freq,)
        Measured temperatures in K.
    model : callable
        ``model(theta (B, P)) -> (B, n_freq)`` in K, with ``param_names``.
    sigma_k : ndarray, shape (n_freq,), optional
        Fixed noise in K (used when ``temperature="data"`` or when given explicitly).
    rel_noise : ndarray, shape (n_freq,), optional
        Delta_rel(nu) = eta_max / sqrt(dnu tau); needed for ``temperature="model"``.
    temperature : {"data", "model"}
        Which T enters sigma = T Delta_rel (see the module docstring).
    """

    def __init__(self, freq_mhz: FloatArray, t_obs_k: FloatArray, model: object, *,
                 sigma_k: FloatArray | None = None, rel_noise: FloatArray | None = None,
                 temperature: str = "data") -> None:
        check_spectrum(freq_mhz, t_obs_k)
        self.freq_mhz = np.asarray(freq_mhz, float)
        self.t_obs_k = np.asarray(t_obs_k, float)
        self.model = model
        self.param_names = tuple(model.param_names)  # type: ignore[attr-defined]
        if temperature not in ("data", "model"):
            raise ConfigError("noise.temperature", temperature, "'data' or 'model'")
        self.temperature = temperature
        if temperature == "model":
            if rel_noise is None:
                raise ConfigError("noise.temperature", "model",
                                  "a relative noise Delta_rel(nu) (eta_max, dnu, tau)")
            self.rel_noise = np.asarray(rel_noise, float)
            self.sigma_k = self.t_obs_k * self.rel_noise
        else:
            if sigma_k is None:
                if rel_noise is None:
                    raise ConfigError("noise.sigma_k", None, "a sigma or a relative noise")
                sigma_k = self.t_obs_k * np.asarray(rel_noise, float)
            self.sigma_k = np.broadcast_to(np.asarray(sigma_k, float), self.t_obs_k.shape).copy()
            self.rel_noise = self.sigma_k / self.t_obs_k
        if not np.all(np.isfinite(self.sigma_k)) or np.any(self.sigma_k <= 0):
            raise InputError("noise sigma must be finite and > 0 K in every channel")
        self._inv_sigma = 1.0 / self.sigma_k
        self._inv_rel = 1.0 / self.rel_noise
        self._const = -0.5 * self.t_obs_k.size * LN2PI - float(np.sum(np.log(self.sigma_k)))
        self._const_rel = -0.5 * self.t_obs_k.size * LN2PI - float(np.sum(np.log(self.rel_noise)))
        self._model_is_batch = True
        self._fixed_sigma = temperature == "data"
        # one compiled call for a sky model whose signal offers one (eorinfer.signal.fused)
        fg = getattr(model, "foreground", None)
        self._fused = fused.build(getattr(model, "signal", None), self.freq_mhz, fg,
                                  self.t_obs_k, self._inv_sigma, self._const) if (
            self._fixed_sigma and hasattr(fg, "param_names")) else None
        # bound once for the hot path: the compiled call and the theta length it serves
        self._fused_call = self._fused.call if self._fused is not None else None
        self._fused_n = self._fused.n_param if self._fused is not None else -1

    def log_likelihood(self, theta: FloatArray) -> FloatArray | float:
        """ln L, theta shape (n_param,) -> float or (B, n_param) -> (B,).

        The one-vector path is written for samplers (1e5-1e6 calls with arrays they made):
        no copies of theta, attributes bound once, scalar arithmetic in Python floats. The
        model checks the shape of theta; its values are the prior's business.
        """
        th = theta if type(theta) is np.ndarray and theta.dtype is _F8 else np.asarray(
            theta, dtype=float)
        if th.shape == (self._fused_n,):  # one compiled call (eorinfer.signal.fused)
            return self._fused_call(th)  # type: ignore[misc]
        if th.ndim == 1:  # fast path: no batch bookkeeping
            t1 = self.model(th)  # type: ignore[operator]
            if self._fixed_sigma:
                z1 = self.t_obs_k - t1
                z1 *= self._inv_sigma
                v = self._const - 0.5 * float(np.dot(z1, z1))
            else:
                if not (t1 > 0).all():
                    return -math.inf
                z1 = self.t_obs_k / t1
                z1 -= 1.0
                z1 *= self._inv_rel
                v = self._const_rel - 0.5 * float(np.dot(z1, z1)) - float(np.log(t1).sum())
            return v if math.isfinite(v) else -math.inf
        t_model = self.model(th)  # type: ignore[operator]
        if self._fixed_sigma:
            z = (self.t_obs_k - t_model) * self._inv_sigma
            out = self._const - 0.5 * np.einsum("bf,bf->b", z, z)
        else:
            with np.errstate(divide="ignore", invalid="ignore"):
                z = (self.t_obs_k / t_model - 1.0) * self._inv_rel
                out = (self._const_rel - 0.5 * np.einsum("bf,bf->b", z, z)
                       - np.sum(np.log(t_model), axis=1))
            out = np.where(np.all(t_model > 0, axis=1), out, -np.inf)
        return np.where(np.isfinite(out), out, -np.inf)

    __call__ = log_likelihood

    def noise_log_likelihood(self) -> float:
        """ln L of the data under a zero model, with the data-based sigma (for reference)."""
        z = self.t_obs_k * self._inv_sigma
        return float(self._const - 0.5 * z @ z)


class ZeroLikelihood:
    """ln L = 0 everywhere: a sampler run on it must return the prior.

    Parameters
    ----------
    param_names : sequence of str
        The parameters.
    """

    def __init__(self, param_names: tuple[str, ...] | list[str]) -> None:
        self.param_names = tuple(param_names)

    def log_likelihood(self, theta: FloatArray) -> FloatArray | float:
        """0 for every theta, shape () or (B,)."""
        th = np.asarray(theta, float)
        return 0.0 if th.ndim == 1 else np.zeros(th.shape[0])

    __call__ = log_likelihood


class LinearGaussianLikelihood:
    """ln L of y = X a + Gaussian noise (the analytic test problem of the samplers).

    Parameters
    ----------
    design : ndarray, shape (n_data, n_param)
        X.
    y : ndarray, shape (n_data,)
        Data.
    sigma : ndarray, shape (n_data,)
        Noise sd.
    param_names : sequence of str, optional
    """

    def __init__(self, design: FloatArray, y: FloatArray, sigma: FloatArray,
                 param_names: tuple[str, ...] | None = None) -> None:
        self.design = np.asarray(design, float)
        self.y = np.asarray(y, float)
        self.sigma = np.broadcast_to(np.asarray(sigma, float), self.y.shape).copy()
        self.param_names = param_names or tuple(f"a{i}" for i in range(self.design.shape[1]))
        self._const = -0.5 * self.y.size * LN2PI - float(np.sum(np.log(self.sigma)))

    def log_likelihood(self, theta: FloatArray) -> FloatArray | float:
        """ln L, theta (P,) -> float or (B, P) -> (B,)."""
        th = np.asarray(theta, float)
        single = th.ndim == 1
        z = (self.y - np.atleast_2d(th) @ self.design.T) / self.sigma
        out = self._const - 0.5 * np.einsum("bf,bf->b", z, z)
        return float(out[0]) if single else out

    __call__ = log_likelihood
