"""Instrument tolerance: Monte Carlo of antenna errors propagated to the recovered 21 cm signal.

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

The perturbed station beam (:class:`PerturbedStationBeam`) is, for a beamformer with a receiver
on every antenna, P = |g_el|^2 |sum_i g_i w_i (1 + sum_k c_ik b_k) e^{i k r_i.n}|^2; for a pruned
design measured in the correlation paradigm (only the kept antennas have receivers, each
baseline's correlation is the mean over its kept pairs) P = |g_el|^2 sum_ij c_ij a_i conj(a_j)
over kept antennas (:func:`pair_coupling`). The 24 h drift-scan spectrum goes through the
simulator's :func:`eorinfer.drift.drift_average` with the configured sky.

Fit
---
The data are the noiseless perturbed spectrum plus the injected 21 cm signal. With
``tolerance.reference = "smooth"`` (the default) the error-free spectrum is first replaced by
its own degree-n log-polynomial fit and each draw adds only its change T_draw - T_error-free:
the error-free fit then recovers the truth and the biases isolate the instrument errors (the
design's own chromaticity is reported separately as ``design_bias_z``). With ``"simulated"``
the simulated spectra are fitted as they are. A maximum-
likelihood fit (:func:`scipy.optimize.least_squares`, started from the truth) of
exp(sum_i a_i (ln nu/nu_0)^i) + delta T_b(nu; theta) with the radiometer noise
sigma(nu) = T(nu) F(nu) / sqrt(dnu tau) (T the error-free spectrum; F the design's exact
noise factor, or its eta_max with ``noise.radiometer = "appendix"``) gives each draw's
parameters. The bias of a draw is its estimate minus the error-free estimate, in units of the
posterior sd from the Fisher matrix of the error-free fit; the trough (frequency and depth of
the model's minimum in the band) is treated the same way by the delta method. The error-free
fit is the same code path with exactly zero errors, so a level of 0 reproduces it bit for bit.
"""

from __future__ import annotations

import dataclasses
import json
import os
import sys
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.errors import ConfigError, InputError
from eorinfer.geometry import C_LIGHT_M_S
from eorinfer.products.design import DesignProduct
from eorinfer.utils.io import atomic_write_text

KINDS = ("gain", "phase", "cable", "pattern", "bandpass")
LEVEL_FIELDS = {"gain": "gain_rms", "phase": "phase_rms_rad", "cable": "cable_rms_m",
                "pattern": "pattern_rms", "bandpass": "bandpass_rms"}
LEVEL_UNITS = {"gain": "", "phase": "rad", "cable": "m", "pattern": "", "bandpass": ""}
N_BASIS = 5
# rms of 1, n_x, n_y, n_x^2 - n_y^2, 2 n_x n_y over the upper hemisphere (uniform in solid angle)
_BASIS_RMS = np.array([1.0, np.sqrt(1 / 3), np.sqrt(1 / 3), np.sqrt(4 / 15), np.sqrt(4 / 15)])


# --------------------------------------------------------------------------- errors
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


# --------------------------------------------------------------------------- beam
def pair_coupling(design: DesignProduct, tol_m: float = 1e-6) -> FloatArray:
    """Correlation-paradigm coefficients c_ij = W(k_ij) / r(k_ij) between kept antennas.

    W(k) = sum over the ordered pairs (i, j) of the full layout with baseline vector k of
    w_i w_j, r(k) the number of *kept* ordered pairs with that vector (DESIGN.md,
    "Correlation paradigm"). With no errors sum_ij c_ij e^{i k (r_i - r_j).n} = |G_a|^2.

    Parameters
    ----------
    design : DesignProduct
    tol_m : float
        Two baselines are the same vector when they agree to ``tol_m``.

    Returns
    -------
    ndarray, shape (n_freq, n_kept, n_kept)

    Raises
    ------
    InputError
        If the kept antennas miss a baseline vector of the full layout.
    """
    x, y = np.asarray(design.x_m, float), np.asarray(design.y_m, float)
    keys = np.stack([np.round((x[:, None] - x[None, :]) / tol_m).ravel(),
                     np.round((y[:, None] - y[None, :]) / tol_m).ravel()], axis=1)
    _, inv = np.unique(keys.astype(np.int64), axis=0, return_inverse=True)
    inv = inv.reshape(x.size, x.size)
    kept = np.nonzero(np.asarray(design.kept, bool))[0]
    sub = inv[np.ix_(kept, kept)]
    n_groups = int(inv.max()) + 1
    r = np.bincount(sub.ravel(), minlength=n_groups)
    if np.any(r == 0):
        raise InputError(f"tolerance: the kept antennas miss {int(np.sum(r == 0))} baseline "
                         "vector(s) of the full layout (the correlation paradigm needs them all)")
    w = np.asarray(design.weights, float)
    coupling = np.empty((w.shape[0], kept.size, kept.size))
    for f, wf in enumerate(w):
        big_w = np.bincount(inv.ravel(), weights=np.outer(wf, wf).ravel(), minlength=n_groups)
        coupling[f] = big_w[sub] / r[sub]
    return coupling


