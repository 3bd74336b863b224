"""Rotation of RING maps into the equatorial frame.

The drift-scan reduction needs iso-declination rings, so every sky map is rotated to
equatorial coordinates (healpy coordinate code ``"C"``). We use
``healpy.Rotator.rotate_map_pixel``: each output pixel centre is rotated back into the input
frame and the input map is bilinearly interpolated there. This smooths the map at the pixel
scale (one pixel of the working nside) but never rings, unlike a harmonic-space rotation
(``rotate_map_alms``) of a map with sharp edges. Work at an nside finer than the map's
intrinsic resolution if that smoothing matters.
"""

from __future__ import annotations

import healpy as hp
import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError

_CODES = {"galactic": "G", "equatorial": "C", "ecliptic": "E"}


def to_equatorial(values: FloatArray, frame: str) -> FloatArray:
    """Rotate RING maps from ``frame`` to equatorial coordinates.

    Parameters
    ----------
    values : ndarray, shape (n_maps, n_pix) or (n_pix,)
        RING-ordered maps.
    frame : {"galactic", "equatorial", "ecliptic"}
        Frame of the input.

    Returns
    -------
    ndarray, same shape as ``values``
        The maps in equatorial coordinates, RING order.
    """
    if frame not in _CODES:
        raise ConfigError("sky.frame", frame, f"one of {sorted(_CODES)}")
    if frame == "equatorial":
        return np.asarray(values, dtype=float)
    rot = hp.Rotator(coord=[_CODES[frame], "C"])
    arr = np.asarray(values, dtype=float)
    if arr.ndim == 1:
        return rotate_pixels(rot, arr[None, :])[0]
    return rotate_pixels(rot, arr)


CHUNK_PIXELS = 1 << 17
"""Output pixels rotated per block: a signal is handled between blocks (within ~0.1 s at any
nside), where one call over a 12.6-million-pixel map held the interpreter for seconds."""


def rotate_pixels(rot: hp.Rotator, maps: FloatArray) -> FloatArray:
    """``rot.rotate_map_pixel`` of each map, computed in blocks of output pixels.

    Each output pixel centre is rotated back into the input frame and every map is bilinearly
    interpolated there, as healpy does, so the result equals ``rotate_map_pixel`` element by
    element; the blocks only let a SIGINT/SIGTERM through between them.

    Parameters
    ----------
    rot : healpy.Rotator
        From the maps' frame to the output frame.
    maps : ndarray, shape (n_maps, n_pix)
        RING-ordered maps.

    Returns
    -------
    ndarray, shape (n_maps, n_pix)
    """
    npix = maps.shape[1]
    nside = hp.npix2nside(npix)
    out = np.empty(maps.shape, dtype=float)
    for start in range(0, npix, CHUNK_PIXELS):
        ipix = np.arange(start, min(start + CHUNK_PIXELS, npix))
        theta, phi = rot.I(*hp.pix2ang(nside, ipix))
        for k, row in enumerate(maps):
            out[k, ipix] = hp.get_interp_val(row, theta, phi)
    return out
