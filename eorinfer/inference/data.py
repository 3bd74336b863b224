"""Observed spectra: mock data from the simulator, or a measured spectrum from a file.

Noise (radiometer equation): sigma(nu) = T(nu) Delta_rel(nu), Delta_rel = F(nu) /
sqrt(dnu tau), with dnu = ``freqs.step_mhz`` (converted to Hz) and tau =
``observation.integration_days`` (converted to s). The noise factor F comes from
``noise.eta_max`` when set; else, for a station beam, from the design product (``beam.design``
or ``design.file``; its frequencies must cover the data): with ``noise.radiometer = "exact"``
(default) its exact ``noise_factor`` (sigma[S] / E[S_sky] from the voltage covariance,
receiver noise included, :mod:`eorinfer.design.exact_noise`), with ``"appendix"`` the
Appendix's ``eta_max`` (the paper's approximation). For a single element (any beam kind except
``station``) F = 1 + T_rcv / T (exact, T the sky spectrum) or 1 (appendix). The paper's
numbers: eta_max = 2.5, tau = 10 days, dnu = 1 MHz give Delta_rel = 2.7e-6.
"""

from __future__ import annotations

import dataclasses
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError
from eorinfer.products.observed import ObservedSpectrum, read_observed_fields


def eta_max_for(cfg: Any, freq_mhz: FloatArray, name: str = "eta_max") -> FloatArray:
    """eta_max(nu) (or the design's ``name`` curve) for a configuration (module docstring).

    Raises
    ------
    ConfigError
        For a station beam without eta_max or design file, or a design file whose
        frequencies do not cover the data.
    """
    freq = np.asarray(freq_mhz, float)
    if cfg.noise.eta_max is not None:
        return np.full(freq.shape, float(cfg.noise.eta_max))
    path = getattr(cfg.beam, "design", None) or getattr(cfg.design, "file", None)
    if path:
        from eorinfer.products.design import read_design

        prod = read_design(path)
        f_d = np.asarray(prod.freq_mhz, float)
        if getattr(prod, name, None) is None:
            raise ConfigError("noise.radiometer", cfg.noise.radiometer,
                              f"'appendix', or a design with the exact {name} ({path} predates "
                              "it: run eorinfer design again)")
        eta = np.asarray(getattr(prod, name), float)
        good = np.isfinite(eta)
        tol = 1e-6 * max(1.0, float(np.max(np.abs(f_d))))
        if not np.any(good) or freq.min() < f_d[good].min() - tol or \
                freq.max() > f_d[good].max() + tol:
            lo, hi = (f_d[good].min(), f_d[good].max()) if np.any(good) else (np.nan, np.nan)
            raise ConfigError("beam.design", str(path),
                              f"a design whose {name} covers the data, {freq.min():g}-"
                              f"{freq.max():g} MHz (it covers {lo:g}-{hi:g} MHz)")
        return np.interp(freq, f_d[good], eta[good])
    if cfg.beam.kind == "station":
        raise ConfigError("noise.eta_max", None, "a value, or beam.design / design.file with "
                          "eta_max, for a station beam")
    return np.ones(freq.shape)


def noise_factor_for(cfg: Any, freq_mhz: FloatArray,
                     t_k: FloatArray | None = None) -> FloatArray:
    """Noise factor F(nu) of the radiometer equation (see the module docstring).

    Parameters
    ----------
    cfg : AnalysisConfig
    freq_mhz : ndarray, shape (n_freq,)
    t_k : ndarray, shape (n_freq,), optional
        Sky spectrum of a single element (its antenna temperature), for the receiver term.

    Returns
    -------
    ndarray, shape (n_freq,)
    """
    exact = getattr(cfg.noise, "radiometer", "appendix") == "exact"
    single = cfg.noise.eta_max is None and not (
        getattr(cfg.beam, "design", None) or getattr(cfg.design, "file", None)) \
        and cfg.beam.kind != "station"
    if not exact:
        return eta_max_for(cfg, freq_mhz)
    if single:
        from eorinfer.design.exact_noise import receiver_temperature

        f = np.asarray(freq_mhz, float)
        if t_k is None:
            return np.ones(f.shape)
        t_rcv = receiver_temperature(cfg.noise.receiver_temperature_k, f)
        return 1.0 + t_rcv / np.asarray(t_k, float)
    return eta_max_for(cfg, freq_mhz, "eta_max" if cfg.noise.eta_max is not None
                       else "noise_factor")


def relative_noise(cfg: Any, freq_mhz: FloatArray,
                   t_k: FloatArray | None = None) -> FloatArray:
    """Delta_rel(nu) = F(nu) / sqrt(dnu tau), shape (n_freq,) (:func:`noise_factor_for`)."""
    dnu_hz = float(cfg.freqs.step_mhz) * 1e6
    tau_s = float(cfg.observation.integration_days) * 86400.0
    return noise_factor_for(cfg, freq_mhz, t_k) / math.sqrt(dnu_hz * tau_s)


def mock_data(cfg: Any, sky_k: FloatArray | None = None,
              freq_mhz: FloatArray | None = None) -> ObservedSpectrum:
    """Simulated sky + injected 21 cm signal + a seeded radiometer-noise realisation.

    Parameters
    ----------
    cfg : AnalysisConfig
        Uses the simulator sections, ``signal``, ``noise``, ``foreground``.
    sky_k, freq_mhz : ndarray, shape (n_freq,), optional
        A precomputed noiseless sky spectrum (skips :func:`eorinfer.simulate.simulate`).

    Returns
    -------
    ObservedSpectrum
    """
    from eorinfer.signal.registry import signal_from_config

    if sky_k is None:
        from eorinfer.simulate import simulate

        spec = simulate(cfg)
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
    rel = relative_noise(cfg, freq, sky) if cfg.noise.sigma_k is None else None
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


def read_spectrum_data(path: str | os.PathLike[str], cfg: Any = None) -> ObservedSpectrum:
    """Read a spectrum to fit.

    Accepted: netCDF with ``t_k`` (and ``sigma_k``; from :func:`write_observed_spectrum` or
    the pipeline's ``data.nc``) or ``t_ant_k`` (from ``eorinfer simulate``), or a text file
    with columns nu [MHz], T [K][, sigma [K]].

    Parameters
    ----------
    path : path
    cfg : AnalysisConfig, optional
        Gives sigma from the radiometer equation when the file has none.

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
            raise InputError(f"{str(Path(path))!r} has no sigma column; give a configuration")
        freq, t = fields["freq_mhz"], fields["t_k"]
        rel = relative_noise(cfg, freq, t) if cfg.noise.sigma_k is None else None
        fields["sigma_k"] = t * rel if rel is not None else np.full(freq.shape,
                                                                    float(cfg.noise.sigma_k))
        if rel is not None:
            fields["delta_rel"] = rel
    return ObservedSpectrum(**fields)


def replace_data(data: ObservedSpectrum, **changes: Any) -> ObservedSpectrum:
    """A copy with some fields changed."""
    return dataclasses.replace(data, **changes)
