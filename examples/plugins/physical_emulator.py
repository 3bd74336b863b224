"""A signal-model plug-in: a small emulator of eorinfer's physical model (a globalemu stand-in).

This module lives outside the package. Put its folder on ``PYTHONPATH`` and name the class in a
configuration::

    [signal]
    model = "physical_emulator:PhysicalEmulator"

It is a labelled stand-in for a neural-network emulator such as globalemu: it was trained
offline (``train_physical_emulator.py`` beside this file) on spectra of eorinfer's physical
model (the ARES-like two-zone model, ``signal.model = "physical"``, ``convention = "ares"``,
``parameterisation = "xi"``, default cosmology and tables; docs/physical_model.md). The spectra
on a 0.5 MHz grid from 50 to 110 MHz are reduced to 12 principal components, whose coefficients
are a least-squares fit of Chebyshev polynomials (total degree 12) of the four parameters'
log10, scaled to [-1, 1] over the training box. The weights are ``physical_emulator.npz``
(written by the training script, which also stores the held-out error it measured; see
:func:`training_summary`): on 2000 held-out spectra (-228 to +30 mK) it reproduces the
physical model to 0.056 mK rms, 1.58 mK in the worst channel, after 15 s of training (30 000
spectra and the fit, on a loaded 2-core machine). Between grid nodes the spectrum is
interpolated linearly (0.056 mK rms there too). One spectrum costs about 0.25 ms, against
about 4 ms for the physical model.

Free parameters (the only combinations the physical model's signal depends on):

======  ======================================  ==============  ================
name    meaning                                 unit            training range
======  ======================================  ==============  ================
T_min   minimum virial temperature of halos     K               [3e3, 1e5]
xi_LW   f_star N_lw (Ly-alpha / LW photons)     photons/baryon  [1e2, 1e4]
xi_X    f_star f_X (X-ray heating)              --              [1e-2, 3]
xi_UV   f_star f_esc N_ion (ionising photons)   photons/baryon  [10, 300]
======  ======================================  ==============  ================

The training draws are log-uniform in the box; the emulator is defined only inside it (the
parameters' bounds), and only from 50 to 110 MHz.
"""

from __future__ import annotations

import itertools
from functools import lru_cache
from pathlib import Path

import numpy as np

from eorinfer.errors import InputError
from eorinfer.signal import ParamSpec, SignalModel

WEIGHTS = Path(__file__).with_name("physical_emulator.npz")
"""The trained weights (written by ``train_physical_emulator.py``)."""

FREE = ("T_min", "xi_LW", "xi_X", "xi_UV")
"""The emulated physical-model parameters (``parameterisation = "xi"``), in the order of theta."""

BOX = {"T_min": (3.0e3, 1.0e5), "xi_LW": (1.0e2, 1.0e4), "xi_X": (1.0e-2, 3.0),
       "xi_UV": (10.0, 300.0)}
"""The training box: the emulator is defined only inside it (its parameters' bounds)."""

DEFAULTS = {"T_min": 1.0e4, "xi_LW": 969.0, "xi_X": 0.1, "xi_UV": 40.0}
"""The physical model's defaults (``parameterisation = "xi"``)."""

DEGREE = 12
"""Total degree of the Chebyshev polynomial regression."""

_LO = np.log10([BOX[n][0] for n in FREE])
_HI = np.log10([BOX[n][1] for n in FREE])


def unit_inputs(theta: np.ndarray) -> np.ndarray:
    """Parameters (n, 4) -> emulator inputs (n, 4): log10, mapped onto [-1, 1] over the box."""
    x = np.log10(np.maximum(np.asarray(theta, float), 1e-300))
    return 2.0 * (x - _LO) / (_HI - _LO) - 1.0


@lru_cache(maxsize=4)
def exponents(degree: int = DEGREE, ndim: int = len(FREE)) -> np.ndarray:
    """Exponents of the Chebyshev products of total degree <= ``degree``, (n_terms, ndim)."""
    return np.array([e for e in itertools.product(range(degree + 1), repeat=ndim)
                     if sum(e) <= degree], dtype=np.intp)


