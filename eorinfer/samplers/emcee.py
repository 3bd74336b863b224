"""emcee adapter (the only module that imports emcee).

The chain is checkpointed every ``checkpoint_every`` seconds (and at the end) into
``emcee.h5`` in the output folder, in the layout of emcee's ``HDFBackend`` (group ``mcmc``; read
it with ``emcee.backends.HDFBackend(path, read_only=True)``). Each checkpoint is written to a
temporary file and renamed, so a killed run leaves the previous complete checkpoint (emcee's own
HDFBackend writes in place, step by step, which both costs milliseconds per step and can leave a
damaged file when killed mid-write). ``resume=True`` continues the chain to the target length.

Walker coordinates: with ``log_space=True`` (the default) a parameter with a log-uniform prior
is walked in y = ln x, where its prior is flat; the target density in y carries the Jacobian
|dx/dy| = x. The stretch move is invariant under affine maps only, so a posterior spread over
decades of x (a log-uniform prior the data constrain from one side) mixes far faster in ln x.
The checkpoint stores y; the result and its log densities are in x.

Burn-in and thinning default to 2 max(tau) and
max(1, min(tau) / 2) from the integrated autocorrelation time tau, and the run is called
converged when the chain is longer than 50 max(tau).
"""

from __future__ import annotations

import os
import time
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from eorinfer.errors import InputError
from eorinfer.inference.priors import PriorSet
from eorinfer.results.result import Result
from eorinfer.samplers.base import Posterior, Sampler, checkpoint_path
from eorinfer.samplers.start import find_start
from eorinfer.utils.console import ProgressLine, progress_bars
from eorinfer.utils.interrupt import checkpoint_on_interrupt
from eorinfer.utils.io import atomic_write_with

CONVERGENCE_TAUS = 50


