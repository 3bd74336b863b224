"""Analytic element beams: isotropic, Gaussian, finite and half-wave dipoles over ground.

All patterns are power patterns on topocentric directions n = (east, north, up) and vanish
below the horizon (n_z <= 0). The dipoles lie along east-west (the x axis), so the E-plane
is the east-west plane and the H-plane the north-south plane.

References
----------
Balanis C. A., *Antenna Theory*, 4th ed. (2016), Sec. 4.2 (short dipole), 4.5-4.6 (finite and
half-wave dipole with sinusoidal current) and 4.7 (horizontal dipole above a perfect
conductor: array factor 2 sin(k h cos theta), i.e. power factor 4 sin^2(k h cos theta)).
"""

from __future__ import annotations

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.errors import ConfigError
from eorinfer.geometry import wavelength_m


def _check(freq_mhz: FloatArray, n: FloatArray) -> tuple[FloatArray, FloatArray]:
    freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
    vec = np.atleast_2d(np.asarray(n, dtype=float))
    if np.any(freq <= 0):
        raise ConfigError("freq_mhz", float(freq.min()), "frequencies > 0 MHz")
    if vec.shape[-1] != 3:
        raise ConfigError("n", vec.shape, "direction vectors of shape (n_dir, 3)")
    return freq, vec


class IsotropicBeam(Beam):
    """P = 1 above the horizon."""

    label = "isotropic"

    def power(self, freq_mhz: FloatArray, n: FloatArray) -> FloatArray:
        """Power pattern, shape (n_freq, n_dir); see :meth:`Beam.power`."""
        freq, vec = _check(freq_mhz, n)
        up = (vec[:, 2] > 0).astype(float)
        return np.broadcast_to(up, (freq.size, up.size)).copy()


class GaussianBeam(Beam):
    """Gaussian in zenith angle: P = exp(-theta^2 / (2 theta_b(nu)^2)).

    theta_b(nu) = theta_b (nu / nu_ref)^(-width_index): ``width_index = 0`` is achromatic,
    ``width_index = 1`` a beam whose width scales like lambda.

    Parameters
    ----------
    theta_b_deg : float
        Width (sigma) in zenith angle at ``ref_freq_mhz``, deg.
    ref_freq_mhz : float
        Reference frequency, MHz.
    width_index : float
        Chromatic index of the width.
    """

    def __init__(self, theta_b_deg: float = 15.0, ref_freq_mhz: float = 75.0,
                 width_index: float = 0.0) -> None:
        if not theta_b_deg > 0:
            raise ConfigError("beam.theta_b_deg", theta_b_deg, "a value > 0 deg")
        if not ref_freq_mhz > 0:
            raise ConfigError("beam.ref_freq_mhz", ref_freq_mhz, "a value > 0 MHz")
        self.theta_b_deg = float(theta_b_deg)
        self.ref_freq_mhz = float(ref_freq_mhz)
        self.width_index = float(width_index)
        self.label = (f"Gaussian, theta_b = {theta_b_deg:g} deg at {ref_freq_mhz:g} MHz, "
                      f"width index {width_index:g}")

    def theta_b_rad(self, freq_mhz: FloatArray) -> FloatArray:
        """Width theta_b(nu) in rad, shape (n_freq,)."""
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        return np.radians(self.theta_b_deg) * (freq / self.ref_freq_mhz) ** (-self.width_index)

    def power(self, freq_mhz: FloatArray, n: FloatArray) -> FloatArray:
        """Power pattern, shape (n_freq, n_dir); see :meth:`Beam.power`."""
        freq, vec = _check(freq_mhz, n)
        nz = vec[:, 2]
        theta2 = np.arccos(np.clip(nz, -1.0, 1.0)) ** 2
        sig2 = self.theta_b_rad(freq) ** 2
        out = np.exp(-theta2[None, :] / (2.0 * sig2[:, None]))
        out[:, nz <= 0] = 0.0
        return out


