"""A built-in analytic Galactic synchrotron sky at 408 MHz (an approximation, not a survey).

It lets a first run work with no data and no network. The model is a smooth halo with a
weak dipole towards the Galactic centre plus an exponential disc that is brightest towards
the centre::

    T(l, b) = 20 K + 4 K cos(l) cos(b)
              + 300 K exp(-|sin b| / 0.06) (0.15 + 0.85 exp(-(l / 50 deg)^2))

with l wrapped to [-180, 180) deg. It gives about 20 K at the poles, about 70 K on the plane
towards the anticentre and about 320 K at the Galactic centre, roughly the Haslam map at 5 deg
resolution, with none of its structure (no North Polar Spur, no sources).
"""

from __future__ import annotations

import healpy as hp
import numpy as np

from eorinfer._typing import FloatArray

LABEL = "analytic approximation (not a survey)"


def analytic_sky_408(nside: int) -> FloatArray:
    """The analytic sky at 408 MHz on a Galactic RING grid.

    Parameters
    ----------
    nside : int
        HEALPix resolution.

    Returns
    -------
    ndarray, shape (12 nside^2,)
        Brightness temperature in K (zero level includes the CMB, like the Haslam map).
    """
    theta, phi = hp.pix2ang(nside, np.arange(hp.nside2npix(nside)))
    b = np.pi / 2 - theta
    l_rad = np.mod(phi + np.pi, 2 * np.pi) - np.pi
    halo = 20.0 + 4.0 * np.cos(l_rad) * np.cos(b)
    disc = 300.0 * np.exp(-np.abs(np.sin(b)) / 0.06) * (
        0.15 + 0.85 * np.exp(-(np.degrees(l_rad) / 50.0) ** 2))
    return halo + disc
