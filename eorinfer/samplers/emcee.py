"""emcee adapter (the only module that imports emcee).

Several independent ensembles, run to convergence
-------------------------------------------------
By default ``ensembles = 4`` independent ensembles of ``walkers`` walkers each are started
over-dispersed (``start = "prior"``: every walker a prior draw) and run in chunks of
``check_every`` steps until the convergence verdict of
:mod:`eorinfer.results.convergence` holds (between-ensemble rank-normalised split-R-hat <
``rhat_max``, bulk and tail ESS >= ``ess_min``, tau stable to ``tau_rtol`` between checks,
length > ``tau_factor`` tau_max), or ``steps`` (now a maximum) or ``max_wall_s`` is reached.
``until_converged = False`` runs exactly ``steps`` steps (the verdict is still computed and
stored). Walkers of one ensemble are not independent chains (an ensemble that collapsed onto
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

Burn-in and thinning default to max(n_steps / 5, min(2 max(tau), n_steps / 2)) and
max(1, min(tau) / 2) from the integrated autocorrelation time tau (averaged over ensembles).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from eorinfer.config.inference import SamplerConfig
from eorinfer.errors import ConfigError, InputError
from eorinfer.inference.priors import PriorSet
from eorinfer.products.result import Result
from eorinfer.results.convergence import ensemble_diagnostics, mcmc_verdict
from eorinfer.samplers.base import Posterior, Sampler, checkpoint_path
from eorinfer.samplers.start import find_start
from eorinfer.utils.interrupt import checkpoint_on_interrupt
from eorinfer.utils.io import atomic_write_with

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
    ln x), and the verdict's thresholds ``rhat_max``, ``ess_min``, ``tau_factor``,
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
        import emcee

        kw = self.kwargs
        post = Posterior(likelihood, priors)
        coords = WalkerCoordinates(post, bool(kw["log_space"]))
        ndim = post.ndim
        nwalk = int(kw["walkers"])
        if nwalk < 2 * ndim:  # never raised silently: the user asked for this many
            raise ConfigError("sampler.emcee.walkers", nwalk, f"at least 2 x ndim = {2 * ndim}")
        nwalk += nwalk % 2  # the stretch move splits the ensemble in two halves
        n_ens = int(kw["ensembles"])
        if n_ens < 1:
            raise ConfigError("sampler.emcee.ensembles", n_ens, "an integer >= 1")
        if kw["start"] not in ("prior", "optimum", "widened"):
            raise ConfigError("sampler.emcee.start", kw["start"],
                              "'prior', 'widened' or 'optimum'")
        steps = int(kw["steps"])
        check = max(int(kw["check_every"]), 10)
        path = checkpoint_path(outdir, "emcee.h5")
        backends = [emcee.backends.Backend() for _ in range(n_ens)]
        done = 0
        if resume and path is not None and path.is_file():
            backends = _load_checkpoint(path)
            shapes = {b.shape for b in backends if getattr(b, "iteration", 0)}
            if len(backends) != n_ens or shapes - {(nwalk, ndim)}:
                raise InputError(f"{path} holds {len(backends)} ensemble(s) of shape "
                                 f"{sorted(shapes)}, this run needs {n_ens} of "
                                 f"{(nwalk, ndim)}; start again without --resume")
            stored = getattr(backends[0], "log_mask", None)
            if stored is not None and not np.array_equal(stored, coords.mask):
                raise InputError(f"{path} was walked with log coordinates {stored.tolist()}, "
                                 f"this run uses {coords.mask.tolist()} "
                                 "(sampler.emcee.log_space changed); start again without "
                                 "--resume")
        moves: Any = None
        if kw["moves"] == "de":
            moves = [(emcee.moves.DEMove(), 0.8), (emcee.moves.DESnookerMove(), 0.2)]
        elif kw["moves"] != "stretch":
            raise ConfigError("sampler.emcee.moves", kw["moves"], "'stretch' or 'de'")
        samplers = [emcee.EnsembleSampler(nwalk, ndim, coords, pool=pool, backend=b,
                                          vectorize=pool is None, moves=moves)
                    for b in backends]
        done = min(s.iteration for s in samplers)
        rng = np.random.default_rng(seed)
        t0 = time.perf_counter()
        fresh = coords.to_walker(np.stack(self._start(post, nwalk, n_ens, rng)))
        states: list[Any] = []
        for k, s in enumerate(samplers):
            if s.iteration:
                states.append(s.get_last_sample())
            else:
                states.append(fresh[k])
                s.random_state = np.random.RandomState(  # noqa: NPY002 - emcee's own RNG
                    int(rng.integers(0, 2**31 - 1)) + k).get_state()
        calls_before = post.n_calls
        resumed_from = max(s.iteration for s in samplers)  # steps restored (longest ensemble)
        every = float(kw["checkpoint_every"])
        max_wall = None if kw["max_wall_s"] is None else float(kw["max_wall_s"])
        last = time.perf_counter()
        until = bool(kw["until_converged"])
        tau_history: list[list[float]] = []
        stopped_by = "fixed length" if not until else "steps"
        ran = 0
        with checkpoint_on_interrupt(
                lambda: path and (_save_checkpoint(path, samplers, coords.mask) or path)):
            while done < steps:
                # every ensemble advances to the same length, chunk by chunk (a killed run
                # leaves ensembles of nearly equal length in its checkpoint)
                n = min(check, steps - done)
                for k, s in enumerate(samplers):
                    todo = done + n - s.iteration
                    if todo <= 0:
                        continue
                    for _ in s.sample(states[k], iterations=todo):
                        if path is not None and time.perf_counter() - last > every:
                            _save_checkpoint(path, samplers, coords.mask)
                            last = time.perf_counter()
                    states[k] = s.get_last_sample()
                done += n
                ran += n
                if until:
                    tau_history.append(self._tau(samplers).tolist())
                    long_enough = done > float(kw["tau_factor"]) * max(tau_history[-1])
                    if progress:
                        import sys

                        print(f"emcee: {done} steps x {n_ens} ensembles, tau_max = "
                              f"{max(tau_history[-1]):.0f} "
                              f"(needs < {done / kw['tau_factor']:.0f})",
                              file=sys.stderr, flush=True)
                    # the cheap length criterion first: R-hat and ESS only once it holds
                    if long_enough and self._verdict(samplers, post, tau_history,
                                                     "")["converged"]:
                        stopped_by = "converged"
                        break
                    if max_wall is not None and time.perf_counter() - t0 > max_wall:
                        stopped_by = "wall_time"
                        break
        if path is not None:
            _save_checkpoint(path, samplers, coords.mask)
        wall = time.perf_counter() - t0
        if pool is not None:  # the workers' calls are not counted here
            post.n_calls = calls_before + nwalk * n_ens * ran
        if not until or len(tau_history) < 2:
            n_all = samplers[0].iteration
            cut = n_all - min(check, n_all // 4)
            tau_history = [self._tau(samplers, upto=cut).tolist(), self._tau(samplers).tolist()]
        verdict = self._verdict(samplers, post, tau_history, stopped_by)
        return self._result(samplers, post, coords, seed, config_hash, wall,
                            resumed_from, verdict)

    def _start(self, post: Posterior, nwalk: int, n_ens: int,
               rng: np.random.Generator) -> list[np.ndarray]:
        """Starting positions (in x) of every ensemble, each shape (nwalk, ndim)."""
        if self.kwargs["start"] in ("optimum", "widened"):
            ball = find_start(post, nwalk * n_ens, rng)
            if self.kwargs["start"] == "widened":
                ball = self._widen(post, ball, rng)
            return [ball[k * nwalk:(k + 1) * nwalk] for k in range(n_ens)]
        out = []
        for _ in range(n_ens):
            got = np.empty((0, post.ndim))
            for _ in range(50):
                draws = post.priors.sample(4 * nwalk, rng)
                ok = np.isfinite(np.asarray(post.log_posterior(draws), float))
                got = np.vstack([got, draws[ok]])
                if got.shape[0] >= nwalk:
                    break
            if got.shape[0] < nwalk:
                raise RuntimeError("fewer than one prior draw in 50 has a finite posterior; "
                                   "check the priors and data, or use "
                                   "sampler.emcee.start = 'optimum'")
            out.append(got[:nwalk])
        return out

    @staticmethod
    def _widen(post: Posterior, ball: np.ndarray, rng: np.random.Generator,
               factor: float = 10.0) -> np.ndarray:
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
            ok = np.isfinite(np.asarray(post.log_posterior(cand), float))
            out[idx[ok]] = cand[ok]
            todo[idx[ok]] = False
        return out

    @staticmethod
    def _tau(samplers: list[Any], upto: int | None = None) -> np.ndarray:
        """tau per parameter (mean over ensembles) on the chain after its first fifth."""
        import emcee

        taus = []
        for s in samplers:
            chain = s.get_chain()
            chain = chain[:upto] if upto is not None else chain
            with np.errstate(invalid="ignore", divide="ignore"):  # a stuck walker: NaN
                taus.append(emcee.autocorr.integrated_time(chain[chain.shape[0] // 5:], tol=0,
                                                           quiet=True))
        tau = np.mean(np.asarray(taus, float), axis=0)
        return np.where(np.isfinite(tau), tau, float(samplers[0].iteration))

    def _burn_thin(self, n_steps: int, tau: np.ndarray) -> tuple[int, int]:
        burn = self.kwargs["burn"]
        if burn is None:
            burn = max(n_steps // 5, min(int(2 * np.max(tau)), n_steps // 2))
        thin = self.kwargs["thin"]
        thin = max(1, int(np.min(tau) / 2)) if thin is None else int(thin)
        return int(burn), int(thin)

    def _verdict(self, samplers: list[Any], post: Posterior, tau_history: list[list[float]],
                 stopped_by: str) -> dict[str, Any]:
        n_steps = samplers[0].iteration
        tau = np.asarray(tau_history[-1], float)
        burn, _ = self._burn_thin(n_steps, tau)
        # thinned by a quarter of the shortest tau: the ESS is unchanged, the cost much less
        step = max(1, int(np.min(tau) / 4))
        chains = np.stack([s.get_chain(discard=burn, thin=step) for s in samplers])
        per = ensemble_diagnostics(chains, tau / step, post.priors.free_names)
        for d in per.values():
            d["tau"] *= step
        return mcmc_verdict(per, n_steps, len(samplers), tau_history, self._criteria(),
                            stopped_by)

    def _result(self, samplers: list[Any], post: Posterior, coords: WalkerCoordinates,
                seed: int, config_hash: str, wall: float, resumed_from: int,
                verdict: dict[str, Any]) -> Result:
        n_steps = samplers[0].iteration
        tau = np.array([verdict["per_parameter"][n]["tau"] for n in post.priors.free_names])
        burn, thin = self._burn_thin(n_steps, tau)
        walked, lps = [], []
        for s in samplers:
            kept = s.get_chain(discard=burn, thin=thin)  # (draw, walker, p)
            walked.append(np.swapaxes(kept, 0, 1).reshape(-1, kept.shape[2]))
            lps.append(np.swapaxes(s.get_log_prob(discard=burn, thin=thin), 0, 1).reshape(-1))
        y = np.concatenate(walked)
        samples = coords.to_x(y)
        lpf = np.concatenate(lps) - coords.log_jacobian(y)
        prior = np.asarray(post.priors.ln_prob(samples), float)
        n = samples.shape[0]
        nwalk = samplers[0].nwalkers
        meta = {"wall_s": wall, "n_calls": int(post.n_calls), "tau": tau.tolist(),
                "burn": burn, "thin": thin, "n_steps": n_steps, "walkers": nwalk,
                "ensembles": len(samplers),
                "acceptance": float(np.mean([s.acceptance_fraction for s in samplers])),
                "converged": bool(verdict["converged"]), "convergence": verdict,
                "convergence_rule": ("between-ensemble rank-normalised split-R-hat, bulk/tail "
                                     "ESS, tau stability and n_steps > "
                                     f"{self.kwargs['tau_factor']:g} max(tau)"),
                "log_space": [nm for nm, m in zip(post.priors.free_names, coords.mask) if m],
                "resumed_from_step": int(resumed_from)}
        return Result(samples=samples, weights=np.full(n, 1.0 / n), log_likelihood=lpf - prior,
                      log_prior=prior, param_names=post.priors.free_names, sampler="emcee",
                      n_chains=nwalk * len(samplers), seed=seed, config_hash=config_hash,
                      meta=meta)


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


def _group(k: int) -> str:
    return "mcmc" if k == 0 else f"mcmc_{k}"


def _save_checkpoint(path: Path, samplers: list[Any], log_mask: np.ndarray | None = None) -> None:
    """Write every ensemble's chain so far atomically, in emcee's HDFBackend layout."""
    import emcee
    import h5py

    def _write(tmp: Path) -> None:
        with h5py.File(tmp, "w") as f:
            for k, sampler in enumerate(samplers):
                b = sampler.backend
                it = b.iteration
                g = f.create_group(_group(k))
                g.attrs["version"] = emcee.__version__
                g.attrs["nwalkers"] = b.nwalkers
                g.attrs["ndim"] = b.ndim
                g.attrs["has_blobs"] = False
                g.attrs["iteration"] = it
                g.attrs["eorinfer_n_ensembles"] = len(samplers)
                if log_mask is not None:
                    g.attrs["eorinfer_log_mask"] = np.asarray(log_mask, dtype=np.int8)
                g.create_dataset("accepted", data=b.accepted)
                g.create_dataset("chain", data=b.chain[:it],
                                 maxshape=(None, b.nwalkers, b.ndim))
                g.create_dataset("log_prob", data=b.log_prob[:it], maxshape=(None, b.nwalkers))
                for i, v in enumerate(sampler.random_state):
                    g.attrs[f"random_state_{i}"] = v

    atomic_write_with(path, _write)


def _load_checkpoint(path: Path) -> list[Any]:
    """In-memory emcee backends holding the checkpointed chain of every ensemble."""
    import emcee
    import h5py

    out = []
    try:
        with h5py.File(path, "r") as f:
            n_ens = int(f["mcmc"].attrs.get("eorinfer_n_ensembles", 1))
        for k in range(n_ens):
            with h5py.File(path, "r") as f:
                started = int(f[_group(k)].attrs.get("iteration", 0)) > 0
            if not started:  # killed before this ensemble took a step: it starts afresh
                out.append(emcee.backends.Backend())
                continue
            hdf = emcee.backends.HDFBackend(str(path), name=_group(k), read_only=True)
            nwalk, ndim = hdf.shape
            mem = emcee.backends.Backend()
            mem.reset(nwalk, ndim)
            mem.chain = np.array(hdf.get_chain())
            mem.log_prob = np.array(hdf.get_log_prob())
            mem.accepted = np.array(hdf.accepted)
            mem.iteration = int(hdf.iteration)
            mem.random_state = hdf.random_state
            with hdf.open() as f:
                stored = f[_group(k)].attrs.get("eorinfer_log_mask")
            mem.log_mask = None if stored is None else np.asarray(stored, dtype=bool)
            out.append(mem)
    except (OSError, KeyError, AttributeError) as exc:
        raise InputError(f"cannot resume from {str(path)!r}: {exc}; start again without "
                         "--resume") from exc
    return out
