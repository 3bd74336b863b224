"""Walker coordinates of the emcee adapter: log-uniform parameters walked in ln x.

No emcee import here (:mod:`eorinfer.samplers.emcee` is the only module that imports it).
"""

from __future__ import annotations

import numpy as np

from eorinfer.samplers.base import Posterior


class WalkerCoordinates:
    """The log target density of emcee in walker coordinates y (picklable, for pools).

    y_j = ln x_j where ``mask[j]`` (log-uniform priors when ``log_space``), y_j = x_j
    elsewhere; ln p_y(y) = ln p_x(x(y)) + sum_j mask_j y_j (the Jacobian |dx/dy| = prod x_j).

    Parameters
    ----------
    posterior : Posterior
        The target in x.
    log_space : bool
        False: y = x (no parameter is transformed).
    """

    def __init__(self, posterior: Posterior, log_space: bool = True) -> None:
        self.posterior = posterior
        self.mask = (posterior.priors.log_uniform_mask if log_space
                     else np.zeros(posterior.ndim, dtype=bool))
        self._any = bool(np.any(self.mask))

    def to_x(self, y: np.ndarray) -> np.ndarray:
        """Walker coordinates -> parameters, shape (..., ndim)."""
        if not self._any:
            return np.asarray(y, float)
        x = np.array(y, dtype=float)
        x[..., self.mask] = np.exp(x[..., self.mask])
        return x

    def to_walker(self, x: np.ndarray) -> np.ndarray:
        """Parameters -> walker coordinates, shape (..., ndim)."""
        if not self._any:
            return np.asarray(x, float)
        y = np.array(x, dtype=float)
        y[..., self.mask] = np.log(y[..., self.mask])
        return y

    def log_jacobian(self, y: np.ndarray) -> np.ndarray | float:
        """ln |dx/dy| = sum of the log coordinates, shape (...)."""
        y = np.asarray(y, float)
        return np.sum(y[..., self.mask], axis=-1) if self._any else np.zeros(y.shape[:-1])

    def __call__(self, y: np.ndarray) -> np.ndarray | float:
        """ln p_y of one walker (ndim,) -> float or of a batch (B, ndim) -> (B,)."""
        lp = self.posterior.log_posterior(self.to_x(y))
        if not self._any:
            return lp
        out = lp + self.log_jacobian(y)
        return float(out) if np.ndim(out) == 0 else out
