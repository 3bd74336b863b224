"""Foreground coefficients integrated out analytically: a likelihood of the 21 cm parameters only.

Z(phi) = integral L(phi, a) pi(a) da over the foreground coefficients a, so the samplers
explore only the 21 cm parameters phi; the result is the marginal posterior of phi and (with
the phi prior) the same evidence as sampling everything.

- **Linear family** (``linlog``, T_fg = X a): with Gaussian priors on a, the integral is
  closed form (the linear-Gaussian evidence of :mod:`eorinfer.inference.analytic`, prior
  normalisation included, so evidences are right). Uniform priors are treated as flat with
  density 1/(max - min) and their truncation is neglected (exact when the box is much wider
  than the likelihood).
- **Log-polynomial** (``logpoly``, T_fg = exp(A a)): for each phi, a* is found by
  Gauss-Newton (start: weighted least squares of ln(T_obs - T_21), then two Gauss-Newton
  steps in T), T_fg is linearised around a* and the resulting Gaussian integral (the Laplace
  approximation) is the first estimate. It is then corrected to the exact integral by
  importance sampling from that Gaussian: ``importance_samples`` fixed standard-normal draws
  (seeded; the same draws on every call, i.e. common random numbers, so the likelihood is a
  deterministic function of phi), Z ~= mean_k L(a_k) pi(a_k) / q(a_k). At radiometer noise
  levels (sigma/T ~ 1e-6) the linearisation error is far below the importance-sampling
  scatter, and both are far below the posterior width.

Noise must not depend on the model here (``noise.temperature = "data"`` or a given sigma).
Internally the basis is orthonormalised (A = Q R) so that degree-7 fits stay well conditioned.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError
from eorinfer.inference.likelihood import LN2PI, check_spectrum
from eorinfer.inference.model import SkyModel
from eorinfer.inference.priors import Normal, Prior, Uniform


class MarginalLikelihood:
    """ln of the foreground-marginalised likelihood Z(phi) of the 21 cm parameters.

    Parameters
    ----------
    t_obs_k : ndarray, shape (n_freq,)
        Measured temperatures in K.
    sky_model : SkyModel
        Foreground + signal model (its signal parameters become ``param_names``).
    sigma_k : ndarray, shape (n_freq,)
        Noise sd in K (fixed; not model dependent).
    fg_priors : sequence of Prior
        Normal or Uniform prior of each foreground coefficient a0..an.
    importance_samples : int
        Draws of the importance-sampling correction (log-polynomial only; 0 = Laplace only).
    seed : int
        Seed of those fixed draws.
    """

    def __init__(self, t_obs_k: FloatArray, sky_model: SkyModel, sigma_k: FloatArray,
                 fg_priors: Sequence[Prior], importance_samples: int = 64,
                 seed: int = 7) -> None:
        check_spectrum(sky_model.freq_mhz, t_obs_k)
        self.freq_mhz = sky_model.freq_mhz
        self.t_obs_k = np.asarray(t_obs_k, float)
        self.sky_model = sky_model
        self.param_names = sky_model.signal_names
        fg = sky_model.foreground
        m = fg.degree + 1
        if len(fg_priors) != m:
            raise ConfigError("priors.foreground", len(fg_priors), f"{m} coefficient priors")
        self.sigma_k = np.broadcast_to(np.asarray(sigma_k, float), self.t_obs_k.shape).copy()
        self.ninv = 1.0 / self.sigma_k**2
        self.linear = fg.is_linear
        q, r = np.linalg.qr(fg.matrix)
        self.q, self.r = q, r
        self._qt = np.ascontiguousarray(q.T)
        self.r_inv = np.linalg.inv(r)
        self.logdet_r = float(np.sum(np.log(np.abs(np.diag(r)))))
        cinv_a = np.zeros((m, m))
        mu_a = np.zeros(m)
        lnorm = 0.0
        self.box = np.tile([-np.inf, np.inf], (m, 1))
        for i, p in enumerate(fg_priors):
            if isinstance(p, Normal):
                cinv_a[i, i] = 1.0 / p.sd**2
                mu_a[i] = p.mean
                lnorm += -0.5 * LN2PI - math.log(p.sd)
            elif isinstance(p, Uniform):
                lnorm += -math.log(p.max - p.min)
                mu_a[i] = 0.5 * (p.min + p.max)
                self.box[i] = (p.min, p.max)
            else:
                raise ConfigError(f"priors.a{i}.dist", type(p).__name__.lower(),
                                  "normal or uniform when the foreground is marginalised")
        self.mu_a, self.cinv_a = mu_a, cinv_a
        self._cinv_diag = np.diag(cinv_a).copy()
        self._has_box = bool(np.any(np.isfinite(self.box)))
        self.cinv_c = self.r_inv.T @ cinv_a @ self.r_inv
        self.mu_c = r @ mu_a
        self.lnorm = lnorm
        self.m = m
        self._const_l = -0.5 * self.t_obs_k.size * LN2PI - float(np.sum(np.log(self.sigma_k)))
        if self.linear:
            prec = q.T @ (q * self.ninv[:, None]) + self.cinv_c
            self._mcov = np.linalg.inv(prec)
            sign, logdet = np.linalg.slogdet(prec)
            self._const_lin = (self._const_l + lnorm + 0.5 * m * LN2PI - 0.5 * logdet
                               - self.logdet_r)
            self._qmu = q @ self.mu_c
            self._qn = q * self.ninv[:, None]
        rng = np.random.default_rng(seed)
        self.n_is = int(importance_samples)
        self._z = rng.standard_normal((self.n_is, m)) if self.n_is else np.zeros((0, m))

    # -- linear family: closed form -------------------------------------------------------
    def _linear(self, y: FloatArray) -> FloatArray:
        r = y - self._qmu
        b = r @ self._qn
        quad = np.einsum("bf,f,bf->b", r, self.ninv, r) - np.einsum("bi,ij,bj->b", b,
                                                                      self._mcov, b)
        return self._const_lin - 0.5 * quad

    # -- log-polynomial: Gauss-Newton + Laplace + importance sampling ---------------------
    def _ln_prior_c(self, c: FloatArray) -> FloatArray:
        """ln pi(a(c)) for c shape (..., m) (independent priors: diagonal precision)."""
        a = c @ self.r_inv.T
        d = a - self.mu_a
        out = self.lnorm - 0.5 * (d * d) @ self._cinv_diag
        if not self._has_box:
            return out
        inside = np.all((a >= self.box[:, 0]) & (a <= self.box[:, 1]), axis=-1)
        return np.where(inside, out, -np.inf)

    def _chi2(self, y: FloatArray, t: FloatArray) -> FloatArray:
        res = y - t
        return (res * res) @ self.ninv

    def _logpoly(self, y: FloatArray) -> FloatArray:
        q = self.q
        bsz = y.shape[0]
        out = np.full(bsz, -np.inf)
        ok = np.all(y > 0, axis=1)
        if not np.any(ok):
            return out
        y = y[ok]
        w = y * y * self.ninv  # weights of ln y: (y / sigma)^2
        qt = self._qt
        g = (qt * w[:, None, :]) @ q + self.cinv_c
        rhs = (w * np.log(y)) @ q + self.cinv_c @ self.mu_c
        c = np.linalg.solve(g, rhs[..., None])[..., 0]
        for _ in range(2):
            t = np.exp(c @ q.T)
            jw = t * self.ninv
            h = (qt * (jw * t)[:, None, :]) @ q + self.cinv_c
            grad = (jw * (y - t)) @ q - (c - self.mu_c) @ self.cinv_c
            c = c + np.linalg.solve(h, grad[..., None])[..., 0]
        t = np.exp(c @ q.T)
        h = (qt * (t * t * self.ninv)[:, None, :]) @ q + self.cinv_c
        chol = np.linalg.cholesky(h)
        logdet_h = 2.0 * np.sum(np.log(np.diagonal(chol, axis1=1, axis2=2)), axis=1)
        ln_l = self._const_l - 0.5 * self._chi2(y, t)
        laplace = ln_l + self._ln_prior_c(c) + 0.5 * self.m * LN2PI - 0.5 * logdet_h
        if self.n_is == 0:
            out[ok] = laplace - self.logdet_r
            return out
        # draws c_k = c* + L^-T z_k, so that cov = H^-1
        delta = np.linalg.solve(np.swapaxes(chol, 1, 2), self._z.T[None, :, :])  # (B, m, K)
        ck = c[:, None, :] + np.swapaxes(delta, 1, 2)  # (B, K, m)
        tk = np.exp(ck @ q.T)  # (B, K, F)
        ln_lk = self._const_l - 0.5 * self._chi2(y[:, None, :], tk)
        ln_qk = (-0.5 * np.sum(self._z**2, axis=1)[None, :] - 0.5 * self.m * LN2PI
                 + 0.5 * logdet_h[:, None])
        lw = ln_lk + self._ln_prior_c(ck) - ln_qk
        top = np.max(lw, axis=1, keepdims=True)
        top = np.where(np.isfinite(top), top, 0.0)
        with np.errstate(divide="ignore"):
            lse = np.log(np.sum(np.exp(lw - top), axis=1)) + top[:, 0]
        out[ok] = lse - math.log(self.n_is) - self.logdet_r
        return out

    def log_likelihood(self, phi: FloatArray) -> FloatArray | float:
        """ln Z(phi), phi shape (n_signal,) -> float or (B, n_signal) -> (B,)."""
        ph = np.asarray(phi, float)
        single = ph.ndim == 1
        ph2 = ph[None, :] if single else ph
        y = self.t_obs_k - self.sky_model.signal_k(ph2)
        out = self._linear(y) if self.linear else self._logpoly(y)
        out = np.where(np.isfinite(out), out, -np.inf)
        return float(out[0]) if single else out

    __call__ = log_likelihood

    def conditional_foreground(self, phi: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Best-fit coefficients a*(phi) and their conditional covariance (Gaussian approx.).

        Parameters
        ----------
        phi : ndarray, shape (n_signal,)

        Returns
        -------
        mean : ndarray, shape (m,)
        cov : ndarray, shape (m, m)
        """
        y = self.t_obs_k - self.sky_model.signal_k(np.atleast_2d(phi))[0]
        q = self.q
        if self.linear:
            prec = q.T @ (q * self.ninv[:, None]) + self.cinv_c
            c = np.linalg.solve(prec, q.T @ (self.ninv * y) + self.cinv_c @ self.mu_c)
        else:
            w = y * y * self.ninv
            prec = q.T @ (q * w[:, None]) + self.cinv_c
            c = np.linalg.solve(prec, q.T @ (w * np.log(y)) + self.cinv_c @ self.mu_c)
            for _ in range(3):
                t = np.exp(q @ c)
                prec = q.T @ (q * (t * t * self.ninv)[:, None]) + self.cinv_c
                grad = q.T @ (t * self.ninv * (y - t)) - self.cinv_c @ (c - self.mu_c)
                c = c + np.linalg.solve(prec, grad)
            t = np.exp(q @ c)
            prec = q.T @ (q * (t * t * self.ninv)[:, None]) + self.cinv_c
        cov_c = np.linalg.inv(prec)
        return self.r_inv @ c, self.r_inv @ cov_c @ self.r_inv.T
