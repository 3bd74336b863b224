"""Eisenstein & Hu (1998) matter transfer function with baryon acoustic wiggles.

The no-CAMB fallback of :func:`eorinfer.signal.hmf.transfer_function` and the shape that
continues CAMB's transfer function beyond its largest wavenumber (as ``hmf`` does).

References
----------
Eisenstein D. J., Hu W., 1998, ApJ 496, 605.
"""

from __future__ import annotations

import math

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.signal.cosmology import DEFAULT_COSMOLOGY, Cosmology


def eh98_transfer(k_mpc: FloatArray, cosmo: Cosmology = DEFAULT_COSMOLOGY) -> FloatArray:
    """Eisenstein & Hu (1998) matter transfer function with baryon acoustic wiggles.

    Parameters
    ----------
    k_mpc : ndarray
        Comoving wavenumber, Mpc^-1 (no h).
    cosmo : Cosmology

    Returns
    -------
    ndarray
        T(k), -> 1 as k -> 0.
    """
    k = np.asarray(k_mpc, dtype=float)
    h2 = cosmo.h**2
    om, ob = cosmo.omega_m * h2, cosmo.omega_b * h2
    fb = cosmo.omega_b / cosmo.omega_m
    fc = 1.0 - fb
    th = cosmo.T_cmb / 2.7
    z_eq = 2.50e4 * om * th**-4
    k_eq = 7.46e-2 * om * th**-2
    b1 = 0.313 * om**-0.419 * (1.0 + 0.607 * om**0.674)
    b2 = 0.238 * om**0.223
    z_d = 1291.0 * om**0.251 / (1.0 + 0.659 * om**0.828) * (1.0 + b1 * ob**b2)
    r_d = 31.5 * ob * th**-4 * (1.0e3 / z_d)
    r_eq = 31.5 * ob * th**-4 * (1.0e3 / z_eq)
    s = (2.0 / (3.0 * k_eq) * math.sqrt(6.0 / r_eq)
         * math.log((math.sqrt(1.0 + r_d) + math.sqrt(r_d + r_eq)) / (1.0 + math.sqrt(r_eq))))
    k_silk = 1.6 * ob**0.52 * om**0.73 * (1.0 + (10.4 * om) ** -0.95)
    q = k / (13.41 * k_eq)

    a1 = (46.9 * om) ** 0.670 * (1.0 + (32.1 * om) ** -0.532)
    a2 = (12.0 * om) ** 0.424 * (1.0 + (45.0 * om) ** -0.582)
    alpha_c = a1**-fb * a2 ** (-(fb**3))
    bb1 = 0.944 / (1.0 + (458.0 * om) ** -0.708)
    bb2 = (0.395 * om) ** -0.0266
    beta_c = 1.0 / (1.0 + bb1 * (fc**bb2 - 1.0))

    def t0(alpha: float, beta: float) -> FloatArray:
        lg = np.log(math.e + 1.8 * beta * q)
        cc = 14.2 / alpha + 386.0 / (1.0 + 69.9 * q**1.08)
        return lg / (lg + cc * q * q)

    ks = k * s
    f = 1.0 / (1.0 + (ks / 5.4) ** 4)
    t_c = f * t0(1.0, beta_c) + (1.0 - f) * t0(alpha_c, beta_c)

    yy = (1.0 + z_eq) / (1.0 + z_d)
    sq = math.sqrt(1.0 + yy)
    g_y = yy * (-6.0 * sq + (2.0 + 3.0 * yy) * math.log((sq + 1.0) / (sq - 1.0)))
    alpha_b = 2.07 * k_eq * s * (1.0 + r_d) ** -0.75 * g_y
    beta_node = 8.41 * om**0.435
    beta_b = 0.5 + fb + (3.0 - 2.0 * fb) * math.sqrt((17.2 * om) ** 2 + 1.0)
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        s_tilde = s / (1.0 + (beta_node / ks) ** 3) ** (1.0 / 3.0)
        x = k * s_tilde
        j0 = np.where(x > 1e-8, np.sin(x) / np.where(x > 1e-8, x, 1.0), 1.0)
        t_b = (t0(1.0, 1.0) / (1.0 + (ks / 5.2) ** 2)
               + alpha_b / (1.0 + (beta_b / ks) ** 3) * np.exp(-((k / k_silk) ** 1.4))) * j0
    t_b = np.where(k > 0, t_b, 1.0)
    return fb * t_b + fc * t_c
