"""LST-resolved drift-scan spectra by a circular correlation along each ring.

At LST t the numerator of Eq. T_sta from ring r is N_r(t) = sum_j T_j b_r(t - RA_j), with
RA_j = RA0_r + 2 pi j / n_r and b_r(h) the beam at the ring's declination and hour angle h.
For K LST bins t_k = t_0 + 2 pi k / K, every needed hour angle t_k - RA_j lies on one grid of
L = lcm(n_r, K) points spaced 2 pi / L (offset by a fraction of a step). On that grid N_r is
the circular convolution of the beam samples with the ring's temperatures spread onto every
(L / n_r)-th point, computed with one FFT of length L per ring; its DFT is the ring's own
length-n_r DFT repeated L / n_r times (real FFTs of length L for the beam). The polar-cap
rings (n_r = 4, 8, ...) get an FFT of their own length in the same way. The result equals
the brute-force sum at every bin to rounding error, for any beam, since no interpolation is
involved. The denominator (the beam sum) is the same correlation with T = 1, which is a sum
of the beam samples over one residue class modulo L / n_r.

By default spectra are instantaneous, at the bin centres t_k = (k + 1/2) 24 h / K (plus
``lst0_hours``). With ``samples_per_bin = S > 1`` each bin is the mean of T_sta at S equally
spaced instants inside it (the midpoint rule for the bin average an observation records).
"""

from __future__ import annotations

import math

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.drift.checks import check_inputs
from eorinfer.drift.rings import rings
from eorinfer.errors import ConfigError
from eorinfer.geometry import equatorial_to_topocentric
from eorinfer.sky.model import SkyModel

_BUDGET = 1 << 22


def lst_bin_centres(n_lst: int, lst0_hours: float = 0.0) -> FloatArray:
    """Centres (k + 1/2) 24 / K + lst0 of K equal LST bins, in hours, shape (K,)."""
    return lst0_hours + 24.0 * (np.arange(n_lst) + 0.5) / n_lst


def drift_lst(beam: Beam, sky: SkyModel, freq_mhz: FloatArray, latitude_deg: float,
              n_lst: int, *, lst0_hours: float = 0.0,
              samples_per_bin: int = 1) -> tuple[FloatArray, FloatArray]:
    """Antenna temperature in ``n_lst`` LST bins (per-ring FFT correlation).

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
    n_lst : int
        Number of LST bins K (>= 1).
    lst0_hours : float
        Shift of the bin grid in hours.
    samples_per_bin : int
        Instants averaged per bin (1: the bin centre only).

    Returns
    -------
    lst_hours : ndarray, shape (n_lst,)
        Bin centres in hours.
    t_lst_k : ndarray, shape (n_lst, n_freq)
        T_sta at each bin centre (or averaged over the bin) in K.
    """
    freq, lat = check_inputs(freq_mhz, latitude_deg)
    if int(n_lst) != n_lst or n_lst < 1:
        raise ConfigError("observation.lst_bins", n_lst, "an integer >= 1")
    if int(samples_per_bin) != samples_per_bin or samples_per_bin < 1:
        raise ConfigError("observation.lst_samples_per_bin", samples_per_bin,
                          "an integer >= 1")
    n_lst, n_sub = int(n_lst), int(samples_per_bin)
    centres = lst_bin_centres(n_lst, lst0_hours)
    if n_sub == 1:
        return centres, _instantaneous(beam, sky, freq, lat, n_lst, lst0_hours)
    inst = _instantaneous(beam, sky, freq, lat, n_lst * n_sub, lst0_hours)
    return centres, inst.reshape(n_lst, n_sub, freq.size).mean(axis=1)


def _instantaneous(beam: Beam, sky: SkyModel, freq: FloatArray, lat: float, n_lst: int,
                   lst0_hours: float) -> FloatArray:
    """T_sta at the centres of ``n_lst`` bins, shape (n_lst, n_freq)."""
    lst_hours = lst_bin_centres(n_lst, lst0_hours)
    t0 = lst_hours[0] * 2 * np.pi / 24.0
    grid = rings(sky.nside)
    num = np.zeros((freq.size, n_lst))
    den = np.zeros((freq.size, n_lst))
    step = max(1, _BUDGET // sky.npix)
    for f0 in range(0, freq.size, step):
        fs = slice(f0, f0 + step)
        t_sky = sky.temperature(freq[fs])
        for r in np.nonzero(grid.visible(lat))[0]:
            n = int(grid.count[r])
            length = math.lcm(n, n_lst)
            u = (t0 - grid.ra0_rad[r]) * length / (2 * np.pi)
            shift = math.floor(u)
            ha = (u - shift + np.arange(length)) * (2 * np.pi / length)
            dirs = equatorial_to_topocentric(np.full(length, grid.dec_rad[r]), ha, lat)
            g = beam.power(freq[fs], dirs)
            g_hat = np.fft.rfft(g, axis=1)
            ring_t = t_sky[:, grid.start[r]:grid.start[r] + n]
            reps = length // n
            t_hat = np.tile(np.fft.fft(ring_t, axis=1), (1, reps))[:, :g_hat.shape[1]]
            pick = (shift + np.arange(n_lst) * (length // n_lst)) % length
            num[fs] += np.fft.irfft(t_hat * g_hat, n=length, axis=1)[:, pick]
            # T = 1: the sum of b over the ring's n pixels, i.e. over one residue class
            # of the grid index modulo L/n
            den[fs] += g.reshape(g.shape[0], n, reps).sum(axis=1)[:, pick % reps]
    return (num / den).T

