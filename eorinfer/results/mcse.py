"""Monte Carlo standard errors of posterior summaries, by a method that fits each sampler.

Four summaries per parameter are published and compared (:mod:`eorinfer.results.agreement`):
the mean, the sd and the 5 % and 95 % quantiles (:data:`STATISTICS`). Their MC errors come
from one of three recipes, each stored with the result (``meta["mcse"]``,
``meta["mcse_method"]``):

- **MCMC** (:func:`ess_mcse`): from the bulk ESS (mean, sd) and the tail ESS (quantiles),
  the standard formulas: sd / sqrt(E) for the mean, sd sqrt((kappa - 1) / (4 E)) for the sd
  (kappa = m4 / m2^2) and the binomial error sqrt(p (1 - p) / E) of a quantile mapped through
  the sample's inverse CDF.
  With two or more independent ensembles (emcee), the error is the larger of that and the
  spread of the 2K half-ensemble estimates (:func:`ensemble_batch_mcse`): K ensembles, each
  chain split into its first and second half, give 2K nearly independent replicates (each half
  is > 25 tau long), so their spread sees a slowly switching mass between modes that a tau
  estimated from the same chains misses. Measured on the exact peak + plateau toy (20
  converged runs): with the ESS formulas alone the errors are too small (sd of z up to 2).
- **Importance sampling** (:func:`importance_mcse`): the delta-method variance of the
  self-normalised estimator, sum_i w_i^2 (g(x_i) - E g)^2 with normalised weights, for
  g = x, (x - m)^2 and the indicator 1[x <= q]. It uses where the weights fall, which the
  Kish ESS 1 / sum w^2 ignores (measured on the peak + plateau toy: 0.36-0.49 times the Kish
  errors, and calibrated: sd of z = 1.05 over 20 runs with Pareto k < 0.7).
- **Nested sampling** (:func:`replicate_mcse`): the sd over simulated replicate runs. A
  nested run's weights are themselves random (the prior volumes are estimated, and the live
  points' threads are one realisation of many), which the Kish ESS of the weights does not
  see. dynesty's ``resample_run`` (bootstrap over threads) followed by ``jitter_run`` (new
  volumes) gives the replicates (Higson et al. 2018). Measured on the exact peak + plateau toy
  (30 runs, rwalk, 400 live points): the Kish errors are 1.6-2.2 times too small (sd of z 1.95
  for the mean, 2.68 for the sd, 6.7 for the 5 % quantile); the replicate errors give sd of z
  1.17, 1.16, 1.65 and 1.09 (docs/inference.md, "Monte Carlo errors").

:func:`equivalent_ess` turns any of these into the (bulk, tail) ESS that the MCMC formulas
would need to give the same errors, so that every run's ESS means the same thing: the number
of independent draws that would be as precise.

References
----------
Higson E., Handley W., Hobson M., Lasenby A., 2018, Bayesian Analysis 13, 873 (the errors of
nested sampling by resampling threads). Vehtari A. et al., 2021, Bayesian Analysis 16, 667.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

STATISTICS = ("mean", "sd", "q05", "q95")
QUANTILES = {"q05": 0.05, "q95": 0.95}


def weighted_quantile(x: np.ndarray, w: np.ndarray, p: np.ndarray | float) -> np.ndarray:
    """Quantile(s) ``p`` of samples ``x`` (n,) with weights ``w`` (n,) (mid-point ECDF)."""
    order = np.argsort(x, kind="stable")
    xs, ws = np.asarray(x, float)[order], np.asarray(w, float)[order]
    cdf = (np.cumsum(ws) - 0.5 * ws) / np.sum(ws)
    return np.interp(p, cdf, xs)


def quantile_mcse(x: np.ndarray, w: np.ndarray, p: float, ess: float) -> tuple[float, float]:
    """(quantile, its MC standard error) at probability ``p`` for effective size ``ess``."""
    return _quantile_with_cdf_error(x, w, p, np.sqrt(p * (1 - p) / max(ess, 1.0)))


def _quantile_with_cdf_error(x: np.ndarray, w: np.ndarray, p: float,
                             se_cdf: float) -> tuple[float, float]:
    """(quantile at ``p``, the error ``se_cdf`` of the CDF mapped through the inverse CDF)."""
    lo, q, hi = weighted_quantile(x, w, np.clip([p - se_cdf, p, p + se_cdf], 0.0, 1.0))
    return float(q), float(0.5 * (hi - lo))


def _normalised(w: np.ndarray) -> np.ndarray:
    w = np.asarray(w, float)
    return w / np.sum(w)


def point_statistics(x: np.ndarray, w: np.ndarray) -> dict[str, float]:
    """Mean, sd, 5 % and 95 % quantiles of one parameter's weighted samples."""
    w = _normalised(w)
    m = float(np.sum(w * x))
    out = {"mean": m, "sd": float(np.sqrt(np.sum(w * (x - m) ** 2)))}
    for key, p in QUANTILES.items():
        out[key] = float(weighted_quantile(x, w, p))
    return out