class EmceeSampler(Sampler):
    """Affine-invariant ensemble MCMC (Foreman-Mackey et al. 2013).

    ``default_kwargs``: ``walkers`` (>= 2 ndim), ``steps`` (target length per walker),
    ``burn`` / ``thin`` (None: from tau), ``checkpoint_every`` (s), ``moves`` ("stretch" or
    "de": differential evolution with a snooker share, ter Braak & Vrugt 2008),
    ``log_space`` (walk log-uniform parameters in ln x; see the module docstring).

    References
    ----------
    Foreman-Mackey D., Hogg D. W., Lang D., Goodman J., 2013, PASP 125, 306.
    Goodman J., Weare J., 2010, CAMCoS 5, 65.
    """

    name: ClassVar[str] = "emcee"
    default_kwargs: ClassVar[dict[str, Any]] = {"walkers": 32, "steps": 3000, "burn": None,
                                                "thin": None, "checkpoint_every": 30.0,
                                                "moves": "stretch", "log_space": True}

    def run(self, likelihood: Any, priors: PriorSet, *, seed: int = 0,
            outdir: str | os.PathLike[str] | None = None, resume: bool = False,
            pool: Any = None, progress: bool = False, config_hash: str = "") -> Result:
        """Run (or resume) the chain; see :meth:`Sampler.run`."""
        import emcee

        post = Posterior(likelihood, priors)
        coords = WalkerCoordinates(post, bool(self.kwargs["log_space"]))
        ndim = post.ndim
        nwalk = int(self.kwargs["walkers"])
        if nwalk < 2 * ndim:  # never raised silently: the user asked for this many
            from eorinfer.errors import ConfigError

            raise ConfigError("sampler.emcee.walkers", nwalk, f"at least 2 x ndim = {2 * ndim}")
        steps = int(self.kwargs["steps"])
        path = checkpoint_path(outdir, "emcee.h5")
        backend = emcee.backends.Backend()
        done = 0
        if resume and path is not None and path.is_file():
            backend = _load_checkpoint(path)
            done = backend.iteration
            if backend.shape != (nwalk, ndim):
                raise RuntimeError(f"{path} holds a chain of shape {backend.shape}, this run "
                                   f"needs {(nwalk, ndim)}")
            stored = getattr(backend, "log_mask", None)
            if stored is not None and not np.array_equal(stored, coords.mask):
                raise InputError(f"{path} was walked with log coordinates {stored.tolist()}, "
                                 f"this run uses {coords.mask.tolist()} "
                                 "(sampler.emcee.log_space changed); start again without "
                                 "--resume")
        moves = None
        if self.kwargs["moves"] == "de":
            moves = [(emcee.moves.DEMove(), 0.8), (emcee.moves.DESnookerMove(), 0.2)]
        elif self.kwargs["moves"] != "stretch":
            from eorinfer.errors import ConfigError

            raise ConfigError("sampler.emcee.moves", self.kwargs["moves"], "'stretch' or 'de'")
        sampler = emcee.EnsembleSampler(nwalk, ndim, coords, pool=pool,
                                        backend=backend, vectorize=pool is None, moves=moves)
        rng = np.random.default_rng(seed)
        t0 = time.perf_counter()
        if done:
            start = sampler.get_last_sample()
        else:
            start = coords.to_walker(find_start(post, nwalk, rng))
            sampler.random_state = np.random.RandomState(seed).get_state()  # noqa: NPY002
        remaining = max(steps - done, 0)
        calls_before = post.n_calls
        every = float(self.kwargs["checkpoint_every"])
        last = time.perf_counter()
        if remaining:
            with checkpoint_on_interrupt(
                    lambda: path and (_save_checkpoint(path, sampler, coords.mask) or path)):
                bar = progress and progress_bars()
                ticker = ProgressLine("emcee steps", remaining) if progress and not bar else None
                for k, _ in enumerate(sampler.sample(start, iterations=remaining, progress=bar)):
                    if ticker is not None:
                        ticker(k + 1)
                    if path is not None and time.perf_counter() - last > every:
                        _save_checkpoint(path, sampler, coords.mask)
                        last = time.perf_counter()
            if path is not None:
                _save_checkpoint(path, sampler, coords.mask)
        wall = time.perf_counter() - t0
        if pool is not None:  # the workers' calls are not counted here
            post.n_calls = calls_before + nwalk * remaining
        return self._result(sampler, post, coords, seed, config_hash, wall, done)

    def _result(self, sampler: Any, post: Posterior, coords: WalkerCoordinates, seed: int,
                config_hash: str, wall: float, resumed_from: int) -> Result:
        chain = sampler.get_chain()
        n_steps = chain.shape[0]
        tau = np.asarray(sampler.get_autocorr_time(tol=0, quiet=True), float)
        tau_max = float(np.nanmax(tau)) if np.any(np.isfinite(tau)) else float(n_steps)
        tau_min = float(np.nanmin(tau)) if np.any(np.isfinite(tau)) else 1.0
        burn = self.kwargs["burn"]
        burn = int(min(2 * tau_max, n_steps // 2)) if burn is None else int(burn)
        thin = self.kwargs["thin"]
        thin = max(1, int(tau_min / 2)) if thin is None else int(thin)
        kept = sampler.get_chain(discard=burn, thin=thin)  # (draw, walker, p)
        lp = sampler.get_log_prob(discard=burn, thin=thin)
        walked = np.swapaxes(kept, 0, 1).reshape(-1, kept.shape[2])
        samples = coords.to_x(walked)
        lpf = np.swapaxes(lp, 0, 1).reshape(-1) - coords.log_jacobian(walked)
        prior = np.asarray(post.priors.ln_prob(samples), float)
        n = samples.shape[0]
        meta = {"wall_s": wall, "n_calls": int(post.n_calls), "tau": tau.tolist(),
                "burn": burn, "thin": thin, "n_steps": n_steps, "walkers": kept.shape[1],
                "acceptance": float(np.mean(sampler.acceptance_fraction)),
                "converged": bool(n_steps > CONVERGENCE_TAUS * tau_max),
                "convergence_rule": f"n_steps > {CONVERGENCE_TAUS} max(tau)",
                "log_space": [n for n, m in zip(post.priors.free_names, coords.mask) if m],
                "resumed_from_step": int(resumed_from)}
        return Result(samples=samples, weights=np.full(n, 1.0 / n), log_likelihood=lpf - prior,
                      log_prior=prior, param_names=post.priors.free_names, sampler="emcee",
                      n_chains=kept.shape[1], seed=seed, config_hash=config_hash, meta=meta)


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


def _save_checkpoint(path: Path, sampler: Any, log_mask: np.ndarray | None = None) -> None:
    """Write the chain so far atomically, in emcee's HDFBackend layout."""
    import emcee
    import h5py

    b = sampler.backend
    it = b.iteration

    def _write(tmp: Path) -> None:
        with h5py.File(tmp, "w") as f:
            g = f.create_group("mcmc")
            g.attrs["version"] = emcee.__version__
            g.attrs["nwalkers"] = b.nwalkers
            g.attrs["ndim"] = b.ndim
            g.attrs["has_blobs"] = False
            g.attrs["iteration"] = it
            if log_mask is not None:
                g.attrs["eorinfer_log_mask"] = np.asarray(log_mask, dtype=np.int8)
            g.create_dataset("accepted", data=b.accepted)
            g.create_dataset("chain", data=b.chain[:it], maxshape=(None, b.nwalkers, b.ndim))
            g.create_dataset("log_prob", data=b.log_prob[:it], maxshape=(None, b.nwalkers))
            for i, v in enumerate(sampler.random_state):
                g.attrs[f"random_state_{i}"] = v

    atomic_write_with(path, _write)


def _load_checkpoint(path: Path) -> Any:
    """An in-memory emcee backend holding the checkpointed chain."""
    import emcee

    try:
        hdf = emcee.backends.HDFBackend(str(path), name="mcmc", read_only=True)
        nwalk, ndim = hdf.shape
        mem = emcee.backends.Backend()
        mem.reset(nwalk, ndim)
        mem.chain = np.array(hdf.get_chain())
        mem.log_prob = np.array(hdf.get_log_prob())
        mem.accepted = np.array(hdf.accepted)
        mem.iteration = int(hdf.iteration)
        mem.random_state = hdf.random_state
        with hdf.open() as f:
            stored = f["mcmc"].attrs.get("eorinfer_log_mask")
        mem.log_mask = None if stored is None else np.asarray(stored, dtype=bool)
    except (OSError, KeyError, AttributeError) as exc:
        raise InputError(f"cannot resume from {str(path)!r}: {exc}; start again without "
                         "--resume") from exc
    return mem
