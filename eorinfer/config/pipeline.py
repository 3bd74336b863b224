"""Configuration sections of the end-to-end pipeline and its studies."""

from __future__ import annotations

import copy
from dataclasses import dataclass
from typing import Any, Literal

from eorinfer.config.core import setting
from eorinfer.config.inference import PriorSpec, check_study_sampler
from eorinfer.errors import ConfigError
from eorinfer.utils.registry import foregrounds, samplers, signals

_STAGES = ("design", "prune", "simulate", "inject", "fit", "report")


@dataclass(frozen=True)
class RunConfig:
    """End-to-end run settings."""

    stages: tuple[str, ...] = setting(_STAGES, doc="stages to run, in order (a prefix of "
                                      "design, prune, simulate, inject, fit, report)")

    def check(self, prefix: str) -> None:
        """Stages must be known, in pipeline order, and start at 'design'."""
        for name in self.stages:
            if name not in _STAGES:
                raise ConfigError(f"{prefix}.stages", name, f"stage names among {_STAGES}")
        if tuple(self.stages) != _STAGES[:len(self.stages)]:
            raise ConfigError(f"{prefix}.stages", list(self.stages),
                              f"a prefix of {list(_STAGES)} (each stage reads the one before)")


@dataclass(frozen=True)
class ToleranceConfig:
    """Monte Carlo of instrument errors (``eorinfer tolerance``).

    Each error kind in ``kinds`` is swept over its own list of rms levels (the other kinds held
    at zero); a level of 0 reproduces the error-free fit exactly.
    """

    gain_rms: tuple[float, ...] = setting((0.0, 1e-5, 1e-4, 1e-3), doc="levels of the per-antenna "
                                          "gain amplitude error rms (fraction)", ge=0)
    phase_rms_rad: tuple[float, ...] = setting((0.0, 1e-5, 1e-4, 1e-3), doc="levels of the "
                                               "per-antenna phase error rms", unit="rad", ge=0)
    cable_rms_m: tuple[float, ...] = setting((0.0, 1e-4, 1e-3, 1e-2), doc="levels of the cable "
                                             "length error rms", unit="m", ge=0)
    pattern_rms: tuple[float, ...] = setting((0.0, 1e-5, 1e-4, 1e-3), doc="levels of the rms of "
                                             "the per-antenna smooth element-pattern "
                                             "perturbation (fraction of g)", ge=0)
    bandpass_rms: tuple[float, ...] = setting((0.0, 1e-6, 1e-5, 1e-4), doc="levels of the "
                                              "per-channel calibration error rms of the "
                                              "measured spectrum (fraction)", ge=0)
    kinds: tuple[Literal["gain", "phase", "cable", "pattern", "bandpass"], ...] = setting(
        ("gain", "phase", "cable", "pattern", "bandpass"), doc="error kinds swept")
    per_channel: bool = setting(True, doc="per-antenna gain and phase errors independent per "
                                "channel (false: one value per antenna for the whole band)")
    paradigm: Literal["auto", "correlation", "beamformer"] = setting(
        "auto", doc="instrument: 'correlation' (receivers on the kept antennas of a pruned "
        "design), 'beamformer' (on every antenna); 'auto': correlation if pruned")
    reference: Literal["smooth", "simulated"] = setting(
        "smooth", doc="'smooth': errors are added to the log-polynomial fit of the error-free "
        "spectrum (isolates them from the design's own chromaticity); 'simulated': fit the "
        "simulated spectra as they are")
    n_draws: int = setting(8, doc="Monte Carlo draws per error level", ge=1)
    seed: int = setting(7, doc="seed of the error draws")
    cable_velocity_factor: float = setting(0.66, doc="signal speed in the cables / c", gt=0,
                                           le=1)
    fit_params: tuple[str, ...] = setting((), doc="21 cm parameters fitted (unset: all; the "
                                          "others are held at their true values)")
    sd_threshold: float = setting(1.0, doc="a bias above this many posterior sd is flagged",
                                  gt=0)


SBC_SAMPLER: dict[str, Any] = {
    "emcee": {"walkers": 12, "ensembles": 4, "steps": 6000, "check_every": 300},
    "dynesty": {"nlive": 150, "dlogz": 0.5, "sample": "unif"},
}
"""The default ``[sbc.sampler]``: SBC needs many short fits (dynesty samples uniformly within
the bounds, fastest in few dimensions). A given ``[sbc.sampler]`` is merged onto it."""


