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

import os
import re
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

from eorinfer.config.inference import SamplerConfig, resolve_sampler
from eorinfer.errors import ConfigError
from eorinfer.utils.registry import samplers

if TYPE_CHECKING:
    from eorinfer.inference.build import Problem
    from eorinfer.products.result import Result
    from eorinfer.samplers.base import Sampler
    from eorinfer.samplers.referee import ImportanceReferee

NAMES = ("emcee", "dynesty", "referee")
"""Adapters :func:`from_config` builds from ``[sampler]`` (``referee``: the importance referee)."""

samplers.register("emcee", "eorinfer.samplers.emcee:EmceeSampler", builtin=True)
samplers.register("dynesty", "eorinfer.samplers.dynesty:DynestySampler", builtin=True)
# optional extras (pip install 'eorinfer[thirdparty]'): plug-ins by lazy import path, each a
# one-line ConfigError naming sampler.name when its package is not installed
samplers.register("ultranest", "eorinfer.samplers.ultranest:UltraNestSampler")
samplers.register("nautilus", "eorinfer.samplers.nautilus:NautilusSampler")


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
    except ConfigError:  # the adapter's own one-line message (e.g. its package is missing)
        raise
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


def sampler_settings(settings: SamplerConfig, overrides: Mapping[str, Any] | None = None, *,
                     section: str = "sampler") -> SamplerConfig:
    """The ``[sampler]`` section with ``overrides`` (same keys) applied and validated.

    Parameters
    ----------
    settings : SamplerConfig
        The resolved ``[sampler]`` section (``cfg.sampler``).
    overrides : mapping, optional
        Nested tables, e.g. ``{"dynesty": {"nlive": 150}}`` or ``cfg.sbc.sampler``.
    section : str
        Dotted name of the overrides in error messages (e.g. ``"sbc.sampler"``).

    Returns
    -------
    SamplerConfig
    """
    return resolve_sampler(settings, overrides, section)


def from_config(name: str, settings: SamplerConfig,
                overrides: Mapping[str, Any] | None = None, *,
                section: str = "sampler") -> Sampler | ImportanceReferee:
    """The adapter ``name`` built from the ``[sampler]`` section with ``overrides`` applied.

    Parameters
    ----------
    name : str
        ``"emcee"``, ``"dynesty"``, ``"referee"`` or a plug-in adapter (see
        :func:`get_sampler`; built with its own ``default_kwargs``).
    settings : SamplerConfig
        The resolved ``[sampler]`` section (``cfg.sampler``).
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
    kwargs = sampler_settings(settings, overrides, section=section).kwargs_for(name)
    if name == "referee":
        from eorinfer.samplers.referee import ImportanceReferee

        return ImportanceReferee(**kwargs)
    return get_sampler(name)(**kwargs)


_SAFE = re.compile(r"[A-Za-z0-9_-]+")


def result_stem(name: str) -> str:
    """The file stem of the runs of sampler ``name`` (``<stem>.nc``, ``corner_<stem>.png``).

    The built-ins keep their names. A plug-in named by a registered or entry-point name keeps
    it when it is a safe file name; one named by ``"package.module:Name"`` uses the
    adapter's ``name`` attribute, else the class name in lower case. A stem that would be a
    built-in's gets ``_plugin`` appended.

    Parameters
    ----------
    name : str
        A sampler name as in ``sampler.name`` (not ``"both"``).

    Returns
    -------
    str
    """
    if samplers.is_builtin(name):
        return name
    stem = name
    if not _SAFE.fullmatch(stem):
        cls = get_sampler(name)
        stem = str(getattr(cls, "name", "") or "") or cls.__name__.lower()
        if not _SAFE.fullmatch(stem):
            stem = re.sub(r"[^A-Za-z0-9_-]", "_", name)
    return f"{stem}_plugin" if stem in (*NAMES, "both") else stem


def run_checked(adapter: Any, likelihood: Any, priors: Any, name: str,
                **run_kwargs: Any) -> Result:
    """``adapter.run(likelihood, priors, **run_kwargs)``, its return checked to be a Result.

    Parameters
    ----------
    adapter : Sampler
        A built adapter.
    likelihood : object
        ``param_names`` and a batch ``log_likelihood``.
    priors : PriorSet
        On ``likelihood.param_names``.
    name : str
        The sampler's configured name (error messages).
    **run_kwargs
        ``seed``, ``outdir``, ``resume``, ``pool``, ``progress``, ``config_hash``.

    Returns
    -------
    Result

    Raises
    ------
    ConfigError
        When the adapter returns something else, or a Result on other parameters.
    """
    from eorinfer.products.result import Result

    res = adapter.run(likelihood, priors, **run_kwargs)
    what = "an adapter whose run() returns an eorinfer Result"
    if not isinstance(res, Result):
        raise ConfigError("sampler.name", name, f"{what} (got {type(res).__name__})")
    if tuple(res.param_names) != tuple(priors.free_names):
        raise ConfigError("sampler.name", name, f"{what} on the free parameters "
                          f"{', '.join(priors.free_names)} (got {', '.join(res.param_names)})")
    return res


def sample(problem: Problem, sampler: str = "dynesty", *, seed: int = 0,
           outdir: str | os.PathLike[str] | None = None, resume: bool = False,
           progress: bool = False, pool: Any = None, **settings: Any) -> Result:
    """Run one sampler on a :class:`~eorinfer.inference.build.Problem`: the one call.

    Parameters
    ----------
    problem : Problem
        Likelihood and priors (:meth:`Problem.from_config` or :meth:`Problem.from_objects`).
    sampler : str
        ``"emcee"``, ``"dynesty"`` or a plug-in adapter (a registered or entry-point name,
        or ``"package.module:Name"``).
    seed : int
        Seed of the run (same seed, same result).
    outdir : path, optional
        Folder of the adapter's checkpoint (none without it).
    resume : bool
        Continue from the checkpoint in ``outdir``.
    progress : bool
        Progress output.
    pool : object, optional
        With ``map`` (:func:`eorinfer.samplers.pool.make_pool`).
    **settings
        The adapter's keyword arguments, e.g. ``nlive=200, dlogz=0.5`` (dynesty) or
        ``walkers=16, steps=4000`` (emcee): the keys of ``[sampler.<name>]``; the rest take
        the adapter's defaults.

    Returns
    -------
    Result
        With the problem's resolved priors and foreground treatment in ``meta``.

    Raises
    ------
    ConfigError
        For an unknown sampler or setting, or an adapter that returns no Result.

    Examples
    --------
    >>> import eorinfer
    >>> problem = eorinfer.Problem.from_config(cfg)              # doctest: +SKIP
    >>> result = eorinfer.sample(problem, "dynesty", nlive=200)  # doctest: +SKIP
    """
    import dataclasses

    if sampler == "both":
        raise ConfigError("sampler", sampler, "one sampler per call: emcee, dynesty or a "
                          "plug-in (eorinfer fit runs both)")
    adapter = get_sampler(sampler)(**settings)
    res = run_checked(adapter, problem.likelihood, problem.priors, sampler, seed=seed,
                      outdir=outdir, resume=resume, pool=pool, progress=progress,
                      config_hash="")
    meta = {**res.meta, "marginalised_foreground": problem.marginalised,
            "resolved_priors": problem.resolved_priors}
    return dataclasses.replace(res, meta=meta)
