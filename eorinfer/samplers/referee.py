"""The referee: a posterior and ln Z found independently of emcee's and dynesty's exploration.

Importance sampling from a heavy-tailed *defensive* mixture that covers the whole prior
support, with Pareto-smoothed weights (PSIS, Vehtari et al. 2024) and the Pareto k reported.

Coordinates: each free parameter is mapped to its prior CDF u in (0, 1) and then to
z = logit(u), so the prior is exactly the product of standard logistic densities in z and the
target is L(x(z)) p_logistic(z). The proposal is the mixture

- ``prior_share`` of the prior itself (the logistic product): every region of the prior's
  support, e.g. a low plateau out to a prior edge that both samplers missed, is proposed at
  its prior rate, so no part of the posterior can be missed by construction;
- the rest multivariate Student t components (``df`` = 3). In the first stage there is one at
  each local maximum that the referee finds itself (up to ``n_starts`` far-apart best of
  ``n_search`` prior draws, each polished by Powell), with its Laplace covariance widened by
  ``widen``. Each of the ``n_stages - 1`` later stages draws from a mixture of up to
  ``components`` t fitted by weighted EM (:func:`eorinfer.samplers.mixture.fit_t_mixture`) to
  all the draws so far, widened by ``widen_fit``.

The fits are *annealed*: a stage's mixture is fitted to the draws weighted for the tempered
target prior x L^beta, with beta the largest value in (0, 1] at which those weights keep a Kish
ESS of at least ``anneal_ess`` x the draws of a stage. A fit to the full posterior from a first
stage whose Kish ESS is a handful of draws (a narrow ridge among prior-wide directions, as on
the paper example's station beam) follows those few draws; the tempered targets lead the
proposal there in steps, each fitted to enough draws, and beta reaches 1 once the weights
allow it (``meta["stages"]`` records every stage's beta and ESS). Every draw is weighted
against the deterministic mixture of all stages' proposals (adaptive multiple importance
sampling, Cornuet et al. 2012), which keeps the estimator consistent and uses every
likelihood call.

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

References
----------
Cornuet J.-M., Marin J.-M., Mira A., Robert C. P., 2012, Scand. J. Stat. 39, 798.
Vehtari A., Simpson D., Gelman A., Yao Y., Gabry J., 2024, JMLR 25, 72.
"""

from __future__ import annotations

import time
import warnings
from typing import Any

import numpy as np
from scipy import optimize, special, stats

from eorinfer.config.inference import RefereeConfig, check_referee_runs
from eorinfer.errors import ConfigError
from eorinfer.inference.priors import PriorSet
from eorinfer.products.result import Result
from eorinfer.results.convergence import kish_ess
from eorinfer.results.mcse import (
    equivalent_ess,
    importance_mcse,
    spread_mcse,
    tail_ess,
    weighted_quantile,
)
from eorinfer.samplers.base import Posterior
from eorinfer.samplers.mixture import fit_t_mixture

