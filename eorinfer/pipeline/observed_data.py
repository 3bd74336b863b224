"""Observed spectra: mock data from the simulator, or a spectrum read from a file.

Noise (radiometer equation): sigma(nu) = T(nu) Delta_rel(nu), with Delta_rel and the noise
factor behind it from :mod:`eorinfer.pipeline.assemble_noise` (``noise_factor_for`` and
``relative_noise`` are re-exported here). The spectrum type and its file format are
:mod:`eorinfer.products.observed`.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.config import AnalysisConfig
from eorinfer.errors import InputError, plain
from eorinfer.pipeline.assemble_noise import noise_factor_for, relative_noise
from eorinfer.products.design import DesignProduct
from eorinfer.products.observed import ObservedSpectrum, read_observed_fields

__all__ = ["mock_data", "noise_factor_for", "read_spectrum_data", "relative_noise"]


def mock_data(cfg: AnalysisConfig, sky_k: FloatArray | None = None,
              freq_mhz: FloatArray | None = None, *,
              design: DesignProduct | None = None) -> ObservedSpectrum:
    """Simulated sky + injected 21 cm signal + a seeded radiometer-noise realisation.

    Parameters
    ----------
    cfg : AnalysisConfig
        Uses the simulator sections, ``signal``, ``noise``, ``foreground``.
    sky_k, freq_mhz : ndarray, shape (n_freq,), optional
        A precomputed noiseless sky spectrum (skips
        :func:`eorinfer.pipeline.assemble_simulate.simulate`).
    design : DesignProduct, optional
        The design of a station beam, for the simulation and the noise factor (default: the
        one ``design.file`` names).

    Returns
    -------
    ObservedSpectrum
    """
    from eorinfer.signal.registry import signal_from_config

    if sky_k is None:
        from eorinfer.pipeline.assemble_simulate import simulate

        spec = simulate(cfg, design=design)
        freq, sky = np.asarray(spec.freq_mhz, float), np.asarray(spec.t_ant_k, float)
        labels = {"sky_label": spec.sky_label, "beam_label": spec.beam_label}
    else:
        freq = np.asarray(freq_mhz, float)
        sky = np.asarray(sky_k, float)
        labels = {"sky_label": "given", "beam_label": "given"}
    truth: dict[str, float] = {}
    if cfg.signal.model != "none":
        model, theta = signal_from_config(cfg.signal)
        sig_mk = np.asarray(model(freq, theta), float)
        truth.update({n: float(v) for n, v in zip(model.param_names, theta, strict=True)})
    else:
        sig_mk = np.zeros_like(freq)
    t_true = sky + 1e-3 * sig_mk
    rel = relative_noise(cfg, freq, sky, design) if cfg.noise.sigma_k is None else None
    sigma = np.full(freq.shape, float(cfg.noise.sigma_k)) if rel is None else t_true * rel
    noise = np.zeros_like(freq)
    if cfg.noise.inject:
        noise = np.random.default_rng(cfg.noise.seed).standard_normal(freq.size) * sigma
    from eorinfer.inference.model import ForegroundBasis

    fg = ForegroundBasis(freq, cfg.foreground.model, cfg.foreground.degree,
                         cfg.foreground.ref_freq_mhz, cfg.foreground.beta)
    coeffs, _ = fg.least_squares(sky, sigma)
    truth.update({n: float(v) for n, v in zip(fg.param_names, coeffs, strict=True)})
    meta = {"signal_mk": sig_mk.tolist(), "t_fg_k": sky.tolist(),
            "noise_seed": int(cfg.noise.seed), "source": "mock", **labels}
    return ObservedSpectrum(freq_mhz=freq, t_k=t_true + noise, sigma_k=sigma, truth=truth,
                            meta=meta, delta_rel=rel if rel is not None else sigma / t_true)


def read_spectrum_data(path: str | os.PathLike[str], cfg: AnalysisConfig | None = None, *,
                       design: DesignProduct | None = None) -> ObservedSpectrum:
    """Read a spectrum to fit.

    Accepted: netCDF with ``t_k`` (and ``sigma_k``; from :func:`write_observed_spectrum` or
    the pipeline's ``data.nc``) or ``t_ant_k`` (from ``eorinfer simulate``), or a text file
    with columns nu [MHz], T [K][, sigma [K]].

    Parameters
    ----------
    path : path
    cfg : AnalysisConfig, optional
        Gives sigma from the radiometer equation when the file has none.
    design : DesignProduct, optional
        The design of a station beam, for that sigma (default: ``design.file``).

    Returns
    -------
    ObservedSpectrum

    Raises
    ------
    InputError
        Missing file, unknown layout, NaN or non-positive temperatures, or no sigma and
        no configuration to derive it from.
    """
    fields = read_observed_fields(path)
    if fields["sigma_k"] is None:
        if cfg is None:
            raise InputError(f"{plain(str(Path(path)))} has no sigma column; give a configuration")
        freq, t = fields["freq_mhz"], fields["t_k"]
        rel = relative_noise(cfg, freq, t, design) if cfg.noise.sigma_k is None else None
        fields["sigma_k"] = t * rel if rel is not None else np.full(freq.shape,
                                                                    float(cfg.noise.sigma_k))
        if rel is not None:
            fields["delta_rel"] = rel
    return ObservedSpectrum(**fields)

