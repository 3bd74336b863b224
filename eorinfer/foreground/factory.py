"""Build a foreground model from its configuration section."""

from __future__ import annotations

from eorinfer.config.models import ForegroundConfig
from eorinfer.errors import ConfigError
from eorinfer.foreground.base import Foreground
from eorinfer.foreground.edges import EdgesPhysicalForeground, EdgesPolyForeground
from eorinfer.foreground.linlog import LinLogForeground
from eorinfer.foreground.logpoly import LogPolyForeground

FOREGROUND_MODELS = ("logpoly", "linlog", "edges_poly", "edges_physical")


def make_foreground(cfg: ForegroundConfig) -> Foreground:
    """The :class:`Foreground` a ``[foreground]`` section describes.

    Parameters
    ----------
    cfg : ForegroundConfig
        ``model`` ('logpoly', 'linlog', 'edges_poly' or 'edges_physical'), ``degree``,
        ``ref_freq_mhz`` (MHz) and, for the linear families, ``beta``.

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
    model : {'logpoly', 'linlog', 'edges_poly', 'edges_physical'}
    degree : int
        Polynomial degree (4 for 'edges_physical').
    ref_freq_mhz : float
        nu_0 in MHz.
    beta : float
        Spectral index of the linear families (unused by 'logpoly').

    Returns
    -------
    Foreground
    """
    if model == "logpoly":
        return LogPolyForeground(degree, ref_freq_mhz)
    if model == "linlog":
        return LinLogForeground(degree, ref_freq_mhz, beta)
    if model == "edges_poly":
        return EdgesPolyForeground(degree, ref_freq_mhz, beta)
    if model == "edges_physical":
        return EdgesPhysicalForeground(degree, ref_freq_mhz, beta)
    raise ConfigError("foreground.model", model, "one of " + ", ".join(FOREGROUND_MODELS))