class PerturbedStationBeam(Beam):
    """A station beam whose antennas carry :class:`InstrumentErrors`.

    Two instruments are modelled (``paradigm``):

    - ``beamformer``: every antenna has a receiver and the voltages are summed,
      P = |g_el|^2 |sum_i w_i g_i (1 + delta_i) e^{i k r_i.n}|^2;
    - ``correlation``: only the kept antennas of a pruned design have receivers; each
      baseline's correlation is the mean over its kept pairs, weighted by W(k) (DESIGN.md),
      P = |g_el|^2 sum_{i,j kept} c_ij a_i conj(a_j), a_i = g_i (1 + delta_i) e^{i k r_i.n}
      (:func:`pair_coupling`). ``auto`` picks ``correlation`` when the design was pruned.

    Both give exactly the design's beam |g_el|^2 |G_a|^2 without errors.

    Parameters
    ----------
    element : Beam
        Nominal element power pattern |g_el|^2.
    design : DesignProduct
        Positions, per-channel weights and kept antennas.
    errors : InstrumentErrors
        Per-antenna errors for all antennas of ``design``.
    paradigm : {'auto', 'beamformer', 'correlation'}
    """

    def __init__(self, element: Beam, design: DesignProduct, errors: InstrumentErrors,
                 paradigm: str = "auto") -> None:
        from eorinfer.beam.station import StationBeam

        if errors.n_antennas != design.n_antennas:
            raise InputError(f"tolerance: errors for {errors.n_antennas} antennas, design has "
                             f"{design.n_antennas}")
        kept = np.asarray(design.kept, bool)
        if paradigm == "auto":
            paradigm = "beamformer" if kept.all() else "correlation"
        if paradigm not in ("beamformer", "correlation"):
            raise ConfigError("tolerance.paradigm", paradigm,
                              "'auto', 'beamformer' or 'correlation'")
        self.paradigm = paradigm
        self.element = element
        self.errors = errors
        self.freq_mhz = np.asarray(design.freq_mhz, float)
        weights = np.asarray(design.weights, float)
        gains = errors.complex_gains(self.freq_mhz)
        lo, hi = self.freq_mhz.min(), self.freq_mhz.max()
        self._x = (2 * (self.freq_mhz - lo) / (hi - lo) - 1) if hi > lo else 0 * self.freq_mhz
        self._base = StationBeam(element, design.x_m, design.y_m, weights, self.freq_mhz)
        self._pattern: list[Any] = []
        if paradigm == "beamformer":
            self._base = StationBeam(element, design.x_m, design.y_m, weights * gains,
                                     self.freq_mhz)
            if errors.pattern is not None:
                for k in range(N_BASIS):
                    coef = (errors.pattern[0, k][None, :]
                            + self._x[:, None] * errors.pattern[1, k][None, :])
                    self._pattern.append(StationBeam(element, design.x_m, design.y_m,
                                                     weights * gains * coef, self.freq_mhz))
        else:
            idx = np.nonzero(kept)[0]
            self._coupling = pair_coupling(design)
            self._gains = gains[:, idx]
            self._xy = np.stack([np.asarray(design.x_m, float)[idx],
                                 np.asarray(design.y_m, float)[idx]])
            self._pert = None if errors.pattern is None else errors.pattern[:, :, idx]
        self.label = (f"perturbed station ({int(kept.sum())} of {design.n_antennas} antennas, "
                      f"{paradigm}) x [{element.label}]")

    def _correlation_power(self, freq: FloatArray, vec: FloatArray) -> FloatArray:
        fidx = self._base.channel_index(freq)
        k = 2 * np.pi * freq * 1e6 / C_LIGHT_M_S
        basis = pattern_basis(vec) if self._pert is not None else None
        out = np.empty((freq.size, vec.shape[0]))
        step = max(1, (1 << 20) // max(self._xy.shape[1], 1))
        for start in range(0, vec.shape[0], step):
            sl = slice(start, start + step)
            path = self._xy.T @ vec[sl, :2].T  # (n_kept, n_dir)
            for f, (kf, i) in enumerate(zip(k, fidx)):
                a = self._gains[i][:, None] * np.exp(1j * kf * path)
                if basis is not None:
                    coef = self._pert[0] + self._x[i] * self._pert[1]  # (N_BASIS, n_kept)
                    a = a * (1.0 + coef.T @ basis[:, sl])
                ca = self._coupling[i] @ np.conj(a)
                out[f, sl] = np.real(np.sum(a * ca, axis=0))
        return out

    def power(self, freq_mhz: FloatArray, n: FloatArray) -> FloatArray:
        """P = |g_el|^2 x (perturbed array response), shape (n_freq, n_dir)."""
        freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
        vec = np.atleast_2d(np.asarray(n, dtype=float))
        if self.paradigm == "correlation":
            return self.element.power(freq, vec) * self._correlation_power(freq, vec)
        af = self._base.array_factor(freq, vec)
        if self._pattern:
            basis = pattern_basis(vec)
            for k, beam in enumerate(self._pattern):
                af = af + basis[k][None, :] * beam.array_factor(freq, vec)
        return self.element.power(freq, vec) * (af.real**2 + af.imag**2)


def gaussian_taper_design(size: int, spacing_m: float, freq_mhz: FloatArray,
                          theta_b_deg: float = 15.0) -> DesignProduct:
    """A small analytic design: s x s grid, real inverse-DFT weights of a Gaussian beam.

    The beam P ~ exp(-u^2 / (2 sigma_u^2)) in u = sin(theta) has the amplitude
    exp(-u^2 / (4 sigma_u^2)), whose inverse Fourier transform is a Gaussian taper
    w(r) = exp(-(2 pi sigma_u r / lambda)^2) (r the antenna's distance from the centre), with
    sigma_u = sin(theta_b). w(0, 0) = 1. This is a test design, not an optimised one.

    Parameters
    ----------
    size : int
        Odd grid size s.
    spacing_m : float
        Grid spacing in m.
    freq_mhz : ndarray, shape (n_freq,)
        Channels in MHz.
    theta_b_deg : float
        Target width in zenith angle, deg.

    Returns
    -------
    DesignProduct
    """
    if size < 1 or size % 2 != 1:
        raise ConfigError("array.size", size, "an odd integer >= 1")
    if spacing_m <= 0:
        raise ConfigError("array.spacing_m", spacing_m, "a value > 0 m")
    freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
    half = size // 2
    p, q = np.meshgrid(np.arange(-half, half + 1), np.arange(-half, half + 1), indexing="ij")
    p, q = p.ravel(), q.ravel()
    x, y = spacing_m * p.astype(float), spacing_m * q.astype(float)
    lam = C_LIGHT_M_S / (freq * 1e6)
    sig_u = np.sin(np.radians(theta_b_deg))
    r2 = x**2 + y**2
    weights = np.exp(-((2 * np.pi * sig_u) ** 2) * r2[None, :] / lam[:, None] ** 2)
    return DesignProduct(freq_mhz=freq, weights=weights, x_m=x, y_m=y,
                         kept=np.ones(p.size, bool), eta_max=np.full(freq.size, np.nan),
                         p=p, q=q, layout="grid", size=size, spacing_m=spacing_m,
                         optimizer="idft-gaussian-taper")


# --------------------------------------------------------------------------- fit
@dataclass(frozen=True)
class FitOutcome:
    """The maximum-likelihood fit of one spectrum.

    Attributes
    ----------
    signal_theta : ndarray, shape (n_signal,)
        All signal parameters (fixed ones at their true values).
    fg_coeffs : ndarray, shape (degree + 1,)
        Log-polynomial coefficients.
    trough : ndarray, shape (2,)
        (frequency in MHz, depth in mK) of the model's minimum in the band.
    chi2 : float
        Sum of squared normalised residuals at the optimum.
    success : bool
        Optimiser status.
    """

    signal_theta: FloatArray
    fg_coeffs: FloatArray
    trough: FloatArray
    chi2: float
    success: bool


class SpectrumFitter:
    """Least-squares fit of log-polynomial foreground + 21 cm model with a fixed sigma(nu).

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
    sigma_k : ndarray, shape (n_freq,)
        Noise sd per channel, K.
    model : SignalModel
        21 cm model (mK).
    theta_true : ndarray, shape (n_signal,)
        True signal parameters (start of the fit, values of the fixed ones).
    fit_names : sequence of str
        Parameters that are fitted.
    degree : int
        Foreground polynomial degree.
    ref_freq_mhz : float
        nu_0 of the polynomial.
    """

    def __init__(self, freq_mhz: FloatArray, sigma_k: FloatArray, model: Any,
                 theta_true: FloatArray, fit_names: tuple[str, ...], degree: int,
                 ref_freq_mhz: float) -> None:
        from eorinfer.foreground.logpoly import logpoly_design_matrix

        self.freq = np.asarray(freq_mhz, float)
        self.sigma = np.asarray(sigma_k, float)
        if self.sigma.shape != self.freq.shape or np.any(~(self.sigma > 0)):
            raise InputError("tolerance: sigma must be > 0 for every channel")
        self.model = model
        self.theta_true = np.asarray(theta_true, float)
        names = tuple(model.param_names)
        unknown = [n for n in fit_names if n not in names]
        if unknown:
            raise ConfigError("tolerance.fit_params", list(fit_names),
                              f"names among the {model.name!r} parameters {list(names)}")
        self.fit_idx = np.array([names.index(n) for n in fit_names], dtype=int)
        self.fit_names = tuple(fit_names)
        self.basis = logpoly_design_matrix(self.freq, degree, ref_freq_mhz)
        self.n_fg = degree + 1
        lo = np.array([model.params[i].lower for i in self.fit_idx], float)
        hi = np.array([model.params[i].upper for i in self.fit_idx], float)
        span = np.maximum(np.abs(self.theta_true[self.fit_idx]), 1.0)
        self._lower = np.concatenate([np.full(self.n_fg, -np.inf), lo + 1e-9 * span])
        self._upper = np.concatenate([np.full(self.n_fg, np.inf), hi - 1e-9 * span])
        self._step = 1e-5 * span
        lo_f, hi_f = float(self.freq.min()), float(self.freq.max())
        self.fine = np.linspace(lo_f, hi_f, max(2, int(round((hi_f - lo_f) / 0.01)) + 1))

    def theta_full(self, theta_fit: FloatArray) -> FloatArray:
        """All signal parameters with the fitted ones replaced."""
        theta = self.theta_true.copy()
        theta[self.fit_idx] = theta_fit
        return theta

    def _signal_k(self, theta_fit: FloatArray) -> FloatArray:
        return 1e-3 * np.asarray(self.model(self.freq, self.theta_full(theta_fit)), float)

    def _residual(self, x: FloatArray, data: FloatArray) -> FloatArray:
        fg = np.exp(self.basis @ x[:self.n_fg])
        return (fg + self._signal_k(x[self.n_fg:]) - data) / self.sigma

    def _jacobian(self, x: FloatArray, data: FloatArray) -> FloatArray:
        fg = np.exp(self.basis @ x[:self.n_fg])
        jac = np.empty((self.freq.size, x.size))
        jac[:, :self.n_fg] = fg[:, None] * self.basis / self.sigma[:, None]
        th = x[self.n_fg:]
        for j in range(th.size):
            up, dn = self._pair(th, j)
            jac[:, self.n_fg + j] = ((self._signal_k(up) - self._signal_k(dn))
                                     / ((up[j] - dn[j]) * self.sigma))
        return jac

    def _pair(self, th: FloatArray, j: int) -> tuple[FloatArray, FloatArray]:
        """Central-difference points, moved inside the physical domain near a boundary."""
        lo, hi = self._lower[self.n_fg + j], self._upper[self.n_fg + j]
        up, dn = th.copy(), th.copy()
        up[j] = min(th[j] + self._step[j], hi)
        dn[j] = max(th[j] - self._step[j], lo)
        return up, dn

    def trough(self, theta_full: FloatArray) -> FloatArray:
        """(nu_min in MHz, depth in mK) of the 21 cm model in the band (parabolic refinement)."""
        y = np.asarray(self.model(self.fine, theta_full), float)
        i = int(np.argmin(y))
        if 0 < i < y.size - 1:
            y0, y1, y2 = y[i - 1], y[i], y[i + 1]
            den = y0 - 2 * y1 + y2
            if den > 0:
                h = self.fine[1] - self.fine[0]
                t = 0.5 * (y0 - y2) / den
                return np.array([self.fine[i] + t * h, y1 - 0.25 * (y0 - y2) * t])
        return np.array([self.fine[i], y[i]])

    def _start(self, data: FloatArray) -> FloatArray:
        signal_true = 1e-3 * np.asarray(self.model(self.freq, self.theta_true), float)
        fg_data = data - signal_true
        if np.any(fg_data <= 0):
            raise InputError("tolerance: the foreground part of the spectrum must be > 0 K")
        wts = fg_data / self.sigma  # sd of ln T is sigma / T
        a0, *_ = np.linalg.lstsq(self.basis * wts[:, None], np.log(fg_data) * wts, rcond=None)
        return a0

    def _solve(self, fun: Callable[..., FloatArray], jac: Callable[..., FloatArray],
               x0: FloatArray, data: FloatArray, bounded: bool = True) -> Any:
        from scipy.optimize import least_squares

        if not bounded:
            return least_squares(fun, x0, jac=jac, args=(data,), method="lm", x_scale="jac",
                                 ftol=1e-14, xtol=1e-14, gtol=1e-14, max_nfev=100 * x0.size)
        x0 = np.clip(x0, self._lower, self._upper)
        return least_squares(fun, x0, jac=jac, args=(data,), method="trf", x_scale="jac",
                             bounds=(self._lower, self._upper), ftol=1e-13, xtol=1e-13,
                             gtol=1e-13, max_nfev=100 * x0.size)

    def fit(self, data_k: FloatArray) -> FitOutcome:
        """Maximum-likelihood fit of one spectrum (K), started from the truth.

        Trust-region reflective least squares within the physical domain of the signal
        parameters; ``success`` is False when the optimiser did not converge or the estimate
        sits on a domain boundary. A spectrum that is not positive (a perturbed beam whose
        integral cancels) cannot be fitted: the estimates are NaN and chi2 is inf.
        """
        data = np.asarray(data_k, float)
        if not np.all(np.isfinite(data)) or np.any(data - 1e-3 * np.asarray(
                self.model(self.freq, self.theta_true), float) <= 0):
            nan = np.full(self.theta_true.size, np.nan)
            return FitOutcome(signal_theta=nan, fg_coeffs=np.full(self.n_fg, np.nan),
                              trough=np.full(2, np.nan), chi2=float("inf"), success=False)
        x0 = np.concatenate([self._start(data), self.theta_true[self.fit_idx]])
        res = self._solve(self._residual, self._jacobian, x0, data)
        theta = self.theta_full(res.x[self.n_fg:])
        on_edge = bool(np.any(res.active_mask != 0))
        return FitOutcome(signal_theta=theta, fg_coeffs=res.x[:self.n_fg],
                          trough=self.trough(theta), chi2=float(np.sum(res.fun**2)),
                          success=bool(res.success) and not on_edge)

    def fit_foreground(self, data_k: FloatArray) -> FitOutcome:
        """Foreground-only fit with the signal held at the truth (the Fisher point)."""
        data = np.asarray(data_k, float)
        n_fg = self.n_fg

        def fun(a: FloatArray, d: FloatArray) -> FloatArray:
            return self._residual(np.concatenate([a, self.theta_true[self.fit_idx]]), d)

        def jac(a: FloatArray, d: FloatArray) -> FloatArray:
            fg = np.exp(self.basis @ a)
            return fg[:, None] * self.basis / self.sigma[:, None]

        res = self._solve(fun, jac, self._start(data), data, bounded=False)
        return FitOutcome(signal_theta=self.theta_true.copy(), fg_coeffs=res.x[:n_fg],
                          trough=self.trough(self.theta_true), chi2=float(np.sum(res.fun**2)),
                          success=bool(res.success))

    def posterior_sd(self, outcome: FitOutcome, data_k: FloatArray) -> tuple[FloatArray,
                                                                            FloatArray]:
        """Fisher-matrix sd of the fitted signal parameters and of the trough (delta method).

        Returns
        -------
        sd_signal : ndarray, shape (n_fit,)
        sd_trough : ndarray, shape (2,)
        """
        x = np.concatenate([outcome.fg_coeffs, outcome.signal_theta[self.fit_idx]])
        jac = self._jacobian(x, np.asarray(data_k, float))
        fisher = jac.T @ jac
        scale = np.sqrt(np.diag(fisher))
        cov = np.linalg.pinv(fisher / np.outer(scale, scale), rcond=1e-13) / np.outer(scale,
                                                                                    scale)
        cov_sig = cov[self.n_fg:, self.n_fg:]
        th = outcome.signal_theta[self.fit_idx]
        grad = np.empty((2, th.size))
        for j in range(th.size):
            up, dn = self._pair(th, j)
            grad[:, j] = (self.trough(self.theta_full(up)) - self.trough(self.theta_full(dn))) \
                / (up[j] - dn[j])
        cov_tr = grad @ cov_sig @ grad.T
        return np.sqrt(np.clip(np.diag(cov_sig), 0, None)), np.sqrt(np.clip(np.diag(cov_tr), 0,
                                                                            None))


# --------------------------------------------------------------------------- study
@dataclass(frozen=True)
class ToleranceResult:
    """Outcome of :func:`run_tolerance`.

    Attributes
    ----------
    rows : list of dict
        One per (kind, level, draw): estimates, biases against the error-free fit, biases in
        posterior sd (``z_<name>``), ``max_abs_z`` and ``flagged``.
    summary : list of dict
        One per (kind, level): median and max over draws of ``max_abs_z``, fraction flagged,
        median ``chi2`` (of the noiseless data: the systematic misfit; compare with ``dof``)
        and the fraction of fits that failed or hit a domain boundary.
    thresholds : dict
        Per kind, the smallest level whose median ``max_abs_z`` exceeds the threshold or
        where most fits fail (None if none does).
    reference : dict
        Truth, the error-free fit, the posterior sd, the error-free bias against the truth,
        and the fit of the simulated error-free spectrum (``design_fit``, ``design_bias_z``,
        ``design_chi2``: the design's own chromaticity).
    meta : dict
        Settings, labels and provenance.
    """

    rows: list[dict[str, Any]]
    summary: list[dict[str, Any]]
    thresholds: dict[str, float | None]
    reference: dict[str, Any]
    meta: dict[str, Any] = field(default_factory=dict)


def _quantity_names(fit_names: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(fit_names) + ("trough_nu", "trough_mk")


def _row(kind: str, level: float, draw: int, outcome: FitOutcome, ref: FitOutcome,
         sd: FloatArray, fitter: SpectrumFitter, threshold: float) -> dict[str, Any]:
    names = _quantity_names(fitter.fit_names)
    est = np.concatenate([outcome.signal_theta[fitter.fit_idx], outcome.trough])
    base = np.concatenate([ref.signal_theta[fitter.fit_idx], ref.trough])
    bias = est - base
    with np.errstate(divide="ignore", invalid="ignore"):
        z = np.where(sd > 0, bias / sd, np.where(bias == 0, 0.0, np.inf))
    row: dict[str, Any] = {"kind": kind, "level": float(level), "unit": LEVEL_UNITS[kind],
                           "draw": int(draw), "success": outcome.success, "chi2": outcome.chi2}
    for name, e, b, zz in zip(names, est, bias, z, strict=True):
        row[name] = float(e)
        row[f"bias_{name}"] = float(b)
        row[f"z_{name}"] = float(zz)
    row["max_abs_z"] = float(np.max(np.abs(z))) if np.all(np.isfinite(z)) else float("inf")
    row["flagged"] = bool(row["max_abs_z"] > threshold)
    return row


def summarise(rows: list[dict[str, Any]], threshold: float) -> tuple[list[dict[str, Any]],
                                                                     dict[str, float | None]]:
    """Per (kind, level) statistics over draws and the per-kind detection line.

    Parameters
    ----------
    rows : list of dict
        Rows of :class:`ToleranceResult`.
    threshold : float
        Bias threshold in posterior sd.

    Returns
    -------
    summary : list of dict
    thresholds : dict
    """
    summary, line = [], {}
    keys = sorted({(r["kind"], r["level"]) for r in rows}, key=lambda k: (KINDS.index(k[0]),
                                                                           k[1]))
    for kind, level in keys:
        sel = [r for r in rows if r["kind"] == kind and r["level"] == level]
        zmax = np.array([r["max_abs_z"] for r in sel])
        entry = {"kind": kind, "level": level, "unit": LEVEL_UNITS[kind], "n_draws": len(sel),
                 "median_max_abs_z": float(np.median(zmax)), "max_max_abs_z": float(zmax.max()),
                 "fraction_flagged": float(np.mean([r["flagged"] for r in sel])),
                 "median_chi2": float(np.median([r["chi2"] for r in sel])),
                 "fraction_failed": float(np.mean([not r["success"] for r in sel]))}
        for name in [k[2:] for k in sel[0] if k.startswith("z_")]:
            zs = np.array([r[f"z_{name}"] for r in sel])
            entry[f"rms_z_{name}"] = float(np.sqrt(np.mean(zs**2)))
        summary.append(entry)
        if kind not in line:
            line[kind] = None
        if line[kind] is None and (entry["median_max_abs_z"] > threshold
                                   or entry["fraction_failed"] > 0.5):
            line[kind] = level
    return summary, line


def _eta_max(cfg: Any, design: DesignProduct) -> FloatArray:
    from eorinfer.design.radiometer import noise_factor_for

    return noise_factor_for(cfg, design.freq_mhz, design=design, derive_missing=True)


def _levels(tcfg: Any) -> list[tuple[str, float]]:
    out = []
    for kind in tcfg.kinds:
        for level in getattr(tcfg, LEVEL_FIELDS[kind]):
            out.append((kind, float(level)))
    return out


def _draw_rng(seed: int, kind: str, level_index: int, draw: int) -> np.random.Generator:
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(KINDS.index(kind),
                                                                         level_index, draw)))


