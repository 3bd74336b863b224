"""The interface shared by all global 21 cm signal models.

Every model declares its parameters (:class:`ParamSpec`: name, default, unit, physical
bounds) and evaluates delta T_b(nu) in mK on any frequency grid, for one parameter vector
(shape (n_param,) -> (n_freq,)) or a batch (shape (n_batch, n_param) -> (n_batch, n_freq)).
:meth:`SignalModel.evaluate` also returns turning points, tau_e and histories where the model
has them.
"""

from __future__ import annotations

import operator
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError
from eorinfer.signal.turning import DEFAULT_SEARCH_MHZ, find_turning_points, search_grid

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


class SignalModel:
    """Base class of global 21 cm models: the public contract of a signal model.

    A subclass sets ``name`` and ``params`` (a tuple of :class:`ParamSpec`: names, defaults,
    units, bounds) and implements :meth:`dtb` for one parameter vector; it may also implement
    :meth:`dtb_batch` for a batch (the default loops over :meth:`dtb`). The built-in models
    implement the batch kernel ``_dtb`` instead, which :meth:`dtb` and :meth:`dtb_batch` use.
    See docs/extending.md.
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

    def _domain(self) -> tuple[FloatArray, FloatArray]:
        """Closed bounds (open ones moved inward by one ulp), cached per ``params`` tuple.

        The cache also holds the bounds as Python lists (for the one-vector check).
        """
        cache = getattr(self, "_domain_cache", None)
        if cache is None or cache[0] is not self.params:
            lo = np.array([np.nextafter(p.lower, np.inf) if p.open_lower else p.lower
                           for p in self.params], dtype=float)
            hi = np.array([np.nextafter(p.upper, -np.inf) if p.open_upper else p.upper
                           for p in self.params], dtype=float)
            cache = (self.params, lo, hi, lo.tolist(), hi.tolist())
            self._domain_cache = cache
        return cache[1], cache[2]

    def _check_batch(self, theta: FloatArray, field_prefix: str = "signal.params") -> None:
        """Fast domain check of a (n_batch, n_param) batch; raises for the first bad value."""
        lo, hi = self._domain()
        if theta.shape[0] == 1:
            row = theta[0].tolist()
            cache = self._domain_cache
            ok = all(map(operator.le, cache[3], row)) and all(map(operator.le, row, cache[4]))
        else:
            ok = bool(((theta >= lo) & (theta <= hi)).all())
        if ok:
            return
        bad = ~((theta >= lo) & (theta <= hi))
        row_i, col = np.argwhere(bad)[0]
        self.params[col].check(float(theta[row_i, col]), field_prefix)
        raise ConfigError(f"{field_prefix}.{self.params[col].name}",  # pragma: no cover
                          float(theta[row_i, col]), "a finite value")

    def _check_theta(self, theta: FloatArray) -> None:
        """Shape and physical domain of theta (n_param,) or (n_batch, n_param).

        The one-vector case (the common one) compares Python floats with the cached bounds,
        which is several times cheaper than array comparisons; NaN fails both comparisons.
        """
        n = len(self.params)
        if theta.ndim == 1 and theta.shape[0] == n:
            cache = getattr(self, "_domain_cache", None)
            if cache is None or cache[0] is not self.params:
                self._domain()
                cache = self._domain_cache
            row = theta.tolist()
            if all(map(operator.le, cache[3], row)) and all(map(operator.le, row, cache[4])):
                return
            self._check_batch(theta[None, :])
        elif theta.ndim == 2 and theta.shape[1] == n:
            self._check_batch(theta)
        else:
            raise InputError(f"the {self.name!r} model takes theta of shape "
                             f"({n},) or (n_batch, {n}) [{', '.join(self.param_names)}]; "
                             f"got {theta.shape}")

    def _check_freq(self, freq: FloatArray) -> None:
        """Frequencies must be a 1-D array of finite values > 0 MHz (last good grid cached)."""
        key = freq.tobytes()
        if freq.ndim == 1 and key == getattr(self, "_freq_ok", None):
            return
        if freq.ndim != 1:
            raise InputError(f"freq_mhz must be 1-D, got shape {freq.shape}")
        good = (freq > 0) & np.isfinite(freq)
        if not good.all():
            raise ConfigError("freq_mhz", float(freq[~good][0]), "finite frequencies > 0 MHz")
        self._freq_ok = key

    def __call__(self, freq_mhz: FloatArray, theta: FloatArray, *,
                 check: bool = True) -> FloatArray:
        """delta T_b in mK on any frequency grid.

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Observed frequencies in MHz (> 0).
        theta : ndarray, shape (n_param,) or (n_batch, n_param)
            Parameters in the order of :attr:`param_names`.
        check : bool
            Check the frequencies and the physical domain of ``theta`` (cheap; turn off only
            inside loops whose inputs are already validated).

        Returns
        -------
        ndarray, shape (n_freq,) or (n_batch, n_freq)

        Raises
        ------
        ConfigError
            On frequencies <= 0 MHz or parameters outside their physical domain.
        InputError
            If ``theta`` does not have ``n_param`` entries in its last axis.
        """
        freq = np.asarray(freq_mhz, dtype=float)
        theta = np.asarray(theta, dtype=float)
        if check:
            self._check_freq(freq)
            self._check_theta(theta)
        if theta.ndim == 1:
            if type(self).dtb is not SignalModel.dtb:
                return _checked_row(self, self.dtb(freq, theta), freq.size)
            return self._dtb(freq, theta[None, :])[0]
        return self._dtb(freq, theta)

    def dtb(self, freq_mhz: FloatArray, theta: FloatArray) -> FloatArray:
        """delta T_b in mK for one parameter vector (the method a plug-in implements).

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Observed frequencies in MHz (finite, > 0; already checked).
        theta : ndarray, shape (n_param,)
            Parameters in the order of :attr:`param_names`, inside their bounds.

        Returns
        -------
        ndarray, shape (n_freq,)
            delta T_b in mK.
        """
        cls = type(self)
        if cls._dtb is SignalModel._dtb and cls.dtb_batch is SignalModel.dtb_batch:
            raise NotImplementedError(f"{cls.__name__} must implement dtb(freq_mhz, theta)")
        theta = np.asarray(theta, dtype=float)
        return self._dtb(np.asarray(freq_mhz, dtype=float), theta[None, :])[0]

    def dtb_batch(self, freq_mhz: FloatArray, theta: FloatArray) -> FloatArray:
        """delta T_b in mK for a batch of parameter vectors (default: :meth:`dtb` per row).

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Observed frequencies in MHz.
        theta : ndarray, shape (n_batch, n_param)

        Returns
        -------
        ndarray, shape (n_batch, n_freq)
        """
        freq = np.asarray(freq_mhz, dtype=float)
        out = np.empty((theta.shape[0], freq.size))
        for i, row in enumerate(np.asarray(theta, dtype=float)):
            out[i] = _checked_row(self, self.dtb(freq, row), freq.size)
        return out

    def _dtb(self, freq_mhz: FloatArray, theta: FloatArray) -> FloatArray:
        """Batch kernel, theta (n_batch, n_param) -> (n_batch, n_freq) mK: :meth:`dtb_batch`.

        The built-in models override this; a plug-in implements :meth:`dtb` (and optionally
        :meth:`dtb_batch`) instead.
        """
        return self.dtb_batch(freq_mhz, theta)

    def _as_theta(self, theta: FloatArray | Mapping[str, float] | None) -> FloatArray:
        if theta is None or isinstance(theta, Mapping):
            return self.theta_from(theta)
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (len(self.params),):
            raise InputError(f"the {self.name!r} model takes theta of shape "
                             f"({len(self.params)},); got {theta.shape}")
        self.check(theta)
        return theta

    def evaluate(self, freq_mhz: FloatArray, theta: FloatArray | Mapping[str, float] | None = None
                 ) -> SignalOutput:
        """Full evaluation: spectrum, turning points, tau_e and histories.

        The base implementation combines :meth:`__call__`, :meth:`turning_points`,
        :meth:`tau_e` and :meth:`histories`; models override the hooks they support.

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Frequencies in MHz.
        theta : ndarray, shape (n_param,), or mapping, optional
            Parameter vector, or a (partial) name -> value mapping (None: defaults).

        Returns
        -------
        SignalOutput
        """
        theta = self._as_theta(theta)
        dtb = self(freq_mhz, theta)
        return SignalOutput(freq_mhz=np.asarray(freq_mhz, float), dtb_mk=dtb,
                            turning_points=self.turning_points(theta),
                            tau_e=self.tau_e(theta), histories=self.histories(theta))

    turning_search_mhz: tuple[float, float, float] = DEFAULT_SEARCH_MHZ
    """(start, stop, step) in MHz of the grid the generic turning-point finder uses."""

    def turning_points(self, theta: FloatArray) -> dict[str, tuple[float, float] | None]:
        """Turning points B, C, D (nu in MHz, delta T_b in mK; None where absent).

        The generic finder evaluates the model on :attr:`turning_search_mhz` and refines
        each extremum with a golden-section search (see :mod:`eorinfer.signal.turning`).
        Models with analytic turning points override this.
        """
        theta = np.asarray(theta, dtype=float)
        grid = search_grid(self.turning_search_mhz)
        dtb = self(grid, theta)
        return find_turning_points(grid, dtb, lambda nu: self(nu, theta, check=False))

    def tau_e(self, theta: FloatArray) -> float | None:
        """Thomson optical depth, or None for models without an ionization history."""
        return None

    def histories(self, theta: FloatArray) -> dict[str, FloatArray]:
        """Histories on a redshift grid (``z``, ``J_alpha``, ``T_K``, ...); empty if none."""
        return {}

    def describe(self) -> dict[str, Any]:
        """Parameter table for documentation and ``--json`` output."""
        return {p.name: {"default": p.default, "unit": p.unit, "lower": p.lower,
                         "upper": p.upper, "doc": p.doc, "open_lower": p.open_lower,
                         "open_upper": p.open_upper} for p in self.params}


def _checked_row(model: SignalModel, row: Any, n_freq: int) -> FloatArray:
    """A model's one-vector output as a float array of shape (n_freq,), else InputError."""
    out = np.asarray(row, dtype=float)
    if out.shape != (n_freq,):
        raise InputError(f"the {model.name!r} signal model's dtb returned shape {out.shape}; "
                         f"its contract is shape ({n_freq},), one value per channel")
    return out
