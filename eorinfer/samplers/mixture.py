"""Student-t mixtures fitted to points: the proposals of emcee's independence move.

:func:`fit_t_mixture` fits a Gaussian mixture to points by expectation-maximisation (EM;
Dempster, Laird & Rubin 1977) from a deterministic start, and returns it as a mixture of
multivariate Student t components with the same weights and locations and widened scales
(:class:`TMixture`). One t cannot follow a curved or peak-plus-plateau posterior: an
independence proposal that does accepts far more often (docs/inference.md gives the measured
rates). The fit is deterministic in its input (no random start), so a resumed run refits the
same proposal from its checkpointed chain.

Densities and draws are vectorised over several mixtures at once (one per emcee ensemble,
:meth:`TMixture.stack`). numpy only.

References
----------
Dempster A. P., Laird N. M., Rubin D. B., 1977, JRSS B 39, 1.
McLachlan G. J., Peel D., 2000, Finite Mixture Models, Wiley.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy import special


@dataclass(frozen=True)
class TMixture:
    """Mixtures of multivariate Student t components, several stacked (one per ensemble).

    Attributes
    ----------
    log_weights : ndarray, shape (n_mix, K)
        ln component weights (-inf for padding components).
    locs : ndarray, shape (n_mix, K, d)
    chol : ndarray, shape (n_mix, K, d, d)
        Lower Cholesky factors of the components' shape matrices.
    df : float
        Degrees of freedom (all components).
    """

    log_weights: np.ndarray
    locs: np.ndarray
    chol: np.ndarray
    df: float

    @staticmethod
    def stack(parts: list[tuple[np.ndarray, np.ndarray, np.ndarray]], d: int,
              df: float) -> TMixture:
        """Stack per-mixture (weights (K_i,), locs (K_i, d), shapes (K_i, d, d)), padded.

        A mixture with no component (K_i = 0) gets one zero-weight identity component.
        """
        k_max = max(1, *(len(w) for w, _, _ in parts))
        n = len(parts)
        lw = np.full((n, k_max), -np.inf)
        locs = np.zeros((n, k_max, d))
        chol = np.broadcast_to(np.eye(d), (n, k_max, d, d)).copy()
        for i, (w, m, s) in enumerate(parts):
            k = len(w)
            with np.errstate(divide="ignore"):
                lw[i, :k] = np.log(w)
            locs[i, :k] = m
            if k:
                chol[i, :k] = np.linalg.cholesky(s)
        return TMixture(lw, locs, chol, float(df))

    @property
    def empty(self) -> np.ndarray:
        """True for a mixture without any component, shape (n_mix,)."""
        return ~np.any(np.isfinite(self.log_weights), axis=1)

    def logpdf(self, y: np.ndarray) -> np.ndarray:
        """ln density of mixture i at y[i], y shape (n_mix, m, d) -> (n_mix, m).

        -inf for an empty mixture.
        """
        n_mix, k, d = self.locs.shape
        nu = self.df
        dy = y[:, None, :, :] - self.locs[:, :, None, :]  # (n_mix, K, m, d)
        # z = L^-1 (y - mu), row by row (forward substitution: per-point arithmetic only)
        z = np.empty_like(dy)
        for i in range(d):
            acc = dy[..., i].copy()
            for j in range(i):
                acc -= self.chol[:, :, i, j][:, :, None] * z[..., j]
            z[..., i] = acc / self.chol[:, :, i, i][:, :, None]
        maha = np.sum(z * z, axis=-1)
        log_det = np.sum(np.log(np.diagonal(self.chol, axis1=2, axis2=3)), axis=-1)
        norm = (special.gammaln(0.5 * (nu + d)) - special.gammaln(0.5 * nu)
                - 0.5 * d * np.log(nu * np.pi))
        lt = norm - log_det[:, :, None] - 0.5 * (nu + d) * np.log1p(maha / nu)
        with np.errstate(invalid="ignore"):
            return special.logsumexp(lt + self.log_weights[:, :, None], axis=1)

    def rvs(self, m: int, random: Any) -> np.ndarray:
        """m draws of every mixture, shape (n_mix, m, d).

        ``random``: a :class:`numpy.random.RandomState` (emcee's generator).
        """
        n_mix, k, d = self.locs.shape
        cum = np.cumsum(np.exp(self.log_weights), axis=1)
        cum /= np.where(cum[:, -1:] > 0, cum[:, -1:], 1.0)
        u = random.rand(n_mix, m)
        label = np.minimum(np.sum(u[:, :, None] > cum[:, None, :], axis=2), k - 1)
        g = random.randn(n_mix, m, d)
        scale = np.sqrt(self.df / random.chisquare(self.df, size=(n_mix, m)))
        idx = np.arange(n_mix)[:, None]
        step = np.einsum("nmij,nmj->nmi", self.chol[idx, label], g)
        return self.locs[idx, label] + scale[:, :, None] * step


def fit_t_mixture(points: np.ndarray, n_components: int, *, widen: float = 1.2,
                  max_points: int = 8000, iters: int = 200,
                  tol: float = 1e-5) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fit a Gaussian mixture by EM; return its weights, locations and widened shapes.

    Start: the points sorted along their first principal axis and cut into
    ``n_components`` groups of equal size (deterministic). Components that end with fewer
    than d + 1 points' weight, or a singular covariance, are dropped; points without spread
    in some coordinate give no component.

    Parameters
    ----------
    points : ndarray, shape (N, d)
        Points (e.g. a pilot's walker positions), strided down to ``max_points``.
    n_components : int
        Components K >= 1.
    widen : float
        Each shape is ``widen**2`` x the component's covariance.
    max_points : int
        Largest number of points used (every ``ceil(N / max_points)``-th point).
    iters, tol : int, float
        EM stops after ``iters`` iterations or when the mean ln likelihood per point
        changes by less than ``tol``.

    Returns
    -------
    weights : ndarray, shape (K',)
    locs : ndarray, shape (K', d)
    shapes : ndarray, shape (K', d, d)
        K' <= K components; K' = 0 when no component is usable.
    """
    x = np.asarray(points, float)
    x = x[np.all(np.isfinite(x), axis=1)]
    x = x[::max(1, -(-x.shape[0] // int(max_points)))]
    n, d = x.shape
    k = max(1, min(int(n_components), n // (2 * (d + 1))))
    if n < d + 1 or np.any(np.var(x, axis=0) == 0):  # too few, or flat in a direction
        return np.zeros(0), np.zeros((0, d)), np.zeros((0, d, d))
    ridge = 1e-9 * np.eye(d) * max(1.0, float(np.max(np.var(x, axis=0))))
    centred = x - x.mean(axis=0)
    axis = np.linalg.svd(centred, full_matrices=False)[2][0]
    groups = np.array_split(np.argsort(centred @ axis, kind="stable"), k)
    resp = np.zeros((n, k))
    for j, g in enumerate(groups):
        resp[g, j] = 1.0
    last = -np.inf
    for _ in range(int(iters)):
        w, mu, cov, keep = _m_step(x, resp, ridge)
        if not np.any(keep):
            return np.zeros(0), np.zeros((0, d)), np.zeros((0, d, d))
        if not np.all(keep):
            w, mu, cov = w[keep] / np.sum(w[keep]), mu[keep], cov[keep]
        lp = _gauss_logpdf(x, w, mu, np.linalg.cholesky(cov))
        total = special.logsumexp(lp, axis=1)
        resp = np.exp(lp - total[:, None])
        now = float(np.mean(total))
        if now - last < tol:
            break
        last = now
    w, mu, cov, keep = _m_step(x, resp, ridge)
    w, mu, cov = w[keep] / np.sum(w[keep]) if np.any(keep) else w[keep], mu[keep], cov[keep]
    return w, mu, float(widen) ** 2 * cov


def _m_step(x: np.ndarray, resp: np.ndarray,
            ridge: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Weights, means and covariances from responsibilities, and which components are usable."""
    n, d = x.shape
    nk = resp.sum(axis=0)
    mu = (resp.T @ x) / np.where(nk > 0, nk, 1.0)[:, None]
    cov = np.empty((resp.shape[1], d, d))
    keep = nk > d + 1
    for j in range(resp.shape[1]):
        dx = x - mu[j]
        c = (resp[:, j, None] * dx).T @ dx / max(nk[j], 1e-300)
        cov[j] = 0.5 * (c + c.T) + ridge
        if keep[j]:
            try:
                np.linalg.cholesky(cov[j])
            except np.linalg.LinAlgError:
                keep[j] = False
    return nk / n, mu, cov, keep


def _gauss_logpdf(x: np.ndarray, w: np.ndarray, mu: np.ndarray,
                  chol: np.ndarray) -> np.ndarray:
    """ln (w_j N(x; mu_j, L_j L_j^T)) per point and component, shape (N, K)."""
    n, d = x.shape
    out = np.empty((n, len(w)))
    for j in range(len(w)):
        z = (x - mu[j]) @ np.linalg.inv(chol[j]).T  # L^-1 (x - mu) for every point
        out[:, j] = (np.log(w[j]) - 0.5 * np.sum(z * z, axis=1)
                     - np.sum(np.log(np.diag(chol[j]))) - 0.5 * d * np.log(2 * np.pi))
    return out
