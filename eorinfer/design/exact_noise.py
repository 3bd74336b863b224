"""Exact statistics of the array output: E[S], Var[S], the exact noise factor and epsilon.

The Appendix of Gu et al. (2023) divides sigma[S] by E[S] ~ sum_i w_i^2 T_ant, i.e. it assumes
that the auto-correlations dominate the array output. Weights that reach a narrow beam by
cancellation (superdirective weights) break that assumption, so this module computes the
moments exactly from the voltage covariance and reports the Appendix's eta_max beside them.

Voltage covariance (one channel, units of K)
--------------------------------------------
R = R_sky + R_rcv with

    R_sky,ij = sum_pix Omega |g(n)|^2 T(n) exp(i 2 pi n . (x_i - x_j) / lambda)
               / sum_pix Omega |g(n)|^2,

so that R_sky,ii = T_ant, the antenna temperature of one element (identical elements; the sky
T(n) is the sky seen from the site at one LST, :func:`horizon_sky_lst`, or its 24 h mean,
:func:`horizon_mean_sky`), and R_rcv = T_rcv I
(uncorrelated receiver noise, ``noise.receiver_temperature_k``). For a grid R_sky,ij depends
only on the lag (p_i - p_j, q_i - q_j); the lag covariance C(k) is a separable sum
(Ex b) Ey^T over the pixels, so 61 channels of a 13 x 13 grid cost milliseconds.

The two paradigms (both estimate the same E[S_sky] when the kept antennas cover every
baseline vector, :mod:`eorinfer.design.correlation`)
-------------------------------------------------------------------------------------
- full DBF: S = |w . v|^2 = v^H (w w^T) v over the full array;
- correlation paradigm: S = v^H Q v with Q_ij = A(k_ij) / r(k_ij) on the kept pairs
  (:func:`eorinfer.design.correlation.correlation_matrices`).

For circular complex Gaussian voltages v ~ CN(0, R) and a Hermitian Q,

    E[S] = tr(Q R),   Var[S] per sample = tr(Q R Q R),

and the mean of dnu tau independent samples has variance tr(QRQR) / (dnu tau). The receiver
bias tr(Q R_rcv) = T_rcv sum_i w_i^2 is known and removed, so the sky estimate has mean
E[S_sky] = tr(Q R_sky) and the same variance. Then

    Delta_rel = sigma[S] / E[S_sky],     noise_factor = Delta_rel sqrt(dnu tau)
              = sqrt(tr(QRQR)) / tr(Q R_sky),
    epsilon   = E[S_sky] / (sum_i w_i^2 T_ant)          (sky efficiency).

For the DBF paradigm tr(QRQR) = (w^T R w)^2, so noise_factor_dbf = 1 + T_rcv sum w^2 /
E[S_sky] = 1 + T_rcv / (epsilon T_ant): without receiver noise a beamformed output is one
Gaussian voltage and is exactly as noisy as a single antenna; superdirective weights amplify
the receiver noise by 1/epsilon. For the correlation paradigm with R = T I (a sparse array,
no sky correlations) noise_factor equals the Appendix's eta_max, and for superdirective
weights noise_factor ~ eta_max / epsilon.

The fitted product is a 24 h average, whose exact variance is the LST mean of tr(QR_tQR_t):
larger than tr(QR_meanQR_mean) by about sqrt(1 + (rms_t S_t / mean S_t)^2) in the noise factor
of the DBF paradigm. ``sky_covariance_for(..., n_lst=n)`` gives the per-LST covariances
(:func:`horizon_sky_lst`; the fringe tables shared by all LSTs) and :func:`exact_noise_for`
then averages the variance over the day. The configuration's default is n =
``design.noise_lst_bins`` = 24; 0 is the 24 h mean-sky shortcut. Paper example (13 x 13,
pruned to 37, 61 channels), largest change of the noise factor against n = 96:

    n      correlation (pruned)   DBF (full array)   rise over the shortcut (corr / DBF)
    0      3.1e-2                 5.1e-2             -
    4      4.4e-2                 2.0e-2             -2.3..1.2 % / 4.8..7.5 %
    8      3.3e-3                 3.0e-4             1.9..3.1 % / 3.7..5.4 %
    12     3.2e-4                 1.0e-4             2.2..3.2 % / 3.7..5.4 %
    24     2.8e-5                 1.3e-5             2.2..3.2 % / 3.8..5.4 %
    48     2.7e-6                 1.3e-5             2.2..3.2 % / 3.8..5.4 %

The cost is about n times the shortcut's (the sky interpolation and the pixel sums per LST;
the exact moments per LST are cheap): on the paper example 0.2-0.3 s of CPU time for the
shortcut and 1.9-2.1 s for n = 24 on one core, once per design.

The sky covariance itself (horizon sky, lag and position covariances, ``sky_covariance_for``)
lives in :mod:`eorinfer.design.sky_covariance` and is re-exported here.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from eorinfer._typing import FloatArray
from eorinfer.design.baselines import autocorrelate, grid_frame
from eorinfer.design.correlation import correlation_matrices
from eorinfer.design.noise import eta_max_grid, eta_max_positions
from eorinfer.design.sky_covariance import (  # the covariance the moments are taken of
    horizon_mean_sky,
    horizon_sky_lst,
    lag_covariance,
    position_covariance,
    sky_covariance_for,
)
from eorinfer.errors import ConfigError, InputError

__all__ = ["DEFAULT_RECEIVER_K", "EFFICIENCY_RTOL", "PARADIGMS", "ExactNoise", "exact_noise_for",
           "exact_noise_grid", "exact_noise_matrix", "exact_noise_positions", "horizon_mean_sky",
           "horizon_sky_lst", "lag_covariance", "position_covariance", "receiver_temperature",
           "sensitivity_summary", "single_antenna", "sky_covariance_for"]

PARADIGMS = ("correlation", "dbf")
#: Relative tolerance of the sensitivity constraint (optimiser and warning alike).
EFFICIENCY_RTOL = 1e-3

#: Default receiver noise temperature in K: the LWA front-end electronics (active balun and
#: LNA), about 250 +/- 50 K over 20-80 MHz (Hicks et al. 2012, PASP 124, 1090). An
#: approximation for a realistic low-frequency LNA; 0 reproduces the paper's sky-dominated
#: assumption.
DEFAULT_RECEIVER_K = 250.0


def receiver_temperature(value: float | Sequence[Sequence[float]],
                         freq_mhz: ArrayLike, field: str = "noise.receiver_temperature_k",
                         ) -> FloatArray:
    """Receiver noise temperature per channel from a number or a table over frequency.

    Parameters
    ----------
    value : float or sequence of (freq_mhz, T_K) pairs
        A constant in K (>= 0), or a table interpolated linearly in frequency (held constant
        beyond its ends); table frequencies strictly increasing.
    freq_mhz : array_like, shape (n_freq,)
        Channel centres, MHz.
    field : str
        Name used in error messages.

    Returns
    -------
    ndarray, shape (n_freq,)
        T_rcv in K.
    """
    f = np.atleast_1d(np.asarray(freq_mhz, float))
    if isinstance(value, int | float | np.floating | np.integer) and not isinstance(value, bool):
        if not (np.isfinite(value) and value >= 0):
            raise ConfigError(field, value, "a temperature >= 0 K or a table of "
                              "[freq_mhz, T_K] rows")
        return np.full(f.shape, float(value))
    try:
        table = np.asarray(value, float)
    except (TypeError, ValueError):
        table = np.empty((0,))
    if table.ndim != 2 or table.shape[1] != 2 or table.shape[0] < 1 \
            or not np.all(np.isfinite(table)) or np.any(table[:, 1] < 0) \
            or np.any(np.diff(table[:, 0]) <= 0):
        raise ConfigError(field, value, "a temperature >= 0 K or a table of [freq_mhz, T_K] "
                          "rows with increasing frequencies and T >= 0")
    return np.interp(f, table[:, 0], table[:, 1])


@dataclass(frozen=True)
class ExactNoise:
    """Exact per-channel statistics of the array output (module docstring).

    Attributes
    ----------
    paradigm : str
        ``"correlation"`` (the kept antennas' correlations) or ``"dbf"`` (full array).
    e_sky : ndarray, shape (n_freq,)
        E[S_sky] = tr(Q R_sky), K (weights as given).
    variance : ndarray, shape (n_freq,)
        Per-sample Var[S] = tr(Q R Q R), K^2.
    t_ant_k : ndarray, shape (n_freq,)
        Antenna temperature of one element, K.
    t_rcv_k : ndarray, shape (n_freq,)
        Receiver noise temperature, K.
    sum_w2 : ndarray, shape (n_freq,)
        sum_i w_i^2 over the full array.
    eta_max : ndarray, shape (n_freq,)
        The Appendix's approximation (Eq. eta_max) for the same weights and kept set
        (for ``dbf``: eta_max of the full array).
    """

    paradigm: str
    e_sky: FloatArray
    variance: FloatArray
    t_ant_k: FloatArray
    t_rcv_k: FloatArray
    sum_w2: FloatArray
    eta_max: FloatArray

    @property
    def noise_factor(self) -> FloatArray:
        """Exact noise factor sqrt(Var[S]) / E[S_sky] (the analogue of eta_max)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.sqrt(self.variance) / self.e_sky

    @property
    def sky_efficiency(self) -> FloatArray:
        """epsilon = E[S_sky] / (sum_i w_i^2 T_ant)."""
        return self.e_sky / (self.sum_w2 * self.t_ant_k)

    def delta_rel(self, dnu_hz: float, tau_s: float) -> FloatArray:
        """Exact relative error sigma[S] / E[S_sky] after dnu tau samples."""
        from eorinfer.design.noise import delta_rel

        return np.asarray(delta_rel(np.abs(self.noise_factor), dnu_hz, tau_s), float)


def _weights(weights: ArrayLike, n_ant: int) -> FloatArray:
    w = np.atleast_2d(np.asarray(weights, float))
    if w.ndim != 2 or w.shape[1] != n_ant or not np.all(np.isfinite(w)):
        raise InputError(f"weights must be finite with shape (n_freq, {n_ant}), got "
                         f"{np.shape(weights)}")
    if np.any(np.sum(w * w, axis=1) == 0):
        raise InputError("weights are all zero in at least one channel")
    return w


def _receiver(t_rcv: ArrayLike, n_freq: int) -> FloatArray:
    t = np.broadcast_to(np.asarray(t_rcv, float), (n_freq,)).astype(float)
    if not np.all(np.isfinite(t)) or np.any(t < 0):
        raise InputError("receiver temperatures must be finite and >= 0 K")
    return t


def exact_noise_grid(p: ArrayLike, q: ArrayLike, weights: ArrayLike, lag_cov: FloatArray,
                     t_rcv_k: ArrayLike = 0.0, kept: ArrayLike | None = None,
                     paradigm: str = "correlation") -> ExactNoise:
    """Exact E[S_sky], Var[S], noise factor and epsilon of a grid layout.

    Parameters
    ----------
    p, q : array_like of int, shape (n_ant,)
        Grid indices of the full layout.
    weights : array_like, shape (n_freq, n_ant)
        Real weights of the full layout.
    lag_cov : ndarray of complex, shape (n_freq, 2 L_p - 1, 2 L_q - 1)
        Sky covariance per lag, :func:`lag_covariance` (K).
    t_rcv_k : float or array_like, shape (n_freq,)
        Receiver noise temperature, K.
    kept : array_like of bool, shape (n_ant,), optional
        Kept antennas of the correlation paradigm (default all).
    paradigm : {"correlation", "dbf"}

    Returns
    -------
    ExactNoise
    """
    if paradigm not in PARADIGMS:
        raise ConfigError("paradigm", paradigm, "one of " + ", ".join(map(repr, PARADIGMS)))
    frame = grid_frame(p, q)
    w = _weights(weights, frame.n_antennas)
    nf = w.shape[0]
    c = np.asarray(lag_cov)
    if c.shape != (nf,) + frame.lag_shape:
        raise InputError(f"lag covariance has shape {c.shape}, expected "
                         f"{(nf,) + frame.lag_shape}")
    t_rcv = _receiver(t_rcv_k, nf)
    k = np.ones(frame.n_antennas, bool) if kept is None else np.asarray(kept, bool)
    if k.shape != (frame.n_antennas,) or not k.any():
        raise InputError(f"kept must be a non-empty mask of shape ({frame.n_antennas},)")
    sum_w2 = np.sum(w * w, axis=1)
    lag_w = autocorrelate(frame.to_grid(w))
    e_sky = np.real(np.sum(lag_w * c, axis=(1, 2)))
    t_ant = np.real(c[:, frame.centre[0], frame.centre[1]])
    if paradigm == "dbf":
        variance = (e_sky + t_rcv * sum_w2) ** 2
        eta = eta_max_grid(frame, w, np.ones(frame.n_antennas, bool))
    else:
        q_mat = correlation_matrices(frame, lag_w, k)
        kp, kq = frame.lag_index()
        sel = np.ix_(k, k)
        r_kk = c[:, kp[sel], kq[sel]] + t_rcv[:, None, None] * np.eye(int(k.sum()))
        m = q_mat @ r_kk
        variance = np.real(np.einsum("fij,fji->f", m, m))
        eta = eta_max_grid(frame, w, k)
    return ExactNoise(paradigm, e_sky, variance, t_ant, t_rcv, sum_w2, eta)


def exact_noise_matrix(weights: ArrayLike, r_sky: FloatArray, t_rcv_k: ArrayLike = 0.0,
                       q_mat: FloatArray | None = None) -> ExactNoise:
    """Exact statistics from a full covariance matrix (any layout; brute force).

    Parameters
    ----------
    weights : array_like, shape (n_freq, n_ant)
    r_sky : ndarray, shape (n_freq, n_ant, n_ant)
        Sky covariance, K (e.g. :func:`position_covariance`).
    t_rcv_k : float or array_like, shape (n_freq,)
    q_mat : ndarray, shape (n_freq, n_ant, n_ant), optional
        Correlation-paradigm matrices Q (zero rows / columns for removed antennas); default
        the DBF matrix w w^T.

    Returns
    -------
    ExactNoise
        ``eta_max`` is the Appendix formula with Q and R replaced by the auto-correlation
        (diagonal) approximation: sqrt(tr(Q D Q D)) / tr(Q D), D = diag(R).
    """
    r = np.asarray(r_sky)
    nf, n_ant = r.shape[0], r.shape[1]
    w = _weights(weights, n_ant)
    t_rcv = _receiver(t_rcv_k, nf)
    qm = np.einsum("fi,fj->fij", w, w) if q_mat is None else np.asarray(q_mat, float)
    e_sky = np.real(np.einsum("fij,fji->f", qm, r))
    rr = r + t_rcv[:, None, None] * np.eye(n_ant)
    m = qm @ rr
    variance = np.real(np.einsum("fij,fji->f", m, m))
    t_ant = np.real(np.einsum("fii->f", r)) / n_ant
    qd = np.einsum("fii->fi", qm)
    eta = np.sqrt(np.sum(qm * qm, axis=(1, 2))) / np.sum(qd, axis=1)
    return ExactNoise("correlation" if q_mat is not None else "dbf", e_sky, variance, t_ant,
                      t_rcv, np.sum(w * w, axis=1), eta)


def exact_noise_positions(x_m: ArrayLike, y_m: ArrayLike, weights: ArrayLike,
                          r_sky: FloatArray, t_rcv_k: ArrayLike = 0.0,
                          paradigm: str = "correlation") -> ExactNoise:
    """Exact statistics of an arbitrary layout (every baseline kept; nothing is redundant).

    Parameters
    ----------
    x_m, y_m : array_like, shape (n_ant,)
    weights : array_like, shape (n_freq, n_ant)
    r_sky : ndarray, shape (n_freq, n_ant, n_ant)
        :func:`position_covariance`.
    t_rcv_k : float or array_like
    paradigm : {"correlation", "dbf"}

    Returns
    -------
    ExactNoise
        With ``eta_max`` from :func:`eorinfer.design.noise.eta_max_positions`.
    """
    if paradigm not in PARADIGMS:
        raise ConfigError("paradigm", paradigm, "one of " + ", ".join(map(repr, PARADIGMS)))
    w = _weights(weights, np.asarray(x_m).size)
    if paradigm == "dbf":
        out = exact_noise_matrix(w, r_sky, t_rcv_k)
    else:
        # every pair kept and each non-redundant baseline its own group: Q = w w^T (the
        # correlation paradigm then equals the DBF estimator term by term), redundant groups
        # averaged as in the grid case
        from eorinfer.design.baselines import position_groups

        groups = position_groups(x_m, y_m)
        gid = groups.group.ravel()
        r = np.bincount(gid, minlength=groups.n_groups).astype(float)
        q_mat = np.stack([(np.bincount(gid, weights=np.outer(wf, wf).ravel(),
                                       minlength=groups.n_groups) / r)[groups.group]
                          for wf in w])
        out = exact_noise_matrix(w, r_sky, t_rcv_k, q_mat)
    eta = np.atleast_1d(eta_max_positions(x_m, y_m, w))
    return ExactNoise(paradigm, out.e_sky, out.variance, out.t_ant_k, out.t_rcv_k,
                      out.sum_w2, eta)


def single_antenna(t_ant_k: ArrayLike, t_rcv_k: ArrayLike = 0.0) -> ExactNoise:
    """The statistics of one antenna (weight 1): epsilon = 1, noise factor 1 + T_rcv / T_ant.

    Parameters
    ----------
    t_ant_k : array_like, shape (n_freq,)
        Antenna temperature, K.
    t_rcv_k : float or array_like

    Returns
    -------
    ExactNoise
    """
    t = np.atleast_1d(np.asarray(t_ant_k, float))
    return exact_noise_matrix(np.ones((t.size, 1)), t[:, None, None].astype(complex), t_rcv_k)


def exact_noise_for(layout: Any, weights: FloatArray, kept: np.ndarray | None,
                    sky_cov: FloatArray, t_rcv_k: ArrayLike,
                    paradigm: str = "correlation") -> ExactNoise:
    """Dispatch to :func:`exact_noise_grid` or :func:`exact_noise_positions`.

    Parameters
    ----------
    layout : Layout or DesignProduct
        Needs ``p``, ``q`` (None for arbitrary layouts), ``x_m``, ``y_m``.
    weights : ndarray, shape (n_freq, n_ant)
    kept : ndarray of bool, shape (n_ant,) or None
    sky_cov : ndarray
        From :func:`sky_covariance_for` (lag form for grids, full matrices otherwise).
    t_rcv_k : float or array_like
    paradigm : {"correlation", "dbf"}

    Returns
    -------
    ExactNoise
        With a leading LST axis on ``sky_cov`` (``sky_covariance_for(..., n_lst)``): E[S_sky]
        and T_ant are the day means and the variance the day mean of tr(Q R_t Q R_t), the
        exact statistics of a 24 h average of equal time per bin.
    """
    grid = layout.p is not None and sky_cov.shape[-2:] == grid_frame(
        layout.p, layout.q).lag_shape and sky_cov.shape[-1] != len(layout.x_m)

    def one(cov: FloatArray) -> ExactNoise:
        if grid:
            return exact_noise_grid(layout.p, layout.q, weights, cov, t_rcv_k, kept, paradigm)
        return exact_noise_positions(layout.x_m, layout.y_m, weights, cov, t_rcv_k, paradigm)

    if sky_cov.ndim == 4:
        parts = [one(c) for c in sky_cov]
        return ExactNoise(paradigm, np.mean([x.e_sky for x in parts], axis=0),
                          np.mean([x.variance for x in parts], axis=0),
                          np.mean([x.t_ant_k for x in parts], axis=0), parts[0].t_rcv_k,
                          parts[0].sum_w2, parts[0].eta_max)
    return one(sky_cov)


def sensitivity_summary(product: Any, min_sky_efficiency: float,
                        max_weight_change: float) -> dict[str, Any]:
    """Worst channel of a design's sensitivity and the checks it must pass.

    Parameters
    ----------
    product : DesignProduct
        With ``sky_efficiency``, ``noise_factor`` and ``eta_max`` (and ``weight_change``).
    min_sky_efficiency : float
        ``design.min_sky_efficiency``: channels below it (by more than the optimiser's
        tolerance ``EFFICIENCY_RTOL``) are named in a warning.
    max_weight_change : float
        ``design.max_weight_change``: channel steps above it are named in a warning.

    Returns
    -------
    dict
        ``worst_channel_mhz`` (lowest epsilon), ``sky_efficiency_min``,
        ``noise_factor_max`` and its channel, ``eta_max_at_worst`` (the Appendix figure
        there), ``weight_change_max`` and its channel, ``low_efficiency_channels_mhz``,
        ``weight_jump_channels_mhz``, ``ok`` and ``warnings`` (plain sentences).
    """
    f = np.asarray(product.freq_mhz, float)
    out: dict[str, Any] = {"min_sky_efficiency": float(min_sky_efficiency),
                           "max_weight_change": float(max_weight_change), "warnings": []}
    eps = None if product.sky_efficiency is None else np.asarray(product.sky_efficiency, float)
    if eps is None or not np.any(np.isfinite(eps)):
        out["warnings"].append("the design carries no exact noise (sky efficiency and noise "
                               "factor not computed): only the Appendix's eta_max is known")
        out["ok"] = False
        return out
    nf = np.asarray(product.noise_factor, float)
    eta = np.asarray(product.eta_max, float)
    i = int(np.nanargmin(eps))
    j = int(np.nanargmax(nf))
    low = f[eps < min_sky_efficiency * (1 - EFFICIENCY_RTOL)]
    out.update({"worst_channel_mhz": float(f[i]), "sky_efficiency_min": float(eps[i]),
                "noise_factor_at_worst": float(nf[i]), "eta_max_at_worst": float(eta[i]),
                "noise_factor_max": float(nf[j]), "noise_factor_max_mhz": float(f[j]),
                "eta_max_max": float(np.nanmax(eta)),
                "low_efficiency_channels_mhz": low.tolist()})
    if low.size:
        out["warnings"].append(
            f"sky efficiency below design.min_sky_efficiency = {min_sky_efficiency:g} in "
            f"{low.size} channel(s): {_channels(low)} MHz (worst {eps[i]:.3g} at {f[i]:g} MHz: "
            f"exact noise factor {nf[i]:.3g} against the Appendix's eta_max {eta[i]:.3g}); "
            "the weights are superdirective there")
    dw = None if product.weight_change is None else np.asarray(product.weight_change, float)
    if dw is not None and dw.size > 1:
        k = int(np.argmax(dw))
        jumps = f[dw > max_weight_change]
        out.update({"weight_change_max": float(dw[k]), "weight_change_max_mhz": float(f[k]),
                    "weight_jump_channels_mhz": jumps.tolist()})
        if jumps.size:
            out["warnings"].append(
                f"weights change by more than design.max_weight_change = "
                f"{max_weight_change:g} between neighbouring channels at {_channels(jumps)} MHz "
                f"(largest {dw[k]:.3g} at {f[k]:g} MHz)")
    out["ok"] = not out["warnings"]
    return out


def _channels(freqs: FloatArray, limit: int = 12) -> str:
    text = ", ".join(f"{x:g}" for x in freqs[:limit])
    return text + (f", ... ({len(freqs)} in all)" if len(freqs) > limit else "")
