"""Antenna errors of a station: one draw of per-antenna gain, phase, cable and pattern errors.

Error model (per antenna i, fixed in time)
------------------------------------------
- ``gain``: amplitude errors, g_i = 1 + a_i with a_i ~ N(0, level^2);
- ``phase``: phase errors, g_i = exp(i phi_i), phi_i ~ N(0, level^2) rad;
  (``tolerance.per_channel = true``, the default: a_i and phi_i are drawn independently for
  every channel, as a per-channel calibration leaves them; false: one value per antenna for
  the whole band);
- ``cable``: cable-length errors dl_i ~ N(0, level^2) m, a chromatic phase
  g_i(nu) = exp(-i 2 pi nu dl_i / (v c)) with v the cable velocity factor;
- ``pattern``: smooth multiplicative element-pattern perturbations,
  g_el,i(n, nu) = g_el(n, nu) (1 + sum_k c_ik(nu) b_k(n)), with b_k = 1, n_x, n_y,
  n_x^2 - n_y^2, 2 n_x n_y (each scaled to unit rms over the hemisphere) and coefficients linear
  in frequency, c_ik(nu) = u_ik + v_ik x(nu), x in [-1, 1] across the band, so that the rms of
  the perturbation over directions and band is ``level``;
- ``bandpass``: not per antenna: the calibration error of the measured power spectrum itself,
  T_meas(nu) = T(nu) (1 + e(nu)), e(nu) ~ N(0, level^2) independently per channel (the
  "gain calibration error" of Gu et al. 2020/2023).

Used by :class:`~eorinfer.beam.perturbed.PerturbedStationBeam` and the tolerance study
(:mod:`eorinfer.pipeline.tolerance`).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError
from eorinfer.geometry import C_LIGHT_M_S

#: Error kinds, their ``[tolerance]`` level keys and the units of the levels.
KINDS = ("gain", "phase", "cable", "pattern", "bandpass")
LEVEL_FIELDS = {"gain": "gain_rms", "phase": "phase_rms_rad", "cable": "cable_rms_m",
                "pattern": "pattern_rms", "bandpass": "bandpass_rms"}
LEVEL_UNITS = {"gain": "", "phase": "rad", "cable": "m", "pattern": "", "bandpass": ""}
#: Number of direction functions b_k of the pattern perturbation.
N_BASIS = 5
# rms of 1, n_x, n_y, n_x^2 - n_y^2, 2 n_x n_y over the upper hemisphere (uniform in solid angle)
_BASIS_RMS = np.array([1.0, np.sqrt(1 / 3), np.sqrt(1 / 3), np.sqrt(4 / 15), np.sqrt(4 / 15)])


@dataclass(frozen=True)
class InstrumentErrors:
    """One draw of instrument errors on the design's channel grid.

    Attributes
    ----------
    amplitude : ndarray, shape (n_freq, n_ant)
        a_i(nu) (fractional gain amplitude error).
    phase_rad : ndarray, shape (n_freq, n_ant)
        phi_i(nu) in rad.
    cable_m : ndarray, shape (n_ant,)
        Cable length errors in m.
    pattern : ndarray, shape (2, N_BASIS, n_ant) or None
        u_ik and v_ik of the element-pattern perturbation (None: none).
    bandpass : ndarray, shape (n_freq,)
        Relative calibration error e(nu) of the measured spectrum.
    velocity_factor : float
        Signal speed in the cables over c.
    """

    amplitude: FloatArray
    phase_rad: FloatArray
    cable_m: FloatArray
    pattern: FloatArray | None
    bandpass: FloatArray
    velocity_factor: float = 0.66

    @property
    def n_antennas(self) -> int:
        """Number of antennas."""
        return int(self.cable_m.size)

    def complex_gains(self, freq_mhz: FloatArray) -> np.ndarray:
        """g_i(nu) = (1 + a_i) exp(i phi_i) exp(-i 2 pi nu dl_i / (v c)), shape (n_freq, n_ant).

        ``freq_mhz`` are the channels the errors were drawn for.
        """
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        if freq.size != self.amplitude.shape[0]:
            raise InputError(f"tolerance: errors drawn for {self.amplitude.shape[0]} channels, "
                             f"asked for {freq.size}")
        phase = self.phase_rad - (2 * np.pi * freq[:, None] * 1e6 * self.cable_m[None, :]
                                  / (self.velocity_factor * C_LIGHT_M_S))
        return (1.0 + self.amplitude) * np.exp(1j * phase)


def zero_errors(n_freq: int, n_ant: int, velocity_factor: float = 0.66) -> InstrumentErrors:
    """No errors at all (the error-free instrument)."""
    return InstrumentErrors(np.zeros((n_freq, n_ant)), np.zeros((n_freq, n_ant)),
                            np.zeros(n_ant), None, np.zeros(n_freq), velocity_factor)


def draw_errors(kind: str, level: float, n_freq: int, n_ant: int, rng: np.random.Generator,
                velocity_factor: float = 0.66, per_channel: bool = True) -> InstrumentErrors:
    """Draw one realisation of one error kind at one rms level.

    Parameters
    ----------
    kind : {'gain', 'phase', 'cable', 'pattern', 'bandpass'}
        Error kind.
    level : float
        rms (fraction, rad, m, fraction, fraction; see the module docstring); 0 gives exactly
        no error.
    n_freq, n_ant : int
        Number of channels and antennas.
    rng : numpy.random.Generator
        Source of randomness.
    velocity_factor : float
        Cable velocity factor.
    per_channel : bool
        Gain and phase errors independent per channel (True) or one per antenna.

    Returns
    -------
    InstrumentErrors
    """
    if kind not in KINDS:
        raise ConfigError("tolerance.kinds", kind, f"one of {KINDS}")
    if not (np.isfinite(level) and level >= 0):
        raise ConfigError(f"tolerance.{LEVEL_FIELDS[kind]}", level, "finite values >= 0")
    err = zero_errors(n_freq, n_ant, velocity_factor)
    if level == 0:
        return err

    def per_antenna() -> FloatArray:
        if per_channel:
            return level * rng.standard_normal((n_freq, n_ant))
        return np.repeat(level * rng.standard_normal((1, n_ant)), n_freq, axis=0)

    if kind == "gain":
        return dataclasses.replace(err, amplitude=per_antenna())
    if kind == "phase":
        return dataclasses.replace(err, phase_rad=per_antenna())
    if kind == "cable":
        return dataclasses.replace(err, cable_m=level * rng.standard_normal(n_ant))
    if kind == "bandpass":
        return dataclasses.replace(err, bandpass=level * rng.standard_normal(n_freq))
    scale = level / np.sqrt(N_BASIS * (1.0 + 1.0 / 3.0))
    return dataclasses.replace(err, pattern=scale * rng.standard_normal((2, N_BASIS, n_ant)))


def pattern_basis(n: FloatArray) -> FloatArray:
    """Smooth direction functions b_k(n) of the element perturbation, shape (N_BASIS, n_dir)."""
    nx, ny = n[:, 0], n[:, 1]
    b = np.stack([np.ones_like(nx), nx, ny, nx**2 - ny**2, 2 * nx * ny])
    return b / _BASIS_RMS[:, None]
