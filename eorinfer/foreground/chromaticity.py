"""The chromaticity residual: what a smooth log-polynomial leaves of a simulated spectrum.

The paper's test of a beam: fit a degree-n polynomial in (ln nu, ln T) to the 24 h spectrum
(:func:`~eorinfer.foreground.logpoly.fit_logpoly`) and take the rms of T minus the fit. The
spectral structure a chromatic beam imprints on the smooth sky is what remains.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.foreground.logpoly import fit_logpoly

#: The degrees the paper quotes.
DEGREES = (3, 7)


def residual_rms(freq_mhz: FloatArray, t_k: FloatArray,
                 degrees: Sequence[int] = DEGREES) -> dict[int, float]:
    """rms (K) of T minus its degree-n log-polynomial fit, for each degree.

    A degree that leaves no degree of freedom (n + 1 >= n_freq) is skipped: its residual is
    zero by construction and says nothing about the beam.

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    t_k : ndarray, shape (n_freq,)
        Antenna temperature in K (> 0).
    degrees : sequence of int
        Polynomial degrees.

    Returns
    -------
    dict of int -> float
    """
    freq = np.asarray(freq_mhz, float)
    return {int(d): fit_logpoly(freq, t_k, int(d)).rms_k for d in degrees
            if freq.size > int(d) + 1}


def chromaticity_residuals(freq_mhz: FloatArray, spectra_k: Mapping[str, FloatArray],
                           degrees: Sequence[int] = DEGREES) -> dict[str, dict[int, float]]:
    """:func:`residual_rms` of several spectra on one grid.

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies, MHz.
    spectra_k : mapping of str -> ndarray, shape (n_freq,)
        Antenna temperatures in K, e.g. ``{"element": ..., "array": ...}``.
    degrees : sequence of int

    Returns
    -------
    dict
        ``{label: {degree: rms_k}}``.
    """
    return {label: residual_rms(freq_mhz, t, degrees) for label, t in spectra_k.items()}
