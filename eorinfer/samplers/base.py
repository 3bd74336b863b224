"""The sampler interface: one PriorSet and one likelihood in, one Result out.

:class:`Posterior` builds both the log posterior (emcee) and the prior transform + log
likelihood pair (dynesty) from the same :class:`~eorinfer.inference.priors.PriorSet`, so the
two samplers cannot disagree about the prior. It is a plain picklable object (for process
pools) that counts its likelihood calls.
"""

from __future__ import annotations

import os
from abc import ABC, abstractmethod
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.inference.priors import PriorSet
from eorinfer.products.result import Result
from eorinfer.utils.interrupt import raise_pending


class Posterior:
    """Likelihood + prior on the sampled (non-fixed) parameters.

    Parameters
    ----------
    likelihood : object
        With ``param_names`` and ``log_likelihood(theta (B, P)) -> (B,)``.
    priors : PriorSet
        Must be built on ``likelihood.param_names``.
    """

    def __init__(self, likelihood: Any, priors: PriorSet) -> None:
        if tuple(priors.names) != tuple(likelihood.param_names):
            raise ValueError(f"priors are on {priors.names}, the likelihood has "
                             f"{likelihood.param_names}")
        self.likelihood = likelihood
        self.priors = priors
        self.n_calls = 0

    @property
    def ndim(self) -> int:
        """Dimension of the sampled vector."""
        return self.priors.ndim

    def log_like(self, x: FloatArray) -> FloatArray | float:
        """ln L of sampled vector(s) x, shape (ndim,) or (B, ndim)."""
        raise_pending()  # an interrupt that C code swallowed stops the sampler here
        x = np.asarray(x, float)
        self.n_calls += 1 if x.ndim == 1 else x.shape[0]
        return self.likelihood.log_likelihood(self.priors.full(x))

    def log_prior(self, x: FloatArray) -> FloatArray | float:
        """ln prior of sampled vector(s)."""
        out = self.priors.ln_prob(np.asarray(x, float))
        return float(out) if np.ndim(out) == 0 else out

    def log_posterior(self, x: FloatArray) -> FloatArray | float:
        """ln prior + ln L; the likelihood is not called outside the prior support."""
        x = np.asarray(x, float)
        lp = np.atleast_1d(self.priors.ln_prob(x))
        out = np.full(lp.shape, -np.inf)
        ok = np.isfinite(lp)
        if np.any(ok):
            xx = np.atleast_2d(x)[ok]
            out[ok] = lp[ok] + np.asarray(self.log_like(xx))
        out = np.where(np.isfinite(out), out, -np.inf)
        return float(out[0]) if x.ndim == 1 else out

    def prior_transform(self, u: FloatArray) -> FloatArray:
        """Unit cube -> sampled vector (dynesty)."""
        return self.priors.rescale(u)

    def __call__(self, x: FloatArray) -> FloatArray | float:
        """Alias of :meth:`log_posterior` (emcee's log_prob_fn)."""
        return self.log_posterior(x)


class BatchLogLike:
    """A posterior's vectorised log-likelihood for a library: (n, ndim) -> (n,).

    Non-finite values become ``floor`` (``-inf`` for nautilus; UltraNest needs a finite
    ``-1e300``). A class, not a closure, so that it pickles into a library's pool.
    """

    def __init__(self, post: Posterior, floor: float = -np.inf) -> None:
        self.post = post
        self.floor = float(floor)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """ln L of each row of ``x`` (n, ndim), shape (n,)."""
        out = np.asarray(self.post.log_like(np.asarray(x, float)), float).reshape(-1)
        return np.where(np.isfinite(out), out, self.floor)


class BatchTransform:
    """A posterior's vectorised prior transform: unit cube (n, ndim) -> parameters (n, ndim)."""

    def __init__(self, post: Posterior) -> None:
        self.post = post

    def __call__(self, u: np.ndarray) -> np.ndarray:
        """The parameters of each unit-cube row of ``u`` (n, ndim), shape (n, ndim)."""
        return np.asarray(self.post.prior_transform(np.asarray(u, float)), float)


class Sampler(ABC):
    """A sampler adapter: class-level ``default_kwargs`` and one ``run`` method."""

    name: ClassVar[str] = ""
    default_kwargs: ClassVar[dict[str, Any]] = {}

    def __init__(self, **kwargs: Any) -> None:
        unknown = [k for k in kwargs if k not in self.default_kwargs]
        if unknown:
            from eorinfer.errors import ConfigError

            raise ConfigError(f"sampler.{self.name}.{unknown[0]}", kwargs[unknown[0]],
                              f"one of {', '.join(sorted(self.default_kwargs))}")
        self.kwargs = {**self.default_kwargs, **kwargs}

    @abstractmethod
    def run(self, likelihood: Any, priors: PriorSet, *, seed: int = 0,
            outdir: str | os.PathLike[str] | None = None, resume: bool = False,
            pool: Any = None, progress: bool = False, config_hash: str = "") -> Result:
        """Sample the posterior and return a :class:`~eorinfer.products.result.Result`.

        Parameters
        ----------
        likelihood : object
            ``param_names`` and a batch ``log_likelihood``.
        priors : PriorSet
            On ``likelihood.param_names``.
        seed : int
            Seed of the run.
        outdir : path, optional
            Folder of the checkpoint / streamed chain.
        resume : bool
            Continue from the checkpoint in ``outdir``.
        pool : object, optional
            With ``map`` (see :mod:`eorinfer.samplers.pool`).
        progress : bool
            Show a progress bar.
        config_hash : str
            Stored in the result.
        """


def checkpoint_path(outdir: str | os.PathLike[str] | None, filename: str) -> Path | None:
    """``outdir / filename`` (folder created), or None without an outdir."""
    if outdir is None:
        return None
    p = Path(outdir)
    p.mkdir(parents=True, exist_ok=True)
    return p / filename
