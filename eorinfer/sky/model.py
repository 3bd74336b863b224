"""The sky brightness model T_sky(n, nu) on the equatorial RING grid."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError


@dataclass(frozen=True)
class SkyModel:
    """A power-law sky: T(nu) = (T_ref - c) (nu / nu_ref)^alpha + c, per pixel.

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
    """

    t_ref_k: FloatArray
    index: FloatArray | float
    ref_freq_mhz: float
    offset_k: float
    nside: int
    label: str
    is_approximation: bool = False

    @property
    def npix(self) -> int:
        """Number of pixels, 12 nside^2."""
        return int(self.t_ref_k.shape[0])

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
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        if np.any(freq <= 0):
            raise ConfigError("freq_mhz", float(freq.min()), "frequencies > 0 MHz")
        ratio = np.log(freq / self.ref_freq_mhz)[:, None]
        index = np.asarray(self.index, dtype=float)
        scale = np.exp(ratio * index[None, ...] if index.ndim else ratio * float(index))
        return (self.t_ref_k - self.offset_k)[None, :] * scale + self.offset_k
