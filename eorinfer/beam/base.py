"""The beam interface shared by analytic, NEC, file and station beams."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np

from eorinfer._typing import FloatArray


class Beam(ABC):
    """A power pattern P(n, nu) on topocentric directions.

    Directions follow :mod:`eorinfer.geometry`: unit vectors (east, north, up). The
    normalisation is arbitrary (the antenna temperature, Eq. T_sta, divides by the beam
    integral); below the horizon (n_z <= 0) the power is zero.

    Attributes
    ----------
    label : str
        Human-readable description (stored in output files).
    """

    label: str = "beam"

    @abstractmethod
    def power(self, freq_mhz: FloatArray, n: FloatArray) -> FloatArray:
        """Power pattern.

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Frequencies in MHz.
        n : ndarray, shape (n_dir, 3)
            Unit direction vectors (east, north, up).

        Returns
        -------
        ndarray, shape (n_freq, n_dir)
            Non-negative power, zero where n_z <= 0.
        """

    def __call__(self, freq_mhz: FloatArray, n: FloatArray) -> FloatArray:
        """Alias of :meth:`power`."""
        return self.power(np.atleast_1d(np.asarray(freq_mhz, dtype=float)), np.asarray(n, float))
