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
        # Fast paths: all-uniform / normal vectors.
        self._kinds = [type(p).__name__ for p in free]

    @property
    def ndim(self) -> int:
        """Number of sampled (non-fixed) parameters."""
        return len(self.free_names)

    @property
    def log_uniform_mask(self) -> np.ndarray:
        """Which sampled parameters have a log-uniform prior, bool array of shape (ndim,)."""
        return np.array([isinstance(p, LogUniform) for p in self._free], dtype=bool)

    def full(self, x: FloatArray) -> FloatArray:
        """Insert the fixed values: (..., ndim) -> (..., n_names)."""
        x = np.asarray(x, float)
        out = np.broadcast_to(self._template, x.shape[:-1] + self._template.shape).copy()
        out[..., self._free_idx] = x
        return out

    def rescale(self, u: FloatArray) -> FloatArray:
        """Unit cube -> sampled parameters, shape (..., ndim) (dynesty's prior transform)."""
        u = np.asarray(u, float)
        out = np.empty_like(u)
        for j, p in enumerate(self._free):
            out[..., j] = p.rescale(u[..., j])
        return out

    def ln_prob(self, x: FloatArray) -> FloatArray:
        """Joint log prior density of sampled vectors, shape (...,) (emcee's log prior)."""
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
