"""Spin temperature and 21 cm brightness temperature (SIGNAL_MODEL.md section 7).

All functions are vectorised: redshift, temperatures and densities broadcast against each
other, so a (n_batch, n_z) array of T_K goes through as easily as a scalar.

Conventions (ARES defaults): the collision rates are linearly interpolated in T and clamped
at the table ends; S_alpha = 1; colour temperature = T_K; J_alpha in *photon* units
(photons s^-1 cm^-2 Hz^-1 sr^-1; multiply J/J_21 by :data:`J21_PHOTON`); the brightness
temperature is linear in the optical depth; T_S is capped at 1e10 K.

References
----------
Zygelman B., 2005, ApJ 622, 1356 (kappa_HH). Furlanetto S. R., Furlanetto M. R., 2007,
MNRAS 374, 547 (kappa_eH). Furlanetto S. R., Oh S. P., Briggs F. H., 2006, Phys. Rep. 433, 181.
"""

from __future__ import annotations

import math

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.signal.cosmology import (
    A10,
    C_LIGHT,
    DEFAULT_COSMOLOGY,
    H_PLANCK,
    J21_PHOTON,
    K_BOLTZ,
    LAMBDA_LYA,
    NU21_HZ,
    T_STAR,
    Cosmology,
)

__all__ = [
    "J21_PHOTON", "KAPPA_EH_T", "KAPPA_EH", "KAPPA_HH_T", "KAPPA_HH", "TAU_PREFACTOR",
    "brightness_temperature", "collisional_coupling", "delta_tb", "kappa_eh", "kappa_hh",
    "lya_coupling", "lya_coupling_constant", "spin_temperature", "tau_21", "saturated_amplitude",
]

KAPPA_HH_T = np.array([1, 2, 4, 6, 8, 10, 15, 20, 25, 30, 40, 50, 60, 70, 80, 90, 100,
                       200, 300, 500, 700, 1000, 2000, 3000, 5000, 7000, 10000], dtype=float)
KAPPA_HH = np.array([1.38e-13, 1.43e-13, 2.71e-13, 6.60e-13, 1.47e-12, 2.88e-12, 9.10e-12,
                     1.78e-11, 2.73e-11, 3.67e-11, 5.38e-11, 6.86e-11, 8.14e-11, 9.25e-11,
                     1.02e-10, 1.11e-10, 1.19e-10, 1.75e-10, 2.09e-10, 2.56e-10, 2.91e-10,
                     3.31e-10, 4.27e-10, 4.97e-10, 6.03e-10, 6.87e-10, 7.87e-10])
KAPPA_EH_T = np.array([1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 3000, 5000, 7000,
                       10000, 15000, 20000], dtype=float)
KAPPA_EH = np.array([2.39e-10, 3.37e-10, 5.30e-10, 7.46e-10, 1.05e-9, 1.63e-9, 2.26e-9,
                     3.11e-9, 4.59e-9, 5.92e-9, 7.15e-9, 7.71e-9, 8.17e-9, 8.32e-9, 8.37e-9,
                     8.29e-9, 8.11e-9])

#: 3 h c^3 A10 / (32 pi k_B nu21^2), cm^3 K s (5.451e-14)
TAU_PREFACTOR = 3.0 * H_PLANCK * C_LIGHT**3 * A10 / (32.0 * math.pi * K_BOLTZ * NU21_HZ**2)
_GAMMA_LYA = 5.0e7  # s^-1, HWHM of the Lyman-alpha line used by ARES
T_S_CAP = 1.0e10  # K


def kappa_hh(T_K: FloatArray | float) -> FloatArray:
    """H-H spin-exchange rate coefficient, cm^3 s^-1 (linear in T, clamped to 1-1e4 K)."""
    return np.interp(T_K, KAPPA_HH_T, KAPPA_HH)


def kappa_eh(T_K: FloatArray | float) -> FloatArray:
    """e-H spin-exchange rate coefficient, cm^3 s^-1 (linear in T, clamped to 1-2e4 K)."""
    return np.interp(T_K, KAPPA_EH_T, KAPPA_EH)


def collisional_coupling(z: FloatArray | float, T_K: FloatArray | float,
                         n_HI: FloatArray | float, n_e: FloatArray | float = 0.0,
                         cosmo: Cosmology = DEFAULT_COSMOLOGY) -> FloatArray:
    """Collisional coupling coefficient x_c.

    Parameters
    ----------
    z : float or ndarray
        Redshift.
    T_K : float or ndarray
        Gas kinetic temperature, K.
    n_HI, n_e : float or ndarray
        Proper number densities of neutral hydrogen and free electrons, cm^-3.
    cosmo : Cosmology

    Returns
    -------
    ndarray
        x_c = T_star / (A10 T_gamma) [n_HI kappa_HH + n_e kappa_eH], dimensionless.
    """
    tg = cosmo.T_gamma(z)
    return T_STAR / (A10 * tg) * (np.asarray(n_HI) * kappa_hh(T_K)
                                  + np.asarray(n_e) * kappa_eh(T_K))


