"""emcee adapter (the only module that imports emcee).

Several independent ensembles, run to convergence
-------------------------------------------------
By default ``ensembles = 4`` independent ensembles of ``walkers`` walkers each are started
over-dispersed (``start = "prior"``: every walker a prior draw) and run in chunks of
``check_every`` steps (later 10 % of the length so far) until the convergence verdict of
:mod:`eorinfer.results.convergence` holds (between-ensemble rank-normalised split-R-hat <
``rhat_max``, bulk and tail ESS >= ``ess_min``, tau stable to ``tau_rtol`` between checks,
length > ``tau_factor`` tau_max), or ``steps`` (now a maximum) or ``max_wall_s`` is reached.
``until_converged = False`` runs exactly ``steps`` steps (the verdict is still computed and
stored). The ensembles are the walker blocks of one :class:`emcee.EnsembleSampler` whose moves
(:mod:`eorinfer.samplers.moves`) act inside each block only, so every step makes one
likelihood call per set for all ensembles (its fixed cost paid once, not ``ensembles``
times). The moves are that module's, vectorised (emcee 3.1.6's DE snooker does not keep its
target). Walkers of one ensemble are not independent chains (an ensemble that collapsed onto
one mode still has walkers that agree), which is why R-hat is computed between ensembles.
The result holds the post-burn-in draws of every ensemble, ``meta["convergence"]`` the
verdict and its reasons.

Checkpoints
-----------
The chain is checkpointed every ``checkpoint_every`` seconds (and at the end) into
``emcee.h5`` in the output folder, one group per ensemble in the layout of emcee's
``HDFBackend`` (ensemble 0 in group ``mcmc``, ensemble k in ``mcmc_k``; read one with
``emcee.backends.HDFBackend(path, name="mcmc", read_only=True)``). Each checkpoint is written
to a temporary file and renamed, so a killed run leaves the previous complete checkpoint
(emcee's own HDFBackend writes in place, step by step, which both costs milliseconds per step
and can leave a damaged file when killed mid-write). ``resume=True`` continues from it.

Walker coordinates: with ``log_space=True`` (the default) a parameter with a log-uniform prior
is walked in y = ln x, where its prior is flat; the target density in y carries the Jacobian
|dx/dy| = x. The stretch move is invariant under affine maps only, so a posterior spread over
decades of x (a log-uniform prior the data constrain from one side) mixes far faster in ln x.
The checkpoint stores y; the result and its log densities are in x.

Independence move (opt-in, ``independence`` > 0): after a pilot of ``independence_pilot`` steps
of block moves, every ensemble gets a frozen proposal (its prior share plus a mixture of
Student t fitted by EM to that ensemble's own pilot walkers) and that share of the later steps
proposes from it independently of the walker's position. The chain after the pilot is a
time-homogeneous Markov chain whose mixing does not depend on the ensemble's spread; the pilot is
always discarded (burn-in >= pilot) and the proposal is refitted from the checkpointed chain on
resume (deterministic), so resume stays bitwise.

Burn-in and thinning default to max(n_steps / 5, min(2 max(tau), n_steps / 2)) and
max(1, min(tau) / 2) from the integrated autocorrelation time tau (averaged over ensembles).
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from eorinfer.config.inference import SamplerConfig
from eorinfer.errors import ConfigError, InputError
from eorinfer.inference.priors import PriorSet
from eorinfer.products.result import Result
from eorinfer.results.convergence import ensemble_diagnostics, mcmc_verdict
from eorinfer.samplers.base import Posterior, Sampler, checkpoint_path
from eorinfer.samplers.emcee_h5 import read_ensembles, write_ensembles
from eorinfer.samplers.moves import DifferentialEvolution, Independence, Snooker, Stretch
from eorinfer.samplers.start import ensemble_starts
from eorinfer.samplers.walkers import WalkerCoordinates
from eorinfer.utils.interrupt import checkpoint_on_interrupt, deferred, safe_point

CONVERGENCE_TAUS = 50


class EmceeSampler(Sampler):
    """Affine-invariant ensemble MCMC (Foreman-Mackey et al. 2013), several ensembles.

    ``default_kwargs``: ``walkers`` per ensemble (>= 2 ndim + 2), ``ensembles`` (independent
    ensembles, >= 2 for a between-ensemble R-hat), ``steps`` (maximum steps per walker, or
    the exact length with ``until_converged = False``), ``until_converged``, ``check_every``
    (steps between convergence checks), ``max_wall_s`` (stop after this wall time, s; None: no
    limit), ``start`` ("prior": over-dispersed prior draws; "optimum": a small ball at the
    maximum a posteriori, not over-dispersed), ``burn`` / ``thin`` (None: from tau),
    ``checkpoint_every`` (s), ``moves`` ("stretch" or "de": differential evolution with a
    snooker share, ter Braak & Vrugt 2008), ``log_space`` (walk log-uniform parameters in
    ln x), ``independence`` (share of steps that are an independence Metropolis-Hastings move,
    :class:`~eorinfer.samplers.moves.Independence`; 0: off), ``independence_pilot`` (steps of
    block moves before its proposals are fitted and frozen; always discarded as burn-in),
    ``independence_prior_share`` (the prior's share in each proposal), and the verdict's
    thresholds ``rhat_max``, ``ess_min``, ``tau_factor``,
    ``tau_rtol`` (see :mod:`eorinfer.results.convergence`).

    References
    ----------
    Foreman-Mackey D., Hogg D. W., Lang D., Goodman J., 2013, PASP 125, 306.
    Goodman J., Weare J., 2010, CAMCoS 5, 65.
    Vehtari A. et al., 2021, Bayesian Analysis 16, 667.
    """

    name: ClassVar[str] = "emcee"
    # the configured defaults ([sampler.emcee], sampler.checkpoint_every_s) plus the verdict's
    # thresholds, which only the adapter has
    default_kwargs: ClassVar[dict[str, Any]] = {
        **SamplerConfig().kwargs_for("emcee"), "rhat_max": 1.01,
        "tau_factor": float(CONVERGENCE_TAUS), "tau_rtol": 0.02}

    def _criteria(self) -> dict[str, float]:
        return {k: float(self.kwargs[k]) for k in ("rhat_max", "ess_min", "tau_factor",
                                                   "tau_rtol")}

    def run(self, likelihood: Any, priors: PriorSet, *, seed: int = 0,
            outdir: str | os.PathLike[str] | None = None, resume: bool = False,
            pool: Any = None, progress: bool = False, config_hash: str = "") -> Result:
        """Run (or resume) the ensembles; see :meth:`Sampler.run`."""
        post = Posterior(likelihood, priors)
        coords = WalkerCoordinates(post, bool(self.kwargs["log_space"]))
        nwalk, n_ens = self._shape(post.ndim)
        path = checkpoint_path(outdir, "emcee.h5")
        backend, calls_saved = _backend(), 0
        if resume and path is not None and path.is_file():
            backend, calls_saved = _restore(path, n_ens, nwalk, post.ndim, coords.mask)
        moves = self._moves(n_ens, coords)
        sampler = _sampler_class()(n_ens * nwalk, post.ndim, coords, pool=pool,
                                   backend=backend, vectorize=pool is None, moves=moves)
        rng = np.random.default_rng(seed)
        t0 = time.perf_counter()
        fresh = coords.to_walker(np.concatenate(ensemble_starts(
            post, str(self.kwargs["start"]), nwalk, n_ens, rng)))
        resumed_from = sampler.iteration
        state: Any = sampler.get_last_sample() if resumed_from else fresh
        if not resumed_from:
            sampler.random_state = np.random.RandomState(  # noqa: NPY002 - emcee's own RNG
                int(rng.integers(0, 2**31 - 1))).get_state()
        calls_before = post.n_calls

        def step_calls() -> int:
            """Likelihood calls of the steps run so far, those before a resume included."""
            if pool is not None:  # the workers' calls are not counted here
                return nwalk * n_ens * sampler.iteration
            return calls_saved + post.n_calls - calls_before

        def save() -> Path | None:
            if path is not None:
                _save_checkpoint(path, sampler, n_ens, coords.mask, step_calls())
            return path

        # an interrupt is let through between two steps (safe_point in the step loops), so no
        # library code prints a traceback of it; the checkpoint is exact either way
        with checkpoint_on_interrupt(save), deferred():
            ran, state = self._pilot(sampler, state, moves, save)
            tau_history, stopped_by, ran_more = self._advance(sampler, state, post, n_ens,
                                                              save, t0, progress)
        ran += ran_more
        save()
        wall = time.perf_counter() - t0
        post.n_calls = calls_before + step_calls()  # the start's calls and every step's
        if len(tau_history) < 2:  # fixed length, or one check: tau now and a chunk earlier
            n_all = sampler.iteration
            cut = n_all - min(int(self.kwargs["check_every"]), n_all // 4)
            tau_history = [self._tau(sampler, n_ens, upto=cut, skip=self._pilot_steps).tolist(),
                           self._tau(sampler, n_ens, skip=self._pilot_steps).tolist()]
        verdict = self._verdict(sampler, n_ens, post, tau_history, stopped_by)
        res = self._result(sampler, n_ens, post, coords, seed, config_hash, wall,
                           resumed_from, verdict)
        if isinstance(moves[-1][0], Independence):
            kw = self.kwargs
            res.meta["independence"] = {
                "share": float(kw["independence"]), "pilot": int(kw["independence_pilot"]),
                "refits": int(kw["independence_refits"]), "adaptive_steps": self._pilot_steps,
                "prior_share": float(kw["independence_prior_share"]),
                "components": int(kw["independence_components"]), **moves[-1][0].summary()}
        return res

    def _shape(self, ndim: int) -> tuple[int, int]:
        """Walkers per ensemble (made even) and the number of ensembles, validated."""
        kw = self.kwargs
        nwalk = int(kw["walkers"])
        if nwalk < 2 * ndim:  # never raised silently: the user asked for this many
            raise ConfigError("sampler.emcee.walkers", nwalk, f"at least 2 x ndim = {2 * ndim}")
        n_ens = int(kw["ensembles"])
        if n_ens < 1:
            raise ConfigError("sampler.emcee.ensembles", n_ens, "an integer >= 1")
        if kw["start"] not in ("prior", "optimum", "widened"):
            raise ConfigError("sampler.emcee.start", kw["start"],
                              "'prior', 'widened' or 'optimum'")
        if kw["moves"] not in ("stretch", "de"):
            raise ConfigError("sampler.emcee.moves", kw["moves"], "'stretch' or 'de'")
        share = float(kw["independence"])
        if not 0 <= share < 1:
            raise ConfigError("sampler.emcee.independence", share, "a share in [0, 1)")
        if int(kw["independence_components"]) < 1:
            raise ConfigError("sampler.emcee.advanced.independence_components",
                              kw["independence_components"], "an integer >= 1")
        if not 0 < float(kw["independence_prior_share"]) < 1:
            raise ConfigError("sampler.emcee.advanced.independence_prior_share",
                              kw["independence_prior_share"], "a share in (0, 1)")
        if share and not 10 <= int(kw["independence_pilot"]) < int(kw["steps"]):
            raise ConfigError("sampler.emcee.advanced.independence_pilot", kw["independence_pilot"],
                              f"an integer in [10, steps = {kw['steps']}) when independence > 0")
        refits = int(kw["independence_refits"])
        if share and (refits < 0 or (1 + refits) * int(kw["independence_pilot"])
                      >= int(kw["steps"])):
            raise ConfigError("sampler.emcee.advanced.independence_refits", refits,
                              "an integer >= 0 with (1 + refits) x independence_pilot < steps "
                              f"= {kw['steps']}")
        return nwalk + nwalk % 2, n_ens  # the red-blue moves split an ensemble in halves

    def _moves(self, n_ens: int, coords: WalkerCoordinates) -> list[tuple[Any, float]]:
        """The moves, each inside every ensemble separately (:mod:`eorinfer.samplers.moves`).

        With ``independence`` > 0 that share of the steps is an :class:`Independence` move
        (the block moves share the rest in their usual ratio); it acts as the first block move
        until :meth:`_pilot` freezes its proposals.
        """
        if self.kwargs["moves"] == "de":
            base: list[tuple[Any, float]] = [(DifferentialEvolution(n_ens), 0.8),
                                             (Snooker(n_ens), 0.2)]
        else:
            base = [(Stretch(n_ens), 1.0)]
        share = float(self.kwargs["independence"])
        if not share:
            return base
        post = coords.posterior

        def prior_logpdf(y: np.ndarray) -> np.ndarray:
            return np.asarray(post.priors.ln_prob(coords.to_x(y)), float) + coords.log_jacobian(y)

        move = Independence(n_ens, base[0][0],
                            lambda u: coords.to_walker(post.priors.rescale(u)), prior_logpdf,
                            float(self.kwargs["independence_prior_share"]),
                            components=int(self.kwargs["independence_components"]))
        return [(m, (1.0 - share) * w) for m, w in base] + [(move, share)]

    @property
    def _pilot_steps(self) -> int:
        """Steps before the independence proposals are final (0 without that move).

        The pilot plus ``independence_refits`` stages of the same length, each ending in a
        refit; all of it is adaptive and never kept.
        """
        if not self.kwargs["independence"]:
            return 0
        pilot, refits = (int(self.kwargs[k]) for k in ("independence_pilot", "independence_refits"))
        return pilot * (1 + refits)

    def _fit_windows(self) -> list[tuple[int, int]]:
        """(first, end) steps of the chain each successive proposal fit uses.

        The first fit uses the pilot's second half (block moves only); each refit uses the
        whole stage before it, run with the previous proposal, whose independence jumps have
        carried walkers across the posterior (onto a plateau the pilot's walkers may not
        have reached).
        """
        pilot, refits = (int(self.kwargs[k]) for k in ("independence_pilot", "independence_refits"))
        return [(pilot // 2, pilot)] + [(s * pilot, (s + 1) * pilot)
                                        for s in range(1, 1 + refits)]

    def _pilot(self, sampler: Any, state: Any, moves: list[tuple[Any, float]],
               save: Callable[[], object]) -> tuple[int, Any]:
        """Run the pilot (block moves only), freeze the independence proposals, refit them.

        Each ensemble's proposal is fitted to its own walkers over the pilot's second half,
        then refitted at the end of every refit stage to that stage's walkers
        (:meth:`_fit_windows`). The chain after the last fit is a time-homogeneous Markov
        chain; everything before it is inside the discarded burn-in (:meth:`_burn_thin`).
        A resumed run refits the same proposals from its checkpointed chain (the fit is
        deterministic). Returns the steps run and the state.
        """
        if not self._pilot_steps:
            return 0, state
        ran = 0
        for first, end in self._fit_windows():
            todo = max(0, end - sampler.iteration)
            if todo:
                last = time.perf_counter()
                for _ in sampler.sample(state, iterations=todo):
                    safe_point()
                    if time.perf_counter() - last > float(self.kwargs["checkpoint_every"]):
                        save()
                        last = time.perf_counter()
                state = sampler.get_last_sample()
                ran += todo
            moves[-1][0].freeze(sampler.get_chain()[first:end])
        return ran, state

    def _advance(self, sampler: Any, state: Any, post: Posterior, n_ens: int,
                 save: Callable[[], object], t0: float,
                 progress: bool) -> tuple[list[list[float]], str, int]:
        """Step in chunks of ``check_every`` until converged or a limit; checkpoint by time.

        Returns the tau history (one entry per check), why the run stopped and the steps run.
        """
        kw = self.kwargs
        steps, check = int(kw["steps"]), max(int(kw["check_every"]), 10)
        until = bool(kw["until_converged"])
        stopped_by = "steps" if until else "fixed length"
        ran, last = 0, time.perf_counter()
        schedule = check_schedule(check, steps)
        # a resumed chain redoes the checks it already passed (same chain prefix, same taus), so
        # that it checks, and stops, where the uninterrupted run does
        tau_history = self._past_taus(sampler, n_ens, schedule) if until else []
        pending_check = until and sampler.iteration in schedule[len(tau_history):]
        with _step_meter(progress, steps) as meter:
            return self._steps(sampler, state, n_ens, post, save, t0, (meter, progress),
                               schedule, tau_history, pending_check, (ran, last, stopped_by))

    def _steps(self, sampler: Any, state: Any, n_ens: int, post: Posterior,
               save: Callable[[], object], t0: float, shown: tuple[Any, bool],
               schedule: list[int], tau_history: list[list[float]], pending_check: bool,
               counters: tuple[int, float, str]) -> tuple[list[list[float]], str, int]:
        """The stepping loop of :meth:`_advance`.

        ``shown``: the progress bar (or None) and whether progress is shown at all.
        """
        kw = self.kwargs
        steps, every = int(kw["steps"]), float(kw["checkpoint_every"])
        max_wall = None if kw["max_wall_s"] is None else float(kw["max_wall_s"])
        until = bool(kw["until_converged"])
        ran, last, stopped_by = counters
        meter, progress = shown
        while sampler.iteration < steps or pending_check:
            if not pending_check:
                # checks at absolute lengths growing by 10 %: O(log n) checks, the same
                # lengths after a resume
                n = next(c for c in schedule if c > sampler.iteration) - sampler.iteration
                for _ in sampler.sample(state, iterations=n):
                    safe_point()
                    if meter:
                        meter(sampler.iteration)
                    if time.perf_counter() - last > every:
                        save()
                        last = time.perf_counter()
                state = sampler.get_last_sample()
                ran += n
            pending_check = False
            if not until:
                continue
            done = sampler.iteration
            thin = max(1, int(min(tau_history[-1]) / 20)) if tau_history else 1
            tau_history.append(self._tau(sampler, n_ens, thin=thin,
                                         skip=self._pilot_steps).tolist())
            if progress:
                line = (f"emcee: {done} steps x {n_ens} ensembles, tau_max = "
                        f"{max(tau_history[-1]):.0f} (needs < {done / kw['tau_factor']:.0f})")
                if meter:
                    meter.write(line)
                else:
                    print(line, file=sys.stderr, flush=True)
            # the cheap length criterion first: R-hat and ESS only once it holds
            if done > float(kw["tau_factor"]) * max(tau_history[-1]) and self._verdict(
                    sampler, n_ens, post, tau_history, "")["converged"]:
                return tau_history, "converged", ran
            if max_wall is not None and time.perf_counter() - t0 > max_wall:
                return tau_history, "wall_time", ran
        return tau_history, stopped_by, ran

    def _past_taus(self, sampler: Any, n_ens: int, schedule: list[int]) -> list[list[float]]:
        """The tau history of the checks before ``sampler.iteration`` (empty on a fresh run).

        Each is recomputed on the chain up to that check's length with that check's thinning,
        which is what the uninterrupted run computed there (the chain prefix is bitwise the
        same); none of them had converged, or the run would have stopped there.
        """
        history: list[list[float]] = []
        for c in schedule:
            if c >= sampler.iteration:
                break
            thin = max(1, int(min(history[-1]) / 20)) if history else 1
            history.append(self._tau(sampler, n_ens, upto=c, thin=thin,
                                     skip=self._pilot_steps).tolist())
        return history

    @staticmethod
    def _tau(sampler: Any, n_ens: int, upto: int | None = None, thin: int = 1,
             skip: int = 0) -> np.ndarray:
        """tau per parameter (steps; mean over ensembles) on the chain after its first fifth.

        ``skip``: never use the first ``skip`` steps (the independence move's pilot), unless
        that leaves fewer than half the steps.

        ``thin``: estimated on every ``thin``-th step and multiplied by ``thin`` (the
        convergence checks thin by a twentieth of the smallest tau of the previous check:
        the estimate changes by ~(thin / tau)^2 / 3, < 0.1 %, at a twentieth of the cost).
        """
        import emcee

        taus = []
        for chain in _ensembles(sampler.get_chain()[:upto], n_ens):
            chain = chain[thin - 1::thin]
            first, cut = chain.shape[0] // 5, -(-skip // thin)
            chain = chain[cut if first < cut <= chain.shape[0] // 2 else first:]
            with np.errstate(invalid="ignore", divide="ignore"):  # a stuck walker: NaN
                taus.append(thin * emcee.autocorr.integrated_time(chain, tol=0, quiet=True))
        tau = np.mean(np.asarray(taus, float), axis=0)
        return np.where(np.isfinite(tau), tau, float(sampler.iteration))

    def _burn_thin(self, n_steps: int, tau: np.ndarray) -> tuple[int, int]:
        burn = self.kwargs["burn"]
        if burn is None:
            burn = max(n_steps // 5, min(int(2 * np.max(tau)), n_steps // 2))
        # the independence move's pilot (an adaptive phase) is never kept
        burn = max(int(burn), min(self._pilot_steps, n_steps - 1))
        thin = self.kwargs["thin"]
        thin = max(1, int(np.min(tau) / 2)) if thin is None else int(thin)
        return int(burn), int(thin)

    def _verdict(self, sampler: Any, n_ens: int, post: Posterior,
                 tau_history: list[list[float]], stopped_by: str) -> dict[str, Any]:
        n_steps = sampler.iteration
        tau = np.asarray(tau_history[-1], float)
        burn, _ = self._burn_thin(n_steps, tau)
        # thinned by a quarter of the shortest tau: the ESS is unchanged, the cost much less
        step = max(1, int(np.min(tau) / 4))
        chains = _ensembles(sampler.get_chain(discard=burn, thin=step), n_ens)
        per = ensemble_diagnostics(chains, tau / step, post.priors.free_names)
        for d in per.values():
            d["tau"] *= step
        return mcmc_verdict(per, n_steps, n_ens, tau_history, self._criteria(), stopped_by)

    def _result(self, sampler: Any, n_ens: int, post: Posterior, coords: WalkerCoordinates,
                seed: int, config_hash: str, wall: float, resumed_from: int,
                verdict: dict[str, Any]) -> Result:
        n_steps = sampler.iteration
        tau = np.array([verdict["per_parameter"][n]["tau"] for n in post.priors.free_names])
        burn, thin = self._burn_thin(n_steps, tau)
        kept = sampler.get_chain(discard=burn, thin=thin)  # (draw, walker, p)
        # walker-major, ensemble by ensemble (the walkers of ensemble k are a block)
        y = np.swapaxes(kept, 0, 1).reshape(-1, kept.shape[2])
        samples = coords.to_x(y)
        lpf = (np.swapaxes(sampler.get_log_prob(discard=burn, thin=thin), 0, 1).reshape(-1)
               - coords.log_jacobian(y))
        prior = np.asarray(post.priors.ln_prob(samples), float)
        n = samples.shape[0]
        nwalk = sampler.nwalkers // n_ens
        meta = {"wall_s": wall, "n_calls": int(post.n_calls), "tau": tau.tolist(),
                "burn": burn, "thin": thin, "n_steps": n_steps, "walkers": nwalk,
                "ensembles": n_ens, "acceptance": float(np.mean(sampler.acceptance_fraction)),
                "converged": bool(verdict["converged"]), "convergence": verdict,
                "convergence_rule": ("between-ensemble rank-normalised split-R-hat, bulk/tail "
                                     "ESS, tau stability and n_steps > "
                                     f"{self.kwargs['tau_factor']:g} max(tau)"),
                "log_space": [nm for nm, m in zip(post.priors.free_names, coords.mask) if m],
                "resumed_from_step": int(resumed_from)}
        return Result(samples=samples, weights=np.full(n, 1.0 / n), log_likelihood=lpf - prior,
                      log_prior=prior, param_names=post.priors.free_names, sampler="emcee",
                      n_chains=nwalk * n_ens, seed=seed, config_hash=config_hash,
                      meta=meta)


def _sampler_class() -> Any:
    """:class:`emcee.EnsembleSampler` with a direct vectorised log-probability call.

    emcee 3.1.6's ``compute_log_prob`` turns a vectorised result into floats one element
    at a time while looking for blobs (about 0.1 ms per call for 64 walkers, 5-8 % of a
    step here). The log target here returns a float array and no blobs, so that path is
    ``np.asarray``; emcee's checks (no infinite or NaN position, no NaN log probability) are
    kept, and a pool or named parameters go to emcee's own method.
    """
    import emcee

    class Sampler(emcee.EnsembleSampler):  # type: ignore[misc]
        def compute_log_prob(self, coords: np.ndarray) -> tuple[np.ndarray, Any]:
            if not self.vectorize or self.params_are_named:
                return super().compute_log_prob(coords)
            if not np.all(np.isfinite(coords)):
                return super().compute_log_prob(coords)  # emcee raises its ValueError
            lp = np.asarray(self.log_prob_fn(coords), dtype=float).reshape(-1)
            if lp.shape != (coords.shape[0],):
                raise ValueError(f"the log probability of {coords.shape[0]} walkers has "
                                 f"{lp.size} values")
            if np.any(np.isnan(lp)):
                raise ValueError("Probability function returned NaN")
            return lp, None

    return Sampler


def _backend() -> Any:
    """emcee's in-memory backend, its storage grown geometrically.

    emcee's ``Backend.grow`` concatenates the whole chain with the new space at every
    ``sample`` call, i.e. at every convergence check: a copy of the whole chain (150 MB at
    25000 steps of 128 walkers) each time. This one reserves half as much again when it runs
    out; what is stored and read is the same (emcee reads ``chain[:iteration]``).
    """
    import emcee

    class Backend(emcee.backends.Backend):  # type: ignore[misc]
        def grow(self, ngrow: int, blobs: Any) -> None:
            need = self.iteration + int(ngrow)
            if blobs is None and len(self.chain) >= need:
                return
            super().grow(max(need, need + len(self.chain) // 2) - self.iteration, blobs)

    return Backend()


class _NoMeter:
    """Stands for a progress bar where there is none: false, and a no-op context."""

    def __bool__(self) -> bool:
        return False

    def __enter__(self) -> None:
        return None

    def __exit__(self, *exc: object) -> None:
        return None


def _step_meter(progress: bool, steps: int) -> Any:
    """A tqdm bar over emcee's steps when progress is on and stderr is a terminal.

    The convergence lines are written above the bar; without one they go to stderr as they
    are (one per check, in logs and under ``--json``).
    """
    from eorinfer.utils.console import progress_bars, progress_meter

    if progress and progress_bars(sys.stderr):
        return progress_meter("emcee", steps, unit="step")
    return _NoMeter()


def check_schedule(check: int, steps: int) -> list[int]:
    """The chain lengths at which emcee's convergence is checked.

    ``check``, then growing by ``max(check, length // 10)`` up to ``steps``: absolute lengths,
    so that a resumed run checks at the same lengths as an uninterrupted one.
    """
    out, at = [], 0
    while at < steps:
        at = min(at + max(check, at // 10), steps)
        out.append(at)
    return out


def _ensembles(chain: np.ndarray, n_ens: int) -> np.ndarray:
    """(draw, n_ens * walker, p) -> (n_ens, draw, walker, p), a view."""
    n, n_all, p = chain.shape
    return np.swapaxes(chain.reshape(n, n_ens, n_all // n_ens, p), 0, 1)


def _save_checkpoint(path: Path, sampler: Any, n_ens: int,
                     log_mask: np.ndarray | None = None, n_calls: int | None = None) -> None:
    """Write every ensemble's chain so far atomically (:mod:`~eorinfer.samplers.emcee_h5`).

    ``n_calls``: the likelihood calls of the saved steps (a resumed run adds its own).
    """
    import emcee

    b = sampler.backend
    it = b.iteration
    # the generator's state after the last completed step (an interrupt can land mid-step,
    # after some of the next step's draws): a resumed run then repeats the uninterrupted one
    state = b.random_state if it and b.random_state is not None else sampler.random_state
    write_ensembles(path, b.chain[:it], b.log_prob[:it], b.accepted, n_ens, state,
                    emcee.__version__, log_mask, n_calls)


def _restore(path: Path, n_ens: int, nwalk: int, ndim: int,
             log_mask: np.ndarray) -> tuple[Any, int]:
    """The checkpointed chain as an in-memory emcee backend, checked against this run.

    Also returns the likelihood calls of its steps (0 from a checkpoint that did not record
    them: the resumed run then reports the calls it made itself).
    """
    got = read_ensembles(path)
    backend = _backend()
    if got["iteration"] == 0:  # killed before the first step: start afresh
        return backend, 0
    chain = got["chain"]
    if got["n_ens"] != n_ens or chain.shape[1:] != (n_ens * nwalk, ndim):
        raise InputError(f"{path} holds {got['n_ens']} ensemble(s) of "
                         f"{chain.shape[1] // got['n_ens']} walkers in {chain.shape[2]} "
                         f"dimensions, this run needs {n_ens} of {(nwalk, ndim)}; start again "
                         "without --resume")
    stored = got["log_mask"]
    if stored is not None and not np.array_equal(stored, log_mask):
        raise InputError(f"{path} was walked with log coordinates {stored.tolist()}, "
                         f"this run uses {log_mask.tolist()} (sampler.emcee.advanced.log_space "
                         "changed); start again without --resume")
    backend.reset(n_ens * nwalk, ndim)
    backend.chain, backend.log_prob = chain, got["log_prob"]
    backend.accepted, backend.iteration = got["accepted"], got["iteration"]
    backend.random_state = got["random_state"]
    return backend, int(got.get("n_calls") or 0)
