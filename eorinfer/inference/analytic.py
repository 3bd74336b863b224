"""Closed-form posterior and evidence of the linear-Gaussian problem.

For y = X a + n, n ~ N(0, diag(sigma^2)), and a prior a ~ N(mu, diag(s^2)):
posterior covariance S = (X^T N^-1 X + C^-1)^-1, mean m = S (X^T N^-1 y + C^-1 mu), and

ln Z = -1/2 [r^T N^-1 r - b^T S b] - n/2 ln 2pi - sum ln sigma - sum ln s - 1/2 ln|S^-1|,

with r = y - X mu and b = X^T N^-1 r. Used as the ground truth of the sampler tests and inside
the analytic foreground marginalisation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eorinfer._typing import FloatArray


@dataclass(frozen=True)
class LinearGaussianPosterior:
    """Exact posterior of the linear-Gaussian problem.

    Attributes
    ----------
    mean : ndarray, shape (n_param,)
    cov : ndarray, shape (n_param, n_param)
    logz : float
        Natural-log evidence.
    """

    mean: FloatArray
    cov: FloatArray
    logz: float


def linear_gaussian_posterior(design: FloatArray, y: FloatArray, sigma: FloatArray,
                              prior_mean: FloatArray, prior_sd: FloatArray
                              ) -> LinearGaussianPosterior:
    """Posterior mean, covariance and ln Z for Gaussian noise and independent normal priors.

    Parameters
    ----------
    design : ndarray, shape (n_data, n_param)
    y : ndarray, shape (n_data,)
    sigma : ndarray, shape (n_data,)
        Noise sd.
    prior_mean, prior_sd : ndarray, shape (n_param,)

    Returns
    -------
    LinearGaussianPosterior
    """
    x = np.asarray(design, float)
    y = np.asarray(y, float)
    sig = np.broadcast_to(np.asarray(sigma, float), y.shape)
    mu = np.asarray(prior_mean, float)
    sd = np.asarray(prior_sd, float)
    ninv = 1.0 / sig**2
    prec = x.T @ (x * ninv[:, None]) + np.diag(1.0 / sd**2)
    chol = np.linalg.cholesky(prec)
    r = y - x @ mu
    b = x.T @ (ninv * r)
    cov = np.linalg.inv(prec)
    mean = mu + cov @ b
    logdet_prec = 2.0 * float(np.sum(np.log(np.diag(chol))))
    logz = (-0.5 * (float(r @ (ninv * r)) - float(b @ cov @ b))
            - 0.5 * y.size * math.log(2 * math.pi) - float(np.sum(np.log(sig)))
            - float(np.sum(np.log(sd))) - 0.5 * logdet_prec)
    return LinearGaussianPosterior(mean=mean, cov=cov, logz=logz)