def kurtosis(x: np.ndarray, w: np.ndarray) -> float:
    """m4 / m2^2 of weighted samples (3 for a Gaussian; 3 where the variance is 0)."""
    w = _normalised(w)
    m = np.sum(w * x)
    m2 = np.sum(w * (x - m) ** 2)
    return float(np.sum(w * (x - m) ** 4) / m2**2) if m2 > 0 else 3.0


def ess_mcse(x: np.ndarray, w: np.ndarray, ess_bulk: float, ess_tail: float
             ) -> dict[str, float]:
    """MC errors of :data:`STATISTICS` from a bulk and a tail effective sample size.

    Parameters
    ----------
    x, w : ndarray, shape (n,)
        One parameter's samples and weights.
    ess_bulk, ess_tail : float
        Effective sample sizes for the moments and for the quantiles.

    Returns
    -------
    dict
        ``statistic -> MC standard error`` (in the parameter's units).
    """
    eb, et = max(float(ess_bulk), 1.0), max(float(ess_tail), 1.0)
    st = point_statistics(x, w)
    out = {"mean": st["sd"] / np.sqrt(eb),
           "sd": st["sd"] * np.sqrt(max(kurtosis(x, w) - 1.0, 0.5) / (4.0 * eb))}
    for key, p in QUANTILES.items():
        out[key] = quantile_mcse(x, w, p, et)[1]
    return {k: float(v) for k, v in out.items()}


def importance_mcse(x: np.ndarray, w: np.ndarray) -> dict[str, float]:
    """Delta-method MC errors of the self-normalised importance-sampling estimates.

    Parameters
    ----------
    x, w : ndarray, shape (n,)
        One parameter's draws and their importance weights (any normalisation).

    Returns
    -------
    dict
        ``statistic -> MC standard error``; valid when the weights' variance is finite
        (Pareto k < 0.7).
    """
    w = _normalised(w)
    w2 = w**2
    st = point_statistics(x, w)
    d2 = (x - st["mean"]) ** 2
    var = st["sd"] ** 2
    out = {"mean": np.sqrt(np.sum(w2 * d2)),
           "sd": np.sqrt(np.sum(w2 * (d2 - var) ** 2)) / (2.0 * st["sd"]) if var > 0 else 0.0}
    for key, p in QUANTILES.items():
        se_cdf = float(np.sqrt(np.sum(w2 * ((x <= st[key]).astype(float) - p) ** 2)))
        out[key] = _quantile_with_cdf_error(x, w, p, se_cdf)[1]
    return {k: float(v) for k, v in out.items()}


def replicate_mcse(replicates: Sequence[dict[str, float]]) -> dict[str, float]:
    """MC errors as the sd (ddof 1) of each statistic over replicate estimates.

    Parameters
    ----------
    replicates : sequence of dict
        :func:`point_statistics` of each replicate (at least 2).

    Returns
    -------
    dict
    """
    if len(replicates) < 2:
        raise ValueError("replicate_mcse needs at least two replicates")
    return {k: float(np.std([r[k] for r in replicates], ddof=1)) for k in STATISTICS}


