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
  volumes) gives the replicates (Higson et al. 2018); :func:`nested_replicate_weights` does
  the same for all replicates at once in arrays (1-2 % of a run's sampling time where
  dynesty's loop took 12-30 %), with :func:`batch_statistics` for their summaries.
  Measured on the exact peak + plateau toy (30 runs, rwalk, 400 live points): the Kish
  errors are 1.6-2.2 times too small (sd of z 1.95 for the mean, 2.68 for the sd, 6.7 for
  the 5 % quantile); the replicate errors give sd of z 1.17, 1.16, 1.65 and 1.09
  (docs/inference.md, "Monte Carlo errors"; on a 2-d Gaussian they are 1.2-1.6 times too
  large, the bootstrap over threads alone calibrated: "Replicate cost").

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


def tail_ess(x: np.ndarray, w: np.ndarray) -> tuple[float, float]:
    """Kish ESS of the draws at or below the 5 % quantile and at or above the 95 % quantile.

    The delta-method error of a quantile (:func:`importance_mcse`) rests on the draws of its
    tail: (sum w)^2 / sum w^2 over that tail's draws says how many equal-weight draws they
    are worth. A few heavy weights there leave the tail's position, and its quoted error,
    to chance, whatever the Pareto k of all the weights says.

    Parameters
    ----------
    x, w : ndarray, shape (n,)
        One parameter's draws and weights (any normalisation).

    Returns
    -------
    tuple of float
        (ESS of the lower tail, ESS of the upper tail); 0 for an empty tail.
    """
    x = np.asarray(x, float)
    w = _normalised(w)
    lo, hi = weighted_quantile(x, w, np.array([QUANTILES["q05"], QUANTILES["q95"]]))

    def kish(sel: np.ndarray) -> float:
        ws = w[sel]
        s2 = float(np.sum(ws**2))
        return float(np.sum(ws) ** 2 / s2) if s2 > 0 else 0.0

    return kish(x <= lo), kish(x >= hi)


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


def batch_statistics(x: np.ndarray, weights: np.ndarray) -> dict[str, np.ndarray]:
    """:func:`point_statistics` of one parameter under many weightings at once.

    Parameters
    ----------
    x : ndarray, shape (n,)
        One parameter's samples (parameter units).
    weights : ndarray, shape (R, n)
        R weightings of the same samples (any positive scale per row; zeros allowed: a
        zero-weight sample is left out, as if it were not in the row's run).

    Returns
    -------
    dict
        ``statistic -> ndarray (R,)`` for :data:`STATISTICS`. The quantiles use the
        mid-point ECDF of :func:`weighted_quantile` over each row's positive-weight samples.
    """
    x = np.asarray(x, float)
    w = np.asarray(weights, float)
    w = w / np.sum(w, axis=1, keepdims=True)
    centre = float(np.median(x))
    d = x - centre
    m1 = w @ d
    var = np.maximum(w @ d**2 - m1**2, 0.0)
    out = {"mean": m1 + centre, "sd": np.sqrt(var)}
    order = np.argsort(x, kind="stable")
    xs, ws = x[order], w[:, order]
    pos = ws > 0
    cdf = np.cumsum(ws, axis=1) - 0.5 * ws
    rows = np.arange(ws.shape[0])
    first = np.argmax(pos, axis=1)
    last = xs.size - 1 - np.argmax(pos[:, ::-1], axis=1)
    for key, p in QUANTILES.items():
        below = pos & (cdf <= p)
        above = pos & (cdf > p)
        lo = xs.size - 1 - np.argmax(below[:, ::-1], axis=1)
        hi = np.argmax(above, axis=1)
        c_lo, c_hi = cdf[rows, lo], cdf[rows, hi]
        frac = np.where(c_hi > c_lo, (p - c_lo) / np.where(c_hi > c_lo, c_hi - c_lo, 1.0), 0.0)
        q = xs[lo] + frac * (xs[hi] - xs[lo])
        q = np.where(below.any(axis=1), q, xs[first])
        out[key] = np.where(above.any(axis=1), q, xs[last])
    return out


def nested_replicate_weights(logl: np.ndarray, strand: np.ndarray, strand_lower: np.ndarray,
                             base: np.ndarray, n_rep: int, rng: np.random.Generator,
                             logvol_init: float = 0.0, jitter: bool = True) -> np.ndarray:
    """Posterior weights of ``n_rep`` simulated replicates of a nested run, all at once.

    The procedure of dynesty's ``jitter_run(resample_run(res))`` (Higson et al. 2018), in
    arrays instead of a loop over strands: (1) the run's strands (the threads of single live
    points) are resampled with replacement, the strands started from the prior (``base``) and
    those started inside a contour separately, each to its own number; (2) the replicate is
    the chosen strands' points, a strand chosen c times contributing c copies of each of its
    points; (3) the live-point count at each copy is the number of chosen strands (with their
    multiplicity) alive at its ln L, a strand ending with c copies counting down c, ..., 1
    across them; (4) the shrinkage of the prior volume at each copy is drawn as
    Beta(n, d), n the count there and d the fall of the count since the previous copy
    (1 if it did not fall): the law of dynesty's jitter (independent Beta(n, 1) maxima where
    the count holds or grows, ratios of uniform order statistics where it falls); (5) the
    copies get trapezoid weights L dX and each point the sum over its copies.

    Parameters
    ----------
    logl : ndarray, shape (n,)
        ln L of the run's points, ascending (a dynesty run's order).
    strand : ndarray of int, shape (n,)
        The strand (0 .. S - 1) each point belongs to.
    strand_lower : ndarray, shape (S,)
        The ln L contour each strand was started in (-inf: drawn from the prior).
    base : ndarray of bool, shape (S,)
        Strands resampled in the baseline group (those started from the prior).
    n_rep : int
        Replicates R.
    rng : numpy.random.Generator
    logvol_init : float
        ln of the prior volume the run starts from (dynesty's ``logvol_init``).
    jitter : bool
        Draw the shrinkages (step 4); False: their expected values ln(n / (n + 1)), as
        dynesty's ``resample_run`` alone (the bootstrap over strands of Higson et al. 2018).

    Returns
    -------
    ndarray, shape (R, n)
        Each replicate's weight of each point (each row sums to 1; a point of a strand not
        chosen has weight 0).

    Notes
    -----
    Ties in ln L between strands' end points are not split the way dynesty splits them
    (measure zero for a continuous likelihood). Cost: O(R n) array operations.
    """
    logl = np.asarray(logl, float)
    strand = np.asarray(strand, np.int64)
    if np.any(np.diff(logl) < 0):
        raise ValueError("nested_replicate_weights needs the points sorted by ln L")
    n, n_s = logl.size, int(np.max(strand)) + 1
    last = np.zeros(n_s, np.int64)
    np.maximum.at(last, strand, np.arange(n))  # each strand's last point (its highest ln L)
    end = np.zeros(n, bool)
    end[last] = True
    start = np.searchsorted(logl, np.asarray(strand_lower, float), side="right")
    counts = _strand_counts(np.asarray(base, bool), int(n_rep), rng)
    alive = _alive_counts(counts, start, last, n)
    m = counts[:, strand]  # (R, n) copies of each point
    return _jittered_weights(logl, m, alive, end, rng if jitter else None, float(logvol_init))


def _strand_counts(base: np.ndarray, n_rep: int, rng: np.random.Generator) -> np.ndarray:
    """(R, S) times each strand is chosen: each group resampled to its own size."""
    if not np.any(base):
        raise ValueError("a nested run needs strands started from the prior")
    counts = np.zeros((n_rep, base.size), np.int64)
    rows = (np.arange(n_rep) * base.size)[:, None]
    for group in (base, ~base):
        ids = np.flatnonzero(group)
        if ids.size:
            pick = ids[rng.integers(0, ids.size, size=(n_rep, ids.size))]
            counts += np.bincount((rows + pick).ravel(),
                                  minlength=n_rep * base.size).reshape(n_rep, base.size)
    return counts


def _alive_counts(counts: np.ndarray, start: np.ndarray, last: np.ndarray,
                  n: int) -> np.ndarray:
    """(R, n) chosen strands alive strictly inside (start, end) at each point's ln L."""
    n_rep = counts.shape[0]
    row = (np.arange(n_rep) * (n + 1))[:, None]
    steps = np.bincount((row + start[None, :]).ravel(), weights=counts.ravel(),
                        minlength=n_rep * (n + 1))
    steps -= np.bincount((row + last[None, :]).ravel(), weights=counts.ravel(),
                         minlength=n_rep * (n + 1))
    return np.cumsum(steps.reshape(n_rep, n + 1), axis=1)[:, :n]


def replicate_copies(m: np.ndarray, alive: np.ndarray, end: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The copies of every replicate in run order: their cell, live count and first flag.

    Parameters
    ----------
    m : ndarray of int, shape (R, n)
        Copies of each point in each replicate.
    alive : ndarray, shape (R, n)
        Chosen strands alive strictly inside their (start, end) at each point.
    end : ndarray of bool, shape (n,)
        Points that end their strand.

    Returns
    -------
    cell : ndarray of int, shape (C,)
        ``r * n + i`` of each copy (replicate r, point i), replicates one after another.
    live : ndarray of int, shape (C,)
        Live points at each copy (dynesty's ``samples_n`` of the replicate).
    first : ndarray of bool, shape (C,)
        The first copy of each replicate.
    """
    n = m.shape[1]
    flat = m.ravel()
    total = int(flat.sum())
    cell = np.repeat(np.arange(flat.size), flat)
    j = np.arange(total) - np.repeat(np.cumsum(flat) - flat, flat)  # copy index in its cell
    live = (np.repeat(alive.ravel(), flat)
            + np.where(end[cell % n], np.repeat(flat, flat) - j, 0)).astype(np.int64)
    rep = cell // n
    first = np.r_[True, rep[1:] != rep[:-1]] if total else np.zeros(0, bool)
    return cell, live, first


def _jittered_weights(logl: np.ndarray, m: np.ndarray, alive: np.ndarray, end: np.ndarray,
                      rng: np.random.Generator | None, logvol_init: float) -> np.ndarray:
    """(R, n) point weights: the copies, their shrinkages and the trapezoid rule.

    The shrinkages are drawn (``rng``) or, with ``rng`` None, their expected values.
    """
    n_rep, n = m.shape
    cell, live, first = replicate_copies(m, alive, end)
    total = cell.size
    if rng is None:
        log_t = np.log(live / (live + 1.0))
    else:
        fall = np.where(first, 1, np.maximum(np.r_[0, live[:-1] - live[1:]], 1))
        log_t = -rng.standard_exponential(total) / live
        big = fall > 1
        if np.any(big):
            log_t[big] = np.log(rng.beta(live[big], fall[big]))
    starts = np.flatnonzero(first)
    sizes = np.diff(np.r_[starts, total])
    csum = np.cumsum(log_t)
    log_x = logvol_init + csum - np.repeat(csum[starts] - log_t[starts], sizes)
    ll = logl[cell % n]
    ll_prev = np.where(first, -1e300, np.r_[-1e300, ll[:-1]])
    log_wt = (np.logaddexp(ll, ll_prev) + np.log(0.5) + log_x - log_t
              + np.log(-np.expm1(np.minimum(log_t, -1e-300))))
    wt = np.exp(log_wt - np.repeat(np.maximum.reduceat(log_wt, starts), sizes))
    w = np.bincount(cell, weights=wt, minlength=n_rep * n).reshape(n_rep, n)
    return w / np.sum(w, axis=1, keepdims=True)
