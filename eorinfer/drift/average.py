"""The exact 24 h drift-scan average by the declination-ring reduction.

The beam is fixed to the ground and the sky turns, so over a sidereal day each sky pixel
sees the beam averaged over hour angle along its declination. With an equatorial
RING-ordered map (rings are iso-declination)::

    T_avg(nu) = sum_r Bbar_r(nu) Tsum_r(nu) / sum_r Bbar_r(nu) n_r,

where Bbar_r is the beam averaged over hour angle on ring r, Tsum_r the ring's sky sum and
n_r its pixel count. The denominator is the day-averaged beam integral of Eq. T_sta; the
continuous beam integral does not change with LST, and the pixel sum changes by far less
than the tolerance of any test here, so normalising the average equals averaging the
normalised T_sta(t). The cost is O(N_pix) beam evaluations per channel instead of
O(N_pix N_LST).

Bbar_r is the mean over M_r equally spaced hour angles, M_r a multiple of n_r and at least
``4 nside x ra_oversample`` (the belt ring length), so the polar-cap rings are sampled as
finely as the belt; for a beam that is smooth in hour angle this is the continuous-time
average to rounding error. The beam is zero below the horizon (the :class:`Beam` contract), so
only the samples with n_up > 0 are evaluated; the mean still divides by M_r.

For a sky with one spectral index the ring sums need no (F, N_pix) cube:
Tsum_r(nu) = (nu / nu_ref)^alpha sum_{p in r} (T_ref,p - c) + c n_r, one ring sum scaled per
channel.
"""

from __future__ import annotations

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.drift.checks import check_inputs
from eorinfer.drift.rings import Rings, ring_sums, rings
from eorinfer.geometry import equatorial_to_topocentric
from eorinfer.sky.model import SkyModel

_BUDGET = 1 << 22  # beam values held at once


def ring_mean_beam(beam: Beam, grid: Rings, freq_mhz: FloatArray, latitude_rad: float,
                   ra_oversample: int = 1) -> FloatArray:
    """Beam averaged over hour angle on each ring.

    Parameters
    ----------
    beam : Beam
        Beam fixed to the ground.
    grid : Rings
        Ring structure of the equatorial grid.
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    latitude_rad : float
        Site latitude in rad.
    ra_oversample : int
        Hour-angle samples per ring are at least ``4 nside ra_oversample``.

    Returns
    -------
    ndarray, shape (n_freq, n_rings)
        Bbar_r (zero for rings that never rise).
    """
    if ra_oversample < 1:
        raise ValueError("ra_oversample must be >= 1")
    n_min = 4 * grid.nside * int(ra_oversample)
    m = grid.count * np.ceil(n_min / grid.count).astype(np.int64)
    vis = np.nonzero(grid.visible(latitude_rad))[0]
    out = np.zeros((freq_mhz.size, grid.n_rings))
    per_group = max(1, _BUDGET // max(freq_mhz.size * int(m.max()), 1))
    for g0 in range(0, vis.size, per_group):
        group = vis[g0:g0 + per_group]
        sizes = m[group]
        ring_of = np.repeat(np.arange(group.size), sizes)
        offsets = np.concatenate([[0], np.cumsum(sizes)[:-1]])
        local = np.arange(int(sizes.sum())) - offsets[ring_of]
        ha = 2 * np.pi * local / sizes[ring_of]
        n = equatorial_to_topocentric(grid.dec_rad[group][ring_of], ha, latitude_rad)
        up = n[:, 2] > 0.0
        if not np.any(up):
            continue
        power = beam.power(freq_mhz, n[up])
        # The kept samples stay ring by ring in order: one reduceat over the rings with any.
        kept = np.bincount(ring_of[up], minlength=group.size)
        has = kept > 0
        starts = np.concatenate([[0], np.cumsum(kept)[:-1]])[has]
        out[:, group[has]] = np.add.reduceat(power, starts, axis=1) / sizes[has][None, :]
    return out


def sky_ring_sums(sky: SkyModel, grid: Rings, freq_mhz: FloatArray) -> FloatArray:
    """Ring sums of the sky brightness, Tsum_r(nu).

    Parameters
    ----------
    sky : SkyModel
        Sky on the equatorial RING grid of ``grid``.
    grid : Rings
        Its ring structure.
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.

    Returns
    -------
    ndarray, shape (n_freq, n_rings)
        Sum of T over each ring in K. With a uniform spectral index this is one ring sum of
        the reference map scaled per channel; with a per-pixel index the cube is summed in
        channel blocks of at most ``_BUDGET`` values.
    """
    index = np.asarray(sky.index, dtype=float)
    if index.ndim == 0:
        base = ring_sums(sky.t_ref_k - sky.offset_k, grid)
        scale = sky.channel_scale(freq_mhz)
        return scale[:, None] * base[None, :] + sky.offset_k * grid.count[None, :]
    step = max(1, _BUDGET // sky.npix)
    return np.concatenate([ring_sums(sky.temperature(freq_mhz[i:i + step]), grid)
                           for i in range(0, freq_mhz.size, step)])


def drift_average(beam: Beam, sky: SkyModel, freq_mhz: FloatArray, latitude_deg: float, *,
                  ra_oversample: int = 1) -> FloatArray:
    """24 h average antenna temperature of a zenith drift scan (ring reduction).

    Parameters
    ----------
    beam : Beam
        Beam fixed to the ground.
    sky : SkyModel
        Sky on the equatorial RING grid.
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    latitude_deg : float
        Site latitude in deg, [-90, 90].
    ra_oversample : int
        See :func:`ring_mean_beam`.

    Returns
    -------
    ndarray, shape (n_freq,)
        Mean T_sta over a sidereal day in K.
    """
    freq, lat = check_inputs(freq_mhz, latitude_deg)
    grid = rings(sky.nside)
    bbar = ring_mean_beam(beam, grid, freq, lat, ra_oversample)
    tsum = sky_ring_sums(sky, grid, freq)
    return np.sum(bbar * tsum, axis=1) / np.sum(bbar * grid.count[None, :], axis=1)
