"""The interface shared by all global 21 cm signal models.

Every model declares its parameters (:class:`ParamSpec`: name, default, unit, physical
bounds) and evaluates delta T_b(nu) in mK on any frequency grid, for one parameter vector
(shape (n_param,) -> (n_freq,)) or a batch (shape (n_batch, n_param) -> (n_batch, n_freq)).
:meth:`SignalModel.evaluate` also returns turning points, tau_e and histories where the model
has them.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError

NU21_MHZ = 1420.405751768


def freq_to_z(freq_mhz: FloatArray | float) -> FloatArray:
    """Redshift of the 21 cm line observed at ``freq_mhz``."""
    return NU21_MHZ / np.asarray(freq_mhz, dtype=float) - 1.0


def z_to_freq(z: FloatArray | float) -> FloatArray:
    """Observed frequency in MHz of the 21 cm line emitted at redshift ``z``."""
    return NU21_MHZ / (1.0 + np.asarray(z, dtype=float))


@dataclass(frozen=True)
class ParamSpec:
    """One model parameter.

    Attributes
    ----------
    name : str
    default : float
    unit : str
    lower, upper : float
        Physical domain (inclusive unless ``open_lower`` / ``open_upper``).
    doc : str
    """

    name: str
    default: float
    unit: str = ""
    lower: float = -np.inf
    upper: float = np.inf
    doc: str = ""
    open_lower: bool = False
    open_upper: bool = False

    def check(self, value: float, field_prefix: str = "signal.params") -> None:
        """Raise :class:`ConfigError` if ``value`` is outside the physical domain."""
        lo_ok = value > self.lower if self.open_lower else value >= self.lower
        hi_ok = value < self.upper if self.open_upper else value <= self.upper
        if not (np.isfinite(value) and lo_ok and hi_ok):
            lo = "(" if self.open_lower else "["
            hi = ")" if self.open_upper else "]"
            raise ConfigError(f"{field_prefix}.{self.name}", value,
                              f"a value in {lo}{self.lower}, {self.upper}{hi} {self.unit}".strip())


@dataclass(frozen=True)
class SignalOutput:
    """What a full evaluation of a signal model returns.

    Attributes
    ----------
    freq_mhz : ndarray, shape (n_freq,)
    dtb_mk : ndarray, shape (n_freq,)
    turning_points : dict
        ``{"B": (nu_mhz, dtb_mk) or None, "C": ..., "D": ...}``.
    tau_e : float or None
        Thomson optical depth (physical model only).
    histories : dict of str -> ndarray
        ``z`` and e.g. ``J_alpha``, ``T_K``, ``T_S``, ``Q``, ``x_e`` on that grid.
    """

    freq_mhz: FloatArray
    dtb_mk: FloatArray
    turning_points: dict[str, tuple[float, float] | None]
    tau_e: float | None = None
    histories: dict[str, FloatArray] = field(default_factory=dict)


class SignalModel(ABC):
    """Base class of global 21 cm models.

    Subclasses set ``name`` and ``params`` and implement :meth:`_dtb`.
    """

    name: str = "signal"
    params: tuple[ParamSpec, ...] = ()

    @property
    def param_names(self) -> tuple[str, ...]:
        """Parameter names in the order of ``theta``."""
        return tuple(p.name for p in self.params)

    @property
    def defaults(self) -> dict[str, float]:
        """Default parameter values."""
        return {p.name: p.default for p in self.params}

    @property
    def units(self) -> dict[str, str]:
        """Units of the parameters."""
        return {p.name: p.unit for p in self.params}

    @property
    def bounds(self) -> dict[str, tuple[float, float]]:
        """Physical domain of each parameter."""
        return {p.name: (p.lower, p.upper) for p in self.params}

    def theta_from(self, values: Mapping[str, float] | None = None,
                   field_prefix: str = "signal.params") -> FloatArray:
        """Parameter vector from a (partial) name -> value mapping; missing take defaults.

        Raises
        ------
        ConfigError
            On an unknown name or a value outside the physical domain.
        """
        values = dict(values or {})
        unknown = [k for k in values if k not in self.param_names]
        if unknown:
            raise ConfigError(f"{field_prefix}.{unknown[0]}", values[unknown[0]],
                              f"a parameter of the {self.name!r} model: "
                              f"{', '.join(self.param_names)}")
        theta = np.array([float(values.get(p.name, p.default)) for p in self.params])
        self.check(theta, field_prefix)
        return theta

    def check(self, theta: FloatArray, field_prefix: str = "signal.params") -> None:
        """Raise :class:`ConfigError` if any parameter is outside its domain."""
        theta = np.atleast_2d(theta)
        for row in theta:
            for spec, value in zip(self.params, row, strict=True):
                spec.check(float(value), field_prefix)

    def __call__(self, freq_mhz: FloatArray, theta: FloatArray) -> FloatArray:
        """delta T_b in mK, shape (n_freq,) or (n_batch, n_freq)."""
        freq = np.asarray(freq_mhz, dtype=float)
        if np.any(freq <= 0):
            raise ConfigError("freq_mhz", float(freq.min()), "frequencies > 0 MHz")
        theta = np.asarray(theta, dtype=float)
        if theta.ndim == 1:
            return self._dtb(freq, theta[None, :])[0]
        return self._dtb(freq, theta)

    @abstractmethod
    def _dtb(self, freq_mhz: FloatArray, theta: FloatArray) -> FloatArray:
        """delta T_b in mK for a batch, theta shape (n_batch, n_param) -> (n_batch, n_freq)."""

    def evaluate(self, freq_mhz: FloatArray, theta: FloatArray | Mapping[str, float] | None = None
                 ) -> SignalOutput:
        """Full evaluation: spectrum, turning points, tau_e and histories.

        The base implementation gives the spectrum and turning points found on a fine
        frequency grid; physical models override it to add histories and tau_e.
        """
        if theta is None or isinstance(theta, Mapping):
            theta = self.theta_from(theta)
        dtb = self(freq_mhz, theta)
        return SignalOutput(freq_mhz=np.asarray(freq_mhz, float), dtb_mk=dtb,
                            turning_points=self.turning_points(theta))

    def turning_points(self, theta: FloatArray) -> dict[str, tuple[float, float] | None]:
        """Turning points B, C, D found on a fine grid (subclasses may do better)."""
        return {"B": None, "C": None, "D": None}

    def describe(self) -> dict[str, Any]:
        """Parameter table for documentation and ``--json`` output."""
        return {p.name: {"default": p.default, "unit": p.unit, "lower": p.lower,
                         "upper": p.upper, "doc": p.doc} for p in self.params}
