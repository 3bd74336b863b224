"""Ranks and coverage of posterior draws: the data of simulation-based calibration.

For one simulation, :func:`ranks_of` gives the rank of each true parameter value among the
posterior draws and :func:`covered` whether each central credible interval contains it;
:func:`independent_draws` picks near-independent draws of a sampler result first.
:class:`SbcResult` holds them for one sampler over many simulations (the loop is
:func:`eorinfer.pipeline.sbc.run_sbc`, the verdict :mod:`eorinfer.pipeline.sbc_verdict`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray

LEVELS = (0.5, 0.68, 0.9, 0.95)

def independent_draws(result: Any, n: int, rng: np.random.Generator) -> tuple[FloatArray, int]:
    """Up to ``n`` nearly independent posterior draws of a sampler result.

    Weighted (nested) samples: a multinomial resample of min(n, Kish ESS) draws. MCMC draws
    (chain-major, ``n_chains`` chains): each chain thinned by ceil(max tau / thin) steps, then
    a random subset of n.

    Parameters
    ----------
    result : Result
    n : int
    rng : numpy.random.Generator

    Returns
    -------
    draws : ndarray, shape (m, n_param)
    m : int
        Number of draws, <= n.
    """
    x = np.asarray(result.samples)
    if result.is_weighted:
        m = int(min(n, max(1, np.floor(result.ess()))))
        idx = rng.choice(x.shape[0], size=m, replace=True, p=result.weights)
        return x[idx], m
    tau = np.asarray(result.meta.get("tau") or [1.0], float)
    thin_done = max(int(result.meta.get("thin", 1)), 1)
    step = max(1, int(np.ceil(np.nanmax(tau) / thin_done)))
    n_ch = max(int(result.n_chains), 1)
    per = x.shape[0] // n_ch
    kept = x[: n_ch * per].reshape(n_ch, per, -1)[:, ::step].reshape(-1, x.shape[1])
    m = int(min(n, kept.shape[0]))
    return kept[rng.choice(kept.shape[0], size=m, replace=False)], m


def min_tail_prob(ranks: np.ndarray, n_post: int) -> float:
    """Smallest two-sided pointwise binomial tail probability of the ECDF of ``ranks``.

    Parameters
    ----------
    ranks : ndarray of int, shape (n,)
        Values in 0..n_post.
    n_post : int

    Returns
    -------
    float
        min over thresholds k = 1..n_post of 2 min(P(X <= c_k), P(X >= c_k)) for the count
        c_k of ranks below k, X ~ Binomial(n, k / (n_post + 1)).
    """
    return float(min_tail_probs(np.asarray(ranks)[None, :], n_post)[0])


def min_tail_probs(ranks: np.ndarray, n_post: int) -> FloatArray:
    """:func:`min_tail_prob` of each row of ``ranks`` at once (one scipy call for all rows).

    Parameters
    ----------
    ranks : ndarray of int, shape (m, n)
        ``m`` sets of ``n`` ranks, values in 0..n_post.
    n_post : int

    Returns
    -------
    ndarray, shape (m,)
    """
    from scipy import stats

    r = np.asarray(ranks, dtype=np.int64)
    m, n = r.shape
    hist = np.zeros((m, n_post + 1), dtype=np.int64)
    np.add.at(hist, (np.repeat(np.arange(m), n), r.reshape(-1)), 1)
    counts = np.cumsum(hist, axis=1)[:, :n_post]  # counts[:, k - 1]: ranks < k, k = 1..n_post
    z = np.arange(1, n_post + 1) / (n_post + 1)
    lo = stats.binom.cdf(counts, n, z[None, :])
    hi = stats.binom.sf(counts - 1, n, z[None, :])
    return np.min(2 * np.minimum(lo, hi), axis=1)


def ranks_of(truth: FloatArray, draws: FloatArray) -> np.ndarray:
    """Rank of each true value among posterior draws (number of draws below it).

    Parameters
    ----------
    truth : ndarray, shape (n_param,)
    draws : ndarray, shape (n_post, n_param)

    Returns
    -------
    ndarray of int, shape (n_param,)
        Values in 0..n_post.
    """
    return np.sum(np.asarray(draws) < np.asarray(truth)[None, :], axis=0).astype(np.int64)


def covered(truth: FloatArray, draws: FloatArray, level: float) -> np.ndarray:
    """Whether the central ``level`` credible interval of the draws contains the truth.

    Parameters
    ----------
    truth : ndarray, shape (n_param,)
    draws : ndarray, shape (n_post, n_param)
    level : float
        In (0, 1).

    Returns
    -------
    ndarray of bool, shape (n_param,)
    """
    lo, hi = np.quantile(draws, [(1 - level) / 2, (1 + level) / 2], axis=0)
    return (truth >= lo) & (truth <= hi)


@dataclass(frozen=True)
class SbcResult:
    """Ranks and interval coverage of one sampler over ``n_draws`` simulations.

    Attributes
    ----------
    sampler : str
    param_names : tuple of str
    ranks : ndarray of int, shape (n_draws, n_param)
    n_post : int
        Posterior draws per fit (ranks run 0..n_post).
    hits : dict of float -> ndarray of bool, shape (n_draws, n_param)
        Whether each level's central interval covered the truth.
    truths : ndarray, shape (n_draws, n_param)
    wall_s : float
    meta : dict
    n_skipped : int
        Fits not counted (not converged, or fewer than n_post near-independent draws).
    """

    sampler: str
    param_names: tuple[str, ...]
    ranks: np.ndarray
    n_post: int
    hits: dict[float, np.ndarray]
    truths: FloatArray
    wall_s: float = 0.0
    meta: dict[str, Any] = field(default_factory=dict)
    n_skipped: int = 0

    @property
    def n_draws(self) -> int:
        """Number of simulations."""
        return int(self.ranks.shape[0])

    def coverage(self, level: float) -> FloatArray:
        """Empirical coverage per parameter, shape (n_param,)."""
        return self.hits[level].mean(axis=0)

    def coverage_error(self, level: float) -> float:
        """Binomial standard error of the coverage at the nominal level."""
        return float(np.sqrt(level * (1 - level) / self.n_draws))

    def ecdfmin_tail_prob(self) -> FloatArray:
        """Smallest two-sided pointwise binomial tail probability of each rank ECDF."""
        return np.array([min_tail_prob(self.ranks[:, j], self.n_post)
                         for j in range(self.ranks.shape[1])])

    def uniformity_pvalues(self, n_bins: int = 10) -> FloatArray:
        """Chi-square p-value of the rank histogram against uniform, per parameter."""
        from scipy import stats

        edges = np.linspace(0, self.n_post + 1, n_bins + 1)
        out = []
        for j in range(self.ranks.shape[1]):
            counts, _ = np.histogram(self.ranks[:, j], bins=edges)
            out.append(stats.chisquare(counts).pvalue)
        return np.array(out)

    def table(self) -> list[dict[str, Any]]:
        """One row per parameter: coverage at each level with its error, rank p-value.

        With no ranked draw (every fit unconverged) the row has ``n_draws`` 0 and no
        coverage, error or p-value (None: strict JSON); the verdict says why.
        """
        empty = self.n_draws == 0
        pv = [None] * len(self.param_names) if empty else self.uniformity_pvalues()
        rows = []
        for j, name in enumerate(self.param_names):
            row: dict[str, Any] = {"sampler": self.sampler, "parameter": name,
                                   "n_draws": self.n_draws}
            for lv in LEVELS:
                if lv in self.hits and empty:
                    row[f"coverage_{int(lv * 100)}"] = row[f"err_{int(lv * 100)}"] = None
                elif lv in self.hits:
                    row[f"coverage_{int(lv * 100)}"] = float(self.coverage(lv)[j])
                    row[f"err_{int(lv * 100)}"] = self.coverage_error(lv)
            row["rank_uniform_p"] = None if pv[j] is None else float(pv[j])
            rows.append(row)
        return rows