def features(z: np.ndarray, degree: int = DEGREE) -> np.ndarray:
    """Chebyshev products prod_j T_{e_j}(z_j) of inputs z (n, ndim), shape (n, n_terms)."""
    cheb = np.empty((degree + 1,) + z.shape)  # T_k(z) by the three-term recurrence
    cheb[0] = 1.0
    if degree > 0:
        cheb[1] = z
    for k in range(2, degree + 1):
        cheb[k] = 2.0 * z * cheb[k - 1] - cheb[k - 2]
    e = exponents(degree, z.shape[1])
    out = cheb[e[:, 0], :, 0].T.copy()
    for j in range(1, z.shape[1]):
        out *= cheb[e[:, j], :, j].T
    return out


@lru_cache(maxsize=1)
def load_weights() -> dict[str, np.ndarray]:
    """The trained emulator: ``freq_mhz``, ``mean``, ``components``, ``coef`` and the summary."""
    if not WEIGHTS.is_file():
        raise InputError(f"{WEIGHTS} is missing: run train_physical_emulator.py beside it")
    with np.load(WEIGHTS) as f:
        return {k: f[k] for k in f.files}


def training_summary() -> dict[str, float]:
    """What the training script measured and stored with the weights.

    Returns
    -------
    dict
        ``n_train``, ``n_test`` (spectra), ``test_rms_mk`` and ``test_max_mk`` (held-out error
        on the training grid, mK), ``train_s`` (wall seconds of the whole training: spectra
        and fit).
    """
    w = load_weights()
    return {k: float(w[k]) for k in ("n_train", "n_test", "test_rms_mk", "test_max_mk",
                                     "train_s")}


def emulate_on_grid(theta: np.ndarray) -> np.ndarray:
    """The emulated spectra on the training grid (``load_weights()["freq_mhz"]``), mK.

    Parameters
    ----------
    theta : ndarray, shape (n, 4)
        (T_min [K], xi_LW, xi_X, xi_UV), inside :data:`BOX`.

    Returns
    -------
    ndarray, shape (n, n_grid)
    """
    w = load_weights()
    return w["mean"] + (features(unit_inputs(np.atleast_2d(theta))) @ w["coef"]) @ w["components"]


class PhysicalEmulator(SignalModel):
    """The physical model's global signal, emulated (PCA + polynomials; a globalemu stand-in)."""

    name = "physical_emulator"
    params = tuple(ParamSpec(n, DEFAULTS[n], u, *BOX[n], doc=d) for n, u, d in (
        ("T_min", "K", "minimum virial temperature of star-forming halos"),
        ("xi_LW", "photons/baryon", "f_star N_lw"),
        ("xi_X", "", "f_star f_X"),
        ("xi_UV", "photons/baryon", "f_star f_esc N_ion")))

    def dtb(self, freq_mhz: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """delta T_b in mK, theta (4,) -> (n_freq,)."""
        return self.dtb_batch(freq_mhz, np.asarray(theta, float)[None, :])[0]

    def dtb_batch(self, freq_mhz: np.ndarray, theta: np.ndarray) -> np.ndarray:
        """delta T_b in mK for a batch, theta (n, 4) -> (n, n_freq); 50-110 MHz only."""
        grid = load_weights()["freq_mhz"]
        freq = np.asarray(freq_mhz, float)
        if freq.min() < grid[0] or freq.max() > grid[-1]:
            raise InputError(f"the physical emulator covers {grid[0]:g}-{grid[-1]:g} MHz; "
                             f"got {freq.min():g}-{freq.max():g} MHz")
        on_grid = emulate_on_grid(theta)
        # linear interpolation from the training grid to the requested channels
        i = np.clip(np.searchsorted(grid, freq) - 1, 0, grid.size - 2)
        t = (freq - grid[i]) / (grid[i + 1] - grid[i])
        return on_grid[:, i] * (1.0 - t) + on_grid[:, i + 1] * t
