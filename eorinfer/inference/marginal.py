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

  **Fast path** (the default for one vector and for batches). The 21 cm signal moves the
  foreground fit by ~|T_21| / T_fg ~ 1e-4, so a* is found by Newton steps with the Hessian
  H0 of a fixed linearisation point (the fit of the data themselves, computed once): each
  step costs two matrix-vector products and one exp over the channels, and the error shrinks
  by ~1e-4 per step. Iteration stops when the decrease of chi^2 / 2 left, extrapolated from
  the contraction of the last two steps, is below 1e-12 nats (at most ``_FAST_STEPS`` steps;
  two or three at radiometer noise); a vector that does not converge, or moves the model by
  more than 1 %, takes the full Gauss-Newton path above. The fast and the reference paths
  agree to ~1e-6 nats, the round-off of chi^2 itself at sigma / T ~ 1e-7. ln det H(a*) is
  ln det H0 + tr(H0^-1 (H - H0)) (first order; the neglected term is ~m (dT/T)^2 nats).
  The importance correction is **adaptive**: at construction it is measured once with 4096
  draws at the linearisation point; if its size is below ``importance_tolerance`` (default
  1e-3 nats) the per-call correction is skipped (``importance_check`` records the measured
  size and the decision), else every call applies it as before.

Noise must not depend on the model here (``noise.temperature = "data"`` or a given sigma).
Internally the basis is orthonormalised (A = Q R) so that degree-7 fits stay well conditioned.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError
from eorinfer.inference.likelihood import LN2PI
from eorinfer.inference.model import SkyModel
from eorinfer.inference.priors import Normal, Prior, Uniform
from eorinfer.products.observed import check_spectrum
from eorinfer.utils.kernels import default_kernel, optional_extension, resolve_kernel

_marginal_c = optional_extension("eorinfer.inference._marginal_c")  # setup.py

C_AVAILABLE: bool = _marginal_c is not None
"""Whether the compiled one-vector kernel ``eorinfer.inference._marginal_c`` is importable."""

