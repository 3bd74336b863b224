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
        return np.asarray(rot.rotate_map_pixel(arr), dtype=float)
    return np.stack([rot.rotate_map_pixel(row) for row in arr]).astype(float)
