"""Built-in spectral-index maps: a labelled construction selectable by name in ``sky.index_map``.

Sign convention: the package writes the power law as T ~ nu^alpha with alpha negative
(``sky.spectral_index = -2.7``). The literature quotes beta = -alpha > 0 (T ~ nu^-beta); the
constructions here are defined in beta and returned as alpha = -beta.

``"brightness_latitude"`` (:func:`brightness_latitude_beta`) ties beta to the 408 MHz
brightness and the Galactic latitude of each pixel::

    w_b = exp(-|b| / 10 deg)                                  (1 on the plane, -> 0 in the halo)
    w_T = clip(ln(T408 / 15 K) / ln(150 K / 15 K), 0, 1)       (0 for the coldest sky, 1 >= 150 K)
    beta = 2.45 + 0.18 (1 - w_b) (1 - w_T)

so beta lies in [2.45, 2.63]: 2.55-2.63 (median 2.60 on Haslam) over the high-latitude halo
and 2.45 on the bright plane. The numbers follow Guzman et al. (2011, A&A 525, A138), whose
45-408 MHz index is 2.5-2.6 in the halo and flatter, about 2.45-2.5, towards the plane, where
free-free absorption and thermal emission flatten the spectrum. This is a labelled
approximation with that range and those trends, **not** a measured index map: no second survey
frequency is available offline. The brightness enters as the map at its reference frequency
scaled to 408 MHz with beta = 2.55 (the identity for a 408 MHz map such as Haslam's).

An optional spectral curvature (``sky.index_curvature``, c) applies to any index:
T = (T_ref - T_off) (nu / nu_ref)^(alpha + c ln(nu / nu_ref)) + T_off
(:meth:`eorinfer.sky.model.SkyModel.temperature`).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError

BETA_PLANE = 2.45
"""beta on the bright Galactic plane (flattest)."""
BETA_HALO = 2.63
"""beta of the coldest high-latitude sky (steepest)."""
LATITUDE_SCALE_DEG = 10.0
"""e-folding of the plane weight w_b in |b|, deg."""
T_COLD_K = 15.0
"""408 MHz brightness at which w_T = 0, K (the coldest Haslam sky is ~14-16 K)."""
T_BRIGHT_K = 150.0
"""408 MHz brightness at and above which w_T = 1, K."""
_BETA_SCALE = 2.55  # only to bring a map at another reference frequency to 408 MHz

SOURCE = "Guzman et al. 2011 (A&A 525, A138) 45-408 MHz range"


def brightness_latitude_beta(t408_k: FloatArray, gal_lat_rad: FloatArray) -> FloatArray:
    """beta = -alpha of the ``"brightness_latitude"`` construction (see the module docstring).

    Parameters
    ----------
    t408_k : ndarray, shape (n_pix,)
        Brightness at 408 MHz in K.
    gal_lat_rad : ndarray, shape (n_pix,)
        Galactic latitude of each pixel in rad.

    Returns
    -------
    ndarray, shape (n_pix,)
        beta in [BETA_PLANE, BETA_HALO]: larger (steeper) at high latitude and low brightness.
    """
    t = np.maximum(np.asarray(t408_k, dtype=float), T_COLD_K)
    w_t = np.clip(np.log(t / T_COLD_K) / np.log(T_BRIGHT_K / T_COLD_K), 0.0, 1.0)
    w_b = np.exp(-np.abs(np.asarray(gal_lat_rad, dtype=float)) / np.deg2rad(LATITUDE_SCALE_DEG))
    return BETA_PLANE + (BETA_HALO - BETA_PLANE) * (1.0 - w_b) * (1.0 - w_t)


def galactic_latitude_equatorial(nside: int) -> FloatArray:
    """Galactic latitude of the pixel centres of an equatorial RING grid.

    Parameters
    ----------
    nside : int
        HEALPix resolution.

    Returns
    -------
    ndarray, shape (12 nside^2,)
        b in rad.
    """
    import healpy as hp

    theta, phi = hp.pix2ang(nside, np.arange(hp.nside2npix(nside)))
    theta_g, _ = hp.Rotator(coord=["C", "G"])(theta, phi)
    return np.pi / 2 - np.asarray(theta_g, dtype=float)


def _brightness_latitude(t_ref_k: FloatArray, nside: int, ref_freq_mhz: float) -> FloatArray:
    t408 = np.asarray(t_ref_k, dtype=float) * (408.0 / ref_freq_mhz) ** (-_BETA_SCALE)
    return -brightness_latitude_beta(t408, galactic_latitude_equatorial(nside))


CONSTRUCTIONS: dict[str, Callable[[FloatArray, int, float], FloatArray]] = {
    "brightness_latitude": _brightness_latitude,
}
"""Name -> f(t_ref_k (equatorial RING), nside, ref_freq_mhz) -> alpha per pixel."""

LABELS = {"brightness_latitude": f"brightness-latitude index (approximation; {SOURCE})"}


def construction_name(value: str) -> str | None:
    """The construction ``sky.index_map`` names, or None when it names a file.

    A value that is an existing file is a file. A config file's relative paths are made
    absolute against its folder, so a construction name also arrives as ``/dir/NAME``; a value
    whose final component is a construction name and that is not a file is that construction.

    Parameters
    ----------
    value : str
        The ``sky.index_map`` setting.

    Returns
    -------
    str or None

    Raises
    ------
    ConfigError
        When the value is neither a known construction nor an existing file.
    """
    if Path(value).is_file():
        return None
    if value in CONSTRUCTIONS or Path(value).name in CONSTRUCTIONS:
        return Path(value).name
    raise ConfigError("sky.index_map", value, "a construction name "
                      f"({', '.join(sorted(CONSTRUCTIONS))}) or an existing HEALPix FITS file")


def index_map_file(value: str | None) -> str | None:
    """The file ``sky.index_map`` names, or None when it is unset or a construction.

    Parameters
    ----------
    value : str or None
        The ``sky.index_map`` setting.

    Returns
    -------
    str or None

    Raises
    ------
    ConfigError
        As :func:`construction_name`.
    """
    if value is None or construction_name(value) is not None:
        return None
    return value


def constructed_index(name: str, t_ref_k: FloatArray, nside: int,
                      ref_freq_mhz: float) -> FloatArray:
    """alpha per pixel of the construction ``name`` for the sky ``t_ref_k``.

    Parameters
    ----------
    name : str
        A key of :data:`CONSTRUCTIONS`.
    t_ref_k : ndarray, shape (12 nside^2,)
        Sky at ``ref_freq_mhz`` in K, equatorial frame, RING order (zero level included).
    nside : int
        Its HEALPix resolution.
    ref_freq_mhz : float
        Its frequency in MHz.

    Returns
    -------
    ndarray, shape (12 nside^2,)
        alpha (negative, package convention).
    """
    return CONSTRUCTIONS[name](t_ref_k, nside, ref_freq_mhz)
