"""Priors: one :class:`PriorSet` gives both samplers their prior.

Each :class:`Prior` has ``sample(size, rng)``, ``rescale(u)`` (unit cube -> value, for
dynesty's prior transform) and ``ln_prob(x)`` (normalised log density, for emcee's log
posterior). :class:`PriorSet` orders them after the likelihood's parameter names and removes
fixed parameters from the sampled vector, so that emcee and dynesty cannot disagree about
the prior.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy import special

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError
from eorinfer.utils.random import SeedLike, as_rng


class Prior(ABC):
    """A one-dimensional prior distribution."""

    @abstractmethod
    def rescale(self, u: FloatArray) -> FloatArray:
        """Map unit-cube values ``u`` in [0, 1] to parameter values (inverse CDF)."""

    @abstractmethod
    def ln_prob(self, x: FloatArray) -> FloatArray:
        """Normalised log density at ``x`` (``-inf`` outside the support)."""

    def sample(self, size: int, rng: SeedLike = None) -> FloatArray:
        """``size`` independent draws, shape (size,)."""
        return self.rescale(as_rng(rng).uniform(size=size))

    @property
    def is_fixed(self) -> bool:
        """True for a fixed (delta) prior."""
        return False

    @property
    def bounds(self) -> tuple[float, float]:
        """Support of the prior."""
        return (-math.inf, math.inf)


@dataclass(frozen=True)
class Uniform(Prior):
    """Uniform on [min, max]."""

    min: float
    max: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.min) and np.isfinite(self.max) and self.min < self.max):
            raise ConfigError("prior.min", self.min, f"a finite value < max = {self.max}")

    def rescale(self, u: FloatArray) -> FloatArray:  # noqa: D102
        return self.min + (self.max - self.min) * np.asarray(u, float)

    def ln_prob(self, x: FloatArray) -> FloatArray:  # noqa: D102
        x = np.asarray(x, float)
        inside = (x >= self.min) & (x <= self.max)
        return np.where(inside, -math.log(self.max - self.min), -np.inf)

    @property
    def bounds(self) -> tuple[float, float]:  # noqa: D102
        return (self.min, self.max)


@dataclass(frozen=True)
class LogUniform(Prior):
    """Uniform in ln x on [min, max], min > 0."""

    min: float
    max: float

    def __post_init__(self) -> None:
        if not (0 < self.min < self.max and np.isfinite(self.max)):
            raise ConfigError("prior.min", self.min, f"a value in (0, max = {self.max})")

    def rescale(self, u: FloatArray) -> FloatArray:  # noqa: D102
        lo, hi = math.log(self.min), math.log(self.max)
        return np.exp(lo + (hi - lo) * np.asarray(u, float))

    def ln_prob(self, x: FloatArray) -> FloatArray:  # noqa: D102
        x = np.asarray(x, float)
        inside = (x >= self.min) & (x <= self.max)
        with np.errstate(divide="ignore", invalid="ignore"):
            val = -np.log(np.where(inside, x, 1.0)) - math.log(math.log(self.max / self.min))
        return np.where(inside, val, -np.inf)

    @property
    def bounds(self) -> tuple[float, float]:  # noqa: D102
        return (self.min, self.max)


@dataclass(frozen=True)
class Normal(Prior):
    """Normal with mean ``mean`` and standard deviation ``sd`` > 0."""

    mean: float
    sd: float

    def __post_init__(self) -> None:
        if not (self.sd > 0 and np.isfinite(self.sd) and np.isfinite(self.mean)):
            raise ConfigError("prior.sd", self.sd, "a finite value > 0")

    def rescale(self, u: FloatArray) -> FloatArray:  # noqa: D102
        return self.mean + self.sd * math.sqrt(2.0) * special.erfinv(
            2.0 * np.asarray(u, float) - 1.0)

    def ln_prob(self, x: FloatArray) -> FloatArray:  # noqa: D102
        z = (np.asarray(x, float) - self.mean) / self.sd
        return -0.5 * z * z - math.log(self.sd) - 0.5 * math.log(2 * math.pi)

    def sample(self, size: int, rng: SeedLike = None) -> FloatArray:  # noqa: D102
        return self.mean + self.sd * as_rng(rng).standard_normal(size)


@dataclass(frozen=True)
class Fixed(Prior):
    """A parameter held at ``value`` (removed from the sampled vector)."""

    value: float

    def rescale(self, u: FloatArray) -> FloatArray:  # noqa: D102
        return np.full(np.shape(u), self.value)

    def ln_prob(self, x: FloatArray) -> FloatArray:  # noqa: D102
        return np.where(np.asarray(x, float) == self.value, 0.0, -np.inf)

    @property
    def is_fixed(self) -> bool:  # noqa: D102
        return True

    @property
    def bounds(self) -> tuple[float, float]:  # noqa: D102
        return (self.value, self.value)


class PriorSet:
    """Independent priors on named parameters, ordered like the likelihood's parameters.

    Parameters
    ----------
    names : sequence of str
        All parameters of the likelihood, in the order of its ``theta``.
    priors : mapping of str -> Prior
        One prior per name (fixed ones included).

    Raises
    ------
    ConfigError
        If a parameter has no prior, or a prior names an unknown parameter.

    Notes
    -----
    ``free_names`` are the non-fixed parameters: the vector the samplers explore.
    :meth:`full` inserts the fixed values to give the likelihood's vector.
    """

    def __init__(self, names: Sequence[str], priors: Mapping[str, Prior]) -> None:
        names = tuple(names)
        missing = [n for n in names if n not in priors]
        if missing:
            raise ConfigError(f"priors.{missing[0]}", None,
                              "a prior for every free parameter, e.g. "
                              f"[priors.{missing[0]}] dist = \"uniform\", min = ..., max = ... "
                              f"(parameters: {', '.join(names)})")
        unknown = [n for n in priors if n not in names]
        if unknown:
            raise ConfigError(f"priors.{unknown[0]}", "", f"a parameter of the model: "
                              f"{', '.join(names)}")
        self.names = names
        self.priors = {n: priors[n] for n in names}
        self.free_names = tuple(n for n in names if not self.priors[n].is_fixed)
        self._free_idx = np.array([i for i, n in enumerate(names)
                                   if not self.priors[n].is_fixed], dtype=int)
        self._template = np.array([p.value if p.is_fixed else np.nan  # type: ignore[attr-defined]
                                   for p in self.priors.values()], float)
        free = [self.priors[n] for n in self.free_names]
        self._free = free
        self.has_fixed = len(free) < len(names)
        self._vector = _VectorPriors(free)

    @property
    def ndim(self) -> int:
        """Number of sampled (non-fixed) parameters."""
        return len(self.free_names)

    @property
    def log_uniform_mask(self) -> np.ndarray:
        """Which sampled parameters have a log-uniform prior, bool array of shape (ndim,)."""
        return np.array([isinstance(p, LogUniform) for p in self._free], dtype=bool)

    def full(self, x: FloatArray) -> FloatArray:
        """Insert the fixed values: (..., ndim) -> (..., n_names); ``x`` itself if none."""
        x = np.asarray(x, float)
        if not self.has_fixed:
            return x
        out = np.broadcast_to(self._template, x.shape[:-1] + self._template.shape).copy()
        out[..., self._free_idx] = x
        return out

    def rescale(self, u: FloatArray) -> FloatArray:
        """Unit cube -> sampled parameters, shape (..., ndim) (dynesty's prior transform)."""
        return self._vector.rescale(np.asarray(u, float))

    def ln_prob(self, x: FloatArray) -> FloatArray:
        """Joint log prior density of sampled vectors, shape (...,) (emcee's log prior)."""
        return self._vector.ln_prob(np.asarray(x, float))

    def rescale_reference(self, u: FloatArray) -> FloatArray:
        """:meth:`rescale` by one call per prior (the reference the vector path is tested on)."""
        u = np.asarray(u, float)
        out = np.empty_like(u)
        for j, p in enumerate(self._free):
            out[..., j] = p.rescale(u[..., j])
        return out

    def ln_prob_reference(self, x: FloatArray) -> FloatArray:
        """:meth:`ln_prob` by one call per prior (the reference the vector path is tested on)."""
        x = np.asarray(x, float)
        total = np.zeros(x.shape[:-1])
        for j, p in enumerate(self._free):
            total = total + p.ln_prob(x[..., j])
        return total

    def sample(self, size: int, rng: SeedLike = None) -> FloatArray:
        """Independent draws of the sampled vector, shape (size, ndim)."""
        gen = as_rng(rng)
        return np.column_stack([p.sample(size, gen) for p in self._free]) if self._free \
            else np.empty((size, 0))

    def bounds(self) -> FloatArray:
        """Support of each sampled parameter, shape (ndim, 2)."""
        return np.array([p.bounds for p in self._free], float).reshape(-1, 2)

    def describe(self) -> dict[str, dict[str, float | str]]:
        """The resolved priors as plain values (for provenance)."""
        out: dict[str, dict[str, float | str]] = {}
        for name, p in self.priors.items():
            entry: dict[str, float | str] = {"dist": type(p).__name__.lower()}
            entry.update({k: float(v) for k, v in vars(p).items()})
            out[name] = entry
        return out


class _VectorPriors:
    """Uniform, log-uniform and normal priors evaluated as whole vectors.

    The priors of each kind are gathered into index and parameter arrays once, so a call does
    a few array operations however many parameters there are; any other :class:`Prior`
    subclass is evaluated by its own method. An all-uniform (or all-log-uniform) set is one
    fused expression.
    """

    def __init__(self, free: Sequence[Prior]) -> None:
        self.ndim = len(free)
        self.others = [(j, p) for j, p in enumerate(free)
                       if type(p) not in (Uniform, LogUniform, Normal)]
        uni = [j for j, p in enumerate(free) if type(p) is Uniform]
        log = [j for j, p in enumerate(free) if type(p) is LogUniform]
        nor = [j for j, p in enumerate(free) if type(p) is Normal]
        self.uni, self.log, self.nor = (np.array(i, dtype=int) for i in (uni, log, nor))
        lo = np.array([free[j].min for j in uni + log], float)  # type: ignore[attr-defined]
        hi = np.array([free[j].max for j in uni + log], float)  # type: ignore[attr-defined]
        k = len(uni)
        self.u_lo, self.u_span = lo[:k], hi[:k] - lo[:k]
        self.l_lo = np.log(lo[k:])
        self.l_span = np.log(hi[k:]) - self.l_lo
        self.n_mean = np.array([free[j].mean for j in nor], float)  # type: ignore[attr-defined]
        self.n_sd = np.array([free[j].sd for j in nor], float)  # type: ignore[attr-defined]
        self.lo_all = np.full(self.ndim, -np.inf)
        self.hi_all = np.full(self.ndim, np.inf)
        box = np.concatenate([self.uni, self.log]).astype(int)
        self.lo_all[box], self.hi_all[box] = lo, hi
        # the constant part of ln p: uniform -ln(span), log-uniform -ln ln(max/min), normal
        self.const = float(-np.sum(np.log(self.u_span)) - np.sum(np.log(self.l_span))
                           - np.sum(np.log(self.n_sd)) - 0.5 * len(nor) * math.log(2 * math.pi))
        self.all_uniform = k == self.ndim
        self.all_log = len(log) == self.ndim and self.ndim > 0

    def rescale(self, u: FloatArray) -> FloatArray:
        if self.all_uniform:
            return self.u_lo + self.u_span * u
        if self.all_log:
            return np.exp(self.l_lo + self.l_span * u)
        out = np.empty_like(u)
        if self.uni.size:
            out[..., self.uni] = self.u_lo + self.u_span * u[..., self.uni]
        if self.log.size:
            out[..., self.log] = np.exp(self.l_lo + self.l_span * u[..., self.log])
        if self.nor.size:
            out[..., self.nor] = self.n_mean + self.n_sd * math.sqrt(2.0) * special.erfinv(
                2.0 * u[..., self.nor] - 1.0)
        for j, p in self.others:
            out[..., j] = p.rescale(u[..., j])
        return out

    def ln_prob(self, x: FloatArray) -> FloatArray:
        # one bounds test over the whole vector (unbounded entries have -inf/inf limits)
        inside = ((x >= self.lo_all) & (x <= self.hi_all)).all(axis=-1)
        if self.all_uniform:
            if x.ndim == 1:
                return np.float64(self.const if inside else -np.inf)
            return np.where(inside, self.const, -np.inf)
        total = self.const
        if self.log.size:
            # outside the support the value is replaced by -inf below; the floor keeps log finite
            total = total - np.log(np.maximum(x[..., self.log], 1e-300)).sum(axis=-1)
        if self.nor.size:
            z = (x[..., self.nor] - self.n_mean) / self.n_sd
            total = total - 0.5 * (z * z).sum(axis=-1)
        for j, p in self.others:
            total = total + p.ln_prob(x[..., j])
        return np.where(inside, total, -np.inf)


def prior_from_spec(spec: object, field: str) -> Prior:
    """Build a :class:`Prior` from a :class:`~eorinfer.config.inference.PriorSpec`.

    Parameters
    ----------
    spec : PriorSpec
        ``dist`` and its keys.
    field : str
        Dotted name for error messages, e.g. ``"priors.zJ"``.

    Returns
    -------
    Prior
    """
    dist = spec.dist  # type: ignore[attr-defined]
    try:
        if dist == "uniform":
            return Uniform(spec.min, spec.max)  # type: ignore[attr-defined]
        if dist == "loguniform":
            return LogUniform(spec.min, spec.max)  # type: ignore[attr-defined]
        if dist == "normal":
            return Normal(spec.mean, spec.sd)  # type: ignore[attr-defined]
        if dist == "fixed":
            return Fixed(float(spec.value))  # type: ignore[attr-defined]
    except ConfigError as exc:
        raise ConfigError(f"{field}.{exc.field.split('.')[-1]}", exc.value, exc.allowed) from exc
    except TypeError as exc:
        raise ConfigError(field, dist, f"the keys that dist = {dist!r} needs") from exc
    raise ConfigError(f"{field}.dist", dist, "uniform, loguniform, normal or fixed")
