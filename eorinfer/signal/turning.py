"""Turning points B, C, D of a global 21 cm spectrum, found on a fine frequency grid.

Labels (Furlanetto 2006; Pritchard & Loeb 2010):

- **C**, the absorption trough: the deepest interior local minimum with delta T_b < 0;
- **B**, the onset of Ly-alpha coupling: the interior local maximum nearest below C in
  frequency (between the dark-ages trough A and C);
- **D**, the emission maximum after the trough: the highest interior local maximum above C.

A point the spectrum does not have is ``None`` (e.g. a Gaussian trough has no B and no D;
extreme heating histories can lose B). Extrema on the edges of the search range are not
turning points. Without a trough, B is ``None`` and D is the highest interior local maximum.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from eorinfer._typing import FloatArray

TurningPoints = dict[str, tuple[float, float] | None]
"""``{"B": (nu_mhz, dtb_mk) or None, "C": ..., "D": ...}``."""

DEFAULT_SEARCH_MHZ = (20.0, 250.0, 0.05)
"""Default (start, stop, step) in MHz of the grid on which turning points are sought."""


def search_grid(search: tuple[float, float, float] = DEFAULT_SEARCH_MHZ) -> FloatArray:
    """Inclusive grid ``start, start + step, ..., stop`` in MHz."""
    start, stop, step = search
    n = int(round((stop - start) / step)) + 1
    return start + step * np.arange(n)


def _local_extrema(y: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Indices of strict interior local minima and maxima of a sampled curve.

    Plateaus (equal neighbours, e.g. an underflowed tail) are walked over: a run of equal
    values counts once, at its middle, when the slope changes sign across it.
    """
    d = np.diff(y)
    nz = np.flatnonzero(d != 0)
    if nz.size < 2:
        return np.array([], int), np.array([], int)
    s = np.sign(d[nz])
    change = np.flatnonzero(s[1:] != s[:-1])
    # extremum lies between the end of step nz[k] and the start of step nz[k+1]
    idx = (nz[change] + 1 + nz[change + 1]) // 2
    kind = s[change]  # +1: rising then falling -> maximum
    return idx[kind < 0], idx[kind > 0]


def _refine(func: Callable[[FloatArray], FloatArray] | None, x: FloatArray, y: FloatArray,
            i: int, sign: float) -> tuple[float, float]:
    """Refine the extremum near sample ``i`` (sign +1: minimum, -1: maximum)."""
    lo, hi = x[max(i - 1, 0)], x[min(i + 1, x.size - 1)]
    if func is None:
        if 0 < i < x.size - 1:
            y0, y1, y2 = y[i - 1], y[i], y[i + 1]
            den = y0 - 2 * y1 + y2
            if den != 0:
                h = x[i + 1] - x[i]
                t = 0.5 * (y0 - y2) / den
                return float(x[i] + t * h), float(y1 - 0.25 * (y0 - y2) * t)
        return float(x[i]), float(y[i])

    exact = getattr(func, "extremum", None)
    if exact is not None:  # e.g. a PiecewiseCubic: exact, and no scipy import
        nu, val = exact(float(lo), float(hi), sign)
        if sign * val > sign * y[i]:
            return float(x[i]), float(y[i])
        return float(nu), float(val)

    def f(nu: float) -> float:
        return sign * float(func(np.array([nu]))[0])

    nu, val = _golden_minimum(f, float(lo), float(hi), 1e-6 * max(1.0, abs(float(x[i]))))
    val = sign * val
    if sign * val > sign * y[i]:  # never worse than the grid sample
        return float(x[i]), float(y[i])
    return nu, val


_INV_PHI = (np.sqrt(5.0) - 1.0) / 2.0  # 1 / golden ratio


def _golden_minimum(f: Callable[[float], float], lo: float, hi: float,
                    xatol: float) -> tuple[float, float]:
    """Minimum of a unimodal ``f`` on [lo, hi] by golden-section search to ``xatol``.

    Plain Python (no scipy import on the CLI's path); the bracket shrinks by 0.618 per
    evaluation, so two grid steps of 0.05 MHz reach 1e-6 relative in about 20 evaluations.

    Returns
    -------
    (x, f(x)) at the best point evaluated.
    """
    a, b = lo, hi
    c = b - _INV_PHI * (b - a)
    d = a + _INV_PHI * (b - a)
    fc, fd = f(c), f(d)
    while b - a > xatol:
        if fc <= fd:
            b, d, fd = d, c, fc
            c = b - _INV_PHI * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + _INV_PHI * (b - a)
            fd = f(d)
    return (c, fc) if fc <= fd else (d, fd)


def find_turning_points(freq_mhz: FloatArray, dtb_mk: FloatArray,
                        func: Callable[[FloatArray], FloatArray] | None = None
                        ) -> TurningPoints:
    """Turning points B, C, D of a spectrum sampled on an ascending fine grid.

    Parameters
    ----------
    freq_mhz : ndarray, shape (n,)
        Ascending frequencies in MHz (the search range; use a fine step, e.g. 0.05 MHz).
    dtb_mk : ndarray, shape (n,)
        delta T_b in mK on that grid.
    func : callable, optional
        ``func(freq_mhz (m,)) -> dtb_mk (m,)``; when given, each extremum is refined to
        ~1e-6 (relative) by a golden-section search between its neighbouring samples, otherwise
        by a parabola through three samples. A ``func`` with a method
        ``extremum(lo, hi, sign) -> (nu, dtb)`` (sign +1: minimum, -1: maximum), such as
        :class:`~eorinfer.signal.spline.PiecewiseCubic`, is refined by that method instead.

    Returns
    -------
    dict
        ``{"B": (nu_mhz, dtb_mk) or None, "C": ..., "D": ...}``.
    """
    x = np.asarray(freq_mhz, dtype=float)
    y = np.asarray(dtb_mk, dtype=float)
    out: TurningPoints = {"B": None, "C": None, "D": None}
    if x.size < 3 or not np.all(np.isfinite(y)):
        return out
    minima, maxima = _local_extrema(y)
    troughs = minima[y[minima] < 0]
    if troughs.size:
        ic = int(troughs[np.argmin(y[troughs])])
        out["C"] = _refine(func, x, y, ic, +1.0)
        below = maxima[maxima < ic]
        if below.size:
            out["B"] = _refine(func, x, y, int(below[-1]), -1.0)
        above = maxima[maxima > ic]
    else:
        above = maxima
    if above.size:
        out["D"] = _refine(func, x, y, int(above[np.argmax(y[above])]), -1.0)
    return out
