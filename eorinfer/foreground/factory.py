"""Build a foreground model from its configuration section.

The built-in families register themselves in :data:`eorinfer.utils.registry.foregrounds`
here; a plug-in family (a :class:`~eorinfer.foreground.base.Foreground` subclass named by
``"package.module:Name"`` or by an ``eorinfer.foregrounds`` entry point) is checked against
:func:`check_foreground_contract` when first looked up.
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np

from eorinfer.config.models import ForegroundConfig
from eorinfer.errors import ConfigError
from eorinfer.foreground.base import Foreground
from eorinfer.foreground.edges import EdgesPhysicalForeground, EdgesPolyForeground
from eorinfer.foreground.linlog import LinLogForeground
from eorinfer.foreground.logpoly import LogPolyForeground
from eorinfer.utils.registry import foregrounds

FOREGROUND_MODELS = ("logpoly", "linlog", "edges_poly", "edges_physical")
"""Names of the built-in families (:data:`eorinfer.utils.registry.foregrounds` lists plug-ins)."""

for _name, _cls in zip(FOREGROUND_MODELS, (LogPolyForeground, LinLogForeground,
                                           EdgesPolyForeground, EdgesPhysicalForeground),
                       strict=True):
    foregrounds.register(_name, _cls, builtin=True)
foregrounds.register("maxsmooth", "eorinfer.foreground.maxsmooth:MaxSmoothForeground",
                     builtin=True)  # lazy: imported when first named (profile likelihood)
foregrounds.register("regions", "eorinfer.foreground.regions:RegionsForeground",
                     builtin=True)  # lazy; evaluated only with the instrument's templates

PROBE_FREQ_MHZ = np.linspace(50.0, 100.0, 8)
"""Frequencies (MHz) of the probe call that checks a plug-in family's contract."""


def build_family(cls: type[Foreground], degree: int, ref_freq_mhz: float,
                 beta: float) -> Foreground:
    """``cls(degree, ref_freq_mhz[, beta])``: ``beta`` only when the constructor takes it."""
    try:
        takes_beta = "beta" in inspect.signature(cls).parameters
    except (TypeError, ValueError):  # pragma: no cover - builtins without a signature
        takes_beta = False
    if takes_beta:
        return cls(degree, ref_freq_mhz, beta=beta)  # type: ignore[call-arg]
    return cls(degree, ref_freq_mhz)


def check_foreground_contract(obj: Any, key: str, name: str) -> None:
    """Raise :class:`ConfigError` unless ``obj`` is a working :class:`Foreground` class.

    It must subclass :class:`Foreground`, build as ``cls(degree, ref_freq_mhz[, beta])``,
    and give a finite basis of shape (n_freq, degree + 1) on :data:`PROBE_FREQ_MHZ`.
    """
    what = "a subclass of eorinfer.foreground.Foreground"
    if not (isinstance(obj, type) and issubclass(obj, Foreground)):
        raise ConfigError(key, name, f"{what} (got {type(obj).__name__} {obj!r})")
    missing = sorted(getattr(obj, "__abstractmethods__", ()))
    if missing:
        raise ConfigError(key, name, f"{what} with the method(s) {', '.join(missing)} "
                          "(missing)")
    try:
        fg = build_family(obj, 2, 75.0, -2.5)
        basis = np.asarray(fg.basis(PROBE_FREQ_MHZ), dtype=float)
    except Exception as exc:  # noqa: BLE001 - the plug-in's failure is reported
        raise ConfigError(key, name, f"{what} that builds as cls(degree=2, ref_freq_mhz=75) "
                          f"and gives basis(freq_mhz) ({type(exc).__name__}: {exc})") from exc
    want = (PROBE_FREQ_MHZ.size, fg.n_coef)
    if basis.shape != want or not np.all(np.isfinite(basis)):
        got = f"shape {basis.shape}" if basis.shape != want else "non-finite values"
        raise ConfigError(key, name, f"{what} whose basis(freq_mhz) has shape (n_freq, "
                          f"degree + 1) = {want} and finite values (got {got})")


foregrounds.set_contract(check_foreground_contract)


def make_foreground(cfg: ForegroundConfig) -> Foreground:
    """The :class:`Foreground` a ``[foreground]`` section describes.

    Parameters
    ----------
    cfg : ForegroundConfig
        ``model`` ('logpoly', 'linlog', 'edges_poly', 'edges_physical' or a plug-in),
        ``degree``, ``ref_freq_mhz`` (MHz) and, for the linear families, ``beta``.

    Returns
    -------
    Foreground

    Raises
    ------
    ConfigError
        For an unknown model name or invalid degree / reference frequency.
    """
    return foreground_family(cfg.model, cfg.degree, cfg.ref_freq_mhz, cfg.beta)


def foreground_family(model: str, degree: int, ref_freq_mhz: float,
                      beta: float = -2.5) -> Foreground:
    """The :class:`Foreground` of one family by name (see :func:`make_foreground`).

    Parameters
    ----------
    model : str
        A built-in family ('logpoly', 'linlog', 'edges_poly', 'edges_physical'), a
        registered name, an entry-point name or ``"package.module:Name"``.
    degree : int
        Polynomial degree (4 for 'edges_physical').
    ref_freq_mhz : float
        nu_0 in MHz.
    beta : float
        Spectral index of the families that take one (unused by 'logpoly').

    Returns
    -------
    Foreground
    """
    return build_family(foregrounds.load(model), degree, ref_freq_mhz, beta)
