"""The sky brightness model T_sky(n, nu) on the equatorial RING grid."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError


@dataclass(frozen=True)
class SkyModel:
    """A power-law sky: T(nu) = (T_ref - c) (nu / nu_ref)^(alpha + k ln(nu / nu_ref)) + c.

    alpha (``index``) is uniform or per pixel, k (``curvature``) uniform (0: a pure power
    law). :meth:`temperature` is the one place where the per-channel sky is made from the
    reference map and the index: the simulator, the LST bins and the design's sky covariance
    all call it, and the uniform-index fast path of the drift reduction scales by
    :meth:`channel_scale`, the same expression.

    ``c`` is T_CMB when the CMB is removed before scaling and added back
    (``cmb_handling = "subtract"``), else 0 (the whole map is scaled).

    Attributes
    ----------
    t_ref_k : ndarray, shape (12 nside^2,)
        Brightness at ``ref_freq_mhz`` in K, equatorial frame, RING order.
    index : ndarray, shape (12 nside^2,) or float
        Spectral index alpha (uniform or per pixel).
    ref_freq_mhz : float
        Reference frequency of ``t_ref_k`` in MHz.
    offset_k : float
        The constant that is not scaled (T_CMB or 0) in K.
    nside : int
        HEALPix resolution.
    label : str
        Description stored with every output.
    is_approximation : bool
        True for the built-in analytic sky.
    curvature : float
        Spectral curvature k (dimensionless; ``sky.index_curvature``).
    """

    t_ref_k: FloatArray
    index: FloatArray | float
    ref_freq_mhz: float
    offset_k: float
    nside: int
    label: str
    is_approximation: bool = False
    curvature: float = 0.0

    @property
    def npix(self) -> int:
        """Number of pixels, 12 nside^2."""
        return int(self.t_ref_k.shape[0])

    def _log_ratio(self, freq_mhz: FloatArray) -> FloatArray:
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        if np.any(freq <= 0):
            raise ConfigError("freq_mhz", float(freq.min()), "frequencies > 0 MHz")
        return np.log(freq / self.ref_freq_mhz)

    def channel_scale(self, freq_mhz: FloatArray) -> FloatArray:
        """(nu / nu_ref)^(alpha + k ln(nu / nu_ref)) of a uniform index.

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Frequencies in MHz (> 0).

        Returns
        -------
        ndarray, shape (n_freq,)
            The factor applied to every pixel of (T_ref - c).

        Raises
        ------
        ValueError
            When the index is a per-pixel map (use :meth:`temperature`).
        """
        index = np.asarray(self.index, dtype=float)
        if index.ndim:
            raise ValueError("channel_scale needs a uniform index; this sky has an index map")
        ratio = self._log_ratio(freq_mhz)
        return np.exp(ratio * (float(index) + self.curvature * ratio))

    def temperature(self, freq_mhz: FloatArray) -> FloatArray:
        """Sky brightness temperature.

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Frequencies in MHz (> 0).

        Returns
        -------
        ndarray, shape (n_freq, n_pix)
            T in K on the equatorial RING grid.
        """
        ratio = self._log_ratio(freq_mhz)[:, None]
        index = np.asarray(self.index, dtype=float)
        exponent = (index[None, :] if index.ndim else float(index)) + self.curvature * ratio
        return (self.t_ref_k - self.offset_k)[None, :] * np.exp(ratio * exponent) + self.offset_k
