"""Atomic rate coefficients and X-ray energy-deposition fractions of the two-zone model.

Fits of Fukugita & Kawasaki (1994) as used by ARES (SIGNAL_MODEL.md section 6), and the
Shull & van Steenberg (1985) fractions of a fast electron's energy that go into heat and
ionisation of a partly ionised hydrogen gas. All take temperatures in K and return cgs.

References
----------
Fukugita M., Kawasaki M., 1994, MNRAS 269, 563. Shull J. M., van Steenberg M. E., 1985,
ApJ 298, 268.
"""

from __future__ import annotations

import numpy as np

from eorinfer._typing import FloatArray


def alpha_a(T: FloatArray | float) -> FloatArray:
    """Case-A recombination coefficient, cm^3 s^-1 (3.811e-13 at 1e4 K)."""
    T = np.asarray(T, dtype=float)
    return 6.28e-11 / np.sqrt(T) * (T / 1e3) ** -0.2 / (1.0 + (T / 1e6) ** 0.7)


def alpha_b(T: FloatArray | float) -> FloatArray:
    """Case-B recombination coefficient, cm^3 s^-1: 2.6e-13 (T / 1e4 K)^-0.85."""
    return 2.6e-13 * (np.asarray(T, dtype=float) / 1e4) ** -0.85


def beta_coll(T: FloatArray | float) -> FloatArray:
    """Collisional ionisation coefficient of H I, cm^3 s^-1."""
    T = np.asarray(T, dtype=float)
    return 5.85e-11 * np.sqrt(T) / (1.0 + np.sqrt(T / 1e5)) * np.exp(-1.578e5 / T)


def cooling_terms(T: FloatArray | float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Collisional-ionisation, excitation and recombination cooling coefficients, erg cm^3 s^-1.

    Returns
    -------
    zeta, psi, eta : ndarray
        Cooling per free electron is n_HI (zeta + psi) + n_HII eta.
    """
    T = np.asarray(T, dtype=float)
    den = 1.0 + np.sqrt(T / 1e5)
    zeta = 1.27e-21 * np.sqrt(T) / den * np.exp(-1.58e5 / T)
    psi = 7.5e-19 / den * np.exp(-1.18e5 / T)
    eta = 6.5e-27 * np.sqrt(T) * (T / 1e3) ** -0.2 / (1.0 + (T / 1e6) ** 0.7)
    return zeta, psi, eta


X_FLOOR_SVS = 1.0e-4
"""Below this electron fraction the SvS85 fits are evaluated at the floor."""


def f_heat_svs(x_e: FloatArray | float) -> FloatArray:
    """Fraction of a fast electron's energy deposited as heat (SvS85 fit, x_e >= 1e-4)."""
    x = np.maximum(np.asarray(x_e, dtype=float), X_FLOOR_SVS)
    return 0.9971 * (1.0 - (1.0 - np.minimum(x, 1.0) ** 0.2663) ** 1.3163)


def f_ion_svs(x_e: FloatArray | float) -> FloatArray:
    """Fraction of a fast electron's energy going into H ionisation (SvS85 fit)."""
    x = np.maximum(np.asarray(x_e, dtype=float), X_FLOOR_SVS)
    return 0.3908 * (1.0 - np.minimum(x, 1.0) ** 0.4092) ** 1.7592
