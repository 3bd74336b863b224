"""Direction conventions shared by beams, the drift scan and the array design.

Directions are unit vectors n = (n_x, n_y, n_z) in the local topocentric frame: e_x east,
e_y north, n_z = cos(zenith angle) up. Beam patterns live on a HEALPix grid whose "polar axis"
is the local zenith, so HEALPix (theta, phi) are (zenith angle, angle from east towards north),
and every pixel has the same solid angle 4 pi / N_pix.
"""

from __future__ import annotations

from dataclasses import dataclass

import healpy as hp
import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError

C_LIGHT_M_S = 299_792_458.0


@dataclass(frozen=True)
class Hemisphere:
    """The upper hemisphere on a HEALPix grid in the topocentric frame.

    Attributes
    ----------
    nside : int
        HEALPix resolution.
    pix : ndarray of int, shape (n_pix,)
        RING indices of the pixels above the horizon (n_z > 0).
    n : ndarray, shape (n_pix, 3)
        Unit direction vectors (east, north, up).
    domega_sr : float
        Solid angle of one pixel in sr.
    """

    nside: int
    pix: np.ndarray
    n: FloatArray
    domega_sr: float

    @property
    def zenith_angle_rad(self) -> FloatArray:
        """Zenith angle of each pixel in rad, shape (n_pix,)."""
        return np.arccos(np.clip(self.n[:, 2], -1.0, 1.0))

    @property
    def azimuth_rad(self) -> FloatArray:
        """Angle from east towards north in rad, shape (n_pix,)."""
        return np.arctan2(self.n[:, 1], self.n[:, 0])


def hemisphere(nside: int) -> Hemisphere:
    """Pixels of the upper hemisphere at HEALPix resolution ``nside``.

    Parameters
    ----------
    nside : int
        A power of two.

    Returns
    -------
    Hemisphere
    """
    if not hp.isnsideok(nside):
        raise ConfigError("nside", nside, "a power of two (1, 2, 4, ..., 8192)")
    npix = hp.nside2npix(nside)
    vec = np.array(hp.pix2vec(nside, np.arange(npix))).T
    up = vec[:, 2] > 0
    return Hemisphere(nside=nside, pix=np.nonzero(up)[0], n=vec[up],
                      domega_sr=4 * np.pi / npix)


def wavelength_m(freq_mhz: FloatArray | float) -> FloatArray:
    """Wavelength in m for frequencies in MHz."""
    return C_LIGHT_M_S / (np.asarray(freq_mhz, dtype=float) * 1e6)


def equatorial_to_topocentric(dec_rad: FloatArray, hour_angle_rad: FloatArray,
                              latitude_rad: float) -> FloatArray:
    """Topocentric unit vectors (east, north, up) of equatorial directions.

    Parameters
    ----------
    dec_rad : ndarray
        Declination in rad.
    hour_angle_rad : ndarray
        Hour angle H = LST - RA in rad (broadcast against ``dec_rad``).
    latitude_rad : float
        Site latitude in rad.

    Returns
    -------
    ndarray, shape (..., 3)
    """
    sd, cd = np.sin(dec_rad), np.cos(dec_rad)
    sh, ch = np.sin(hour_angle_rad), np.cos(hour_angle_rad)
    sl, cl = np.sin(latitude_rad), np.cos(latitude_rad)
    east = -cd * sh
    north = cl * sd - sl * cd * ch
    up = sl * sd + cl * cd * ch
    return np.stack(np.broadcast_arrays(east, north, up), axis=-1)
