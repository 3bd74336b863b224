"""Checks of a fit's configuration that need the model's parameter list.

Run when a command starts (before any design or simulation), and again on the data actually
fitted (its number of channels):

- emcee needs at least 2 x ndim walkers (ndim = free parameters);
- the data need more channels than foreground coefficients plus free 21 cm parameters;
- a prior that excludes the injected value of a parameter is a warning (the fit cannot
  recover it).
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

import numpy as np

from eorinfer.config.inference import check_dynesty_runs, check_referee_runs
from eorinfer.errors import ConfigError

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig


def _signal_model(cfg: AnalysisConfig) -> tuple[Any, dict[str, float]]:
    if cfg.signal.model == "none":
        return None, {}
    from eorinfer.signal.registry import signal_from_config

    model, theta = signal_from_config(cfg.signal)
    return model, {n: float(v) for n, v in zip(model.param_names, theta, strict=True)}


def free_parameters(cfg: AnalysisConfig) -> list[str]:
    """Names of the parameters the samplers explore (not fixed, foreground only if sampled)."""
    model, _ = _signal_model(cfg)
    names = list(model.param_names) if model is not None else []
    if cfg.foreground.model == "regions":  # its N indices are always sampled
        names += [f"beta_{r + 1}" for r in range(cfg.foreground.regions)]
    elif not cfg.likelihood.marginalise_foreground:
        names += [f"a{i}" for i in range(cfg.foreground.degree + 1)]
    if cfg.noise.model == "fit":  # the noise level is sampled too
        from eorinfer.inference.noisefit import noise_param_names

        names += list(noise_param_names(cfg.noise.fit_index))
    return [n for n in names if not (n in cfg.priors and cfg.priors[n].dist == "fixed")]


def check_sampling(cfg: AnalysisConfig, *, n_channels: int | None = None,
                   log: Callable[[str], None] | None = None, warn: bool = True,
                   channels: bool = True) -> list[str]:
    """Sampler and prior checks that need the model's parameter list.

    Parameters
    ----------
    cfg : AnalysisConfig
    n_channels : int, optional
        Channels of the data (default: the configured frequency grid).
    log : callable, optional
        Where warnings go (they are also returned).
    warn : bool
        Print the warnings (False: only return them).
    channels : bool
        Check the number of channels (False when the data, read later, decide it).

    Returns
    -------
    list of str
        Warnings (a prior that excludes the injected value).

    Raises
    ------
    ConfigError
        Too few walkers, too many dynesty runs for its live points, too many referee runs for
        its draws, or too few channels for the foreground degree.
    """
    free = free_parameters(cfg)
    ndim = len(free)
    walkers = cfg.sampler.emcee.walkers
    if cfg.sampler.name in ("emcee", "both") and walkers < 2 * ndim:
        raise ConfigError("sampler.emcee.walkers", walkers,
                          f"at least 2 x ndim = {2 * ndim} walkers for the {ndim} free "
                          f"parameters ({', '.join(free)})")
    if cfg.sampler.name in ("dynesty", "both"):
        dyn = cfg.sampler.dynesty
        check_dynesty_runs(dyn.nlive, dyn.runs, dyn.dynamic, ndim)
    if cfg.sampler.referee.run:
        check_referee_runs(cfg.sampler.referee.draws, cfg.sampler.referee.runs)
    f = cfg.freqs  # counted, not built: the size pre-flight may not have run yet
    n_grid = int(np.floor((f.stop_mhz - f.start_mhz) / f.step_mhz + 1e-9)) + 1
    n_chan = n_grid if n_channels is None else int(n_channels)
    n_coef = cfg.foreground.degree + 1
    coefs = {f"a{i}" for i in range(n_coef)}
    if cfg.foreground.model == "regions":  # N region indices beta_r instead of a_i
        n_coef = cfg.foreground.regions
        coefs = {f"beta_{r + 1}" for r in range(n_coef)}
    n_sig = len([n for n in free if n not in coefs])
    need = n_coef + n_sig + 1
    if channels and n_chan < need:
        raise ConfigError("foreground.degree", cfg.foreground.degree,
                          f"a degree the data can constrain: {n_chan} channels are too few for "
                          f"degree {cfg.foreground.degree} ({n_coef} coefficients) and "
                          f"{n_sig} free 21 cm parameters (need at least {need} channels); "
                          "lower foreground.degree or add channels")
    warnings = prior_warnings(cfg)
    for line in warnings if warn else ():
        (log or _stderr)(line)
    return warnings


def prior_warnings(cfg: AnalysisConfig) -> list[str]:
    """One line per uniform or log-uniform prior that excludes the injected value.

    A warning, not an error: the fit runs, but cannot recover that parameter. Shown on the
    console (:func:`check_sampling`), in ``eorinfer run --json`` and in the run report.

    Returns
    -------
    list of str
        ``"warning: the prior of zJ [22, 26] excludes the injected value zJ = 20: ..."``.
    """
    out = []
    _, truth = _signal_model(cfg)
    for name, value in truth.items():
        spec = cfg.priors.get(name)
        if spec is None or spec.dist not in ("uniform", "loguniform"):
            continue
        if not spec.min <= value <= spec.max:
            out.append(f"warning: the prior of {name} [{spec.min:g}, {spec.max:g}] excludes "
                       f"the injected value {name} = {value:g}: the fit cannot recover it "
                       f"(widen priors.{name} or change signal.params.{name})")
    return out


def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)