@dataclass(frozen=True)
class SbcConfig:
    """Simulation-based calibration (``eorinfer sbc``).

    The sampler settings are those of ``[sampler]`` with the overrides of ``[sbc.sampler]``
    (same keys; by default :data:`SBC_SAMPLER`, small settings for many short fits). Each
    sampler's ``ess_min`` is ``n_post`` unless ``[sbc.sampler]`` sets it.
    """

    n: int = setting(100, doc="number of prior draws (simulations)", ge=1)
    seed: int = setting(11, doc="seed of the prior draws and noise realisations")
    samplers: tuple[str, ...] = setting(
        ("emcee", "dynesty"), doc="samplers calibrated, one after another: emcee, dynesty, a "
        "registered plug-in (ultranest, nautilus), an eorinfer.samplers entry point or "
        "'package.module:Name' (a plug-in is built with its default_kwargs, ess_min = n_post)")
    n_post: int = setting(100, doc="near-independent posterior draws per fit used for the "
                          "ranks (a fit with fewer is not counted)", ge=10)
    foreground: Literal["prior", "fixed"] = setting(
        "prior", doc="'prior': foreground coefficients drawn from their prior for every draw; "
        "'fixed': the simulated sky projected onto the foreground family, for every draw")
    sampler: dict[str, Any] = setting(
        default_factory=lambda: copy.deepcopy(SBC_SAMPLER), merge=True,
        doc="overrides of [sampler] for the SBC fits (keys emcee, dynesty, "
        "checkpoint_every_s; merged onto the small defaults)")

    def check(self, prefix: str) -> None:
        """``samplers`` are adapters the registry knows; ``[sbc.sampler]`` valid keys.

        Raises
        ------
        ConfigError
            For no sampler, an unknown name (or ``both``), a plug-in that breaks the adapter
            contract, a name given twice, or a bad ``[sbc.sampler]`` key.
        """
        key = f"{prefix}.samplers"
        if not self.samplers:
            raise ConfigError(key, [], "at least one sampler, e.g. [\"dynesty\"]")
        for name in self.samplers:
            try:
                samplers.validate(name, key)
            except ConfigError as exc:  # an adapter's own check names sampler.name
                if exc.field == key:
                    raise
                raise ConfigError(key, name, exc.allowed) from exc
        repeated = [n for i, n in enumerate(self.samplers) if n in self.samplers[:i]]
        if repeated:
            raise ConfigError(key, list(self.samplers), f"each sampler once ({repeated[0]!r} "
                              "repeats)")
        check_study_sampler(self.sampler, f"{prefix}.sampler")


@dataclass(frozen=True)
class CompareConfig:
    """Model-comparison grid (``eorinfer compare``): two scans around the configured model."""

    degrees: tuple[int, ...] = setting((3, 4, 5, 6, 7, 8), doc="foreground degrees scanned "
                                       "with the configured 21 cm model", ge=0, le=15)
    signal_models: tuple[str, ...] = setting(
        ("none", "tanh", "gaussian"), doc="21 cm models compared at the configured degree "
        "(names as signal.model takes them, plug-ins too)")
    foreground_models: tuple[str, ...] = setting(
        (), doc="foreground families compared with the configured 21 cm model and degree "
        "(each also against no signal); edges_physical always has degree 4")
    regions: tuple[int, ...] = setting(
        (), doc="numbers N of index regions compared with the configured 21 cm model, each a "
        "'regions' foreground row (see docs/regions.md)", ge=1, le=64)
    bands_mhz: tuple[tuple[float, ...], ...] = setting(
        (), doc="[min, max] bands: in each, the configured model against no signal (ln B of "
        "different bands are not comparable: they are evidences of different data)",
        unit="MHz")
    seeds: tuple[int, ...] = setting((1, 2, 3), doc="dynesty seeds per model (scatter of ln Z; "
                                     ">= 3 for a trustworthy ln B error)")
    width_factors: tuple[float, ...] = setting(
        (0.1, 10.0), doc="foreground prior width factors at which every model is rerun (first "
        "seed) to report the prior sensitivity of ln B (empty: no sensitivity runs)", gt=0)
    sampler: dict[str, Any] = setting(
        default_factory=dict, doc="overrides of [sampler] for the comparison's dynesty runs "
        "(same keys, e.g. [compare.sampler.dynesty] nlive = 150)")
    priors: dict[str, dict[str, PriorSpec]] = setting(
        default_factory=dict, doc="priors of the 21 cm parameters of each compared model "
        "(table per model name); the configured model uses [priors]")

    def check(self, prefix: str) -> None:
        """``[compare.sampler]`` holds valid ``[sampler]`` keys; the models are known."""
        check_study_sampler(self.sampler, f"{prefix}.sampler")
        for i, name in enumerate(self.signal_models):
            signals.validate(name, f"{prefix}.signal_models[{i}]")
        for i, name in enumerate(self.foreground_models):
            foregrounds.validate(name, f"{prefix}.foreground_models[{i}]")
