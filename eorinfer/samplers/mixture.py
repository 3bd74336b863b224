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
                  max_points: int = 8000, iters: int = 200, tol: float = 1e-5,
                  weights: np.ndarray | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Fit a Gaussian mixture by EM; return its weights, locations and widened shapes.

    Start: the points sorted along their first principal axis and cut into
    ``n_components`` groups of equal size (equal weight when weighted; deterministic).
    Components that end with fewer than d + 1 points' weight (effective points when
    weighted), or a singular covariance, are dropped; points without spread in some
    coordinate give no component.

    Parameters
    ----------
    points : ndarray, shape (N, d)
        Points (e.g. a pilot's walker positions), strided down to ``max_points``.
    n_components : int
        Components K >= 1.
    widen : float
        Each shape is ``widen**2`` x the component's covariance.
    max_points : int
        Largest number of points used: every ``ceil(N / max_points)``-th point, or, when
        weighted, about ``max_points`` thinned in proportion to weight (heavy points all
        kept, light ones standing for their neighbours in weight; the weighted moments are
        kept).
    iters, tol : int, float
        EM stops after ``iters`` iterations or when the mean ln likelihood per point
        changes by less than ``tol``.
    weights : ndarray, shape (N,), optional
        Importance weights of the points (any positive scale; zero and non-finite ones drop
        the point). Each point then counts in proportion to its weight, and the total count
        is the Kish effective sample size of the points used.

    Returns
    -------
    weights : ndarray, shape (K',)
    locs : ndarray, shape (K', d)
    shapes : ndarray, shape (K', d, d)
        K' <= K components; K' = 0 when no component is usable.
    """
    x, count, n_eff = _points_used(points, weights, int(max_points))
    n, d = x.shape
    k = max(1, min(int(n_components), int(n_eff) // (2 * (d + 1))))
    if n_eff < d + 1 or np.any(np.var(x, axis=0) == 0):  # too few, or flat in a direction
        return np.zeros(0), np.zeros((0, d)), np.zeros((0, d, d))
    ridge = 1e-9 * np.eye(d) * max(1.0, float(np.max(np.var(x, axis=0))))
    resp = _em(x, count, _initial_resp(x, count, n_eff, k), ridge, n_eff, int(iters), tol)
    if resp is None:
        return np.zeros(0), np.zeros((0, d)), np.zeros((0, d, d))
    w, mu, cov, keep = _m_step(x, _in_counts(resp, count), ridge, n_eff)
    w, mu, cov = w[keep] / np.sum(w[keep]) if np.any(keep) else w[keep], mu[keep], cov[keep]
    return w, mu, float(widen) ** 2 * cov


def _points_used(points: np.ndarray, weights: np.ndarray | None,
                 max_points: int) -> tuple[np.ndarray, np.ndarray | None, float]:
    """The points the fit uses, their counts and their total (effective) count.

    Unweighted: the finite points, strided down to ``max_points``, each counting once
    (``count`` None). Weighted: :func:`_thinned`.

    Returns
    -------
    x : ndarray, shape (n, d)
    count : ndarray, shape (n,), or None
    n_eff : float
        ``n`` unweighted, else the sum of ``count``.
    """
    x = np.asarray(points, float)
    if weights is None:
        x = x[np.all(np.isfinite(x), axis=1)]
        x = x[::max(1, -(-x.shape[0] // max_points))]
        return x, None, float(x.shape[0])
    x, count = _thinned(x, np.asarray(weights, float), max_points)
    return x, count, float(np.sum(count))


def _initial_resp(x: np.ndarray, count: np.ndarray | None, n_eff: float,
                  k: int) -> np.ndarray:
    """Hard responsibilities, shape (n, k): ``k`` equal-count groups along the first axis.

    The points are sorted along their first principal axis (weighted by ``count`` when
    given) and cut into ``k`` groups of equal size (of equal total count when weighted).
    """
    if count is None:
        centred = x - x.mean(axis=0)
        axis = np.linalg.svd(centred, full_matrices=False)[2][0]
        groups = np.array_split(np.argsort(centred @ axis, kind="stable"), k)
    else:
        centred = x - (count @ x) / n_eff
        axis = np.linalg.svd(centred * np.sqrt(count)[:, None], full_matrices=False)[2][0]
        order = np.argsort(centred @ axis, kind="stable")
        cut = np.searchsorted(np.cumsum(count[order]), n_eff * np.arange(1, k) / k)
        groups = np.split(order, cut)
    resp = np.zeros((x.shape[0], k))
    for j, g in enumerate(groups):
        resp[g, j] = 1.0
    return resp


def _em(x: np.ndarray, count: np.ndarray | None, resp: np.ndarray, ridge: np.ndarray,
        n_eff: float, iters: int, tol: float) -> np.ndarray | None:
    """EM iterations from ``resp``; the final responsibilities, or None when none is usable.

    Components that become unusable (:func:`_m_step`) are dropped as the iterations go. Stops
    after ``iters`` iterations or when the mean ln likelihood per point (count-weighted)
    changes by less than ``tol``.
    """
    last = -np.inf
    for _ in range(iters):
        w, mu, cov, keep = _m_step(x, _in_counts(resp, count), ridge, n_eff)
        if not np.any(keep):
            return None
        if not np.all(keep):
            w, mu, cov = w[keep] / np.sum(w[keep]), mu[keep], cov[keep]
        lp = _gauss_logpdf(x, w, mu, np.linalg.cholesky(cov))
        total = special.logsumexp(lp, axis=1)
        resp = np.exp(lp - total[:, None])
        now = float(np.mean(total)) if count is None else float(count @ total / n_eff)
        if now - last < tol:
            break
        last = now
    return resp


def _m_step(x: np.ndarray, resp: np.ndarray, ridge: np.ndarray,
            total: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Weights, means, covariances and usability of the components from responsibilities.

    ``resp`` is in counts (weighted: each point's count times its responsibility) that sum
    to ``total``.
    """
    n, d = x.shape
    nk = resp.sum(axis=0)
    mu = (resp.T @ x) / np.where(nk > 0, nk, 1.0)[:, None]
    cov = np.empty((resp.shape[1], d, d))
    # enough weight, spread over enough distinct points (the same rule when unweighted)
    with np.errstate(invalid="ignore", divide="ignore"):
        distinct = nk**2 / np.sum(resp * resp, axis=0)
    keep = (nk > d + 1) & (distinct > d + 1)
    for j in range(resp.shape[1]):
        dx = x - mu[j]
        c = (resp[:, j, None] * dx).T @ dx / max(nk[j], 1e-300)
        cov[j] = 0.5 * (c + c.T) + ridge
        if keep[j]:
            try:
                np.linalg.cholesky(cov[j])
            except np.linalg.LinAlgError:
                keep[j] = False
    return nk / total, mu, cov, keep


def _in_counts(resp: np.ndarray, count: np.ndarray | None) -> np.ndarray:
    """Responsibilities in counts: as they are, or times each weighted point's count."""
    return resp if count is None else resp * count[:, None]


def _thinned(x: np.ndarray, weights: np.ndarray, n_max: int) -> tuple[np.ndarray, np.ndarray]:
    """At most ~``n_max`` weighted points standing for all of them, and their counts.

    Deterministic systematic thinning in proportion to weight: a point is kept with
    "probability" p_i = min(1, c w_i), c set so that sum p_i = n_max, at the points where the
    running sum of p crosses k + 1/2, and a kept point carries w_i / p_i. Heavy points are all
    kept with their own weight; light ones are thinned without biasing the weighted moments
    (keeping only the heaviest points would cut every component's tails). The counts sum to
    the Kish ESS of the kept points.
    """
    ok = np.all(np.isfinite(x), axis=1) & np.isfinite(weights) & (weights > 0)
    x, wt = x[ok], weights[ok] / np.max(weights[ok]) if np.any(ok) else weights[ok]
    if wt.size > n_max:
        # ln c with sum min(1, c w) = n_max lies in [ln n_max - ln sum w, -ln min w]
        lo, hi = np.log(n_max) - np.log(np.sum(wt)), -np.log(np.min(wt))
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if np.sum(np.minimum(1.0, np.exp(mid) * wt)) < n_max else (lo, mid)
        prob = np.minimum(1.0, np.exp(hi) * wt)
        run = np.cumsum(prob)
        keep = np.floor(run + 0.5) > np.floor(run - prob + 0.5)
        x, wt = x[keep], wt[keep] / prob[keep]
    if wt.size == 0:
        return x, wt
    wt = wt / np.max(wt)
    return x, wt * (np.sum(wt) / np.sum(wt * wt))  # sum = (sum w)^2 / sum w^2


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
