"""A Gaussian ln L: foreground, 21 cm term, residual and chi^2 in one compiled call.

For a sky model T = T_fg(a) + 1e-3 dT_21(phi) and fixed noise sigma, the one-vector
ln L = c0 - 0.5 sum ((d - T) / sigma)^2 is what
:class:`eorinfer.inference.likelihood.GaussianLikelihood` evaluates millions of times. Here
one call of the signal kernel (``_tanh_c.loglike_fg``, ``_profiles_c.gaussian_loglike_fg`` /
``flattened_loglike_fg``, sharing ``eorinfer/include/eorinfer_loglike.h``) computes the
foreground from the basis's precomputed matrix (T_fg = B a for the linear families,
exp(B a) for ``logpoly``), adds the signal and returns ln L, without the numpy temporaries
and their call overhead. Signal models offer their kernel through ``loglike_kernel(freq)``;
a foreground offers its ``matrix`` (n_freq, n_coef) and ``is_linear``. The numpy path stays
the reference: the two agree to rounding, not to the bit (the foreground's and the chi^2's
summation order differ; tests/signal/test_fused_loglike.py bounds the difference by that
rounding).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray


class FusedGaussianLoglike:
    """``f(theta) -> ln L`` for one theta (n_param,), float64 (-inf where not finite).

    Parameters
    ----------
    fn : callable
        The compiled ``loglike_fg(*signal_args, basis_t, log_fg, data, inv_sigma, c0, theta)``.
    signal_args : tuple
        Its leading (signal) arguments.
    basis_t : ndarray, shape (n_coef, n_freq)
        The foreground's basis matrix, transposed: T_fg = basis_t^T a (or its exp).
    log_fg : bool
        True where T_fg = exp(basis_t^T a) (``logpoly``).
    n_signal : int
        Number of signal parameters (first in theta); n_param = n_signal + n_coef.
    t_obs_k, inv_sigma : ndarray, shape (n_freq,)
        Data [K] and 1 / sigma [K^-1].
    c0 : float
        The constant of ln L, -n/2 ln 2 pi - sum ln sigma.
    """

    __slots__ = ("call", "n_param")

    def __init__(self, fn: Callable[..., float], signal_args: tuple[Any, ...],
                 basis_t: FloatArray, log_fg: bool, n_signal: int, t_obs_k: FloatArray,
                 inv_sigma: FloatArray, c0: float) -> None:
        basis = np.ascontiguousarray(basis_t, dtype=float)
        self.n_param = n_signal + basis.shape[0]
        self.call = functools.partial(
            fn, *signal_args, basis, bool(log_fg), np.ascontiguousarray(t_obs_k, dtype=float),
            np.ascontiguousarray(inv_sigma, dtype=float), float(c0))

    def __call__(self, theta: FloatArray) -> float:
        """ln L for theta (n_param,) float64."""
        return self.call(theta)


def build(signal: Any, freq_mhz: FloatArray, foreground: Any, t_obs_k: FloatArray,
          inv_sigma: FloatArray, c0: float) -> FusedGaussianLoglike | None:
    """The fused ln L of ``signal`` plus ``foreground``, or None where not compiled.

    Parameters
    ----------
    signal : SignalModel or None
        Must offer ``loglike_kernel(freq_mhz) -> (fn, signal_args) | None``.
    freq_mhz : ndarray, shape (n_freq,)
    foreground : ForegroundBasis
        Must offer ``matrix`` (n_freq, n_coef) and ``is_linear`` (otherwise None).
    t_obs_k, inv_sigma : ndarray, shape (n_freq,)
        Data [K] and 1 / sigma [K^-1].
    c0 : float

    Returns
    -------
    FusedGaussianLoglike or None
    """
    matrix = getattr(foreground, "matrix", None)
    make = getattr(signal, "loglike_kernel", None) if signal is not None else None
    if make is None or matrix is None or not hasattr(foreground, "is_linear"):
        return None
    got = make(freq_mhz)
    if got is None:
        return None
    fn, signal_args = got
    return FusedGaussianLoglike(fn, signal_args, np.asarray(matrix, dtype=float).T,
                                not foreground.is_linear, len(signal.param_names), t_obs_k,
                                inv_sigma, c0)
