"""The referee: a posterior and ln Z found independently of emcee's and dynesty's exploration.

Importance sampling from a heavy-tailed *defensive* mixture that covers the whole prior
support, with Pareto-smoothed weights (PSIS, Vehtari et al. 2024) and the Pareto k reported.

Coordinates: each free parameter is mapped to its prior CDF u in (0, 1) and then to
z = logit(u), so the prior is exactly the product of standard logistic densities in z and the
target is L(x(z)) p_logistic(z). The proposal is the mixture

- ``prior_share`` of the prior itself (the logistic product): every region of the prior's
  support, e.g. a low plateau out to a prior edge that both samplers missed, is proposed at
  its prior rate, so no part of the posterior can be missed by construction;
- the rest multivariate Student t components (``df`` = 3): one at each local maximum that the
  referee finds itself (up to ``n_starts`` far-apart best of ``n_search`` prior draws, each
  polished by Powell), with its Laplace covariance widened by ``widen``; then, over ``n_stages``
  adaptive stages, one more per stage fitted to the referee's own weighted draws so far (widened
  by ``widen_fit``). Every draw is weighted against the deterministic mixture of all stages'
  proposals (adaptive multiple importance sampling).

Nothing is fitted to the samplers' samples. ln Z = ln mean(w) and its error
sd(w) / (mean(w) sqrt(N)) (delta method) hold when k < 0.7; k > 0.7 is flagged (the weights'
variance is then effectively infinite: the moments and ln Z are unreliable; more draws or a
better proposal are needed). The MC errors of the moments and quantiles are the delta-method
errors of the self-normalised estimates (:func:`eorinfer.results.mcse.importance_mcse`), and
the per-parameter ESS the sizes equivalent to them. The result is a weighted
:class:`~eorinfer.products.result.Result` with ``sampler = "referee"``; its convergence verdict
is k <= 0.7 and Kish ESS >= ``ess_min`` (the Kish ESS is the more cautious one here).

Cost: ``n_draws`` + about ``n_search`` + a few thousand likelihood calls (documented in the
result's ``meta``: ``n_calls``, ``wall_s``).
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np
from scipy import optimize, special, stats

from eorinfer.config.inference import RefereeConfig
from eorinfer.errors import ConfigError
from eorinfer.inference.priors import PriorSet
from eorinfer.products.result import Result
from eorinfer.results.convergence import kish_ess
from eorinfer.results.mcse import equivalent_ess, importance_mcse, weighted_quantile
from eorinfer.samplers.base import Posterior

PARETO_K_MAX = 0.7
_DEFAULTS = RefereeConfig()  # the defaults live in the configuration ([sampler.referee])


class ImportanceReferee:
    """Defensive-mixture importance sampling with PSIS (see the module docstring).

    Parameters
    ----------
    n_draws : int
        Proposal draws (likelihood calls).
    prior_share : float
        Share of the prior component in the mixture, in (0, 1).
    df : float
        Degrees of freedom of the Student t component.
    widen : float
        Scale factor of the Laplace covariance.
    n_search : int
        Prior draws searched for the starting point of the optimiser.
    n_stages : int
        Adaptive stages; each after the first adds a t fitted to the weighted draws so far.
    widen_fit : float
        Scale factor of the fitted t components.
    n_starts : int
        Distinct starting points polished into local optima (one t component each).
    ess_min : float
        Kish ESS required for the verdict ``converged``.
    """

    name = "referee"

    def __init__(self, n_draws: int = _DEFAULTS.draws, prior_share: float = _DEFAULTS.prior_share,
                 df: float = _DEFAULTS.df, widen: float = _DEFAULTS.widen,
                 n_search: int = _DEFAULTS.n_search, ess_min: float = _DEFAULTS.ess_min,
                 n_stages: int = _DEFAULTS.n_stages, widen_fit: float = _DEFAULTS.widen_fit,
                 n_starts: int = _DEFAULTS.n_starts) -> None:
        if n_draws < 100:
            raise ConfigError("sampler.referee.draws", n_draws, "an integer >= 100")
        if not 0 < prior_share < 1:
            raise ConfigError("sampler.referee.prior_share", prior_share, "a value in (0, 1)")
        self.n_draws, self.prior_share, self.df = int(n_draws), float(prior_share), float(df)
        self.widen, self.n_search, self.ess_min = float(widen), int(n_search), float(ess_min)
        self.n_stages, self.widen_fit = max(int(n_stages), 1), float(widen_fit)
        if int(n_starts) < 1:
            raise ConfigError("sampler.referee.n_starts", n_starts, "an integer >= 1")
        self.n_starts = int(n_starts)

    def _to_x(self, priors: PriorSet, z: np.ndarray) -> np.ndarray:
        u = np.clip(special.expit(z), 1e-15, 1 - 1e-15)
        return priors.rescale(u)

    @staticmethod
    def _log_logistic(z: np.ndarray) -> np.ndarray:
        return np.sum(-z - 2.0 * np.logaddexp(0.0, -z), axis=-1)

    def _target(self, post: Posterior, z: np.ndarray) -> np.ndarray:
        ll = np.asarray(post.log_like(self._to_x(post.priors, np.atleast_2d(z))), float)
        ll = np.where(np.isfinite(ll), ll, -np.inf)
        return ll + self._log_logistic(np.atleast_2d(z))

    def _optima(self, post: Posterior, rng: np.random.Generator
                ) -> list[tuple[np.ndarray, np.ndarray]]:
        """(mode, Laplace covariance) in z of up to ``n_starts`` distinct local maxima.

        The starts are the best of ``n_search`` prior draws, taken greedily so that each is more
        than 1 (in z, about half a logistic sd) from those already taken: a narrow peak that
        one prior draw happened to land in is polished as well as the broad mode that most
        draws sit on. Optima closer than 0.1 to an earlier one are dropped.
        """
        d = post.ndim
        z0 = rng.logistic(size=(self.n_search, d))
        f0 = self._target(post, z0)
        starts: list[np.ndarray] = []
        for i in np.argsort(-np.where(np.isfinite(f0), f0, -np.inf), kind="stable"):
            if not np.isfinite(f0[i]) and starts:
                break
            if all(np.linalg.norm(z0[i] - s) > 1.0 for s in starts):
                starts.append(z0[i])
            if len(starts) == self.n_starts:
                break
        optima: list[tuple[np.ndarray, np.ndarray]] = []
        for start in starts:
            mu, cov = self._polish(post, start)
            if all(np.linalg.norm(mu - m) > 0.1 for m, _ in optima):
                optima.append((mu, cov))
        return optima

    def _polish(self, post: Posterior, best: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Powell from ``best`` to a local maximum, and its Laplace covariance (clipped)."""
        d = post.ndim

        def neg(z: np.ndarray) -> float:
            v = float(self._target(post, z)[0])
            return 1e300 if not np.isfinite(v) else -v

        res = optimize.minimize(neg, best, method="Powell",
                                options={"maxfev": 3000 * d, "xtol": 1e-6, "ftol": 1e-9})
        mu = res.x if np.isfinite(-res.fun) else best
        h = 1e-3
        hess = np.empty((d, d))
        eye = np.eye(d) * h
        for i in range(d):
            for j in range(i, d):
                fpp = -neg(mu + eye[i] + eye[j])
                fpm = -neg(mu + eye[i] - eye[j])
                fmp = -neg(mu - eye[i] + eye[j])
                fmm = -neg(mu - eye[i] - eye[j])
                hess[i, j] = hess[j, i] = (fpp - fpm - fmp + fmm) / (4 * h * h)
        try:
            cov = np.linalg.inv(-hess)
            np.linalg.cholesky(cov)
        except np.linalg.LinAlgError:
            cov = np.eye(d)
        # never narrower than 1 % of the logistic sd, never wider than the prior itself
        w, v = np.linalg.eigh(0.5 * (cov + cov.T))
        w = np.clip(w, 1e-4, np.pi**2 / 3)
        return mu, (v * w) @ v.T

    def run(self, likelihood: Any, priors: PriorSet, *, seed: int = 0,
            config_hash: str = "") -> Result:
        """Sample the posterior by importance sampling; returns a weighted Result.

        Parameters
        ----------
        likelihood : object
            ``param_names`` and a batch ``log_likelihood``.
        priors : PriorSet
        seed : int
        config_hash : str

        Returns
        -------
        Result
            ``sampler = "referee"``; ``meta``: ``pareto_k``, ``pareto_k_flag``, ``kish_ess``,
            ``n_calls``, ``wall_s``, ``convergence``.
        """
        post = Posterior(likelihood, priors)
        rng = np.random.default_rng(seed)
        t0 = time.perf_counter()
        z, ll, log_w = self._sample(post, rng, self._optima(post, rng))
        x = self._to_x(priors, z)
        n = log_w.size
        logz = float(special.logsumexp(log_w) - np.log(n))
        w_raw = np.exp(log_w - np.max(log_w))
        logzerr = float(np.std(w_raw) / (np.mean(w_raw) * np.sqrt(n)))
        w, k = _psis_weights(log_w)
        ess = kish_ess(w)
        mcse = {name: importance_mcse(x[:, j], w) for j, name in enumerate(priors.free_names)}
        verdict = self._verdict(k, ess, priors.free_names)
        for j, name in enumerate(priors.free_names):
            bulk, tail = equivalent_ess(x[:, j], w, mcse[name])
            verdict["per_parameter"][name].update(ess_bulk=bulk, ess_tail=tail)
        meta = {"wall_s": time.perf_counter() - t0, "n_calls": int(post.n_calls),
                "pareto_k": k, "pareto_k_flag": bool(k > PARETO_K_MAX), "kish_ess": ess,
                "n_draws": self.n_draws, "prior_share": self.prior_share, "df": self.df,
                "widen": self.widen, "converged": verdict["converged"],
                "convergence": verdict, "mcse": mcse,
                "mcse_method": "delta method of the self-normalised importance-sampling "
                               "estimates (Pareto-smoothed weights)",
                "method": "defensive-mixture importance sampling with PSIS"}
        prior = np.asarray(priors.ln_prob(x), float)
        return Result(samples=x, weights=w, log_likelihood=ll, log_prior=prior,
                      param_names=priors.free_names, sampler="referee", n_chains=1,
                      logz=logz, logzerr=logzerr, seed=seed, config_hash=config_hash, meta=meta)

    def _sample(self, post: Posterior, rng: np.random.Generator,
                optima: list[tuple[np.ndarray, np.ndarray]]
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Every stage's draws z (N, d), their ln L (N,) and log weights (N,).

        Adaptive multiple importance sampling: stage 1 proposes from the prior and a t at each
        of the referee's own local optima (Laplace fits); each later stage adds a t fitted to
        the weighted draws so far. All draws are weighted against the deterministic mixture of
        every stage's proposal (each in proportion to its number of draws), which keeps the
        estimator unbiased and uses every likelihood call.
        """
        d = post.ndim
        comps: list[Any] = [stats.multivariate_t(loc=mu, shape=self.widen**2 * cov,
                                                 df=self.df, seed=rng) for mu, cov in optima]
        stage_n = np.full(self.n_stages, self.n_draws // self.n_stages)
        stage_n[-1] += self.n_draws - stage_n.sum()
        zs: list[np.ndarray] = []
        lls: list[np.ndarray] = []
        props: list[tuple[int, list[tuple[float, Any]]]] = []
        for s_i, n_s in enumerate(stage_n):
            z_s = self._draw(rng, comps, int(n_s), d)
            zs.append(z_s)
            ll = np.asarray(post.log_like(self._to_x(post.priors, z_s)), float)
            lls.append(np.where(np.isfinite(ll), ll, -np.inf))
            share_t = (1 - self.prior_share) / len(comps)
            props.append((n_s, [(self.prior_share, None)] + [(share_t, c) for c in comps]))
            z = np.vstack(zs)
            ll_all = np.concatenate(lls)
            log_p = self._log_logistic(z)
            log_w = ll_all + log_p - mixture_logpdf(z, log_p, props)
            if s_i < self.n_stages - 1:
                comps = comps + self._fitted(z, log_w, rng)
        return z, ll_all, log_w

    def _draw(self, rng: np.random.Generator, comps: list[Any], n_s: int, d: int) -> np.ndarray:
        """n_s draws from the stage's mixture: the prior (logistic) and the t components."""
        n_prior = rng.binomial(n_s, self.prior_share)
        counts = rng.multinomial(n_s - n_prior, [1 / len(comps)] * len(comps))
        parts = [rng.logistic(size=(n_prior, d))]
        parts += [np.asarray(c.rvs(size=max(k, 1))).reshape(-1, d)[:k]
                  for c, k in zip(comps, counts, strict=True)]
        return np.vstack(parts)

    def _fitted(self, z: np.ndarray, log_w: np.ndarray, rng: np.random.Generator) -> list[Any]:
        """A t fitted to the weighted draws (a one-element list; empty if not positive)."""
        return fit_t(z, log_w, self.df, self.widen_fit, rng)

    def _verdict(self, k: float, ess: float, names: Any) -> dict[str, Any]:
        """Converged: Pareto k <= 0.7 and Kish ESS >= ``ess_min``."""
        reasons = []
        if not k <= PARETO_K_MAX:
            reasons.append(f"Pareto k = {k:.2f} > {PARETO_K_MAX}: importance weights unreliable")
        if not ess >= self.ess_min:
            reasons.append(f"Kish ESS = {ess:.0f} < {self.ess_min:.0f}")
        per = {nm: {"rhat": float("nan"), "ess_bulk": ess, "ess_tail": ess,
                    "tau": float("nan")} for nm in names}
        return {"converged": not reasons, "reasons": reasons,
                "criteria": {"pareto_k_max": PARETO_K_MAX, "ess_min": self.ess_min},
                "per_parameter": per, "kish_ess": ess, "pareto_k": k,
                "stopped_by": "fixed number of draws"}


def mixture_logpdf(z: np.ndarray, log_p: np.ndarray,
                   stages: list[tuple[int, list[tuple[float, Any]]]]) -> np.ndarray:
    """ln of the deterministic mixture sum_s (N_s / N) q_s(z) of every stage's proposal.

    Parameters
    ----------
    z : ndarray, shape (N, d)
    log_p : ndarray, shape (N,)
        ln density of the defensive component (a component given as None) at ``z``.
    stages : list of (N_s, [(share, component), ...])
        Each stage's number of draws and its mixture: shares summing to 1, components with a
        ``logpdf`` (a frozen scipy distribution) or None for the defensive one.

    Returns
    -------
    ndarray, shape (N,)
    """
    n_tot = sum(n for n, _ in stages)
    cache: dict[int, np.ndarray] = {}
    terms = []
    for n_s, comps in stages:
        parts = []
        for share, comp in comps:
            if comp is None:
                lp = log_p
            else:
                key = id(comp)
                if key not in cache:
                    cache[key] = comp.logpdf(z)
                lp = cache[key]
            parts.append(np.log(share) + lp)
        terms.append(np.log(n_s / n_tot) + special.logsumexp(np.stack(parts), axis=0))
    return special.logsumexp(np.stack(terms), axis=0)


def fit_t(z: np.ndarray, log_w: np.ndarray, df: float, widen: float,
          rng: Any = None) -> list[Any]:
    """A multivariate Student t fitted to weighted points: [t], or [] if the fit is degenerate.

    Parameters
    ----------
    z : ndarray, shape (N, d)
        Points.
    log_w : ndarray, shape (N,)
        Their log weights (zeros: equal weights).
    df : float
        Degrees of freedom.
    widen : float
        Factor on the scale: shape = widen^2 x the weighted covariance.
    rng : Generator or RandomState, optional
        The t's own generator (``rvs`` without ``random_state``).

    Returns
    -------
    list
        Zero or one ``scipy.stats.multivariate_t``, located at the weighted mean.
    """
    d = z.shape[1]
    w = np.exp(log_w - np.max(log_w))
    w /= w.sum()
    m = w @ z
    c = ((z - m) * w[:, None]).T @ (z - m) / max(1 - np.sum(w**2), 1e-12)
    c = 0.5 * (c + c.T) + 1e-9 * np.eye(d)
    try:
        np.linalg.cholesky(c)
    except np.linalg.LinAlgError:
        return []
    return [stats.multivariate_t(loc=m, shape=widen**2 * c, df=df, seed=rng)]


def _psis_weights(log_w: np.ndarray) -> tuple[np.ndarray, float]:
    """Pareto-smoothed normalised weights (arviz ``psislw``) and the Pareto k."""
    from eorinfer.products.result_io import _az

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        lw, k = _az().psislw(np.where(np.isfinite(log_w), log_w, -1e300))
    w = np.exp(np.asarray(lw, float) - np.max(lw))
    return w / np.sum(w), float(k)


def tail_masses(result: Result, reference: Result) -> dict[str, dict[str, float]]:
    """Mass of ``result`` below the reference's 5 % and above its 95 % quantile per parameter.

    Parameters
    ----------
    result, reference : Result

    Returns
    -------
    dict
        ``name -> {"below_ref_q05", "above_ref_q95"}`` (a calibrated run gives 0.05 each).
    """
    out = {}
    for j, name in enumerate(result.param_names):
        lo, hi = weighted_quantile(reference.samples[:, j], reference.weights, [0.05, 0.95])
        x, w = result.samples[:, j], result.weights
        out[name] = {"below_ref_q05": float(np.sum(w[x < lo])),
                     "above_ref_q95": float(np.sum(w[x > hi]))}
    return out