def spread_mcse(runs: Sequence[tuple[np.ndarray, np.ndarray]],
                names: Sequence[str]) -> dict[str, dict[str, float]]:
    """MC errors of K merged independent runs from their spread: sd over runs / sqrt(K).

    Merged, the runs hold about K times one run's information, so the merged estimate's
    variance is about 1 / K of one run's; the spread sees every source of error (correlated
    draws, an adapted proposal) with K - 1 degrees of freedom.

    Parameters
    ----------
    runs : sequence of (samples (n_k, P), weights (n_k,))
        Each run's draws and weights (any positive scale), at least two runs.
    names : sequence of str
        The P parameter names.

    Returns
    -------
    dict
        ``name -> {statistic: error}`` for :data:`STATISTICS`.
    """
    reps: dict[str, list[dict[str, float]]] = {n: [] for n in names}
    for x, w in runs:
        for j, name in enumerate(names):
            reps[name].append(point_statistics(np.asarray(x, float)[:, j], w))
    k = np.sqrt(len(runs))
    return {name: {s: v / k for s, v in replicate_mcse(r).items()} for name, r in reps.items()}


def equivalent_ess(x: np.ndarray, w: np.ndarray, mcse: dict[str, float]) -> tuple[float, float]:
    """(bulk, tail) ESS for which :func:`ess_mcse` reproduces the errors ``mcse``.

    Bulk: the smaller of the mean's and the sd's; tail: the smaller of the two quantiles'.
    A quantile error scales as 1 / sqrt(E), so E_q = E_0 (e_q(E_0) / e_q)^2 from the error
    e_q(E_0) of the formula at a reference size E_0 (the Kish ESS).

    Returns
    -------
    tuple of float
    """
    kish = 1.0 / float(np.sum(_normalised(w) ** 2))
    ref = ess_mcse(x, w, kish, kish)
    big = float(np.sum(np.asarray(w) > 0))

    def size(key: str) -> float:
        e = mcse[key]
        return big if e <= 0 else float(min(kish * (ref[key] / e) ** 2, big))

    return min(size("mean"), size("sd")), min(size("q05"), size("q95"))


def ensemble_batch_mcse(x: np.ndarray, n_ens: int, n_walk: int) -> dict[str, float] | None:
    """MC errors from the spread of 2K half-ensemble estimates (None if not enough draws).

    Parameters
    ----------
    x : ndarray, shape (n_ens * n_walk * n_draw,)
        One parameter's equal-weight draws, walker-major and ensemble by ensemble (the
        layout of an emcee :class:`~eorinfer.products.result.Result`).
    n_ens, n_walk : int
        Independent ensembles and walkers per ensemble.

    Returns
    -------
    dict or None
        ``statistic -> sd(half-ensemble estimates) / sqrt(2K)``; None with fewer than two
        ensembles or two draws per walker.
    """
    x = np.asarray(x, float)
    if n_ens < 2 or n_walk < 1 or x.size % (n_ens * n_walk):
        return None
    n_draw = x.size // (n_ens * n_walk)
    if n_draw < 2:
        return None
    chains = x.reshape(n_ens, n_walk, n_draw)
    half = n_draw // 2
    batches = [c[:, sl].ravel() for c in chains for sl in (slice(0, half), slice(half, None))]
    reps = [point_statistics(b, np.ones(b.size)) for b in batches]
    return {k: v / np.sqrt(len(batches)) for k, v in replicate_mcse(reps).items()}


def mcmc_mcse(x: np.ndarray, ess_bulk: float, ess_tail: float, n_ens: int = 1,
              n_walk: int = 1) -> dict[str, float]:
    """MCMC errors: the ESS formulas, or the half-ensemble spread where that is larger.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Equal-weight draws in the layout of :func:`ensemble_batch_mcse`.
    ess_bulk, ess_tail : float
    n_ens, n_walk : int

    Returns
    -------
    dict
        ``statistic -> MC standard error``.
    """
    x = np.asarray(x, float)
    out = ess_mcse(x, np.ones(x.size), ess_bulk, ess_tail)
    batch = ensemble_batch_mcse(x, n_ens, n_walk)
    if batch is not None:
        out = {k: max(out[k], batch[k]) for k in STATISTICS}
    return out
