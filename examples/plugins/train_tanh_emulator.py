"""Train the tanh emulator offline: ``python examples/plugins/train_tanh_emulator.py``.

Draws 8000 parameter vectors uniformly in the training box (log-uniformly in J0 and T0),
evaluates eorinfer's tanh model on a 1 MHz grid from 50 to 110 MHz, keeps 12 principal
components of the spectra and fits their coefficients by least squares on Chebyshev products of
total degree 8 of the inputs; it writes ``tanh_emulator.npz`` beside this file and prints the
held-out error (2000 fresh draws). Seeded: the same weights every time.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from tanh_emulator import BOX, FREE, LOG_SCALED, WEIGHTS, features, unit_inputs  # noqa: E402

from eorinfer.signal import get_signal_model  # noqa: E402

N_TRAIN, N_TEST, N_COMPONENTS, SEED = 8000, 2000, 12, 2026
FREQ_MHZ = np.arange(50.0, 110.0 + 0.5, 1.0)


def draw(n: int, rng: np.random.Generator) -> np.ndarray:
    """n parameter vectors (J0, zJ, T0, zT) in the training box."""
    out = np.empty((n, len(FREE)))
    for j, name in enumerate(FREE):
        lo, hi = BOX[name]
        if name in LOG_SCALED:
            out[:, j] = 10.0 ** rng.uniform(np.log10(lo), np.log10(hi), n)
        else:
            out[:, j] = rng.uniform(lo, hi, n)
    return out


def tanh_spectra(theta: np.ndarray) -> np.ndarray:
    """eorinfer's tanh model (other parameters at their defaults), shape (n, n_freq) mK."""
    model = get_signal_model("tanh")
    full = np.tile([model.defaults[n] for n in model.param_names], (len(theta), 1))
    for j, name in enumerate(FREE):
        full[:, model.param_names.index(name)] = theta[:, j]
    return model(FREQ_MHZ, full)


def train() -> dict[str, np.ndarray]:
    """Fit the emulator; returns its weights and held-out errors (mK)."""
    rng = np.random.default_rng(SEED)
    theta = draw(N_TRAIN, rng)
    spectra = tanh_spectra(theta)
    mean = spectra.mean(axis=0)
    _, _, vt = np.linalg.svd(spectra - mean, full_matrices=False)
    components = vt[:N_COMPONENTS]
    target = (spectra - mean) @ components.T
    coef, *_ = np.linalg.lstsq(features(unit_inputs(theta)), target, rcond=None)
    test = draw(N_TEST, rng)
    pred = mean + features(unit_inputs(test)) @ coef @ components
    err = pred - tanh_spectra(test)
    return {"freq_mhz": FREQ_MHZ, "mean": mean, "components": components, "coef": coef,
            "test_rms_mk": np.sqrt(np.mean(err**2)),
            "test_max_mk": np.abs(err).max()}


if __name__ == "__main__":
    w = train()
    np.savez(WEIGHTS, **{k: w[k] for k in ("freq_mhz", "mean", "components", "coef")})
    print(f"wrote {WEIGHTS}: held-out error {float(w['test_rms_mk']):.3f} mK rms, "
          f"{float(w['test_max_mk']):.2f} mK worst channel of {N_TEST} spectra")
