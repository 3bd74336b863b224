"""Helpers of measured spectra: channel weights, subsets, a first noise estimate.

The reader that applies the ``[data]`` section to a file (:func:`load_measured`) is assembled
at the pipeline layer, :mod:`eorinfer.pipeline.measured_data`.
"""

from __future__ import annotations

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import InputError
from eorinfer.products.observed import META_PER_CHANNEL, ObservedSpectrum

_D4 = np.array([1.0, -4.0, 6.0, -4.0, 1.0])

def estimate_noise_level(t_k: FloatArray, weights: FloatArray | None = None) -> float:
    """Robust white-noise level sigma0 (K) from fourth differences of a spectrum.

    d_i = sum_k c_k T_{i+k}, c = (1, -4, 6, -4, 1), has variance sigma0^2 sum_k c_k^2 / w_{i+k}
    for noise sigma0 / sqrt(w); smooth foregrounds and broad troughs are nearly cancelled.

    Parameters
    ----------
    t_k : ndarray, shape (n_freq,)
    weights : ndarray, shape (n_freq,), optional

    Returns
    -------
    float
        1.4826 median |d_i| / sqrt(sum_k c_k^2 / w_{i+k}).
    """
    t = np.asarray(t_k, float)
    w = np.ones_like(t) if weights is None else np.asarray(weights, float)
    if t.size < 6:
        raise InputError(f"at least 6 channels are needed to estimate the noise; got {t.size}")
    d = np.convolve(t, _D4, mode="valid")
    var = np.convolve(1.0 / w, _D4**2, mode="valid")
    return float(1.4826 * np.median(np.abs(d) / np.sqrt(var)))


def subset_spectrum(data: ObservedSpectrum, keep: np.ndarray) -> ObservedSpectrum:
    """The channels ``keep`` (bool, shape (n_freq,)) of a spectrum; the others count as flagged.

    Per-channel ``meta`` entries are cut the same way.
    """
    if np.all(keep):
        return data
    freq = np.asarray(data.freq_mhz)
    meta = dict(data.meta)
    for key in META_PER_CHANNEL:
        if key in meta:
            meta[key] = np.asarray(meta[key], float)[keep].tolist()
    meta["n_flagged"] = int(meta.get("n_flagged", 0)) + int((~keep).sum())
    meta["flagged_mhz"] = list(meta.get("flagged_mhz", [])) + [float(v) for v in freq[~keep]]
    return ObservedSpectrum(freq_mhz=freq[keep], t_k=np.asarray(data.t_k)[keep],
                            sigma_k=np.asarray(data.sigma_k)[keep], truth=data.truth, meta=meta,
                            delta_rel=None if data.delta_rel is None else data.delta_rel[keep],
                            weights=None if data.weights is None else data.weights[keep])


def weights_of(data: ObservedSpectrum) -> FloatArray:
    """Channel weights of a spectrum (ones for mock data), shape (n_freq,)."""
    return data.channel_weights


def is_measured(data: ObservedSpectrum) -> bool:
    """True for a spectrum read through :func:`load_measured` (no truth, no mock)."""
    return bool(data.meta.get("measured", False))