PARETO_K_MAX = 0.7
TAIL_ESS_MIN = 20.0  # calibrated: benchmarks/calibrate_referee_tails.py, docs/inference.md
EM_ITERS = 50  # a proposal needs the mixture's shape, not EM's last digits
_DEFAULTS = RefereeConfig()  # the defaults live in the configuration ([sampler.referee])
_ADV = _DEFAULTS.advanced  # and its [sampler.referee.advanced] sub-table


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
    components : int
        Most t components of each fitted stage.
    anneal_ess : float
        Kish ESS, as a share of a stage's draws, that the tempered weights of a fit keep.
    runs : int
        Independent runs sharing ``n_draws``; merged, with MC errors from their spread where
        it is larger than the delta method's.
    tail_ess_min : float
        Kish ESS that the draws beyond each parameter's 5 % and 95 % quantiles must keep for
        the verdict ``converged`` (:func:`eorinfer.results.mcse.tail_ess`; default
        :data:`TAIL_ESS_MIN`, calibrated on a heavy tail to a prior edge).
    """

    name = "referee"

    def __init__(self, n_draws: int = _DEFAULTS.draws, prior_share: float = _ADV.prior_share,
                 df: float = _ADV.df, widen: float = _ADV.widen,
                 n_search: int = _ADV.n_search, ess_min: float = _DEFAULTS.ess_min,
                 n_stages: int = _ADV.n_stages, widen_fit: float = _ADV.widen_fit,
                 n_starts: int = _ADV.n_starts, components: int = _ADV.components,
                 anneal_ess: float = _ADV.anneal_ess, runs: int = _DEFAULTS.runs,
                 tail_ess_min: float = TAIL_ESS_MIN) -> None:
        if n_draws < 100:
            raise ConfigError("sampler.referee.draws", n_draws, "an integer >= 100")
        if not 0 < prior_share < 1:
            raise ConfigError("sampler.referee.advanced.prior_share", prior_share,
                              "a value in (0, 1)")
        self.n_draws, self.prior_share, self.df = int(n_draws), float(prior_share), float(df)
        self.widen, self.n_search, self.ess_min = float(widen), int(n_search), float(ess_min)
        self.n_stages, self.widen_fit = max(int(n_stages), 1), float(widen_fit)
        if int(n_starts) < 1:
            raise ConfigError("sampler.referee.advanced.n_starts", n_starts, "an integer >= 1")
        self.n_starts = int(n_starts)
        if int(components) < 1:
            raise ConfigError("sampler.referee.advanced.components", components, "an integer >= 1")
        if not 0 < anneal_ess <= 1:
            raise ConfigError("sampler.referee.advanced.anneal_ess", anneal_ess,
                              "a share in (0, 1]")
        self.components, self.anneal_ess = int(components), float(anneal_ess)
        check_referee_runs(int(n_draws), int(runs))
        self.runs = int(runs)
        self.tail_ess_min = float(tail_ess_min)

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
        t0 = time.perf_counter()
        gens = ([np.random.default_rng(seed)] if self.runs == 1 else
                [np.random.default_rng(s) for s in np.random.SeedSequence(seed).spawn(self.runs)])
        per_run = [self.n_draws // self.runs + (i < self.n_draws % self.runs)
                   for i in range(self.runs)]
        parts = [self._sample(post, rng, self._optima(post, rng), n)
                 for rng, n in zip(gens, per_run, strict=True)]
        z = np.vstack([q[0] for q in parts])
        ll = np.concatenate([q[1] for q in parts])
        log_w = np.concatenate([q[2] for q in parts])
        stages = [{"run": i + 1, **rec} for i, q in enumerate(parts) for rec in q[3]]
        x = self._to_x(priors, z)
        names = priors.free_names
        logz, logzerr = _log_evidence(log_w)
        w, k = _psis_weights(log_w)
        ess = kish_ess(w)
        mcse = {name: importance_mcse(x[:, j], w) for j, name in enumerate(names)}
        method = ("delta method of the self-normalised importance-sampling estimates "
                  "(Pareto-smoothed weights)")
        extra: dict[str, Any] = {}
        if self.runs > 1:  # the spread of independent runs sees the adaptation's variance too
            own = [(self._to_x(priors, q[0]), _psis_weights(q[2])[0]) for q in parts]
            between = spread_mcse(own, names)
            mcse = {n: {s: max(mcse[n][s], between[n][s]) for s in mcse[n]} for n in names}
            logz_k = [_log_evidence(q[2])[0] for q in parts]
            logzerr = max(logzerr, float(np.std(logz_k, ddof=1) / np.sqrt(self.runs)))
            method += (f", or the spread of the {self.runs} independent runs / sqrt"
                       f"({self.runs}) where larger")
            extra = {"runs": self.runs, "logz_runs": logz_k}
        tails = {name: tail_ess(x[:, j], w) for j, name in enumerate(names)}
        verdict = self._verdict(k, ess, names, tails)
        for j, name in enumerate(names):
            bulk, tail = equivalent_ess(x[:, j], w, mcse[name])
            verdict["per_parameter"][name].update(ess_bulk=bulk, ess_tail=tail)
        meta = {"wall_s": time.perf_counter() - t0, "n_calls": int(post.n_calls),
                "pareto_k": k, "pareto_k_flag": bool(k > PARETO_K_MAX), "kish_ess": ess,
                "n_draws": self.n_draws, "prior_share": self.prior_share, "df": self.df,
                "widen": self.widen, "converged": verdict["converged"], "stages": stages,
                "convergence": verdict, "mcse": mcse, "mcse_method": method,
                "method": "annealed adaptive defensive-mixture importance sampling with PSIS",
                **extra}
        prior = np.asarray(priors.ln_prob(x), float)
        return Result(samples=x, weights=w, log_likelihood=ll, log_prior=prior,
                      param_names=priors.free_names, sampler="referee", n_chains=1,
                      logz=logz, logzerr=logzerr, seed=seed, config_hash=config_hash, meta=meta)

    def _sample(self, post: Posterior, rng: np.random.Generator,
                optima: list[tuple[np.ndarray, np.ndarray]], n_draws: int
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, float]]]:
        """Every stage's draws z (N, d), their ln L (N,), log weights (N,) and stage records.

        Annealed adaptive multiple importance sampling (see the module docstring): stage 1
        proposes from the prior and a t at each of the referee's own local optima; each later
        stage from the prior and a t mixture fitted to all draws so far, weighted for the
        tempered target. All draws are weighted against the deterministic mixture of every
        stage's proposal (each in proportion to its number of draws).
        """
        d = post.ndim
        comps = self._components([(1.0, mu, self.widen**2 * cov) for mu, cov in optima], rng)
        stage_n = np.full(self.n_stages, n_draws // self.n_stages)
        stage_n[-1] += n_draws - stage_n.sum()
        zs: list[np.ndarray] = []
        lls: list[np.ndarray] = []
        props: list[tuple[int, list[tuple[float, Any]]]] = []
        records: list[dict[str, float]] = []
        cache: dict[int, np.ndarray] = {}  # each component's ln density at the draws so far
        beta = 0.0
        for s_i, n_s in enumerate(stage_n):
            zs.append(self._draw(rng, comps, int(n_s), d))
            ll = np.asarray(post.log_like(self._to_x(post.priors, zs[-1])), float)
            lls.append(np.where(np.isfinite(ll), ll, -np.inf))
            share0 = self.prior_share if comps else 1.0  # no t component: the prior alone
            props.append((n_s, [(share0, None)]
                          + [((1 - self.prior_share) * a, c) for a, c in comps]))
            z = np.vstack(zs)
            ll_all = np.concatenate(lls)
            log_p = self._log_logistic(z)
            log_base = log_p - mixture_logpdf(z, log_p, props, cache)
            log_w = ll_all + log_base
            records.append({"draws": int(n_s), "components": len(comps), "fit_beta": beta,
                            "kish_ess": kish_ess(np.exp(log_w - np.max(log_w)))})
            if s_i < self.n_stages - 1:
                beta = tempered_beta(ll_all, log_base, self.anneal_ess * n_s)
                lw_beta = beta * np.where(np.isfinite(ll_all), ll_all, -1e300) + log_base
                fitted = fit_t_mixture(z, self.components, widen=self.widen_fit, iters=EM_ITERS,
                                       weights=np.exp(lw_beta - np.max(lw_beta)))
                comps = self._components(list(zip(*fitted, strict=True)), rng) or comps
        return z, ll_all, log_w, records

    def _components(self, parts: list[tuple[float, np.ndarray, np.ndarray]],
                    rng: np.random.Generator) -> list[tuple[float, Any]]:
        """(share, frozen t) per usable (weight, location, shape); shares sum to 1.

        A shape that scipy finds singular (a component fitted to a few near-collinear
        points) is left out.
        """
        out = []
        for weight, loc, shape in parts:
            try:
                out.append((float(weight), stats.multivariate_t(loc=loc, shape=shape,
                                                                df=self.df, seed=rng)))
            except (np.linalg.LinAlgError, ValueError):
                continue
        total = sum(a for a, _ in out)
        return [(a / total, c) for a, c in out]

    def _draw(self, rng: np.random.Generator, comps: list[tuple[float, Any]], n_s: int,
              d: int) -> np.ndarray:
        """n_s draws from the stage's mixture: the prior (logistic) and the t components."""
        n_prior = rng.binomial(n_s, self.prior_share) if comps else n_s
        parts = [rng.logistic(size=(n_prior, d))]
        if comps:
            counts = rng.multinomial(n_s - n_prior, [a for a, _ in comps])
            parts += [np.asarray(c.rvs(size=max(k, 1))).reshape(-1, d)[:k]
                      for (_, c), k in zip(comps, counts, strict=True)]
        return np.vstack(parts)

    def _verdict(self, k: float, ess: float, names: Any,
                 tails: dict[str, tuple[float, float]]) -> dict[str, Any]:
        """Converged: k <= 0.7, Kish ESS >= ``ess_min``, every tail ESS >= ``tail_ess_min``.

        ``tails``: name -> (ESS of the draws below q05, ESS above q95).
        """
        reasons = []
        if not k <= PARETO_K_MAX:
            reasons.append(f"Pareto k = {k:.2f} > {PARETO_K_MAX}: importance weights unreliable")
        if not ess >= self.ess_min:
            reasons.append(f"Kish ESS = {ess:.0f} < {self.ess_min:.0f}")
        thin = thin_tails(tails, self.tail_ess_min)
        if thin:
            reasons.append(f"tail ESS < {self.tail_ess_min:.0f} in {', '.join(thin)}: too few "
                           f"effective draws beyond those quantiles for their quoted errors "
                           f"(Pareto k = {k:.2f} notwithstanding; more draws)")
        per = {nm: {"rhat": float("nan"), "ess_bulk": ess, "ess_tail": ess,
                    "tau": float("nan"), "tail_ess_q05": float(tails[nm][0]),
                    "tail_ess_q95": float(tails[nm][1])} for nm in names}
        return {"converged": not reasons, "reasons": reasons, "thin_tails": thin,
                "criteria": {"pareto_k_max": PARETO_K_MAX, "ess_min": self.ess_min,
                             "tail_ess_min": self.tail_ess_min},
                "per_parameter": per, "kish_ess": ess, "pareto_k": k,
                "stopped_by": "fixed number of draws"}


