"""The noise factor eta_max of the correlation paradigm and the relative error Delta_rel.

Reading of the paper's Eq. (eta_max) implemented here
-----------------------------------------------------

    eta_max^2 = 1/N + sum_{k != 0} (1 / r(k)) (sum_{(i,j) in B(k)} w_i w_j)^2 / (sum_i w_i^2)^2

- k runs over the *directed* baseline vectors (dp, dq) != (0, 0) of the full layout;
- B(k) is the set of *ordered* antenna pairs of the full (unpruned) layout with difference k,
  so A(k) = sum_{B(k)} w_i w_j is the 2-D autocorrelation of the weight grid;
- r(k) is the number of ordered pairs with difference k among the *kept* antennas (the
  autocorrelation of the kept mask), N the number of kept antennas;
- sum_i w_i^2 = A(0) runs over the full layout: the station is the full DBF array, the kept
  antennas only measure its correlations.

Because r(0) = N, the 1/N term is the k = 0 term of the same sum, so
eta_max^2 = sum_k A(k)^2 / r(k) / A(0)^2 over all k. For circular complex Gaussian voltages
with uncorrelated antennas (rho = 0) this is exactly the per-sample relative variance of the
correlation-paradigm estimator (see :mod:`eorinfer.design.correlation`); the paper calls it
the worst case (rho = 1) of its real/imaginary-part derivation.

The relative error of the measured power after averaging dnu * tau independent samples is
Delta_rel = eta_max / sqrt(dnu tau) (Eq. worst_delta_rel).

For arbitrary positions, baselines are redundant only where position differences coincide
(:func:`eorinfer.design.baselines.position_groups`); the same formula holds with B(k) and r(k)
taken over those groups (r(k) = 1 for a non-redundant kept baseline).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from eorinfer._typing import FloatArray
from eorinfer.design.baselines import (
    GridFrame,
    autocorrelate,
    grid_frame,
    pair_counts,
    position_groups,
)
from eorinfer.errors import ConfigError, InputError

SECONDS_PER_DAY = 86_400.0


def _as_weights(weights: ArrayLike, n_ant: int) -> tuple[FloatArray, bool]:
    w = np.asarray(weights, dtype=float)
    one = w.ndim == 1
    w2 = w[None, :] if one else w
    if w2.ndim != 2 or w2.shape[1] != n_ant:
        raise InputError(f"weights must have shape (n_ant,) or (n_freq, n_ant) with "
                         f"n_ant = {n_ant}, got {w.shape}")
    if not np.all(np.isfinite(w2)):
        raise InputError("weights must be finite")
    if np.any(np.sum(w2**2, axis=1) == 0):
        raise InputError("weights are all zero in at least one channel")
    return w2, one


def _as_kept(kept: ArrayLike | None, n_ant: int) -> np.ndarray:
    if kept is None:
        return np.ones(n_ant, bool)
    k = np.asarray(kept)
    if k.shape != (n_ant,):
        raise InputError(f"kept must have shape ({n_ant},), got {k.shape}")
    k = k.astype(bool)
    if not k.any():
        raise InputError("kept selects no antenna")
    return k


def _eta_sq(lag_w: FloatArray, r: np.ndarray, full: np.ndarray) -> FloatArray:
    """eta^2 from lag arrays: lag_w (F, *lags), r and full (*lags); r > 0 wherever full."""
    a0 = lag_w[(slice(None),) + tuple(np.array(r.shape) // 2)]
    use = full & (r > 0)
    total = np.sum(lag_w[:, use] ** 2 / r[use], axis=1)
    return total / a0**2


def eta_max_grid(frame: GridFrame, weights: FloatArray, kept: np.ndarray, *,
                 counts: np.ndarray | None = None,
                 full: np.ndarray | None = None) -> FloatArray:
    """eta_max for validated inputs (no checks; for optimisers and search loops).

    Parameters
    ----------
    frame : GridFrame
        The layout.
    weights : ndarray, shape (n_freq, n_ant)
        Real weights.
    kept : ndarray of bool, shape (n_ant,)
        Kept antennas; must cover every baseline vector of the full layout.
    counts : ndarray of int, shape frame.lag_shape, optional
        Precomputed ``r(k)`` of ``kept``.
    full : ndarray of bool, shape frame.lag_shape, optional
        Precomputed mask of the vectors present in the full layout.

    Returns
    -------
    ndarray, shape (n_freq,)
    """
    lag_w = autocorrelate(frame.to_grid(weights))
    r = pair_counts(frame, kept) if counts is None else counts
    f = (pair_counts(frame) > 0) if full is None else full
    return np.sqrt(_eta_sq(lag_w, r, f))


def eta_max(p: ArrayLike, q: ArrayLike, weights: ArrayLike,
            kept: ArrayLike | None = None) -> FloatArray | float:
    """Noise factor eta_max of a grid layout for given weights and kept antennas.

    Parameters
    ----------
    p, q : array_like of int, shape (n_ant,)
        Grid indices of the full layout (any integer layout: square grid, line, ...).
    weights : array_like, shape (n_ant,) or (n_freq, n_ant)
        Real antenna weights of the full layout (one row per channel).
    kept : array_like of bool, shape (n_ant,), optional
        Antennas whose correlations are measured (default: all).

    Returns
    -------
    float or ndarray, shape (n_freq,)
        eta_max per channel (a float for 1-D ``weights``); dimensionless.

    Raises
    ------
    InputError
        On inconsistent shapes, all-zero weights, or a kept set that misses a baseline vector
        of the full layout (the estimator is then undefined).
    """
    frame = grid_frame(p, q)
    w, one = _as_weights(weights, frame.n_antennas)
    k = _as_kept(kept, frame.n_antennas)
    r = pair_counts(frame, k)
    full = pair_counts(frame) > 0
    missing = int(np.count_nonzero(full & (r == 0)))
    if missing:
        raise InputError(f"kept antennas miss {missing // 2} baseline vector(s) of the full "
                         "layout: eta_max is undefined (every vector needs a kept pair)")
    eta = eta_max_grid(frame, w, k, counts=r, full=full)
    return float(eta[0]) if one else eta


def eta_max_grad(p: ArrayLike, q: ArrayLike, weights: ArrayLike,
                 kept: ArrayLike | None = None) -> tuple[FloatArray, FloatArray]:
    """eta_max and its gradient with respect to the weights.

    With A(k) the weight autocorrelation, G(k) = A(k) / r(k), E = sum_k A(k)^2 / r(k) and
    A0 = sum_i w_i^2, ``d(eta^2)/dw_x = 4 (G * W)(x) / A0^2 - 4 E w_x / A0^3`` (``*`` a 2-D
    convolution), and ``d eta / dw = d(eta^2)/dw / (2 eta)``.

    Parameters
    ----------
    p, q : array_like of int, shape (n_ant,)
        Grid indices.
    weights : array_like, shape (n_freq, n_ant)
        Real weights.
    kept : array_like of bool, shape (n_ant,), optional
        Kept antennas (default all).

    Returns
    -------
    eta : ndarray, shape (n_freq,)
    grad : ndarray, shape (n_freq, n_ant)
        d eta / d w_i.
    """
    from scipy.signal import fftconvolve  # on use: scipy.signal costs ~0.8 s to import

    frame = grid_frame(p, q)
    w, _ = _as_weights(weights, frame.n_antennas)
    k = _as_kept(kept, frame.n_antennas)
    r = pair_counts(frame, k)
    full = pair_counts(frame) > 0
    if np.any(full & (r == 0)):
        raise InputError("kept antennas miss a baseline vector: eta_max is undefined")
    wg = frame.to_grid(w)
    lag_w = autocorrelate(wg)
    use = full & (r > 0)
    g = np.where(use, lag_w / np.where(use, r, 1), 0.0)
    a0 = np.sum(w**2, axis=1)
    e = np.sum(lag_w * g, axis=(1, 2))
    conv = fftconvolve(g, wg, axes=(-2, -1))
    cp, cq = frame.centre
    gw = conv[:, cp + frame.ip, cq + frame.iq]
    eta = np.sqrt(e / a0**2)
    d_eta_sq = 4 * gw / a0[:, None] ** 2 - 4 * (e / a0**3)[:, None] * w
    return eta, d_eta_sq / (2 * eta[:, None])


def eta_max_positions(x_m: ArrayLike, y_m: ArrayLike, weights: ArrayLike,
                      kept: ArrayLike | None = None, tol_m: float = 1e-6) -> FloatArray | float:
    """eta_max of an arbitrary layout (baselines redundant only where differences coincide).

    Parameters
    ----------
    x_m, y_m : array_like, shape (n_ant,)
        Positions east / north in m.
    weights : array_like, shape (n_ant,) or (n_freq, n_ant)
        Real weights.
    kept : array_like of bool, shape (n_ant,), optional
        Kept antennas (default all).
    tol_m : float
        Tolerance in m for two baselines to count as the same vector.

    Returns
    -------
    float or ndarray, shape (n_freq,)
    """
    groups = position_groups(x_m, y_m, tol_m)
    n = groups.group.shape[0]
    w, one = _as_weights(weights, n)
    k = _as_kept(kept, n)
    gid = groups.group.ravel()
    r = np.bincount(groups.group[np.ix_(k, k)].ravel(), minlength=groups.n_groups)
    if np.any(r == 0):
        raise InputError(f"kept antennas miss {int(np.sum(r == 0))} directed baseline "
                         "vector(s) of the full layout: eta_max is undefined")
    lag_w = np.stack([np.bincount(gid, weights=np.outer(wf, wf).ravel(),
                                  minlength=groups.n_groups) for wf in w])
    eta = np.sqrt(np.sum(lag_w**2 / r, axis=1) / lag_w[:, 0] ** 2)
    return float(eta[0]) if one else eta


def delta_rel(eta: ArrayLike, dnu_hz: float, tau_s: float) -> FloatArray | float:
    """Worst-case relative error of the measured power, Delta_rel = eta_max / sqrt(dnu tau).

    Parameters
    ----------
    eta : float or array_like, shape (n_freq,)
        Noise factor eta_max (dimensionless).
    dnu_hz : float
        Channel width in Hz (> 0).
    tau_s : float
        Integration time in s (> 0); e.g. ``10 * SECONDS_PER_DAY``.

    Returns
    -------
    float or ndarray, shape (n_freq,)
        2.69e-6 for eta = 2.5, dnu = 1 MHz, tau = 10 days (the paper's 2.7e-6).
    """
    for name, v in (("dnu_hz", dnu_hz), ("tau_s", tau_s)):
        if isinstance(v, bool) or not isinstance(v, int | float | np.floating | np.integer) \
                or not np.isfinite(v) or v <= 0:
            raise ConfigError(name, v, "a finite number > 0")
    e = np.asarray(eta, dtype=float)
    if np.any(~np.isfinite(e)) or np.any(e < 0):
        raise InputError("eta must be finite and >= 0")
    out = e / np.sqrt(float(dnu_hz) * float(tau_s))
    return float(out) if out.ndim == 0 else out
