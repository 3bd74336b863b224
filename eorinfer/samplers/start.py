"""Starting points for MCMC walkers: a small ball around an approximate maximum a posteriori.

If the best ``n_walkers`` of many prior draws have nearly the same ln L (a posterior about as
wide as the prior, e.g. a zero likelihood), they are the start. Otherwise the best draw is
refined with a derivative-free optimiser (Powell), and the
ball is scaled by the curvature of ln p along each axis (finite differences), so walkers start
inside the posterior without the long burn-in of prior draws in a narrow posterior.
"""

from __future__ import annotations

import numpy as np
from scipy import optimize

from eorinfer._typing import FloatArray
from eorinfer.samplers.base import Posterior


def find_start(posterior: Posterior, n_walkers: int, rng: np.random.Generator,
               n_draws: int = 2000, maxfev: int = 4000) -> FloatArray:
    """Initial walker positions, shape (n_walkers, ndim), all with finite ln p.

    Parameters
    ----------
    posterior : Posterior
    n_walkers : int
    rng : numpy.random.Generator
    n_draws : int
        Prior draws among which the best start is chosen.
    maxfev : int
        Function-evaluation budget of the optimiser.

    Returns
    -------
    ndarray, shape (n_walkers, ndim)
    """
    pri = posterior.priors
    draws = pri.sample(n_draws, rng)
    lp = np.asarray(posterior.log_posterior(draws))
    if not np.any(np.isfinite(lp)):
        raise RuntimeError("no prior draw has a finite posterior; check the priors and data")
    ll = lp - np.asarray(pri.ln_prob(draws), float)
    order = np.argsort(-np.where(np.isfinite(ll), ll, -np.inf), kind="stable")
    top = order[:n_walkers]
    if np.all(np.isfinite(ll[top])) and ll[top[0]] - ll[top[-1]] < 0.5 * draws.shape[1] + 1:
        # the posterior is about as wide as the prior: prior draws are a good start
        return draws[top]
    x0 = draws[int(np.nanargmax(lp))]
    bounds = pri.bounds()
    width = np.where(np.isfinite(bounds[:, 1] - bounds[:, 0]), bounds[:, 1] - bounds[:, 0],
                     np.std(draws, axis=0))

    def neg(x: FloatArray) -> float:
        v = posterior.log_posterior(x)
        return 1e300 if not np.isfinite(v) else -float(v)

    res = optimize.minimize(neg, x0, method="Powell",
                            options={"maxfev": maxfev, "xtol": 1e-8, "ftol": 1e-10})
    best = res.x if np.isfinite(posterior.log_posterior(res.x)) else x0
    f0 = posterior.log_posterior(best)
    scale = np.empty_like(best)
    for j in range(best.size):
        h = 1e-4 * width[j]
        e = np.zeros_like(best)
        e[j] = h
        fp, fm = posterior.log_posterior(best + e), posterior.log_posterior(best - e)
        curv = (fp - 2 * f0 + fm) / h**2 if np.isfinite(fp) and np.isfinite(fm) else np.nan
        scale[j] = 1.0 / np.sqrt(-curv) if np.isfinite(curv) and curv < 0 else 1e-3 * width[j]
    scale = np.clip(scale, 1e-9 * width, 0.1 * width)
    out = np.empty((n_walkers, best.size))
    filled = 0
    for _ in range(100):
        cand = best + 0.5 * scale * rng.standard_normal((n_walkers, best.size))
        ok = np.isfinite(np.asarray(posterior.log_posterior(cand)))
        take = cand[ok][: n_walkers - filled]
        out[filled:filled + take.shape[0]] = take
        filled += take.shape[0]
        if filled == n_walkers:
            return out
        scale = scale * 0.5
    raise RuntimeError("could not place the walkers inside the prior support")


def ensemble_starts(posterior: Posterior, kind: str, nwalk: int, n_ens: int,
                    rng: np.random.Generator) -> list[FloatArray]:
    """Starting positions (in x) of ``n_ens`` ensembles, each shape (nwalk, ndim).

    Parameters
    ----------
    posterior : Posterior
    kind : {"prior", "optimum", "widened"}
        "prior": every walker a prior draw with a finite posterior (over-dispersed);
        "optimum": the ball of :func:`find_start`; "widened": that ball widened 10 x about its
        centre (:func:`widen_ball`).
    nwalk, n_ens : int
        Walkers per ensemble and ensembles.
    rng : numpy.random.Generator

    Returns
    -------
    list of ndarray
    """
    if kind in ("optimum", "widened"):
        ball = find_start(posterior, nwalk * n_ens, rng)
        if kind == "widened":
            ball = widen_ball(posterior, ball, rng)
        return [ball[k * nwalk:(k + 1) * nwalk] for k in range(n_ens)]
    out = []
    for _ in range(n_ens):
        got = np.empty((0, posterior.ndim))
        for _ in range(50):
            draws = posterior.priors.sample(4 * nwalk, rng)
            ok = np.isfinite(np.asarray(posterior.log_posterior(draws), float))
            got = np.vstack([got, draws[ok]])
            if got.shape[0] >= nwalk:
                break
        if got.shape[0] < nwalk:
            raise RuntimeError("fewer than one prior draw in 50 has a finite posterior; "
                               "check the priors and data, or use "
                               "sampler.emcee.start = 'optimum'")
        out.append(got[:nwalk])
    return out


def widen_ball(posterior: Posterior, ball: FloatArray, rng: np.random.Generator,
               factor: float = 10.0) -> FloatArray:
    """The optimum's ball widened ``factor`` times about its centre, inside the support."""
    centre = np.mean(ball, axis=0)
    out = ball.copy()
    todo = np.ones(ball.shape[0], bool)
    for _ in range(200):
        idx = np.flatnonzero(todo)
        if idx.size == 0:
            break
        pick = ball[rng.integers(0, ball.shape[0], idx.size)]
        cand = centre + factor * (pick - centre) * rng.uniform(0.2, 1.0, (idx.size, 1))
        ok = np.isfinite(np.asarray(posterior.log_posterior(cand), float))
        out[idx[ok]] = cand[ok]
        todo[idx[ok]] = False
    return out
