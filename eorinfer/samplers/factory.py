"""One sampler factory: a configuration (and a study's overrides) in, an adapter out.

Every driver builds its samplers here: the fit (``[sampler]``), the comparison
(``[compare.sampler]``), simulation-based calibration (``[sbc.sampler]``) and the referee
(``[sampler.referee]``). The keyword arguments come from
:meth:`~eorinfer.config.inference.SamplerConfig.kwargs_for`, the one table from configuration
keys to adapter arguments. emcee and dynesty are imported when an adapter is built, not here.

The built-in adapters register themselves in :data:`eorinfer.utils.registry.samplers` here; a
plug-in adapter (a :class:`~eorinfer.samplers.base.Sampler` subclass named by
``"package.module:Name"`` or an ``eorinfer.samplers`` entry point) is checked against
:func:`check_sampler_contract` when first looked up and built with its own ``default_kwargs``.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from eorinfer.config.inference import SamplerConfig, resolve_sampler
from eorinfer.errors import ConfigError
from eorinfer.utils.registry import samplers

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig
    from eorinfer.samplers.base import Sampler
    from eorinfer.samplers.referee import ImportanceReferee

NAMES = ("emcee", "dynesty", "referee")
"""Adapters :func:`from_config` builds from ``[sampler]`` (``referee``: the importance referee)."""

samplers.register("emcee", "eorinfer.samplers.emcee:EmceeSampler", builtin=True)
samplers.register("dynesty", "eorinfer.samplers.dynesty:DynestySampler", builtin=True)


def check_sampler_contract(obj: Any, key: str, name: str) -> None:
    """Raise :class:`ConfigError` unless ``obj`` is a sampler adapter class.

    It must subclass :class:`~eorinfer.samplers.base.Sampler`, implement ``run`` and build
    without arguments (its ``default_kwargs``). That ``run`` returns a
    :class:`~eorinfer.products.result.Result` is checked on every run by
    :func:`eorinfer.sample`.
    """
    from eorinfer.samplers.base import Sampler

    what = "a subclass of eorinfer.samplers.Sampler"
    if not (isinstance(obj, type) and issubclass(obj, Sampler)):
        raise ConfigError(key, name, f"{what} (got {type(obj).__name__} {obj!r})")
    if getattr(obj, "__abstractmethods__", ()):
        raise ConfigError(key, name, f"{what} with a method run(likelihood, priors, ...) "
                          "(missing)")
    try:
        obj()
    except Exception as exc:  # noqa: BLE001 - the plug-in's failure is reported
        raise ConfigError(key, name, f"{what} that builds without arguments "
                          f"({type(exc).__name__}: {exc})") from exc


samplers.set_contract(check_sampler_contract)


def get_sampler(name: str) -> type[Sampler]:
    """The adapter class called ``name``: ``"emcee"``, ``"dynesty"`` or a plug-in.

    Parameters
    ----------
    name : str
        A built-in or registered name, an ``eorinfer.samplers`` entry-point name or
        ``"package.module:Name"``.

    Returns
    -------
    type of Sampler

    Raises
    ------
    ConfigError
        For an unknown name or an adapter that breaks the contract.
    """
    return samplers.load(name)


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
    name : str
        ``"emcee"``, ``"dynesty"``, ``"referee"`` or a plug-in adapter (see
        :func:`get_sampler`; built with its own ``default_kwargs``).
    cfg : AnalysisConfig
    overrides : mapping, optional
        A study's overrides with the keys of ``[sampler]``, e.g. ``cfg.compare.sampler``.
    section : str
        Dotted name of the overrides in error messages.

    Returns
    -------
    EmceeSampler, DynestySampler, ImportanceReferee or the plug-in adapter

    Raises
    ------
    ConfigError
        For an unknown name, or an override key or value that ``[sampler]`` does not allow
        (one line naming ``<section>.<key>``).
    """
    if name not in NAMES:
        return get_sampler(name)()
    kwargs = sampler_settings(cfg, overrides, section=section).kwargs_for(name)
    if name == "referee":
        from eorinfer.samplers.referee import ImportanceReferee

        return ImportanceReferee(**kwargs)
    return get_sampler(name)(**kwargs)
