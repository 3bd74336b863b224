"""Configuration sections of the end-to-end pipeline and its studies."""

from __future__ import annotations

from dataclasses import dataclass

from eorinfer.config.core import setting


@dataclass(frozen=True)
class RunConfig:
    """End-to-end run settings."""

    stages: tuple[str, ...] = setting(("design", "prune", "simulate", "inject", "fit", "report"),
                                      doc="stages to run, in order")


@dataclass(frozen=True)
class ToleranceConfig:
    """Monte Carlo of instrument errors."""

    gain_rms: tuple[float, ...] = setting((0.0, 1e-5, 1e-4, 1e-3), doc="gain amplitude rms", ge=0)
    phase_rms_rad: tuple[float, ...] = setting((0.0, 1e-5, 1e-4, 1e-3), ge=0)
    n_draws: int = setting(8, ge=1)
    seed: int = setting(7)


@dataclass(frozen=True)
class SbcConfig:
    """Simulation-based calibration."""

    n: int = setting(100, ge=1)
    seed: int = setting(11)


@dataclass(frozen=True)
class CompareConfig:
    """Model-comparison grid."""

    degrees: tuple[int, ...] = setting((3, 4, 5, 6, 7, 8), ge=0)
    signal_models: tuple[str, ...] = setting(("none", "tanh", "gaussian"))
    seeds: tuple[int, ...] = setting((1, 2, 3))
