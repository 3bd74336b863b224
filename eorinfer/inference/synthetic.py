"""The bundled synthetic measured spectrum (``eorinfer/data/synthetic_edges_like.csv``).

A stand-in for a published global-signal release, in the same layout: a CSV with a header,
a weight column (0 = flagged), flagged channels whose T is 0 or NaN, no sigma column. The
sky is the non-linear EDGES physical foreground (:func:`~eorinfer.foreground.edges.
physical_closed_form`, b = 1750 K, -0.05, 0.02, 0.01, 1 K at 75 MHz) plus a flattened-Gaussian
trough (A = 500 mK, nu0 = 78 MHz, w = 19 MHz, tau = 7) plus white noise of sigma0 = 25 mK
divided by sqrt(weight); 120 channels from 51.0 to 98.6 MHz in 0.4 MHz steps. Weights: 1,
except 0.5 on every seventh channel and 0 on eight flagged channels (six with T = 0, two with
T = NaN). Everything is drawn from ``numpy.random.default_rng(seed)``.

Regenerate the file (byte-identical for the default seed)::

    python -m eorinfer.inference.synthetic eorinfer/data/synthetic_edges_like.csv
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.foreground.edges import physical_closed_form
from eorinfer.signal.flattened import FlattenedGaussianModel
from eorinfer.utils.io import atomic_write_text

BUNDLED_NAME = "synthetic_edges_like.csv"
FLAGGED_ZERO = (9, 10, 47, 48, 49, 101)
FLAGGED_NAN = (75, 113)


@dataclass(frozen=True)
class SyntheticTruth:
    """What went into the synthetic spectrum.

    Attributes
    ----------
    sigma0_k : float
        Noise sd at weight 1, K.
    signal : dict
        Flattened-Gaussian parameters (A in mK, nu0 and w in MHz, tau_flat).
    foreground_b : tuple
        Physical-model parameters b0..b4.
    seed : int
    """

    sigma0_k: float = 0.025
    signal: dict[str, float] = field(default_factory=lambda: {"A": 500.0, "nu0": 78.0,
                                                              "w": 19.0, "tau_flat": 7.0})
    foreground_b: tuple[float, ...] = (1750.0, -0.05, 0.02, 0.01, 1.0)
    seed: int = 2018


def synthetic_spectrum(truth: SyntheticTruth | None = None, trough: bool = True
                       ) -> dict[str, FloatArray]:
    """The synthetic spectrum's columns.

    Parameters
    ----------
    truth : SyntheticTruth, optional
        Defaults as in the module docstring.
    trough : bool
        Inject the flattened Gaussian (False: foreground + noise only).

    Returns
    -------
    dict
        ``freq_mhz``, ``weight``, ``t_k`` (NaN/0 where flagged), ``t21_k`` (injected).
    """
    tr = truth or SyntheticTruth()
    rng = np.random.default_rng(tr.seed)
    freq = np.round(51.0 + 0.4 * np.arange(120), 6)
    w = np.ones(freq.size)
    w[::7] = 0.5
    w[list(FLAGGED_ZERO + FLAGGED_NAN)] = 0.0
    model = FlattenedGaussianModel()
    theta = np.array([tr.signal[n] for n in model.param_names])
    t21 = 1e-3 * model(freq, theta) if trough else np.zeros(freq.size)
    noise = rng.standard_normal(freq.size) * tr.sigma0_k / np.sqrt(np.where(w > 0, w, 1.0))
    t = physical_closed_form(freq, tr.foreground_b, 75.0, -2.5) + t21 + noise
    t[list(FLAGGED_ZERO)] = 0.0
    t[list(FLAGGED_NAN)] = np.nan
    return {"freq_mhz": freq, "weight": w, "t_k": t, "t21_k": t21}


def write_synthetic(path: str | os.PathLike[str], truth: SyntheticTruth | None = None,
                    trough: bool = True) -> Path:
    """Write the synthetic spectrum as CSV (atomically) and return the path."""
    cols = synthetic_spectrum(truth, trough)
    tr = truth or SyntheticTruth()
    lines = [f"# synthetic EDGES-like sky spectrum (eorinfer.inference.synthetic, seed {tr.seed},"
             f" trough {'on' if trough else 'off'}); weight 0 = flagged; no sigma column",
             "Frequency [MHz],Weight,a: Tsky [K],b: T21 injected [K]"]
    for f, w, t, s in zip(cols["freq_mhz"], cols["weight"], cols["t_k"], cols["t21_k"],
                          strict=True):
        tt = "NaN" if not np.isfinite(t) else f"{t:.6f}"
        lines.append(f"{f:.1f},{w:g},{tt},{s:.6f}")
    return atomic_write_text(Path(path), "\n".join(lines) + "\n")


def bundled_path() -> Path:
    """Path of the bundled synthetic file inside the package."""
    return Path(__file__).resolve().parents[1] / "data" / BUNDLED_NAME


if __name__ == "__main__":  # pragma: no cover - the regeneration command
    write_synthetic(sys.argv[1] if len(sys.argv) > 1 else bundled_path())
