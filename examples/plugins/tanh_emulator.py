"""A signal-model plug-in: a small emulator of the tanh model (a stand-in for globalemu).

This module lives outside the package. Put its folder on ``PYTHONPATH`` and name the class in a
configuration::

    [signal]
    model = "tanh_emulator:TanhEmulator"

The emulator is a labelled stand-in for a neural-network emulator such as globalemu: it was
trained offline (``train_tanh_emulator.py`` beside this file) on spectra of eorinfer's own tanh
model, as a principal-component basis of the spectra on a 1 MHz grid from 50 to 110 MHz whose
coefficients are a least-squares fit of Chebyshev polynomials (total degree 8) of the four free
parameters, and it reads its weights from ``tanh_emulator.npz``. On held-out spectra of the
training box it reproduces the tanh model to about 0.15 mK rms (see the training script).

Free parameters (the other tanh parameters are held at eorinfer's tanh defaults: dzJ = 3,
dzT = 4, x0 = 1, zx = 10, dzx = 2):

=====  ==========================  ========  ===============
name   meaning                     unit      training range
=====  ==========================  ========  ===============
J0     Ly-alpha background          J21       [2, 50]
zJ     Ly-alpha step redshift       --        [14, 26]
T0     heating amplitude            K         [200, 5000]
zT     heating step redshift        --        [5, 13]
=====  ==========================  ========  ===============
"""

from __future__ import annotations

import itertools
from functools import lru_cache
from pathlib import Path

import numpy as np

from eorinfer.errors import InputError
from eorinfer.signal import ParamSpec, SignalModel

WEIGHTS = Path(__file__).with_name("tanh_emulator.npz")
"""The trained weights (written by ``train_tanh_emulator.py``)."""

FREE = ("J0", "zJ", "T0", "zT")
"""The emulated tanh parameters, in the order of theta."""

LOG_SCALED = ("J0", "T0")
"""Parameters whose log10 is the emulator's input (they span decades)."""

BOX = {"J0": (2.0, 50.0), "zJ": (14.0, 26.0), "T0": (200.0, 5000.0), "zT": (5.0, 13.0)}
"""The training box: the emulator is defined only inside it (its parameters' bounds)."""

DEGREE = 8
"""Total degree of the Chebyshev polynomial regression."""


_IS_LOG = np.array([name in LOG_SCALED for name in FREE])
_LO = np.array([np.log10(BOX[n][0]) if n in LOG_SCALED else BOX[n][0] for n in FREE])
_HI = np.array([np.log10(BOX[n][1]) if n in LOG_SCALED else BOX[n][1] for n in FREE])


def unit_inputs(theta: np.ndarray) -> np.ndarray:
    """Parameters (n, 4) -> emulator inputs in [-1, 1] (log10 for J0 and T0)."""
    x = np.where(_IS_LOG, np.log10(np.maximum(theta, 1e-300)), theta)
    return 2.0 * (x - _LO) / (_HI - _LO) - 1.0


@lru_cache(maxsize=1)
def exponents(degree: int = DEGREE) -> np.ndarray:
    """Exponents of the Chebyshev products of total degree <= ``degree``, (n_terms, 4)."""
    return np.array([e for e in itertools.product(range(degree + 1), repeat=len(FREE))
                     if sum(e) <= degree], dtype=np.intp)


def features(z: np.ndarray, degree: int = DEGREE) -> np.ndarray:
    """Chebyshev products T_a(z1) T_b(z2) T_c(z3) T_d(z4), shape (n, n_terms)."""
    cheb = np.empty((degree + 1,) + z.shape)  # T_k(z) by the recurrence
    cheb[0] = 1.0
    if degree > 0:
        cheb[1] = z
    for k in range(2, degree + 1):
        cheb[k] = 2.0 * z * cheb[k - 1] - cheb[k - 2]
    e = exponents(degree)
    out = cheb[e[:, 0], :, 0].T.copy()
    for j in range(1, z.shape[1]):
        out *= cheb[e[:, j], :, j].T
    return out


@lru_cache(maxsize=1)
def load_weights() -> dict[str, np.ndarray]:
    """The trained emulator: ``freq_mhz``, ``mean``, ``components``, ``coef``."""
    if not WEIGHTS.is_file():
        raise InputError(f"{WEIGHTS} is missing: run train_tanh_emulator.py beside it")
    with np.load(WEIGHTS) as f:
        return {k: f[k] for k in f.files}


class TanhEmulator(SignalModel):
    """The tanh global signal, emulated (PCA + polynomial regression; a globalemu stand-in)."""

    name = "tanh_emulator"
    params = (ParamSpec("J0", 10.0, "J21", *BOX["J0"], doc="Ly-alpha background amplitude"),
              ParamSpec("zJ", 20.0, "", *BOX["zJ"], doc="Ly-alpha step redshift"),
              ParamSpec("T0", 1000.0, "K", *BOX["T0"], doc="heating amplitude"),
              ParamSpec("zT", 8.0, "", *BOX["zT"], doc="heating step redshift"))

    def dtb(self, freq_mhz: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """delta T_b in mK, theta (4,) -> (n_freq,)."""
        return self.dtb_batch(freq_mhz, np.asarray(theta, float)[None, :])[0]

    def dtb_batch(self, freq_mhz: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """delta T_b in mK for a batch, theta (n, 4) -> (n, n_freq); 50-110 MHz only."""
        w = load_weights()
        freq = np.asarray(freq_mhz, float)
        grid = w["freq_mhz"]
        if freq.min() < grid[0] or freq.max() > grid[-1]:
            raise InputError(f"the tanh emulator covers {grid[0]:g}-{grid[-1]:g} MHz; got "
                             f"{freq.min():g}-{freq.max():g} MHz")
        coeffs = features(unit_inputs(np.atleast_2d(theta))) @ w["coef"]
        on_grid = w["mean"] + coeffs @ w["components"]
        # linear interpolation from the training grid to the requested channels
        i = np.clip(np.searchsorted(grid, freq) - 1, 0, grid.size - 2)
        t = (freq - grid[i]) / (grid[i + 1] - grid[i])
        return on_grid[:, i] * (1.0 - t) + on_grid[:, i + 1] * t
