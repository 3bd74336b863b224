"""The two paradigms of measuring the station power: DBF and correlation (Section 2.3).

DBF paradigm
    S = < |sum_i w_i v_i|^2 > = w^T R w over the *full* array, with R_ij = < v_i v_j^* >.
Correlation paradigm
    S = sum_k C(k) A(k), A(k) = sum_{(i,j) in B(k)} w_i w_j over the full array, C(k) the mean of
    the *kept* pairs' correlations with baseline vector k. Equivalently S = sum_ij Q_ij R_ij with
    Q_ij = A(k_ij) / r(k_ij) on kept pairs (0 elsewhere).

For a sky of incoherent sources seen through identical elements, R_ij depends only on x_i - x_j,
so the two are equal whenever the kept antennas measure every baseline vector: pruning loses
nothing but noise. With a finite number T of samples the per-sample variance of a Hermitian
quadratic form v^H Q v of circular complex Gaussian voltages is tr(Q R Q R) (exact), which for
uncorrelated antennas (R = sigma^2 I) gives the relative scatter eta_max / sqrt(T)
(:mod:`eorinfer.design.noise`).

Voltage model (narrow band, one channel): v_i(t) = sum_s a_s(t) exp(i 2 pi x_i . n_s / lambda)
+ noise, with a_s(t) complex Gaussian of variance P_s (the source power times the element power
pattern |g(n_s)|^2 in that direction).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from eorinfer._typing import FloatArray
from eorinfer.design.baselines import GridFrame, autocorrelate, grid_frame, pair_counts
from eorinfer.errors import ConfigError, InputError
from eorinfer.geometry import hemisphere, wavelength_m


@dataclass(frozen=True)
class SkySources:
    """Incoherent sources above the horizon.

    Attributes
    ----------
    n : ndarray, shape (n_src, 3)
        Unit directions (east, north, up).
    power : ndarray, shape (n_src,)
        Power of each source as seen by one element, P_s = <|a_s|^2> |g(n_s)|^2 (arbitrary
        units, e.g. K).
    """

    n: FloatArray
    power: FloatArray


def element_power_cos2(n: FloatArray) -> FloatArray:
    """A simple analytic element power pattern, cos^2(zenith angle), shape (n_src,)."""
    return np.clip(n[:, 2], 0.0, None) ** 2


def point_sources(n_src: int, rng: np.random.Generator,
                  element_power: object = element_power_cos2) -> SkySources:
    """Random point sources, isotropic on the upper hemisphere, exponential powers.

    Parameters
    ----------
    n_src : int
        Number of sources (>= 1).
    rng : numpy.random.Generator
        Random generator.
    element_power : callable
        ``f(n (n_src, 3)) -> (n_src,)``, the element power pattern.

    Returns
    -------
    SkySources
    """
    if isinstance(n_src, bool) or not isinstance(n_src, int | np.integer) or n_src < 1:
        raise ConfigError("n_src", n_src, "an integer >= 1")
    nz = rng.uniform(0.0, 1.0, n_src)
    phi = rng.uniform(0.0, 2 * np.pi, n_src)
    st = np.sqrt(1 - nz**2)
    n = np.stack([st * np.cos(phi), st * np.sin(phi), nz], axis=1)
    return SkySources(n=n, power=rng.exponential(1.0, n_src) * element_power(n))


def diffuse_sky(nside: int, rng: np.random.Generator, contrast: float = 0.5,
                element_power: object = element_power_cos2) -> SkySources:
    """A diffuse random sky on the HEALPix hemisphere: every pixel an incoherent source.

    Parameters
    ----------
    nside : int
        HEALPix resolution.
    rng : numpy.random.Generator
        Random generator.
    contrast : float
        rms of the log-normal brightness fluctuations (>= 0).
    element_power : callable
        Element power pattern ``f(n) -> (n_pix,)``.

    Returns
    -------
    SkySources
    """
    if not (np.isfinite(contrast) and contrast >= 0):
        raise ConfigError("contrast", contrast, "a number >= 0")
    hemi = hemisphere(nside)
    bright = np.exp(contrast * rng.standard_normal(hemi.n.shape[0]))
    return SkySources(n=hemi.n, power=bright * element_power(hemi.n) * hemi.domega_sr)


def _phases(x_m: ArrayLike, y_m: ArrayLike, freq_mhz: float, sky: SkySources) -> np.ndarray:
    x, y = np.asarray(x_m, float), np.asarray(y_m, float)
    if x.ndim != 1 or x.shape != y.shape:
        raise InputError(f"positions must be 1-D of equal length, got {x.shape}, {y.shape}")
    if not (np.isfinite(freq_mhz) and freq_mhz > 0):
        raise ConfigError("freq_mhz", freq_mhz, "a frequency > 0 MHz")
    k = 2 * np.pi / float(wavelength_m(freq_mhz))
    return np.exp(1j * k * (np.outer(x, sky.n[:, 0]) + np.outer(y, sky.n[:, 1])))


def model_correlation(x_m: ArrayLike, y_m: ArrayLike, freq_mhz: float,
                      sky: SkySources, noise_power: float = 0.0) -> np.ndarray:
    """Noiseless expected correlation matrix R_ij = <v_i v_j^*> of the antennas.

    Parameters
    ----------
    x_m, y_m : array_like, shape (n_ant,)
        Positions east / north in m.
    freq_mhz : float
        Channel frequency in MHz.
    sky : SkySources
        The sources.
    noise_power : float
        Uncorrelated receiver-noise power added to the diagonal (same units as the sky).

    Returns
    -------
    ndarray of complex, shape (n_ant, n_ant)
        Hermitian; equal for all pairs with the same baseline vector.
    """
    e = _phases(x_m, y_m, freq_mhz, sky)
    r = (e * sky.power[None, :]) @ e.conj().T
    return r + noise_power * np.eye(e.shape[0])


def simulate_voltages(x_m: ArrayLike, y_m: ArrayLike, freq_mhz: float, sky: SkySources,
                      n_samples: int, rng: np.random.Generator,
                      noise_power: float = 0.0) -> np.ndarray:
    """Complex voltages of every antenna, T independent samples (seeded).

    Parameters
    ----------
    x_m, y_m : array_like, shape (n_ant,)
        Positions in m.
    freq_mhz : float
        Channel frequency in MHz.
    sky : SkySources
        Incoherent sources; a_s(t) ~ CN(0, P_s).
    n_samples : int
        Number of time samples T (the dnu * tau of a real integration).
    rng : numpy.random.Generator
        Random generator.
    noise_power : float
        Power of independent receiver noise per antenna.

    Returns
    -------
    ndarray of complex, shape (n_samples, n_ant)
    """
    if isinstance(n_samples, bool) or not isinstance(n_samples, int | np.integer) \
            or n_samples < 1:
        raise ConfigError("n_samples", n_samples, "an integer >= 1")
    e = _phases(x_m, y_m, freq_mhz, sky)
    n_src = sky.power.size
    amp = np.sqrt(sky.power / 2.0)
    a = amp * (rng.standard_normal((n_samples, n_src)) + 1j * rng.standard_normal(
        (n_samples, n_src)))
    v = a @ e.T
    if noise_power > 0:
        v = v + np.sqrt(noise_power / 2.0) * (rng.standard_normal(v.shape)
                                              + 1j * rng.standard_normal(v.shape))
    return v


def sample_correlation(v: np.ndarray) -> np.ndarray:
    """Sample correlation matrix R_ij = mean_t v_i(t) v_j(t)^*, shape (n_ant, n_ant)."""
    v = np.asarray(v)
    return (v.T @ v.conj()) / v.shape[0]


def dbf_power(weights: ArrayLike, r: np.ndarray) -> float:
    """DBF paradigm on the full array, S = w^T R w (equal to mean_t |w . v(t)|^2).

    Parameters
    ----------
    weights : array_like, shape (n_ant,)
        Real weights.
    r : ndarray of complex, shape (n_ant, n_ant)
        Correlation matrix (model or sample).

    Returns
    -------
    float
    """
    w = np.asarray(weights, float)
    return float(np.real(w @ r @ w))


def dbf_power_voltages(weights: ArrayLike, v: np.ndarray) -> float:
    """DBF paradigm from voltages: mean over samples of |sum_i w_i v_i|^2."""
    beam = np.asarray(v) @ np.asarray(weights, float)
    return float(np.mean(np.abs(beam) ** 2))


def correlation_weights(p: ArrayLike, q: ArrayLike, weights: ArrayLike,
                        kept: ArrayLike) -> np.ndarray:
    """The matrix Q of the correlation paradigm, S = sum_ij Q_ij R_ij.

    Parameters
    ----------
    p, q : array_like of int, shape (n_ant,)
        Grid indices of the full layout.
    weights : array_like, shape (n_ant,)
        Real weights of the full layout.
    kept : array_like of bool, shape (n_ant,)
        Kept antennas (must cover every baseline vector).

    Returns
    -------
    ndarray, shape (n_ant, n_ant)
        Q_ij = A(k_ij) / r(k_ij) for kept i, j, else 0 (real symmetric).
    """
    frame = grid_frame(p, q)
    w = np.asarray(weights, float)
    k = np.asarray(kept, bool)
    if w.shape != (frame.n_antennas,) or k.shape != w.shape:
        raise InputError(f"weights and kept must have shape ({frame.n_antennas},)")
    q_kk = correlation_matrices(frame, autocorrelate(frame.to_grid(w))[None], k)[0]
    q_mat = np.zeros((frame.n_antennas, frame.n_antennas))
    q_mat[np.ix_(k, k)] = q_kk
    return q_mat


def correlation_matrices(frame: GridFrame, lag_w: np.ndarray, kept: np.ndarray) -> np.ndarray:
    """Q of the correlation paradigm restricted to the kept antennas, for many channels.

    Parameters
    ----------
    frame : GridFrame
        The full layout.
    lag_w : ndarray, shape (n_freq, 2 L_p - 1, 2 L_q - 1)
        Weight autocorrelations A(k) (:func:`~eorinfer.design.baselines.autocorrelate`).
    kept : ndarray of bool, shape (n_ant,)
        Kept antennas (must cover every baseline vector).

    Returns
    -------
    ndarray, shape (n_freq, n_kept, n_kept)
        Q_ij = A(k_ij) / r(k_ij) over the kept antennas, in their order in the layout.
    """
    k = np.asarray(kept, bool)
    r = pair_counts(frame, k)
    if np.any((pair_counts(frame) > 0) & (r == 0)):
        raise InputError("kept antennas miss a baseline vector: the correlation paradigm "
                         "cannot be formed")
    kp, kq = frame.lag_index()
    sel = np.ix_(k, k)
    kp, kq = kp[sel], kq[sel]
    return lag_w[:, kp, kq] / r[kp, kq]


def correlation_power(p: ArrayLike, q: ArrayLike, weights: ArrayLike, kept: ArrayLike,
                      r: np.ndarray) -> float:
    """Correlation paradigm S = sum_k C(k) A(k) from the kept antennas' correlations.

    C(k) is the mean of R_ij over the kept ordered pairs with vector k; only those entries of
    ``r`` are read.

    Parameters
    ----------
    p, q : array_like of int, shape (n_ant,)
        Grid indices of the full layout.
    weights : array_like, shape (n_ant,)
        Real weights of the full layout.
    kept : array_like of bool, shape (n_ant,)
        Kept antennas.
    r : ndarray of complex, shape (n_ant, n_ant)
        Correlations (model or sample); rows / columns of removed antennas are ignored.

    Returns
    -------
    float
    """
    frame = grid_frame(p, q)
    w = np.asarray(weights, float)
    k = np.asarray(kept, bool)
    r = np.asarray(r)
    if r.shape != (frame.n_antennas, frame.n_antennas):
        raise InputError(f"correlation matrix must have shape ({frame.n_antennas},) * 2, "
                         f"got {r.shape}")
    lag_w = autocorrelate(frame.to_grid(w))
    counts = pair_counts(frame, k)
    full = pair_counts(frame) > 0
    if np.any(full & (counts == 0)):
        raise InputError("kept antennas miss a baseline vector: the correlation paradigm "
                         "cannot be formed")
    kp, kq = frame.lag_index()
    sel = k[:, None] & k[None, :]
    flat = (kp * frame.lag_shape[1] + kq)[sel]
    size = frame.lag_shape[0] * frame.lag_shape[1]
    c_re = np.bincount(flat, weights=np.real(r[sel]), minlength=size)
    c_im = np.bincount(flat, weights=np.imag(r[sel]), minlength=size)
    n = np.maximum(counts.ravel(), 1)
    c = (c_re + 1j * c_im) / n
    return float(np.real(np.sum(c * lag_w.ravel())))


def quadratic_form_variance(q_mat: np.ndarray, r: np.ndarray) -> float:
    """Per-sample variance tr(Q R Q R) of v^H Q v for v ~ CN(0, R) (Q Hermitian).

    Parameters
    ----------
    q_mat : ndarray, shape (n_ant, n_ant)
        Hermitian weight matrix (e.g. :func:`correlation_weights`, or ``outer(w, w)`` for DBF).
    r : ndarray, shape (n_ant, n_ant)
        Expected correlation matrix.

    Returns
    -------
    float
        Divide by the number of samples T for the variance of the T-sample mean.
    """
    m = q_mat @ r
    return float(np.real(np.trace(m @ m)))
