"""Brute-force drift scan: Eq. T_sta evaluated at every LST (the reference implementation).

At each LST the topocentric direction of every equatorial pixel is obtained by rotating its
unit vector: first by -LST about the celestial pole (giving hour angle H = LST - RA), then
into (east, north, up) at the site latitude. This is a different route from
:func:`eorinfer.geometry.equatorial_to_topocentric`, which the fast reductions use, so the
comparison also checks the geometry. The beam is evaluated there and
T_sta = sum_p P T_sky / sum_p P (equal-area pixels, so dOmega cancels).
It costs O(N_pix N_LST) beam evaluations per channel and exists to check the fast
reductions in :mod:`eorinfer.drift.average` and :mod:`eorinfer.drift.lst`.
"""

from __future__ import annotations

import healpy as hp
import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.drift.checks import check_inputs
from eorinfer.sky.model import SkyModel


def _rot_z(angle: float) -> FloatArray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def topocentric_matrix(latitude_rad: float) -> FloatArray:
    """Matrix taking hour-angle-frame vectors (cos d cos H, -cos d sin H, sin d) to (E, N, U).

    Returns
    -------
    ndarray, shape (3, 3)
    """
    sl, cl = np.sin(latitude_rad), np.cos(latitude_rad)
    return np.array([[0.0, 1.0, 0.0], [-sl, 0.0, cl], [cl, 0.0, sl]])


def brute_force_spectrum(beam: Beam, sky: SkyModel, freq_mhz: FloatArray, latitude_deg: float,
                         lst_hours: FloatArray) -> FloatArray:
    """Instantaneous antenna temperature at each LST, by direct summation over pixels.

    Parameters
    ----------
    beam : Beam
        Beam fixed to the ground.
    sky : SkyModel
        Sky on the equatorial RING grid.
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    latitude_deg : float
        Site latitude in deg.
    lst_hours : ndarray, shape (n_lst,)
        Local sidereal times in hours.

    Returns
    -------
    ndarray, shape (n_lst, n_freq)
        T_sta in K.
    """
    freq, lat = check_inputs(freq_mhz, latitude_deg)
    lst = np.atleast_1d(np.asarray(lst_hours, dtype=float)) * (2 * np.pi / 24.0)
    vec = np.array(hp.pix2vec(sky.nside, np.arange(sky.npix)))  # (3, n_pix), equatorial
    t_sky = sky.temperature(freq)
    out = np.empty((lst.size, freq.size))
    for i, t in enumerate(lst):
        n = (topocentric_matrix(lat) @ _rot_z(-t)) @ vec
        n = n.T
        up = n[:, 2] > 0
        p = beam.power(freq, n[up])
        out[i] = np.sum(p * t_sky[:, up], axis=1) / np.sum(p, axis=1)
    return out


def brute_force_average(beam: Beam, sky: SkyModel, freq_mhz: FloatArray, latitude_deg: float,
                        n_lst: int = 720, lst0_hours: float = 0.0) -> FloatArray:
    """24 h average of :func:`brute_force_spectrum` over ``n_lst`` equally spaced LSTs.

    Returns
    -------
    ndarray, shape (n_freq,)
        Mean T_sta in K.
    """
    lst = lst0_hours + 24.0 * np.arange(n_lst) / n_lst
    return brute_force_spectrum(beam, sky, freq_mhz, latitude_deg, lst).mean(axis=0)