def run_tolerance(cfg: Any, *, design: DesignProduct | None = None, element: Beam | None = None,
                  checkpoint: str | os.PathLike[str] | None = None, progress: bool = False,
                  simulate_fn: Callable[[Beam], FloatArray] | None = None) -> ToleranceResult:
    """Run the instrument-tolerance Monte Carlo an analysis configuration describes.

    Parameters
    ----------
    cfg : AnalysisConfig
        Uses ``tolerance``, ``freqs``, ``sky``, ``site``, ``beam`` (``design`` and
        ``element``), ``array``/``design`` (for the analytic fallback design), ``signal``,
        ``foreground``, ``noise`` and ``observation.integration_days``.
    design : DesignProduct, optional
        Weights and positions; default ``read_design(cfg.design.file)``, or without one the
        analytic Gaussian-taper grid of :func:`gaussian_taper_design`.
    element : Beam, optional
        Element pattern; default the configured ``beam.element``.
    checkpoint : path, optional
        JSON file of finished rows; rows already there are not recomputed (resume).
    progress : bool
        Progress messages on stderr.
    simulate_fn : callable, optional
        ``beam -> T_24h (K)`` replacing the drift scan (for tests).

    Returns
    -------
    ToleranceResult
    """
    from eorinfer.beam.factory import make_element
    from eorinfer.signal.registry import signal_from_config

    tcfg = cfg.tolerance
    freq = cfg.freqs.grid()
    if cfg.foreground.model != "logpoly":
        raise ConfigError("foreground.model", cfg.foreground.model,
                          "'logpoly' for the tolerance study")
    if design is None:
        if cfg.design.file is not None:
            from eorinfer.products.design import read_design

            design = read_design(cfg.design.file)
        else:
            design = gaussian_taper_design(cfg.array.size, cfg.array.spacing_m, freq,
                                           cfg.design.theta_b_deg)
    missing = [f for f in freq if not np.any(np.abs(design.freq_mhz - f) < 1e-6)]
    if missing:
        raise ConfigError("freqs", [float(freq[0]), float(freq[-1])],
                          f"channels of the design (it lacks {missing[:3]} MHz)")
    if element is None:
        element = make_element(dataclasses.replace(cfg.beam, kind=cfg.beam.element))
    if simulate_fn is None:
        from eorinfer.drift import drift_average
        from eorinfer.sky import make_sky

        sky = make_sky(cfg.sky)

        def simulate_fn(beam: Beam) -> FloatArray:
            return drift_average(beam, sky, freq, cfg.site.latitude_deg)

    model, theta_true = signal_from_config(cfg.signal)
    fit_names = tuple(tcfg.fit_params) or tuple(model.param_names)
    vf = tcfg.cable_velocity_factor

    def log(msg: str) -> None:
        if progress:
            print(f"tolerance: {msg}", file=sys.stderr, flush=True)

    signal_k = 1e-3 * np.asarray(model(freq, theta_true), float)
    n_fd = design.freq_mhz.size
    idx = np.array([int(np.argmin(np.abs(design.freq_mhz - f))) for f in freq])
    paradigm = tcfg.paradigm
    t_ref = simulate_fn(PerturbedStationBeam(element, design,
                                             zero_errors(n_fd, design.n_antennas, vf), paradigm))
    if tcfg.reference == "smooth":
        from eorinfer.foreground.logpoly import fit_logpoly

        base = fit_logpoly(freq, t_ref, cfg.foreground.degree,
                           cfg.foreground.ref_freq_mhz).model_k
    else:
        base = t_ref
    data_ref = base + signal_k
    eta = _eta_max(cfg, design)[idx]
    from eorinfer.design.radiometer import delta_rel_for

    sigma = t_ref * delta_rel_for(cfg, eta)
    fitter = SpectrumFitter(freq, sigma, model, theta_true, fit_names, cfg.foreground.degree,
                            cfg.foreground.ref_freq_mhz)
    ref = fitter.fit(data_ref)
    design_fit = fitter.fit(t_ref + signal_k) if tcfg.reference == "smooth" else ref
    sd_sig, sd_tr = fitter.posterior_sd(fitter.fit_foreground(data_ref), data_ref)
    sd = np.concatenate([sd_sig, sd_tr])
    truth_q = np.concatenate([theta_true[fitter.fit_idx], fitter.trough(theta_true)])
    ref_q = np.concatenate([ref.signal_theta[fitter.fit_idx], ref.trough])
    design_q = np.concatenate([design_fit.signal_theta[fitter.fit_idx], design_fit.trough])
    names = _quantity_names(fit_names)
    sd_safe = np.where(sd > 0, sd, np.inf)
    reference = {
        "quantities": list(names),
        "truth": dict(zip(names, truth_q.tolist(), strict=True)),
        "error_free_fit": dict(zip(names, ref_q.tolist(), strict=True)),
        "posterior_sd": dict(zip(names, sd.tolist(), strict=True)),
        "error_free_bias_z": dict(zip(names, ((ref_q - truth_q) / sd_safe).tolist(),
                                      strict=True)),
        "design_fit": dict(zip(names, design_q.tolist(), strict=True)),
        "design_bias_z": dict(zip(names, ((design_q - truth_q) / sd_safe).tolist(),
                                  strict=True)),
        "design_chi2": design_fit.chi2, "reference_spectrum": tcfg.reference,
        "sigma_k": sigma.tolist(), "t_ref_k": t_ref.tolist(), "freq_mhz": freq.tolist(),
        "chi2": ref.chi2, "dof": int(freq.size - fitter.n_fg - fitter.fit_idx.size),
    }
    log(f"error-free design itself: chi2 = {design_fit.chi2:.3g}, bias/sd vs truth "
        + ", ".join(f"{n} {z:.3g}" for n, z in zip(names, (design_q - truth_q) / sd_safe,
                                                     strict=True)))
    log(f"error-free fit chi2 = {ref.chi2:.3g}; sd = "
        + ", ".join(f"{n} {s:.3g}" for n, s in zip(names, sd, strict=True)))

    done: dict[tuple[str, float, int], dict[str, Any]] = {}
    ck = Path(checkpoint) if checkpoint is not None else None
    if ck is not None and ck.is_file():
        for r in json.loads(ck.read_text(encoding="utf-8")).get("rows", []):
            done[(r["kind"], float(r["level"]), int(r["draw"]))] = r
    rows: list[dict[str, Any]] = []
    level_lists = {k: [float(v) for v in getattr(tcfg, LEVEL_FIELDS[k])] for k in tcfg.kinds}
    for kind, level in _levels(tcfg):
        li = level_lists[kind].index(level)
        for draw in range(tcfg.n_draws):
            key = (kind, level, draw)
            if key in done:
                rows.append(done[key])
                continue
            if level == 0:
                outcome = ref  # exactly the error-free instrument: the same fit
            else:
                rng = _draw_rng(tcfg.seed, kind, li, draw)
                errs = draw_errors(kind, level, n_fd, design.n_antennas, rng, vf,
                                   tcfg.per_channel)
                if kind == "bandpass":
                    t = t_ref  # the beam is untouched; the spectrum's calibration is not
                else:
                    t = simulate_fn(PerturbedStationBeam(element, design, errs, paradigm))
                data = base + (t - t_ref) + signal_k  # exactly data_ref for t == t_ref
                outcome = fitter.fit(data * (1.0 + errs.bandpass[idx]))
            row = _row(kind, level, draw, outcome, ref, sd, fitter, tcfg.sd_threshold)
            rows.append(row)
            if ck is not None:
                atomic_write_text(ck, json.dumps({"rows": rows}, default=float))  # inf ok
        zmed = np.median([r["max_abs_z"] for r in rows[-tcfg.n_draws:]])
        log(f"{kind} rms {level:g}{LEVEL_UNITS[kind]}: max|bias|/sd median {zmed:.3g}")
    summary, line = summarise(rows, tcfg.sd_threshold)
    meta = {"signal_model": model.name, "fit_params": list(fit_names),
            "foreground_degree": cfg.foreground.degree, "n_antennas": design.n_antennas,
            "n_kept": int(np.sum(design.kept)), "design": design.optimizer or design.layout,
            "paradigm": PerturbedStationBeam(element, design, zero_errors(
                n_fd, design.n_antennas, vf), paradigm).paradigm,
            "element": element.label, "threshold_sd": tcfg.sd_threshold,
            "eta_max_range": [float(eta.min()), float(eta.max())]}
    return ToleranceResult(rows=rows, summary=summary, thresholds=line, reference=reference,
                           meta=meta)


