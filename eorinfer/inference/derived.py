"""Quantities derived from posterior samples: the absorption trough (turning point C)."""

from __future__ import annotations

import numpy as np

from eorinfer._typing import FloatArray


def trough(signal: object, phi: FloatArray, freq_mhz: FloatArray | None = None
           ) -> tuple[FloatArray, FloatArray]:
    """Frequency and depth of the deepest point of dT_b for each parameter vector.

    Parameters
    ----------
    signal : SpectralModel
        21 cm model (mK).
    phi : ndarray, shape (B, n_signal)
        Full signal parameter vectors (fixed values included).
    freq_mhz : ndarray, optional
        Search grid; default 40-200 MHz in 0.1 MHz steps. The minimum is refined by a
        parabola through the three grid points around it.

    Returns
    -------
    nu_c : ndarray, shape (B,)
        Trough frequency in MHz.
    t_c : ndarray, shape (B,)
        Trough depth in mK.
    """
    grid = np.arange(40.0, 200.0, 0.1) if freq_mhz is None else np.asarray(freq_mhz, float)
    dtb = np.atleast_2d(signal(grid, np.atleast_2d(phi)))  # type: ignore[operator]
    i = np.clip(np.argmin(dtb, axis=1), 1, grid.size - 2)
    rows = np.arange(dtb.shape[0])
    y0, y1, y2 = dtb[rows, i - 1], dtb[rows, i], dtb[rows, i + 1]
    den = y0 - 2 * y1 + y2
    with np.errstate(divide="ignore", invalid="ignore"):
        shift = np.where(den > 0, 0.5 * (y0 - y2) / den, 0.0)
    step = grid[1] - grid[0]
    nu_c = grid[i] + shift * step
    t_c = y1 - 0.25 * (y0 - y2) * shift
    return nu_c, t_c
