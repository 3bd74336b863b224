"""One sampler factory: a configuration (and a study's overrides) in, an adapter out.

Every driver builds its samplers here: the fit (``[sampler]``), the comparison
(``[compare.sampler]``), simulation-based calibration (``[sbc.sampler]``) and the referee
(``[sampler.referee]``). The keyword arguments come from
:meth:`~eorinfer.config.inference.SamplerConfig.kwargs_for`, the one table from configuration
keys to adapter arguments. emcee and dynesty are imported when an adapter is built, not here.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from eorinfer.config.inference import SamplerConfig, resolve_sampler

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig
    from eorinfer.samplers.base import Sampler
    from eorinfer.samplers.referee import ImportanceReferee

NAMES = ("emcee", "dynesty", "referee")


def sampler_settings(cfg: AnalysisConfig, overrides: Mapping[str, Any] | None = None, *,
                     section: str = "sampler") -> SamplerConfig:
    """``cfg.sampler`` with ``overrides`` (same keys as ``[sampler]``) applied and validated.

    Parameters
    ----------
    cfg : AnalysisConfig
    overrides : mapping, optional
        Nested tables, e.g. ``{"dynesty": {"nlive": 150}}`` or ``cfg.sbc.sampler``.
    section : str
        Dotted name of the overrides in error messages (e.g. ``"sbc.sampler"``).

    Returns
    -------
    SamplerConfig
    """
    return resolve_sampler(cfg.sampler, overrides, section)


def from_config(name: str, cfg: AnalysisConfig, overrides: Mapping[str, Any] | None = None,
                *, section: str = "sampler") -> Sampler | ImportanceReferee:
    """The adapter ``name`` built from ``cfg.sampler`` with ``overrides`` applied.

    Parameters
    ----------
    name : {"emcee", "dynesty", "referee"}
    cfg : AnalysisConfig
    overrides : mapping, optional
        A study's overrides with the keys of ``[sampler]``, e.g. ``cfg.compare.sampler``.
    section : str
        Dotted name of the overrides in error messages.

    Returns
    -------
    EmceeSampler, DynestySampler or ImportanceReferee

    Raises
    ------
    ConfigError
        For an unknown name, or an override key or value that ``[sampler]`` does not allow
        (one line naming ``<section>.<key>``).
    """
    from eorinfer.errors import ConfigError

    if name not in NAMES:
        raise ConfigError("sampler.name", name, "'emcee', 'dynesty' or 'referee'")
    kwargs = sampler_settings(cfg, overrides, section=section).kwargs_for(name)
    if name == "referee":
        from eorinfer.samplers.referee import ImportanceReferee

        return ImportanceReferee(**kwargs)
    from eorinfer.samplers import get_sampler

    return get_sampler(name)(**kwargs)
