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
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError
from eorinfer.inference.likelihood import check_spectrum
from eorinfer.utils.io import load_netcdf, write_netcdf

#: Per-channel entries of ``meta`` stored as netCDF variables (weights: measured data).
_PER_CHANNEL = ("rel_noise", "signal_mk", "t_fg_k", "weights")
#: Entries of a measured spectrum's ``meta`` read back from the netCDF ``meta`` attribute.
_MEASURED_KEYS = ("measured", "n_flagged", "flagged_mhz", "flagged_lines", "sigma_source",
                  "noise_model", "columns", "units", "data_file")


@dataclass(frozen=True)
class ObservedSpectrum:
    """A spectrum to fit.

    Attributes
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Channel centres in MHz.
    t_k : ndarray, shape (n_freq,)
        Measured (or mock) antenna temperature in K.
    sigma_k : ndarray, shape (n_freq,)
        Noise sd in K (the one used to draw the mock noise, or given with the data).
    truth : dict or None
        Injected values (signal parameters by name, foreground ``a0..an`` of the noiseless
        spectrum's least-squares fit); None for real data.
    meta : dict
        ``rel_noise`` (Delta_rel, shape (n_freq,)), ``signal_mk`` (injected dT_b),
        ``t_fg_k`` (noiseless sky), labels.
    """

    freq_mhz: FloatArray
    t_k: FloatArray
    sigma_k: FloatArray
    truth: dict[str, float] | None = None
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        check_spectrum(self.freq_mhz, self.t_k, "data")
        s = np.broadcast_to(np.asarray(self.sigma_k, float), np.shape(self.t_k)).copy()
        if not np.all(np.isfinite(s)) or np.any(s <= 0):
            raise InputError("data: sigma_k must be finite and > 0 K in every channel")
        object.__setattr__(self, "sigma_k", s)

    @property
    def rel_noise(self) -> FloatArray:
        """Delta_rel(nu) (from meta, else sigma / T)."""
        rel = self.meta.get("rel_noise")
        return np.asarray(rel, float) if rel is not None else self.sigma_k / self.t_k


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
        from eorinfer.design.products import read_design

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
    meta = {"rel_noise": (rel if rel is not None else sigma / t_true).tolist(),
            "signal_mk": sig_mk.tolist(), "t_fg_k": sky.tolist(),
            "noise_seed": int(cfg.noise.seed), "source": "mock", **labels}
    return ObservedSpectrum(freq_mhz=freq, t_k=t_true + noise, sigma_k=sigma, truth=truth,
                            meta=meta)


def write_observed_spectrum(data: ObservedSpectrum, path: str | os.PathLike[str]) -> Path:
    """Write an :class:`ObservedSpectrum` to netCDF atomically.

    Read it back with :func:`read_spectrum_data`.
    """
    import xarray as xr

    from eorinfer.utils.provenance import provenance

    meta = {k: v for k, v in data.meta.items() if k not in _PER_CHANNEL}
    dvars: dict[str, Any] = {"t_k": (("freq",), np.asarray(data.t_k)),
                             "sigma_k": (("freq",), np.asarray(data.sigma_k))}
    for key in _PER_CHANNEL:
        if key in data.meta:
            dvars[key] = (("freq",), np.asarray(data.meta[key], float))
    ds = xr.Dataset(dvars, coords={"freq_mhz": (("freq",), np.asarray(data.freq_mhz))},
                    attrs={"truth": json.dumps(data.truth), "meta": json.dumps(meta, default=str),
                           "eorinfer_version": provenance()["eorinfer_version"]})
    return write_netcdf(ds, path)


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
    p = Path(path)
    if not p.is_file():
        raise InputError(f"data file {str(p)!r} does not exist")
    truth = None
    meta: dict[str, Any] = {"source": str(p)}
    sigma = None
    if p.suffix in (".nc", ".h5", ".nc4"):
        with load_netcdf(p, "data file") as ds:
            if "freq_mhz" not in ds.coords and "freq_mhz" not in ds:
                raise InputError(f"{str(p)!r} has no freq_mhz")
            freq = ds["freq_mhz"].values.astype(float)
            key = "t_k" if "t_k" in ds else "t_ant_k" if "t_ant_k" in ds else None
            if key is None:
                raise InputError(f"{str(p)!r} has neither t_k nor t_ant_k")
            t = ds[key].values.astype(float)
            if "sigma_k" in ds:
                sigma = ds["sigma_k"].values.astype(float)
            for extra in _PER_CHANNEL:
                if extra in ds:
                    meta[extra] = ds[extra].values.astype(float).tolist()
            if "meta" in ds.attrs:  # what a measured spectrum carries besides its channels
                stored = json.loads(ds.attrs["meta"])
                meta.update({k: stored[k] for k in _MEASURED_KEYS if k in stored})
            if "truth" in ds.attrs:
                truth = json.loads(ds.attrs["truth"]) or None
    else:
        try:
            arr = np.loadtxt(p, ndmin=2)
        except ValueError as exc:
            raise InputError(f"{str(p)!r} is not a numeric table nu, T[, sigma]: {exc}") from exc
        if arr.shape[1] not in (2, 3):
            raise InputError(f"{str(p)!r} has {arr.shape[1]} columns; expected nu, T[, sigma]")
        freq, t = arr[:, 0], arr[:, 1]
        sigma = arr[:, 2] if arr.shape[1] == 3 else None
    check_spectrum(freq, t, str(p))
    if sigma is None:
        if cfg is None:
            raise InputError(f"{str(p)!r} has no sigma column; give a configuration")
        rel = relative_noise(cfg, freq, t) if cfg.noise.sigma_k is None else None
        sigma = t * rel if rel is not None else np.full(freq.shape, float(cfg.noise.sigma_k))
        if rel is not None:
            meta["rel_noise"] = rel.tolist()
    return ObservedSpectrum(freq_mhz=freq, t_k=t, sigma_k=sigma, truth=truth, meta=meta)


def replace_data(data: ObservedSpectrum, **changes: Any) -> ObservedSpectrum:
    """A copy with some fields changed."""
    return dataclasses.replace(data, **changes)
