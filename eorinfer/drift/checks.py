"""Input validation shared by the drift-scan functions."""

from __future__ import annotations

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError


def check_inputs(freq_mhz: FloatArray, latitude_deg: float) -> tuple[FloatArray, float]:
    """Validate frequencies (> 0 MHz, finite) and latitude ([-90, 90] deg).

    Returns
    -------
    freq : ndarray, shape (n_freq,)
        Frequencies in MHz.
    latitude_rad : float
        Latitude in rad.
    """
    freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
    if freq.ndim != 1 or freq.size == 0:
        raise ConfigError("freqs", freq.shape, "a non-empty 1-d array of frequencies")
    if not np.all(np.isfinite(freq)) or np.any(freq <= 0):
        raise ConfigError("freqs", float(np.nanmin(freq)), "finite frequencies > 0 MHz")
    lat = float(latitude_deg)
    if not -90.0 <= lat <= 90.0:
        raise ConfigError("site.latitude_deg", lat, "a latitude in [-90, 90] deg")
    return freq, np.radians(lat)
