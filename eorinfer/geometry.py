"""Direction conventions and layout geometry shared by beams, the drift scan and the design.

Directions are unit vectors n = (n_x, n_y, n_z) in the local topocentric frame: e_x east,
e_y north, n_z = cos(zenith angle) up. Beam patterns live on a HEALPix grid whose "polar axis"
is the local zenith, so HEALPix (theta, phi) are (zenith angle, angle from east towards north),
and every pixel has the same solid angle 4 pi / N_pix.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError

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
    import healpy as hp  # here, not at module import: only a map needs healpy (~1 s)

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


@dataclass(frozen=True)
class PositionGroups:
    """Redundant-baseline groups of an arbitrary layout.

    Attributes
    ----------
    group : ndarray of int, shape (n_ant, n_ant)
        Group id of the ordered pair (i, j); group 0 holds the zero vector (i = j).
    vectors_m : ndarray, shape (n_groups, 2)
        Representative baseline vector (east, north) of each group in m.
    tol_m : float
        Tolerance used to decide that two baselines coincide, m.
    """

    group: np.ndarray
    vectors_m: FloatArray
    tol_m: float

    @property
    def n_groups(self) -> int:
        """Number of distinct directed vectors, including the zero vector."""
        return int(self.vectors_m.shape[0])


def position_groups(x_m: ArrayLike, y_m: ArrayLike, tol_m: float = 1e-6) -> PositionGroups:
    """Group ordered antenna pairs whose position differences coincide within ``tol_m``.

    Differences are rounded to the nearest multiple of ``tol_m`` before comparison, so two
    differences closer than ``tol_m`` can still fall on either side of a rounding boundary;
    choose ``tol_m`` well below the smallest distinct separation and well above the position
    errors. For a random layout every non-zero baseline is then its own group (r(k) = 1).

    Parameters
    ----------
    x_m, y_m : array_like, shape (n_ant,)
        Positions east / north in m.
    tol_m : float
        Coincidence tolerance in m (> 0).

    Returns
    -------
    PositionGroups
    """
    x, y = np.asarray(x_m, float), np.asarray(y_m, float)
    if x.ndim != 1 or x.shape != y.shape or x.size < 1:
        raise InputError(f"positions x_m, y_m must be 1-D of equal length, got {x.shape}, "
                         f"{y.shape}")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise InputError("positions x_m, y_m must be finite")
    if not (np.isfinite(tol_m) and tol_m > 0):
        raise ConfigError("tol_m", tol_m, "a tolerance > 0 m")
    dx = np.rint((x[:, None] - x[None, :]) / tol_m).astype(np.int64)
    dy = np.rint((y[:, None] - y[None, :]) / tol_m).astype(np.int64)
    keys = np.stack([dx.ravel(), dy.ravel()], axis=1)
    keys[np.eye(x.size, dtype=bool).ravel()] = 0
    # put the zero vector first so that it is group 0
    uniq, inverse = np.unique(keys, axis=0, return_inverse=True)
    zero = int(np.flatnonzero((uniq == 0).all(axis=1))[0])
    order = np.r_[zero, np.delete(np.arange(len(uniq)), zero)]
    relabel = np.empty_like(order)
    relabel[order] = np.arange(len(order))
    group = relabel[inverse.ravel()].reshape(x.size, x.size)
    return PositionGroups(group=group, vectors_m=uniq[order] * tol_m, tol_m=float(tol_m))
