"""A measured spectrum ready to fit: the ``[data]`` section applied to a file.

:func:`load_measured` reads the file (text through :mod:`eorinfer.inference.textspec`, or
netCDF), drops flagged channels (weight 0, outside ``data.band_mhz``, inside a
``data.flag_mhz`` range) and attaches the noise the likelihood will use:

============  =====================================================================
noise.model   sigma_k of the returned spectrum
============  =====================================================================
fit           a first estimate from fourth differences of T (robust: 1.4826 x the
              median absolute value, normalised by the weights); it only sets the
              widths of ``auto_foreground`` priors and the report's reference lines,
              the fit treats the level as a parameter
given         the file's sigma column, else ``noise.sigma_k``; divided by sqrt(weight)
radiometer    T Delta_rel / sqrt(weight), with dnu the median channel spacing of the
              data and tau = ``observation.integration_days``
auto          given when the file has a sigma column or ``noise.sigma_k`` is set, else
              radiometer
============  =====================================================================

The weights of the kept channels are stored in ``weights`` (typed); the frequencies and line
numbers of every dropped channel in ``meta["flagged_mhz"]`` / ``meta["n_flagged"]``.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.config import AnalysisConfig
from eorinfer.errors import ConfigError, InputError, plain
from eorinfer.inference.measured import estimate_noise_level, subset_spectrum, weights_of
from eorinfer.inference.textspec import read_text_spectrum
from eorinfer.pipeline.observed_data import read_spectrum_data, relative_noise
from eorinfer.products.observed import NETCDF_SUFFIXES, LSTSpectra, ObservedSpectrum, is_lst_text


def noise_mode(cfg: AnalysisConfig, has_sigma_column: bool) -> str:
    """The effective noise model: 'fit', 'given' or 'radiometer' (see the module docstring)."""
    mode = cfg.noise.model
    if mode == "auto":
        return "given" if (has_sigma_column or cfg.noise.sigma_k is not None) else "radiometer"
    if mode == "given" and not (has_sigma_column or cfg.noise.sigma_k is not None):
        raise ConfigError("noise.model", "given", "a sigma column in the data or noise.sigma_k "
                          "(or noise.model = 'fit' to fit the level)")
    return mode


def _mask(freq: FloatArray, weights: FloatArray, cfg: AnalysisConfig) -> np.ndarray:
    keep = weights > 0
    band = cfg.data.band_mhz
    if band is not None:
        keep &= (freq >= band[0]) & (freq <= band[1])
    for lo, hi in cfg.data.flag_mhz:
        keep &= ~((freq >= lo) & (freq <= hi))
    return keep


def check_grid(cfg: AnalysisConfig, freq_mhz: FloatArray,
               log: Callable[[str], None] | None = None) -> None:
    """Compare ``[freqs]`` with the data grid (``data.freqs``: 'ignore' logs, 'error' raises)."""
    grid = cfg.freqs.grid()
    freq = np.asarray(freq_mhz, float)
    same = grid.shape == freq.shape and np.allclose(grid, freq, rtol=0, atol=1e-6)
    if same:
        return
    text = (f"[freqs] ({cfg.freqs.start_mhz:g}-{cfg.freqs.stop_mhz:g} MHz in "
            f"{cfg.freqs.step_mhz:g} MHz steps, {grid.size} channels) differs from the data "
            f"grid ({freq.min():g}-{freq.max():g} MHz, {freq.size} channels)")
    if cfg.data.freqs == "error":
        raise ConfigError("freqs", f"{cfg.freqs.start_mhz:g}-{cfg.freqs.stop_mhz:g} MHz",
                          f"the data grid ({text}); remove [freqs] or set data.freqs = "
                          "'ignore'")
    if log is not None:
        log(f"note: {text}; the data grid is used")


def load_measured(cfg: AnalysisConfig, path: str | os.PathLike[str] | None = None,
                  log: Callable[[str], None] | None = None) -> ObservedSpectrum:
    """The measured spectrum of ``cfg.data`` (or ``path``), flagged channels removed.

    Parameters
    ----------
    cfg : AnalysisConfig
        ``data``, ``noise``, ``observation``, ``freqs``.
    path : path, optional
        Overrides ``data.file`` (``--set data.file=FILE``).
    log : callable, optional
        Receives the message about a disagreeing [freqs] section.

    Returns
    -------
    ObservedSpectrum
        ``truth`` None; ``meta`` with ``source``, ``measured`` (True), ``weights``,
        ``n_flagged``, ``flagged_mhz``, ``sigma_source``, ``noise_model``, ``columns``,
        ``units``.

    Raises
    ------
    InputError
        For an unreadable file (naming the line and column) or fewer than 6 channels left.
    ConfigError
        For a noise model the data cannot support, or a [freqs] grid that disagrees when
        ``data.freqs = 'error'``.
    """
    src = path if path is not None else cfg.data.file
    if not src:
        raise ConfigError("data.file", None, "a spectrum file (or --set data.file=FILE)")
    p = Path(src)
    meta: dict[str, Any] = {"source": str(p), "data_file": str(p), "measured": True}
    if p.suffix in NETCDF_SUFFIXES or is_lst_text(p):  # an LST text file reads like a cube
        return _netcdf_spectrum(p, cfg, log)
    ts = read_text_spectrum(p, cfg.data.columns)
    freq, t, w, sig_file, lines = ts.freq_mhz, ts.t_k, ts.weights, ts.sigma_k, ts.lines
    meta.update({"columns": ts.columns, "units": ts.units})
    keep = _mask(freq, w, cfg)
    if int(keep.sum()) < 6:
        raise InputError(f"{plain(str(p))}: {int(keep.sum())} channels left after flagging and "
                         f"data.band_mhz = {plain(cfg.data.band_mhz)}; at least 6 are needed")
    meta["n_flagged"] = int((~keep).sum())
    meta["flagged_mhz"] = [float(v) for v in freq[~keep]]
    meta["flagged_lines"] = [int(v) for v in lines[~keep]]
    freq, t, w = freq[keep], t[keep], w[keep]
    sig_file = sig_file[keep] if sig_file is not None else None
    check_grid(cfg, freq, log)
    mode = noise_mode(cfg, sig_file is not None)
    root_w = np.sqrt(w)
    rel = None
    if mode == "fit":
        sigma = estimate_noise_level(t, w) / root_w
        meta["sigma_source"] = "estimate (fourth differences; the fit treats it as a parameter)"
    elif mode == "given":
        if sig_file is not None:
            sigma, meta["sigma_source"] = sig_file / root_w, "file"
        else:
            sigma = float(cfg.noise.sigma_k) / root_w
            meta["sigma_source"] = "noise.sigma_k"
    else:
        step = float(np.median(np.diff(freq)))
        rel = relative_noise(cfg, freq, step_mhz=step) / root_w
        sigma = t * rel
        meta["sigma_source"] = f"radiometer (dnu = {step:g} MHz)"
    meta["noise_model"] = mode
    return ObservedSpectrum(freq_mhz=freq, t_k=t, sigma_k=sigma, truth=None, meta=meta,
                            delta_rel=rel, weights=w)


def _netcdf_spectrum(p: Path, cfg: AnalysisConfig,
                     log: Callable[[str], None] | None) -> ObservedSpectrum:
    """A netCDF spectrum (as today: truth and sigma kept) with the [data] band and flags."""
    data = read_spectrum_data(p, cfg)
    freq = np.asarray(data.freq_mhz)
    keep = _mask(freq, weights_of(data), cfg)
    if int(keep.sum()) < 6:
        raise InputError(f"{plain(str(p))}: {int(keep.sum())} channels left after flagging; at "
                         "least 6 are needed")
    check_grid(cfg, freq[keep], log)
    if isinstance(data, LSTSpectra):  # an LST-resolved cube: the same channels of every bin
        return data.select(keep)  # type: ignore[return-value]
    return subset_spectrum(data, keep)


