"""One immutable result type for MCMC and nested-sampling runs."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.utils.random import SeedLike, as_rng

#: The schema: (name, dtype, shape, meaning). It generates the docstring of :class:`Result`.
RESULT_SCHEMA: tuple[tuple[str, str, str, str], ...] = (
    ("samples", "float64", "(n, p)", "posterior samples (emcee: chain-major, burn-in removed "
     "and thinned; dynesty: every dead and live point, see weights)"),
    ("weights", "float64", "(n,)", "normalised importance weights (all equal for emcee)"),
    ("log_likelihood", "float64", "(n,)", "ln L of each sample"),
    ("log_prior", "float64", "(n,)", "ln prior of each sample"),
    ("param_names", "str", "(p,)", "names of the sampled parameters"),
    ("sampler", "str", "()", "'emcee' or 'dynesty'"),
    ("n_chains", "int", "()", "independent chains (emcee walkers; 1 for dynesty)"),
    ("logz", "float", "()", "ln evidence (NaN for emcee)"),
    ("logzerr", "float", "()", "its error (NaN for emcee)"),
    ("seed", "int", "()", "seed of the run"),
    ("config_hash", "str", "()", "hash of the resolved configuration ('' if none)"),
    ("logl_birth", "float64", "(n,)", "nested runs: ln L of the contour each point was born "
     "in (-inf: drawn from the prior); None otherwise"),
    ("nlive", "int64", "(n,)", "nested runs: live points when each point died; None otherwise"),
    ("run_id", "int64", "(n,)", "nested runs: the independent run (0 .. runs-1) of each point; "
     "None otherwise"),
    ("meta", "dict", "-", "wall_s, n_calls, tau, acceptance, converged, convergence (the "
     "verdict, eorinfer.results.convergence), burn, thin, ..."),
)


def _schema_doc() -> str:
    lines = ["Attributes", "----------"]
    for name, dtype, shape, meaning in RESULT_SCHEMA:
        lines.append(f"{name} : {dtype}, shape {shape}")
        lines.append(f"    {meaning}")
    return "\n    ".join(lines)


@dataclass(frozen=True, eq=False)
class Result:
    """The posterior of one sampler run (frozen: assigning a field raises)."""

    samples: FloatArray
    weights: FloatArray
    log_likelihood: FloatArray
    log_prior: FloatArray
    param_names: tuple[str, ...]
    sampler: str
    n_chains: int = 1
    logz: float = float("nan")
    logzerr: float = float("nan")
    seed: int = 0
    config_hash: str = ""
    meta: dict[str, Any] = field(default_factory=dict)
    logl_birth: FloatArray | None = None
    nlive: np.ndarray | None = None
    run_id: np.ndarray | None = None

    def __post_init__(self) -> None:
        s = np.asarray(self.samples, float)
        n = s.shape[0]
        for name in ("weights", "log_likelihood", "log_prior"):
            arr = np.asarray(getattr(self, name), float)
            if arr.shape != (n,):
                raise ValueError(f"Result.{name} has shape {arr.shape}, expected ({n},)")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        if s.ndim != 2 or s.shape[1] != len(self.param_names):
            raise ValueError(f"Result.samples has shape {s.shape} for {len(self.param_names)} "
                             "parameters")
        for name, kind in (("logl_birth", float), ("nlive", np.int64), ("run_id", np.int64)):
            value = getattr(self, name)
            if value is None:
                continue
            arr = np.array(value, kind)
            if arr.shape != (n,):
                raise ValueError(f"Result.{name} has shape {arr.shape}, expected ({n},)")
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)
        s.setflags(write=False)
        object.__setattr__(self, "samples", s)
        object.__setattr__(self, "param_names", tuple(self.param_names))

    @property
    def is_weighted(self) -> bool:
        """True if the weights are not all equal (nested sampling)."""
        return bool(np.ptp(self.weights) > 0)

    @property
    def has_birth_contours(self) -> bool:
        """True if every point's birth contour and live-point count are stored (nested runs)."""
        return self.logl_birth is not None and self.nlive is not None

    def mean(self) -> FloatArray:
        """Weighted posterior mean, shape (p,)."""
        return self.weights @ self.samples

    def cov(self) -> FloatArray:
        """Weighted posterior covariance, shape (p, p)."""
        d = self.samples - self.mean()
        return (d * self.weights[:, None]).T @ d / (1.0 - np.sum(self.weights**2))

    def std(self) -> FloatArray:
        """Posterior standard deviations, shape (p,)."""
        return np.sqrt(np.diag(self.cov()))

    def equal_weight(self, rng: SeedLike = None) -> FloatArray:
        """Equal-weight samples, shape (n, p).

        The samples themselves if unweighted, else a systematic resample (seeded by ``rng``,
        default the run's seed).
        """
        if not self.is_weighted:
            return np.asarray(self.samples)
        return self.samples[self.equal_weight_index(rng)]

    def equal_weight_index(self, rng: SeedLike = None, size: int | None = None) -> np.ndarray:
        """Indices of a systematic equal-weight resample of the weighted samples.

        Parameters
        ----------
        rng : seed or Generator, optional
            Default the run's seed.
        size : int, optional
            Draws (default n, the number of weighted samples).

        Returns
        -------
        ndarray of int, shape (size,)
            In random order.
        """
        gen = as_rng(self.seed if rng is None else rng)
        n = self.samples.shape[0]
        m = n if size is None else int(size)
        cdf = np.cumsum(self.weights)
        cdf /= cdf[-1]
        pos = (gen.uniform() + np.arange(m)) / m
        idx = np.minimum(np.searchsorted(cdf, pos), n - 1)
        return gen.permutation(idx)

    def ess(self) -> float:
        """Kish effective sample size of the weights (n for equal weights)."""
        return float(1.0 / np.sum(self.weights**2))

    def reported_ess(self) -> float:
        """The effective sample size eorinfer reports for the run (a number of draws).

        The smallest per-parameter bulk ESS of the stored verdict (for nested runs the size
        equivalent to the replicate-run MC errors), capped at the Kish ESS; the Kish ESS where
        the verdict holds none.
        """
        per = (self.meta.get("convergence") or {}).get("per_parameter") or {}
        sizes = [float(d.get("ess_bulk", np.nan)) for d in per.values() if isinstance(d, dict)]
        sizes = [x for x in sizes if np.isfinite(x) and x > 0]
        return min([*sizes, self.ess()]) if sizes else self.ess()

    def column(self, name: str) -> FloatArray:
        """Samples of one parameter, shape (n,)."""
        return self.samples[:, self.param_names.index(name)]


Result.__doc__ = (Result.__doc__ or "") + "\n\n    " + _schema_doc()


def verdict_of(meta: dict[str, Any]) -> dict[str, Any]:
    """The stored verdict of a result's meta, or an explicit 'unknown (not converged)' one."""
    conv = meta.get("convergence")
    if isinstance(conv, dict) and "converged" in conv:
        return conv
    return {"converged": False, "reasons": ["no convergence diagnostics stored with this "
                                            "result"], "per_parameter": {}}