# --------------------------------------------------------------------------- output
def _write_csv(path: Path, rows: list[Mapping[str, Any]]) -> Path:
    import csv
    import io

    buf = io.StringIO()
    cols: list[str] = []
    for r in rows:
        cols += [k for k in r if k not in cols]
    writer = csv.DictWriter(buf, fieldnames=cols, lineterminator="\n")
    writer.writeheader()
    for r in rows:
        writer.writerow({k: (repr(v) if isinstance(v, float) else v) for k, v in r.items()})
    return atomic_write_text(path, buf.getvalue())


def jsonable(obj: Any) -> Any:
    """A copy with non-finite floats replaced by None (strict JSON)."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v) for v in obj]
    if isinstance(obj, float | np.floating):
        return float(obj) if np.isfinite(obj) else None
    return obj


def write_tolerance(result: ToleranceResult, outdir: str | os.PathLike[str]) -> dict[str, Path]:
    """Write the tables and the full record atomically.

    ``tolerance.csv`` has one row per draw, ``tolerance_summary.csv`` one per (kind, level),
    ``tolerance.json`` everything with provenance.

    Parameters
    ----------
    result : ToleranceResult
    outdir : path

    Returns
    -------
    dict of str -> pathlib.Path
    """
    from eorinfer.utils.provenance import provenance

    out = Path(outdir)
    paths = {"table": _write_csv(out / "tolerance.csv", result.rows),
             "summary": _write_csv(out / "tolerance_summary.csv", result.summary)}
    body = {"summary": result.summary, "thresholds": result.thresholds,
            "reference": result.reference, "meta": {**result.meta, **provenance()},
            "rows": result.rows}
    paths["json"] = atomic_write_text(out / "tolerance.json",
                                      json.dumps(jsonable(body), indent=1, default=float))
    return paths
