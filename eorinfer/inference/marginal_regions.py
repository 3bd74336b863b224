"""The regions foreground with free amplitudes: the amplitudes integrated out in closed form.

With ``foreground.regions_amplitude = "free"`` (:mod:`eorinfer.foreground.regions`) the model
is T(nu) = sum_r a_r X_r(nu; beta) + c + 1e-3 dT_21(nu; phi), X_r = A_r(nu) exp(-beta_r x +
k x^2): linear in the amplitudes a = (a_1..a_N) for every (phi, beta). With independent normal
priors a_r ~ N(mu_r, s_r^2) (or uniform ones, taken as flat with density 1/(max - min) and
their truncation neglected, as the linear families of :mod:`eorinfer.inference.marginal` do)
the integral over a is the linear-Gaussian evidence of :mod:`eorinfer.inference.analytic`, here
for a design matrix that changes with beta::

    ln Z(phi, beta) = -n/2 ln 2pi - sum ln sigma + ln_norm + N/2 ln 2pi - 1/2 ln det P
                      - 1/2 min_d [(r - X d)^T Sigma^-1 (r - X d) + d^T C^-1 d],

with r = y - X mu, y = T_obs - c - T_21, P = X^T Sigma^-1 X + C^-1 and ln_norm the sum of
-1/2 ln 2pi - ln s_r (normal) or -ln(max - min) (uniform). The minimum is evaluated as the sum
of its two (non-negative) terms at d* = P^-1 X^T Sigma^-1 r, not as the difference of two
large numbers, and X is scaled to unit-norm columns before P is solved (the region columns are
nearly collinear power laws). The samplers then explore (phi, beta) only. Cost O(B N^2 n_freq)
per batch of B vectors.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError
from eorinfer.inference.likelihood import LN2PI
from eorinfer.inference.model import SkyModel
from eorinfer.inference.priors import Normal, Prior, Uniform


class RegionsAmplitudeLikelihood:
    """ln of the likelihood of (phi, beta) with the regions' amplitudes a_r integrated out.

    Parameters
    ----------
    t_obs_k : ndarray, shape (n_freq,)
        Measured temperatures in K.
    sky_model : SkyModel
        Its foreground a :class:`~eorinfer.foreground.regions.RegionsBasis` with
        ``free_amplitude=True`` (parameters ``amp_1..amp_N, beta_1..beta_N``).
    sigma_k : ndarray, shape (n_freq,)
        Noise sd in K (fixed).
    amp_priors : sequence of Prior
        Normal or Uniform prior of each amplitude a_1..a_N.

    Attributes
    ----------
    param_names : tuple of str
        The 21 cm parameters, then ``beta_1..beta_N``.
    sigma_k : ndarray, shape (n_freq,)
    """

    def __init__(self, t_obs_k: FloatArray, sky_model: SkyModel, sigma_k: FloatArray,
                 amp_priors: Sequence[Prior]) -> None:
        fg: Any = sky_model.foreground
        if not getattr(fg, "free_amplitude", False):
            raise ConfigError("foreground.regions_amplitude", "fixed", "'free' for the "
                              "amplitude-marginalised likelihood")
        self.sky_model = sky_model
        self.n_regions = n = int(fg.n_regions)
        self.t_obs_k = np.asarray(t_obs_k, float)
        self.sigma_k = np.broadcast_to(np.asarray(sigma_k, float), self.t_obs_k.shape).copy()
        if not np.all(np.isfinite(self.sigma_k)) or np.any(self.sigma_k <= 0):
            raise ConfigError("noise.sigma_k", "non-positive", "a noise sd > 0 K per channel")
        self.ninv = 1.0 / self.sigma_k**2
        self.param_names = tuple(sky_model.signal_names) + tuple(fg.param_names[n:])
        if len(amp_priors) != n:
            raise ConfigError("priors.amp_1", len(amp_priors), f"{n} amplitude priors")
        self.mu = np.zeros(n)
        self.cinv = np.zeros(n)
        lnorm = 0.0
        for r, p in enumerate(amp_priors):
            if isinstance(p, Normal):
                self.mu[r], self.cinv[r] = p.mean, 1.0 / p.sd**2
                lnorm += -0.5 * LN2PI - math.log(p.sd)
            elif isinstance(p, Uniform):
                self.mu[r] = 0.5 * (p.min + p.max)
                lnorm += -math.log(p.max - p.min)
            else:
                raise ConfigError(f"priors.amp_{r + 1}.dist", type(p).__name__.lower(),
                                  "normal or uniform when the amplitudes are marginalised")
        self._const = (-0.5 * self.t_obs_k.size * LN2PI - float(np.sum(np.log(self.sigma_k)))
                       + lnorm + 0.5 * n * LN2PI)

    def _solve(self, theta: FloatArray) -> tuple[FloatArray, ...]:
        """For theta (B, n_param): d* (B, N), P (B, N, N) in scaled units, the scales, quad."""
        ns = self.sky_model.n_signal
        fg: Any = self.sky_model.foreground
        y = self.t_obs_k - fg.offset_k - self.sky_model.signal_k(theta[:, :ns])
        x = fg.columns(theta[:, ns:])  # (B, N, F)
        r = y - np.einsum("r,brf->bf", self.mu, x)
        scale = np.sqrt(np.einsum("brf,f->br", x * x, self.ninv))
        scale = np.where(scale > 0, scale, 1.0)
        xs = x / scale[..., None]
        prec = np.einsum("brf,f,bsf->brs", xs, self.ninv, xs)
        prec += np.einsum("r,br,rs->brs", self.cinv, 1.0 / scale**2, np.eye(self.n_regions))
        b = np.einsum("brf,bf->br", xs, r * self.ninv)
        d = np.linalg.solve(prec, b[..., None])[..., 0] / scale  # amplitude - prior mean
        res = r - np.einsum("br,brf->bf", d, x)
        quad = np.einsum("bf,f,bf->b", res, self.ninv, res) + (d * d) @ self.cinv
        return d, prec, scale, quad

    def _one(self, th: FloatArray) -> float:
        """:meth:`log_likelihood` of one vector (the samplers' path: no batch einsums)."""
        ns = self.sky_model.n_signal
        fg: Any = self.sky_model.foreground
        y = self.t_obs_k - fg.offset_k
        if ns:
            y = y - self.sky_model.signal_k(th[None, :ns])[0]
        x = fg.columns(th[ns:])  # (N, F)
        xw = x * self.ninv
        r = y - self.mu @ x
        scale = np.sqrt(np.einsum("rf,rf->r", x, xw))
        scale[scale <= 0] = 1.0
        prec = (xw @ x.T) / np.outer(scale, scale)
        prec.flat[::self.n_regions + 1] += self.cinv / scale**2
        d = np.linalg.solve(prec, (xw @ r) / scale) / scale
        res = r - d @ x
        quad = float(res @ (res * self.ninv)) + float((d * d) @ self.cinv)
        sign, logdet = np.linalg.slogdet(prec)
        out = self._const - 0.5 * quad - 0.5 * (logdet + 2.0 * float(np.log(scale).sum()))
        return out if sign > 0 and math.isfinite(out) else -math.inf

    def log_likelihood(self, theta: FloatArray) -> FloatArray | float:
        """ln Z(phi, beta): theta shape (n_param,) -> float or (B, n_param) -> (B,)."""
        th = np.asarray(theta, float)
        single = th.ndim == 1
        if single:
            return self._one(th)
        _, prec, scale, quad = self._solve(np.atleast_2d(th))
        sign, logdet = np.linalg.slogdet(prec)
        out = self._const - 0.5 * quad - 0.5 * (logdet + 2.0 * np.log(scale).sum(axis=1))
        out = np.where((sign > 0) & np.isfinite(out), out, -np.inf)
        return float(out[0]) if single else out

    __call__ = log_likelihood

    def conditional_foreground(self, phi: FloatArray) -> tuple[FloatArray, FloatArray]:
        """The amplitudes' conditional posterior given (phi, beta): mean (N,), cov (N, N).

        Parameters
        ----------
        phi : ndarray, shape (n_param,)
            The 21 cm parameters and the indices, in ``param_names`` order.
        """
        d, prec, scale, _ = self._solve(np.atleast_2d(np.asarray(phi, float)))
        cov = np.linalg.inv(prec[0]) / np.outer(scale[0], scale[0])
        return self.mu + d[0], cov