_FAST_STEPS = 6  # fixed-Hessian Newton steps at most (3 suffice for |T_21| / T_fg ~ 1e-3)
_FAST_TOL = 1e-9  # nats: the decrease of chi^2 / 2 left when the iteration stops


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
    importance_tolerance : float
        Skip the per-call importance correction when its measured size at the linearisation
        point is below this many nats (0: always apply it). See ``importance_check``.
    fast : bool
        Use the fixed-Hessian Newton path (log-polynomial); False gives the reference path.
    kernel : {"auto", "c", "numpy"}
        One-vector fast path in the compiled kernel (``"auto"``: when built and
        ``EORINFER_PURE_PYTHON`` is not set) or in numpy. Batches always use numpy.

    Attributes
    ----------
    importance_check : dict
        ``{"delta_ln_z": measured correction (nats), "tolerance": ..., "applied": bool}``
        (log-polynomial only; empty for the linear family).
    """

    def __init__(self, t_obs_k: FloatArray, sky_model: SkyModel, sigma_k: FloatArray,
                 fg_priors: Sequence[Prior], importance_samples: int = 64,
                 seed: int = 7, importance_tolerance: float = 1e-3,
                 fast: bool = True, kernel: str = "auto") -> None:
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
        self.kernel = resolve_kernel(None if kernel == "auto" else kernel,
                                     default_kernel(_marginal_c), _marginal_c, "kernel",
                                     "eorinfer.inference._marginal_c")
        self.importance_check: dict[str, float | bool] = {}
        self._fast = False
        self._apply_is = self.n_is > 0
        if not self.linear and fast and np.all(self.t_obs_k > 0):
            self._setup_fast(seed, float(importance_tolerance))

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
        out[ok] = lse - math.log(self._z.shape[0]) - self.logdet_r
        return out

    # -- log-polynomial fast path: fixed-Hessian Newton steps ----------------------------
    def _setup_fast(self, seed: int, tolerance: float) -> None:
        """Linearise at the fit of the data and measure the importance correction there."""
        y0 = self.t_obs_k[None, :]
        c0 = self._gauss_newton(y0, steps=8)[0]
        t0 = np.exp(self.q @ c0)
        h0 = self.q.T @ (self.q * (t0 * t0 * self.ninv)[:, None]) + self.cinv_c
        self._c0, self._t0 = c0, t0
        self._h0_inv = np.linalg.inv(h0)
        self._h0_inv_t = np.ascontiguousarray(self._h0_inv.T)
        self._logdet_h0 = float(np.linalg.slogdet(h0)[1])
        # leverages diag(Q H0^-1 Q^T) x N: the first-order change of ln det H per unit t^2
        self._lev_n = np.einsum("fi,ij,fj->f", self.q, self._h0_inv, self.q) * self.ninv
        self._t0sq = t0 * t0
        self._cmu = self.cinv_c @ self.mu_c
        # the gradient at c0 as a linear map of y - T0 (the first Newton step needs no exp)
        self._grad0_map = np.ascontiguousarray((t0 * self.ninv)[:, None] * self.q)
        self._grad0_const = self._cmu - c0 @ self.cinv_c
        self._const_fast = (self._const_l + self.lnorm + 0.5 * self.m * LN2PI
                            - self.logdet_r)
        self._q_c = np.ascontiguousarray(self.q)
        self._cinv_c_c = np.ascontiguousarray(self.cinv_c)
        self._c_out = np.empty(self.m)
        self._fast = True
        laplace = float(self._logpoly_fast(y0[0], importance=False))
        if self.n_is == 0:
            self.importance_check = {"delta_ln_z": math.nan, "tolerance": tolerance,
                                     "applied": False}
            return
        z_saved = self._z
        self._z = np.random.default_rng([seed, 4096]).standard_normal((4096, self.m))
        precise = float(self._logpoly(y0)[0])
        self._z = z_saved
        delta = precise - laplace
        self._apply_is = not abs(delta) < tolerance
        self.importance_check = {"delta_ln_z": delta, "tolerance": tolerance,
                                 "applied": self._apply_is}

    def _gauss_newton(self, y: FloatArray, steps: int) -> FloatArray:
        """a* (in the orthonormal basis) by weighted least squares of ln y + Gauss-Newton."""
        q, qt = self.q, self._qt
        w = y * y * self.ninv
        g = (qt * w[:, None, :]) @ q + self.cinv_c
        rhs = (w * np.log(y)) @ q + self.cinv_c @ self.mu_c
        c = np.linalg.solve(g, rhs[..., None])[..., 0]
        for _ in range(steps):
            t = np.exp(c @ q.T)
            jw = t * self.ninv
            h = (qt * (jw * t)[:, None, :]) @ q + self.cinv_c
            grad = (jw * (y - t)) @ q - (c - self.mu_c) @ self.cinv_c
            c = c + np.linalg.solve(h, grad[..., None])[..., 0]
        return c

    def _logpoly_fast(self, y: FloatArray, importance: bool | None = None) -> FloatArray:
        """ln Z for y, shape (F,) or (B, F), by fixed-Hessian Newton steps (module docstring).

        The gradient at the linearisation point is one precomputed linear map of y - T0.
        Iteration stops once the predicted decrease of -ln(L pi) of the step just taken is
        below 1e-3 nats and the decrease it leaves, extrapolated from the contraction of the
        last two steps (dec^2 / prev), is below 1e-3 ``_FAST_TOL`` nats.
        """
        importance = self._apply_is if importance is None else importance
        if y.ndim == 1 and self.kernel == "c" and not importance:
            return self._fast_one_c(y)
        q = self.q
        grad = (y - self._t0) @ self._grad0_map + self._grad0_const
        step = grad @ self._h0_inv_t
        prev = (step * grad).sum(axis=-1)
        c = self._c0 + step
        t = np.exp(c @ q.T)
        done = np.zeros(y.shape[:-1], dtype=bool)
        for _ in range(_FAST_STEPS - 1):
            grad = ((y - t) * t * self.ninv) @ q - c @ self.cinv_c + self._cmu
            step = grad @ self._h0_inv_t
            dec = (step * grad).sum(axis=-1)
            c = c + step
            t = np.exp(c @ q.T)
            # The decrease contracts geometrically (rate ~ (T_21 / T_fg)^2 per step), so after
            # this step what is left is ~ dec^2 / prev: stop when that, with a factor 1e3 of
            # margin, is below the tolerance. Converged rows stay converged.
            done |= ((dec < 1e-3) & (1e3 * dec * dec < _FAST_TOL * prev)) | (dec < 1e-15)
            if done.all():
                break
            prev = dec
        done &= (np.abs(t / self._t0 - 1.0) < 1e-2).all(axis=-1)
        res = y - t
        d = c - self.mu_c
        quad = (res * res) @ self.ninv + (d @ self.cinv_c * d).sum(axis=-1)
        logdet_h = self._logdet_h0 + (t * t - self._t0sq) @ self._lev_n
        out = self._const_fast - 0.5 * quad - 0.5 * logdet_h
        if self._has_box:
            a = c @ self.r_inv.T
            inside = ((a >= self.box[:, 0]) & (a <= self.box[:, 1])).all(axis=-1)
            out = np.where(inside, out, -np.inf)
        if importance or not done.all():
            y2, out2 = np.atleast_2d(y), np.atleast_1d(out).copy()
            redo = np.ones(y2.shape[0], bool) if importance else ~np.atleast_1d(done)
            out2[redo] = self._logpoly(y2[redo])
            out = out2.reshape(np.shape(out))
        return out

    def _fast_one_c(self, y: FloatArray) -> float:
        """One vector of :meth:`_logpoly_fast` in the compiled kernel (same algebra)."""
        val, ok = _marginal_c.newton(  # type: ignore[union-attr]
            np.ascontiguousarray(y), self._q_c, self._t0, self.ninv, self._lev_n,
            self._grad0_map, self._grad0_const, self._c0, self._h0_inv_t, self._cinv_c_c,
            self._cmu, self.mu_c, self._c_out, self._const_fast, self._logdet_h0, _FAST_TOL,
            _FAST_STEPS)
        if not ok:
            return float(self._logpoly(y[None, :])[0])
        if self._has_box:
            a = self.r_inv @ self._c_out
            if not np.all((a >= self.box[:, 0]) & (a <= self.box[:, 1])):
                return -math.inf
        return val

    def log_likelihood(self, phi: FloatArray) -> FloatArray | float:
        """ln Z(phi), phi shape (n_signal,) -> float or (B, n_signal) -> (B,)."""
        ph = np.asarray(phi, float)
        single = ph.ndim == 1
        ph2 = ph[None, :] if single else ph
        y = self.t_obs_k - self.sky_model.signal_k(ph2)
        if self.linear:
            out = self._linear(y)
        elif self._fast and (y > 0).all():
            out = np.atleast_1d(self._logpoly_fast(y[0] if single else y))
        else:
            out = self._logpoly(y)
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