def lya_coupling_constant(cosmo: Cosmology = DEFAULT_COSMOLOGY) -> float:
    """x_alpha (1+z) / (S_alpha J_alpha) with J_alpha in photon units (1.8045e11)."""
    return (8.0 * math.pi * LAMBDA_LYA**2 * _GAMMA_LYA * T_STAR
            / (9.0 * A10 * cosmo.T_cmb))


def lya_coupling(z: FloatArray | float, J_alpha: FloatArray | float, s_alpha: float = 1.0,
                 cosmo: Cosmology = DEFAULT_COSMOLOGY) -> FloatArray:
    """Wouthuysen-Field coupling x_alpha.

    Parameters
    ----------
    z : float or ndarray
    J_alpha : float or ndarray
        Lyman-alpha intensity in photons s^-1 cm^-2 Hz^-1 sr^-1 (J/J21 times
        :data:`J21_PHOTON`).
    s_alpha : float
        Scattering correction (ARES default 1).
    cosmo : Cosmology

    Returns
    -------
    ndarray
        x_alpha, dimensionless.
    """
    zp1 = 1.0 + np.asarray(z, dtype=float)
    return lya_coupling_constant(cosmo) * s_alpha * np.asarray(J_alpha) / zp1


def spin_temperature(T_gamma: FloatArray | float, T_K: FloatArray | float,
                     x_c: FloatArray | float, x_alpha: FloatArray | float) -> FloatArray:
    """Spin temperature, K (colour temperature = T_K; capped at 1e10 K).

    T_S^-1 = [T_gamma^-1 + (x_c + x_alpha) T_K^-1] / (1 + x_c + x_alpha).
    """
    xt = np.asarray(x_c) + np.asarray(x_alpha)
    inv = (1.0 / np.asarray(T_gamma) + xt / np.asarray(T_K)) / (1.0 + xt)
    return np.minimum(1.0 / inv, T_S_CAP)


def tau_21(z: FloatArray | float, T_S: FloatArray | float, x_ion: FloatArray | float,
           cosmo: Cosmology = DEFAULT_COSMOLOGY) -> FloatArray:
    """21 cm optical depth tau = 5.451e-14 (1 - x) n_H(z) / (T_S H(z)) (ARES H, no radiation)."""
    return (TAU_PREFACTOR * (1.0 - np.asarray(x_ion)) * cosmo.n_H(z)
            / (np.asarray(T_S) * cosmo.hubble(z)))


def brightness_temperature(z: FloatArray | float, T_S: FloatArray | float,
                           tau: FloatArray | float,
                           cosmo: Cosmology = DEFAULT_COSMOLOGY) -> FloatArray:
    """Differential brightness temperature, mK, linear in tau: 1e3 (T_S - T_gamma) tau / (1+z)."""
    zp1 = 1.0 + np.asarray(z, dtype=float)
    return 1.0e3 * (np.asarray(T_S) - cosmo.T_gamma(z)) * np.asarray(tau) / zp1


def saturated_amplitude(z: FloatArray | float,
                        cosmo: Cosmology = DEFAULT_COSMOLOGY) -> FloatArray:
    """T_0(z) in mK: delta T_b for T_S >> T_gamma and a neutral IGM (27.97 mK at z = 10)."""
    zp1 = 1.0 + np.asarray(z, dtype=float)
    return 1.0e3 * TAU_PREFACTOR * cosmo.n_H(z) / (zp1 * cosmo.hubble(z))


def delta_tb(z: FloatArray | float, T_K: FloatArray | float, J_alpha: FloatArray | float,
             x_HII: FloatArray | float = 0.0, x_e: FloatArray | float = 0.0,
             x_ion: FloatArray | float | None = None, s_alpha: float = 1.0,
             cosmo: Cosmology = DEFAULT_COSMOLOGY) -> tuple[FloatArray, FloatArray]:
    """Spin temperature and brightness temperature from the gas state.

    Parameters
    ----------
    z : float or ndarray
    T_K : float or ndarray
        Kinetic temperature of the neutral (bulk) gas, K.
    J_alpha : float or ndarray
        Lyman-alpha intensity, photon units.
    x_HII : float or ndarray
        Ionised fraction of the bulk gas (reduces n_HI in x_c).
    x_e : float or ndarray
        Electron fraction n_e / n_H of the bulk gas (e-H collisions).
    x_ion : float or ndarray, optional
        Volume-averaged ionised fraction entering tau (default ``x_HII``).
    s_alpha : float
    cosmo : Cosmology

    Returns
    -------
    T_S : ndarray
        Spin temperature, K.
    dtb : ndarray
        delta T_b, mK.
    """
    nh = cosmo.n_H(z)
    x_c = collisional_coupling(z, T_K, nh * (1.0 - np.asarray(x_HII)), nh * np.asarray(x_e),
                               cosmo)
    x_a = lya_coupling(z, J_alpha, s_alpha, cosmo)
    ts = spin_temperature(cosmo.T_gamma(z), T_K, x_c, x_a)
    tau = tau_21(z, ts, x_HII if x_ion is None else x_ion, cosmo)
    return ts, brightness_temperature(z, ts, tau, cosmo)