def ground_factor(freq_mhz: FloatArray, nz: FloatArray, height_m: float) -> FloatArray:
    """Power array factor of a horizontal dipole at height h above a perfect ground plane.

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    nz : ndarray, shape (n_dir,)
        cos(zenith angle).
    height_m : float
        Height in m; 0 means a quarter wavelength at every frequency.

    Returns
    -------
    ndarray, shape (n_freq, n_dir)
        4 sin^2(2 pi h cos(theta) / lambda), zero below the horizon.
    """
    lam = wavelength_m(freq_mhz)
    h = lam / 4.0 if height_m == 0 else np.full_like(lam, float(height_m))
    out = 4.0 * np.sin(2 * np.pi * (h / lam)[:, None] * nz[None, :]) ** 2
    out[:, nz <= 0] = 0.0
    return out


def dipole_pattern(freq_mhz: FloatArray, nx: FloatArray, length_m: FloatArray) -> FloatArray:
    """Free-space power pattern of a thin centre-fed dipole along x (sinusoidal current).

    P = [(cos(k L/2 cos psi) - cos(k L/2)) / sin psi]^2 with cos psi = n_x, normalised by
    (1 - cos(k L/2))^2 so that P = 1 broadside. For k L -> 0 it tends to the short-dipole
    sin^2 psi; for L = lambda/2 it is the half-wave pattern cos^2(pi/2 cos psi) / sin^2 psi.

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    nx : ndarray, shape (n_dir,)
        Direction cosine along the dipole.
    length_m : ndarray, shape (n_freq,) or float
        Full length in m.

    Returns
    -------
    ndarray, shape (n_freq, n_dir)
    """
    half_kl = (np.pi * np.broadcast_to(length_m, np.shape(freq_mhz)) / wavelength_m(freq_mhz))
    half_kl = half_kl[:, None]
    cospsi = np.clip(nx, -1.0, 1.0)[None, :]
    sin2 = np.maximum(1.0 - cospsi**2, 0.0)
    # cos(a c) - cos(a) = 2 sin(a (1 + c) / 2) sin(a (1 - c) / 2): no cancellation as a -> 0
    num = 2 * np.sin(half_kl * (1 + cospsi) / 2) * np.sin(half_kl * (1 - cospsi) / 2)
    ratio = num / (2 * np.sin(half_kl / 2) ** 2)
    out = np.where(sin2 > 1e-15, ratio**2 / np.maximum(sin2, 1e-300), 0.0)
    return out


class DipoleBeam(Beam):
    """Horizontal east-west dipole above a perfect ground plane.

    P = D(n, nu) x 4 sin^2(2 pi h n_z / lambda), where D is :func:`dipole_pattern`.

    Parameters
    ----------
    length_m : float or None
        Full dipole length in m; None makes a half-wave dipole (L = lambda/2 at every
        frequency). A length much shorter than lambda is the short (Hertzian) dipole.
    height_m : float
        Height above the ground plane in m; 0 means lambda/4 at every frequency
        (which makes the ground factor achromatic).
    """

    def __init__(self, length_m: float | None = 1.0, height_m: float = 0.0) -> None:
        if length_m is not None and not length_m > 0:
            raise ConfigError("beam.dipole_length_m", length_m, "a value > 0 m")
        if not height_m >= 0:
            raise ConfigError("beam.height_m", height_m, "a value >= 0 m")
        self.length_m = length_m
        self.height_m = float(height_m)
        kind = "half-wave dipole" if length_m is None else f"dipole L = {length_m:g} m"
        where = "h = lambda/4" if height_m == 0 else f"h = {height_m:g} m"
        self.label = f"{kind} (east-west) over ground, {where}"

    def power(self, freq_mhz: FloatArray, n: FloatArray) -> FloatArray:
        """Power pattern, shape (n_freq, n_dir); see :meth:`Beam.power`."""
        freq, vec = _check(freq_mhz, n)
        length = wavelength_m(freq) / 2 if self.length_m is None else self.length_m
        return (dipole_pattern(freq, vec[:, 0], length)
                * ground_factor(freq, vec[:, 2], self.height_m))
