"""The sky covariance of an array: the voltage covariance R_sky of the exact noise.

R_sky,ij = sum_pix Omega |g(n)|^2 T(n) exp(i 2 pi n . (x_i - x_j) / lambda)
           / sum_pix Omega |g(n)|^2,

with T(n) the sky seen from the site (the 24 h mean, :func:`horizon_mean_sky`, or per LST
bin, :func:`horizon_sky_lst`). For a grid it depends only on the lag (:func:`lag_covariance`,
a separable sum over the pixels); for other layouts it is the full matrix
(:func:`position_covariance`). :func:`sky_covariance_for` builds it from the resolved
settings of the exact noise (:class:`ExactNoiseInputs`);
:mod:`eorinfer.design.exact_noise` turns it into the moments of the array output.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import ArrayLike

from eorinfer._typing import FloatArray
from eorinfer.config.design import ArrayConfig, DesignConfig
from eorinfer.config.inference import NoiseConfig
from eorinfer.config.simulate import BeamConfig, SiteConfig, SkyConfig
from eorinfer.design.baselines import grid_frame
from eorinfer.drift.lst import lst_bin_centres
from eorinfer.geometry import C_LIGHT_M_S

if TYPE_CHECKING:
    from eorinfer.beam.base import Beam


@dataclass(frozen=True)
class ExactNoiseInputs:
    """The settings the exact noise of a design reads (resolved from a configuration).

    Attributes
    ----------
    sky : SkyConfig
        The ``[sky]`` section (the sky the covariance is taken over).
    site : SiteConfig
        The ``[site]`` section (``latitude_deg``, deg).
    beam : BeamConfig
        The ``[beam]`` section (``element`` and its settings: the default element pattern).
    noise : NoiseConfig
        The ``[noise]`` section (``receiver_temperature_k``, K).
    nside : int
        HEALPix resolution of the hemisphere sum (``design.nside``).
    noise_lst_bins : int
        LST bins of the exact 24 h noise (``design.noise_lst_bins``; 0: the mean-sky
        shortcut).
    element_rotation_deg : float
        Rotation of the default element about the zenith, deg (``array.element_rotation_deg``).
    """

    sky: SkyConfig
    site: SiteConfig
    beam: BeamConfig
    noise: NoiseConfig
    nside: int
    noise_lst_bins: int = 0
    element_rotation_deg: float = 0.0

    @classmethod
    def from_sections(cls, sky: SkyConfig, site: SiteConfig, beam: BeamConfig,
                      noise: NoiseConfig, design: DesignConfig,
                      array: ArrayConfig) -> ExactNoiseInputs:
        """The inputs of the configuration's sections.

        ``[sky]``, ``[site]``, ``[beam]``, ``[noise]``, ``[design]`` (``nside``,
        ``noise_lst_bins``) and ``[array]`` (``element_rotation_deg``).
        """
        return cls(sky=sky, site=site, beam=beam, noise=noise, nside=design.nside,
                   noise_lst_bins=design.noise_lst_bins,
                   element_rotation_deg=array.element_rotation_deg)

    def element(self) -> Beam:
        """The default element pattern (:func:`eorinfer.design.element.design_element`)."""
        from eorinfer.design.element import design_element

        return design_element(self.beam, self.element_rotation_deg)


def horizon_mean_sky(t_eq: FloatArray, nside: int, n: FloatArray,
                     latitude_deg: float) -> FloatArray:
    """24 h mean sky brightness seen in topocentric directions.

    Over a sidereal day a fixed direction n sees every right ascension of its declination,
    so the 24 h mean is the mean of the equatorial map over the iso-declination ring at
    dec(n), sin dec = n_north cos(lat) + n_up sin(lat) (linear in dec between HEALPix rings).

    Parameters
    ----------
    t_eq : ndarray, shape (n_freq, 12 nside^2)
        Sky in K, equatorial frame, RING order.
    nside : int
        Its HEALPix resolution.
    n : ndarray, shape (n_pix, 3)
        Topocentric unit vectors (east, north, up).
    latitude_deg : float
        Site latitude, deg.

    Returns
    -------
    ndarray, shape (n_freq, n_pix)
    """
    from eorinfer.drift.rings import ring_sums, rings

    grid = rings(nside)
    mean = ring_sums(np.atleast_2d(t_eq), grid) / grid.count[None, :]
    lat = np.deg2rad(latitude_deg)
    sin_dec = np.clip(n[:, 1] * np.cos(lat) + n[:, 2] * np.sin(lat), -1.0, 1.0)
    dec = np.arcsin(sin_dec)
    order = np.argsort(grid.dec_rad)
    return np.stack([np.interp(dec, grid.dec_rad[order], m[order]) for m in mean])


def horizon_sky_lst(t_eq: FloatArray, nside: int, n: FloatArray, latitude_deg: float,
                    lst_rad: float) -> FloatArray:
    """Sky brightness seen in topocentric directions at one local sidereal time.

    Parameters
    ----------
    t_eq : ndarray, shape (n_freq, 12 nside^2)
        Sky in K, equatorial frame, RING order.
    nside : int
    n : ndarray, shape (n_pix, 3)
        Topocentric unit vectors (east, north, up).
    latitude_deg : float
    lst_rad : float
        Local sidereal time as an angle, rad (RA on the meridian).

    Returns
    -------
    ndarray, shape (n_freq, n_pix)
        Bilinear HEALPix interpolation of the map at (dec, RA = LST - H) of each direction.
    """
    import healpy as hp

    from eorinfer.drift.brute import topocentric_matrix

    h = np.asarray(n, float) @ topocentric_matrix(np.deg2rad(latitude_deg))
    dec = np.arcsin(np.clip(h[:, 2], -1.0, 1.0))
    ra = np.mod(lst_rad + np.arctan2(h[:, 1], h[:, 0]), 2 * np.pi)
    return np.atleast_2d(hp.get_interp_val(np.atleast_2d(t_eq), np.pi / 2 - dec, ra))


def lag_covariance(p: ArrayLike, q: ArrayLike, spacing_m: float, freq_mhz: ArrayLike,
                   n: FloatArray, g2: FloatArray, t_sky: FloatArray,
                   omega: ArrayLike) -> FloatArray:
    """Sky covariance C(k) of a grid per directed lag, normalised so that C(0) = T_ant.

    Parameters
    ----------
    p, q : array_like of int, shape (n_ant,)
        Grid indices (positions x = d p, y = d q).
    spacing_m : float
        Grid spacing d, m.
    freq_mhz : array_like, shape (n_freq,)
    n : ndarray, shape (n_pix, 3)
        Hemisphere directions.
    g2 : ndarray, shape (n_freq, n_pix)
        Element power pattern (any scale).
    t_sky : ndarray, shape (n_freq, n_pix) or (n_lst, n_freq, n_pix)
        Sky brightness in K at ``n``; with a leading LST axis, one covariance per LST (the
        fringe tables are computed once per channel for all of them).
    omega : array_like, shape (n_pix,) or float
        Pixel solid angles, sr.

    Returns
    -------
    ndarray of complex, shape (n_freq, 2 L_p - 1, 2 L_q - 1) or (n_lst, n_freq, ...)
        Lag array with the zero lag at the centre (as :func:`~eorinfer.design.baselines.
        autocorrelate`); R_sky,ij = C(k_ij).
    """
    frame = grid_frame(p, q)
    f = np.atleast_1d(np.asarray(freq_mhz, float))
    n = np.asarray(n, float)
    t_in = np.asarray(t_sky, float)
    t_all = t_in if t_in.ndim == 3 else t_in[None]
    om = np.broadcast_to(np.asarray(omega, float), (n.shape[0],))
    hp_, hq = frame.shape[0] - 1, frame.shape[1] - 1
    out = np.empty((t_all.shape[0], f.size) + frame.lag_shape, complex)
    for c, fc in enumerate(f):
        a = 2 * np.pi * float(spacing_m) * fc * 1e6 / C_LIGHT_M_S
        b = om * g2[c]
        bt = b * t_all[:, c, :] / b.sum()  # (n_lst, n_pix)
        # real form on lags k >= 0 (cos / sin by the Chebyshev recurrence); k < 0 by parity
        cpx, spx = _cos_sin(a * n[:, 0], hp_)
        cqy, sqy = _cos_sin(a * n[:, 1], hq)
        # the four sums over pixels of every LST as one matrix product
        xs = np.concatenate([cpx, spx])[None] * bt[:, None, :]  # (n_lst, 2 L_p', n_pix)
        prod = (xs.reshape(-1, n.shape[0]) @ np.concatenate([cqy, sqy]).T).reshape(
            bt.shape[0], 2, hp_ + 1, 2, hq + 1)
        cc, cs, sc, ss = prod[:, 0, :, 0], prod[:, 0, :, 1], prod[:, 1, :, 0], prod[:, 1, :, 1]
        up = (cc - ss) + 1j * (sc + cs)  # (kp >= 0, kq >= 0)
        dn = (cc + ss) + 1j * (sc - cs)  # (kp >= 0, kq <= 0), column j is kq = -j
        half = out[:, c, hp_:, :]
        half[:, :, hq:] = up
        half[:, :, :hq + 1] = dn[:, :, ::-1]
        out[:, c, :hp_ + 1, :] = np.conj(half[:, ::-1, ::-1])  # C(-k) = conj C(k)
    return out if t_in.ndim == 3 else out[0]


def _cos_sin(x: FloatArray, k_max: int) -> tuple[FloatArray, FloatArray]:
    """cos(k x) and sin(k x) for k = 0..k_max, shape (k_max + 1, n) each."""
    c = np.empty((k_max + 1, x.size))
    s = np.empty_like(c)
    c[0], s[0] = 1.0, 0.0
    if k_max >= 1:
        c[1], s[1] = np.cos(x), np.sin(x)
    two_c = 2 * c[min(1, k_max)]
    for k in range(2, k_max + 1):
        c[k] = two_c * c[k - 1] - c[k - 2]
        s[k] = two_c * s[k - 1] - s[k - 2]
    return c, s


def position_covariance(x_m: ArrayLike, y_m: ArrayLike, freq_mhz: ArrayLike, n: FloatArray,
                        g2: FloatArray, t_sky: FloatArray, omega: ArrayLike) -> FloatArray:
    """Sky covariance R_sky of an arbitrary layout (direct sum), R_ii = T_ant.

    Parameters
    ----------
    x_m, y_m : array_like, shape (n_ant,)
        Positions, m.
    freq_mhz, n, g2, t_sky, omega
        As :func:`lag_covariance` (``t_sky`` with an optional leading LST axis).

    Returns
    -------
    ndarray of complex, shape (n_freq, n_ant, n_ant) or (n_lst, n_freq, n_ant, n_ant)
    """
    x, y = np.asarray(x_m, float), np.asarray(y_m, float)
    f = np.atleast_1d(np.asarray(freq_mhz, float))
    t_in = np.asarray(t_sky, float)
    t_all = t_in if t_in.ndim == 3 else t_in[None]
    om = np.broadcast_to(np.asarray(omega, float), (np.shape(n)[0],))
    out = np.empty((t_all.shape[0], f.size, x.size, x.size), complex)
    for c, fc in enumerate(f):
        k = 2 * np.pi * fc * 1e6 / C_LIGHT_M_S
        e = np.exp(1j * k * (np.outer(x, n[:, 0]) + np.outer(y, n[:, 1])))
        b = om * g2[c]
        out[:, c] = ((e[None] * (b * t_all[:, c, :])[:, None, :]) @ e.conj().T) / b.sum()
    return out if t_in.ndim == 3 else out[0]


def sky_covariance_for(inputs: ExactNoiseInputs, layout: Any, freq_mhz: FloatArray,
                       element: Any | None = None, n_lst: int = 0) -> FloatArray:
    """Sky covariance of a layout: the sky per LST or its 24 h mean.

    Uses ``inputs.sky``, ``inputs.site.latitude_deg``, the element (default
    :meth:`ExactNoiseInputs.element`) and the HEALPix resolution ``inputs.nside`` for the
    hemisphere sum. The design's exact noise passes
    ``n_lst = design.noise_lst_bins`` (24 by default, the exact noise of the 24 h average);
    the optimiser's sensitivity constraint uses the 24 h mean (0).

    Parameters
    ----------
    inputs : ExactNoiseInputs
    layout : Layout or DesignProduct
        ``p``, ``q`` (None for arbitrary layouts), ``x_m``, ``y_m``, ``spacing_m``.
    freq_mhz : ndarray, shape (n_freq,)
    element : Beam, optional
        Element pattern (default ``inputs.element()``, the configured ``beam.element``).
    n_lst : int
        0: the 24 h mean sky. > 0: one covariance per LST bin (centres 2 pi (k + 1/2) / n_lst),
        stacked on a leading axis, for :func:`exact_noise_for` to average the variance over
        the day (the exact variance of a 24 h average); about n_lst times the cost of 0.

    Returns
    -------
    ndarray of complex
        :func:`lag_covariance` (grid layouts) or :func:`position_covariance` (others), with a
        leading LST axis when ``n_lst > 0``.
    """
    from eorinfer.geometry import hemisphere
    from eorinfer.sky.factory import make_sky

    if element is None:
        element = inputs.element()
    f = np.atleast_1d(np.asarray(freq_mhz, float))
    sky = make_sky(inputs.sky)
    hemi = hemisphere(int(inputs.nside))
    t_eq = sky.temperature(f)
    g2 = element.power(f, hemi.n)
    grid = layout.p is not None and layout.spacing_m > 0 and np.allclose(
        layout.x_m, layout.spacing_m * layout.p) and np.allclose(
        layout.y_m, layout.spacing_m * layout.q)

    def cov(t_h: FloatArray) -> FloatArray:
        if grid:
            return lag_covariance(layout.p, layout.q, layout.spacing_m, f, hemi.n, g2, t_h,
                                  hemi.domega_sr)
        return position_covariance(layout.x_m, layout.y_m, f, hemi.n, g2, t_h,
                                   hemi.domega_sr)

    if n_lst > 0:
        lst = np.deg2rad(15.0 * lst_bin_centres(n_lst))  # hours -> rad
        return cov(np.stack([horizon_sky_lst(t_eq, sky.nside, hemi.n, inputs.site.latitude_deg,
                                             x) for x in lst]))
    return cov(horizon_mean_sky(t_eq, sky.nside, hemi.n, inputs.site.latitude_deg))
