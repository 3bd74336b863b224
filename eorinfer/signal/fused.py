"""A Gaussian log-likelihood with the 21 cm term, the residual and chi^2 in one compiled call.

For a sky model T = T_fg(a) + 1e-3 dT_21(phi) and fixed noise sigma, the one-vector
ln L = c0 - 0.5 sum ((d - T) / sigma)^2 is what
:class:`eorinfer.inference.likelihood.GaussianLikelihood` evaluates millions of times. Here
the foreground is computed by the sky model's own basis (so T_fg is the numpy path's to the
bit, whatever the family), and one call of the signal kernel (``_tanh_c.loglike``,
``_profiles_c.gaussian_loglike`` / ``flattened_loglike``, sharing
``eorinfer/include/eorinfer_loglike.h``) adds the signal in place and returns ln L, without
the numpy temporaries and their call overhead. Signal models offer their kernel through
``loglike_kernel(freq)``. The numpy path stays the reference (tests/signal/
test_fused_loglike.py compares the two to rounding: the chi^2 sum's order).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray


class FusedGaussianLoglike:
    """``f(theta) -> ln L`` for one theta (n_param,), float64 (-inf where not finite).

    Parameters
    ----------
    fn : callable
        The compiled ``loglike(*signal_args, t_fg, data, inv_sigma, theta, c0)``.
    signal_args : tuple
        Its leading (signal) arguments.
    foreground : callable
        ``foreground(a) -> T_fg`` [K], a new C-contiguous float64 array (n_freq,).
    n_signal, n_param : int
        Number of signal parameters (first in theta) and length of theta.
    t_obs_k, inv_sigma : ndarray, shape (n_freq,)
        Data [K] and 1 / sigma [K^-1].
    c0 : float
        The constant of ln L, -n/2 ln 2 pi - sum ln sigma.
    """

    __slots__ = ("fn", "head", "foreground", "n_signal", "n_param", "data", "inv", "c0")

    def __init__(self, fn: Callable[..., float], signal_args: tuple[Any, ...],
                 foreground: Callable[[FloatArray], FloatArray], n_signal: int, n_param: int,
                 t_obs_k: FloatArray, inv_sigma: FloatArray, c0: float) -> None:
        self.fn, self.head, self.foreground = fn, signal_args, foreground
        self.n_signal, self.n_param = n_signal, n_param
        self.data = np.ascontiguousarray(t_obs_k, dtype=float)
        self.inv = np.ascontiguousarray(inv_sigma, dtype=float)
        self.c0 = float(c0)

    def __call__(self, theta: FloatArray) -> float:
        """ln L for theta (n_param,) float64."""
        t = self.foreground(theta[self.n_signal:])
        return self.fn(*self.head, t, self.data, self.inv, theta, self.c0)


def build(signal: Any, freq_mhz: FloatArray, foreground: Any, t_obs_k: FloatArray,
          inv_sigma: FloatArray, c0: float) -> FusedGaussianLoglike | None:
    """The fused ln L of ``signal`` plus ``foreground``, or None where not compiled.

    Parameters
    ----------
    signal : SignalModel or None
        Must offer ``loglike_kernel(freq_mhz) -> (fn, signal_args) | None``.
    freq_mhz : ndarray, shape (n_freq,)
    foreground : ForegroundBasis
        Called with the coefficients; ``param_names`` gives their number.
    t_obs_k, inv_sigma : ndarray, shape (n_freq,)
        Data [K] and 1 / sigma [K^-1].
    c0 : float

    Returns
    -------
    FusedGaussianLoglike or None
    """
    make = getattr(signal, "loglike_kernel", None) if signal is not None else None
    got = make(freq_mhz) if make is not None else None
    if got is None:
        return None
    fn, signal_args = got
    n_signal = len(signal.param_names)
    return FusedGaussianLoglike(fn, signal_args, foreground, n_signal,
                                n_signal + len(foreground.param_names), t_obs_k, inv_sigma,
                                c0)
