"""Shared type aliases and protocols."""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]
BoolArray = NDArray[np.bool_]


@runtime_checkable
class SpectralModel(Protocol):
    """A model evaluated on a frequency grid for a parameter vector.

    Attributes
    ----------
    param_names : tuple of str
        Names of the parameters, in the order of ``theta``.
    """

    param_names: tuple[str, ...]

    def __call__(self, freq_mhz: FloatArray, theta: FloatArray) -> FloatArray:
        """Evaluate the model.

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Frequencies in MHz.
        theta : ndarray, shape (n_param,) or (n_batch, n_param)
            Parameter vector(s).

        Returns
        -------
        ndarray, shape (n_freq,) or (n_batch, n_freq)
        """
        ...
