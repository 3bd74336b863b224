"""Iso-declination rings of an equatorial RING-ordered HEALPix grid."""

from __future__ import annotations

from dataclasses import dataclass

import healpy as hp
import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError


@dataclass(frozen=True)
class Rings:
    """The rings of a RING-ordered HEALPix grid in equatorial coordinates.

    Attributes
    ----------
    nside : int
        HEALPix resolution.
    start : ndarray of int, shape (n_rings,)
        Index of each ring's first pixel (pixels of a ring are contiguous).
    count : ndarray of int, shape (n_rings,)
        Pixels per ring (4, 8, ... in the polar caps, 4 nside in the belt).
    dec_rad : ndarray, shape (n_rings,)
        Declination of each ring in rad.
    ra0_rad : ndarray, shape (n_rings,)
        Right ascension of each ring's first pixel in rad; pixel j of a ring sits at
        ``ra0 + 2 pi j / count``.
    """

    nside: int
    start: np.ndarray
    count: np.ndarray
    dec_rad: FloatArray
    ra0_rad: FloatArray

    @property
    def n_rings(self) -> int:
        """Number of rings, 4 nside - 1."""
        return int(self.start.size)

    def visible(self, latitude_rad: float) -> np.ndarray:
        """Boolean mask of rings that rise above the horizon at some time of day.

        The highest elevation of declination dec is 90 deg - |lat - dec|, so a ring is ever
        above the horizon iff cos(lat - dec) > 0.
        """
        return np.cos(latitude_rad - self.dec_rad) > 1e-12


def rings(nside: int) -> Rings:
    """Ring structure of a RING HEALPix grid.

    Parameters
    ----------
    nside : int
        HEALPix resolution (a power of two).

    Returns
    -------
    Rings
    """
    if not hp.isnsideok(nside):
        raise ConfigError("sky.nside", nside, "a power of two (1, 2, 4, ..., 8192)")
    idx = np.arange(1, 4 * nside)
    start, count, cos_theta, _, _ = hp.ringinfo(nside, idx)
    start = np.asarray(start, dtype=np.int64)
    _, ra0 = hp.pix2ang(nside, start)
    dec = np.pi / 2 - np.arccos(np.clip(cos_theta, -1.0, 1.0))
    return Rings(nside=nside, start=start, count=np.asarray(count, dtype=np.int64),
                 dec_rad=np.asarray(dec, dtype=float), ra0_rad=np.asarray(ra0, dtype=float))


def ring_sums(values: FloatArray, grid: Rings) -> FloatArray:
    """Sum of a RING map over each ring.

    Parameters
    ----------
    values : ndarray, shape (n_freq, n_pix)
        Maps in RING order.
    grid : Rings
        Their ring structure.

    Returns
    -------
    ndarray, shape (n_freq, n_rings)
    """
    return np.add.reduceat(values, grid.start, axis=-1)
