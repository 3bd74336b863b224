"""The sky-spectrum model the likelihood compares with data: foreground + 21 cm signal.

T(nu; theta) = T_fg(nu; a) + 1e-3 dT_21(nu; phi)  [K], with theta = (phi, a): the 21 cm
parameters first (in the signal model's order, mK model), then the foreground coefficients
``a0 .. an``. The foreground is a :class:`~eorinfer.foreground.grid.ForegroundBasis` (its
families are listed there), whose basis is computed once, so an evaluation is a few array
operations. ``ForegroundBasis`` is re-exported here for the inference API.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import numpy as np

from eorinfer._typing import FloatArray, SpectralModel
from eorinfer.errors import ConfigError, InputError
from eorinfer.foreground.grid import FAMILIES, ForegroundBasis

__all__ = ["FAMILIES", "ForegroundBasis", "SkyModel"]

_F8 = np.dtype(np.float64)


class SkyModel:
    """Foreground + 21 cm signal, theta = (signal parameters, foreground coefficients).

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    foreground : ForegroundBasis
        The foreground on the same grid.
    signal : SpectralModel or None
        21 cm model returning dT_b in **mK**; None for a foreground-only model.

    Notes
    -----
    An evaluation is called 1e5-1e6 times by the samplers, whose priors already bound theta,
    so it skips the signal model's per-call checks: a signal model offering
    ``dtb_adder(freq_mhz)`` (the tanh model) adds 1e-3 dT_b to the foreground in place through
    it, any other through its batch kernel ``_dtb`` when present, else its public call.
    """

    def __init__(self, freq_mhz: FloatArray, foreground: ForegroundBasis,
                 signal: SpectralModel | None = None) -> None:
        self.freq_mhz = np.asarray(freq_mhz, float)
        if foreground.freq_mhz.shape != self.freq_mhz.shape or not np.allclose(
                foreground.freq_mhz, self.freq_mhz):
            raise ConfigError("foreground.freq_mhz", foreground.freq_mhz.shape,
                              "the frequency grid of the data")
        self.foreground = foreground
        self.signal = signal
        self.signal_names: tuple[str, ...] = tuple(signal.param_names) if signal else ()
        self.n_signal = len(self.signal_names)
        self.param_names: tuple[str, ...] = self.signal_names + foreground.param_names
        self._n_param = len(self.param_names)
        # Bypass the public wrapper's per-call checks when the model offers a batch kernel.
        self._sig = getattr(signal, "_dtb", None) if signal is not None else None
        make_adder = getattr(signal, "dtb_adder", None) if signal is not None else None
        self._adder: Callable[[FloatArray, FloatArray, float], None] | None = (
            make_adder(self.freq_mhz) if make_adder is not None else None)

    def _add_signal_k(self, out: FloatArray, phi: FloatArray) -> None:
        """out += 1e-3 dT_21(phi) in K; phi (n_signal,) with out (n_freq,), or batched."""
        if self._adder is not None:
            self._adder(out, phi, 1e-3)
        elif phi.ndim == 1:
            out += self.signal_k(phi[None, :])[0]
        else:
            out += self.signal_k(phi)

    def signal_k(self, phi: FloatArray) -> FloatArray:
        """The 21 cm term in K, phi shape (B, n_signal) -> (B, n_freq)."""
        if self.signal is None:
            return np.zeros((phi.shape[0], self.freq_mhz.size))
        if self._adder is not None:
            out = np.zeros((phi.shape[0], self.freq_mhz.size))
            self._adder(out, np.asarray(phi, dtype=float), 1e-3)
            return out
        if self._sig is not None:
            return 1e-3 * self._sig(self.freq_mhz, phi)
        return 1e-3 * np.atleast_2d(self.signal(self.freq_mhz, phi))

    def __call__(self, theta: FloatArray) -> FloatArray:
        """T(nu) in K, theta shape (B, n_param) -> (B, n_freq) (or (n_param,) -> (n_freq,)).

        Raises
        ------
        InputError
            If the last axis of ``theta`` does not have ``n_param`` entries.
        """
        th = theta if type(theta) is np.ndarray and theta.dtype is _F8 else np.asarray(
            theta, dtype=float)
        ns = self.n_signal
        if th.ndim > 2 or th.shape[-1:] != (self._n_param,):
            raise InputError(f"the sky model takes theta of shape ({self._n_param},) or "
                             f"(n_batch, {self._n_param}) [{', '.join(self.param_names)}]; "
                             f"got {th.shape}")
        if th.ndim == 1:
            t = self.foreground(th[ns:])
            if ns:
                self._add_signal_k(t, th[:ns])
            return t
        t = self.foreground(th[:, ns:])
        if ns:
            self._add_signal_k(t, th[:, :ns])
        return t

    def split(self, names: Sequence[str]) -> tuple[list[int], list[int]]:
        """Indices of the signal and foreground entries of ``names``."""
        sig = [i for i, n in enumerate(names) if n in self.signal_names]
        fg = [i for i, n in enumerate(names) if n in self.foreground.param_names]
        return sig, fg
