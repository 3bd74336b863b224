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
    if cfg.model == "logpoly":
        return LogPolyForeground(cfg.degree, cfg.ref_freq_mhz)
    if cfg.model == "linlog":
        return LinLogForeground(cfg.degree, cfg.ref_freq_mhz, cfg.beta)
    if cfg.model == "edges_poly":
        return EdgesPolyForeground(cfg.degree, cfg.ref_freq_mhz, cfg.beta)
    if cfg.model == "edges_physical":
        return EdgesPhysicalForeground(cfg.degree, cfg.ref_freq_mhz, cfg.beta)
    raise ConfigError("foreground.model", cfg.model, "one of " + ", ".join(FOREGROUND_MODELS))