def thin_tails(tails: dict[str, tuple[float, float]], need: float) -> list[str]:
    """``"T0 q95 (6.1)"`` for each parameter tail whose ESS is below ``need``, worst first.

    Parameters
    ----------
    tails : dict
        ``name -> (ESS of the draws at or below q05, ESS at or above q95)``.
    need : float

    Returns
    -------
    list of str
    """
    low = [(e, f"{name} {key} ({e:.1f})") for name, pair in tails.items()
           for key, e in zip(("q05", "q95"), pair, strict=True) if not e >= need]
    return [text for _, text in sorted(low)]


def mixture_logpdf(z: np.ndarray, log_p: np.ndarray,
                   stages: list[tuple[int, list[tuple[float, Any]]]],
                   cache: dict[int, np.ndarray] | None = None) -> np.ndarray:
    """ln of the deterministic mixture sum_s (N_s / N) q_s(z) of every stage's proposal.

    Parameters
    ----------
    z : ndarray, shape (N, d)
    log_p : ndarray, shape (N,)
        ln density of the defensive component (a component given as None) at ``z``.
    stages : list of (N_s, [(share, component), ...])
        Each stage's number of draws and its mixture: shares summing to 1, components with a
        ``logpdf`` (a frozen scipy distribution) or None for the defensive one.
    cache : dict, optional
        ``id(component) -> ln density at the first rows of z``, kept by the caller between
        calls on a growing ``z`` (rows only appended): only the new rows are evaluated.

    Returns
    -------
    ndarray, shape (N,)
    """
    n_tot = sum(n for n, _ in stages)
    cache = {} if cache is None else cache
    terms = []
    for n_s, comps in stages:
        parts = []
        for share, comp in comps:
            if comp is None:
                lp = log_p
            else:
                done = cache.get(id(comp), np.zeros(0))
                if done.size < z.shape[0]:
                    done = np.concatenate([done, np.atleast_1d(comp.logpdf(z[done.size:]))])
                    cache[id(comp)] = done
                lp = done
            parts.append(np.log(share) + lp)
        terms.append(np.log(n_s / n_tot) + special.logsumexp(np.stack(parts), axis=0))
    return special.logsumexp(np.stack(terms), axis=0)


