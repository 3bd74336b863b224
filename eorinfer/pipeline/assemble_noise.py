"""Configuration -> radiometer noise: the noise factor and Delta_rel of a configuration.

:func:`radiometer` is the :class:`~eorinfer.design.radiometer.Radiometer` of a configuration:
it resolves ``[noise]``, ``freqs.step_mhz``, ``observation.integration_days``,
``beam.kind``, ``design.file`` and the exact-noise settings
(:func:`eorinfer.pipeline.assemble_design.noise_inputs`); :func:`noise_factor_for`,
:func:`delta_rel_for` and :func:`relative_noise` are its methods for the pipeline stages, the
data builders and the tests.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from numpy.typing import ArrayLike

if TYPE_CHECKING:  # the design modules are imported when a function needs them
    from eorinfer._typing import FloatArray
    from eorinfer.config import AnalysisConfig
    from eorinfer.design.radiometer import Radiometer
    from eorinfer.products.design import DesignProduct

__all__ = ["delta_rel_for", "noise_factor_for", "radiometer", "relative_noise"]


def radiometer(cfg: AnalysisConfig) -> Radiometer:
    """The radiometer settings of ``cfg``.

    ``[noise]``, ``freqs.step_mhz``, ``observation.integration_days``, ``beam.kind``,
    ``design.file`` and :func:`~eorinfer.pipeline.assemble_design.noise_inputs`.
    """
    from eorinfer.design.radiometer import Radiometer
    from eorinfer.pipeline.assemble_design import noise_inputs

    return Radiometer(noise=cfg.noise, step_mhz=cfg.freqs.step_mhz,
                      integration_days=cfg.observation.integration_days,
                      beam_kind=cfg.beam.kind, design_file=cfg.design.file,
                      exact=noise_inputs(cfg))


def delta_rel_for(cfg: AnalysisConfig, factor: ArrayLike,
                  step_mhz: float | None = None) -> FloatArray:
    """Delta_rel(nu) = F(nu) / sqrt(dnu tau) for the channels and integration of ``cfg``.

    Parameters
    ----------
    cfg : AnalysisConfig
        ``freqs.step_mhz`` (dnu) and ``observation.integration_days`` (tau).
    factor : array_like, shape (n_freq,)
        Noise factor F (eta_max or the exact noise factor), dimensionless.
    step_mhz : float, optional
        Channel width in MHz instead of ``freqs.step_mhz`` (e.g. a measured spectrum's).

    Returns
    -------
    ndarray, shape (n_freq,)
    """
    return radiometer(cfg).delta_rel(factor, step_mhz)


def noise_factor_for(cfg: AnalysisConfig, freq_mhz: FloatArray, t_k: FloatArray | None = None,
                     design: DesignProduct | None = None, *,
                     derive_missing: bool = False) -> FloatArray:
    """Noise factor F(nu) of the radiometer equation of ``cfg``, shape (n_freq,).

    :meth:`eorinfer.design.radiometer.Radiometer.noise_factor` of :func:`radiometer`:
    ``noise.eta_max`` when set, else the design's curve (``design``, or the one
    ``design.file`` names), else 1 + T_rcv / ``t_k`` for a single element (exact) or 1.
    ``derive_missing`` computes a curve the design lacks from its weights.
    """
    return radiometer(cfg).noise_factor(freq_mhz, t_k, design, derive_missing=derive_missing)


def relative_noise(cfg: AnalysisConfig, freq_mhz: FloatArray, t_k: FloatArray | None = None,
                   design: DesignProduct | None = None, *,
                   step_mhz: float | None = None) -> FloatArray:
    """Delta_rel(nu) = F(nu) / sqrt(dnu tau) of ``cfg``, shape (n_freq,).

    :func:`noise_factor_for` then :func:`delta_rel_for` (``step_mhz`` overrides dnu).
    """
    return radiometer(cfg).relative_noise(freq_mhz, t_k, design, step_mhz=step_mhz)
