"""Train the physical-model emulator offline.

Run ``python examples/plugins/train_physical_emulator.py`` (about 15 s, 1.5 GB of memory). It
draws 30 000 parameter vectors log-uniformly in the training box of ``physical_emulator.BOX``,
evaluates eorinfer's physical model (``convention = "ares"``, ``parameterisation = "xi"``,
default cosmology and tables) on a 0.5 MHz grid from 50 to 110 MHz, keeps 12 principal
components of the spectra and fits their coefficients by least squares on Chebyshev products of
total degree 12 of the scaled log10 inputs. It writes ``physical_emulator.npz`` beside this file
(with the held-out error on 2000 fresh draws and the training time) and prints them. Seeded:
the same spectra and, up to the last bits of the least-squares solve, the same weights.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from physical_emulator import BOX, DEGREE, FREE, WEIGHTS, features, unit_inputs  # noqa: E402

from eorinfer.signal.physical import PhysicalModel  # noqa: E402

N_TRAIN, N_TEST, N_COMPONENTS, SEED = 30000, 2000, 12, 2026
FREQ_MHZ = np.arange(50.0, 110.0 + 0.25, 0.5)


def draw(n: int, rng: np.random.Generator) -> np.ndarray:
    """n parameter vectors (T_min, xi_LW, xi_X, xi_UV), log-uniform in the box, shape (n, 4)."""
    lo = np.log10([BOX[name][0] for name in FREE])
    hi = np.log10([BOX[name][1] for name in FREE])
    return 10.0 ** rng.uniform(lo, hi, (n, len(FREE)))


def physical_spectra(theta: np.ndarray, freq_mhz: np.ndarray = FREQ_MHZ) -> np.ndarray:
    """eorinfer's physical model (xi parameterisation), shape (n, n_freq), mK."""
    model = PhysicalModel(parameterisation="xi")
    assert model.param_names == FREE
    return model(freq_mhz, theta)


def train() -> dict[str, np.ndarray]:
    """Fit the emulator; returns its weights, held-out errors (mK) and training time (s)."""
    t0 = time.perf_counter()
    rng = np.random.default_rng(SEED)
    theta = draw(N_TRAIN, rng)
    spectra = physical_spectra(theta)
    mean = spectra.mean(axis=0)
    _, _, vt = np.linalg.svd(spectra - mean, full_matrices=False)
    components = vt[:N_COMPONENTS]
    target = (spectra - mean) @ components.T
    coef, *_ = np.linalg.lstsq(features(unit_inputs(theta)), target, rcond=None)
    train_s = time.perf_counter() - t0
    test = draw(N_TEST, rng)
    pred = mean + features(unit_inputs(test)) @ coef @ components
    err = pred - physical_spectra(test)
    return {"freq_mhz": FREQ_MHZ, "mean": mean, "components": components, "coef": coef,
            "n_train": np.int64(N_TRAIN), "n_test": np.int64(N_TEST),
            "degree": np.int64(DEGREE), "seed": np.int64(SEED),
            "test_rms_mk": np.sqrt(np.mean(err**2)), "test_max_mk": np.abs(err).max(),
            "signal_range_mk": np.array([spectra.min(), spectra.max()]),
            "train_s": np.float64(train_s)}


if __name__ == "__main__":
    w = train()
    np.savez(WEIGHTS, **w)
    print(f"wrote {WEIGHTS} ({WEIGHTS.stat().st_size / 1e3:.0f} kB) in {float(w['train_s']):.1f} "
          f"s: held-out error {float(w['test_rms_mk']):.3f} mK rms, "
          f"{float(w['test_max_mk']):.2f} mK worst channel of {N_TEST} spectra "
          f"(training spectra span {w['signal_range_mk'][0]:.0f} to "
          f"{w['signal_range_mk'][1]:.0f} mK)")