def tempered_beta(log_like: np.ndarray, log_base: np.ndarray, ess_target: float) -> float:
    """The largest beta in [0, 1] whose weights L^beta x base keep a Kish ESS >= ess_target.

    Parameters
    ----------
    log_like : ndarray, shape (N,)
        ln L of the draws (-inf allowed).
    log_base : ndarray, shape (N,)
        ln (prior / proposal) of the draws.
    ess_target : float
        Kish ESS the tempered weights must keep.

    Returns
    -------
    float
        1 when the untempered weights already keep it; otherwise found by bisection to
        1e-6 (the ESS falls as beta grows on all but contrived draws).
    """
    ll = np.where(np.isfinite(log_like), log_like, -1e300)

    def ess(beta: float) -> float:
        lw = beta * ll + log_base
        return kish_ess(np.exp(lw - np.max(lw)))

    if ess(1.0) >= ess_target:
        return 1.0
    lo, hi = 0.0, 1.0
    while hi - lo > 1e-6:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if ess(mid) >= ess_target else (lo, mid)
    return lo


def _log_evidence(log_w: np.ndarray) -> tuple[float, float]:
    """ln Z = ln mean(w) of raw log weights, and its delta-method error sd(w) / (mean(w) sqrt N)."""
    n = log_w.size
    w = np.exp(log_w - np.max(log_w))
    return (float(special.logsumexp(log_w) - np.log(n)),
            float(np.std(w) / (np.mean(w) * np.sqrt(n))))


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
