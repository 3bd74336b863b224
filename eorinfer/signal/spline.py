"""Piecewise-cubic interpolants built and evaluated with numpy alone.

The signal models interpolate a few smooth tables (ln sigma(ln M), ln D(ln(1+z)), the
dark-ages T_gas(z), delta T_b between integration nodes). :class:`PiecewiseCubic` holds the
breakpoints and the local power-basis coefficients, so a table can be stored on disk and
evaluated again without importing scipy (whose import costs more than half a second);
:meth:`PiecewiseCubic.not_a_knot` builds the same interpolant as
``scipy.interpolate.CubicSpline(x, y)`` (not-a-knot ends) to rounding error.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError


@dataclass(frozen=True, eq=False)
class PiecewiseCubic:
    """A C^2 (or C^1) piecewise cubic in the local power basis.

    On [x[i], x[i+1]], with t = u - x[i]:
    f(u) = c[0, i] t^3 + c[1, i] t^2 + c[2, i] t + c[3, i].
    Outside [x[0], x[-1]] the end pieces are extrapolated (as scipy's ``PPoly``).

    Attributes
    ----------
    x : ndarray, shape (n,)
        Strictly increasing breakpoints.
    c : ndarray, shape (4, n - 1)
        Coefficients, highest power first.
    """

    x: FloatArray
    c: FloatArray

    @classmethod
    def not_a_knot(cls, x: FloatArray, y: FloatArray) -> PiecewiseCubic:
        """Cubic spline through (x, y) with not-a-knot end conditions.

        Parameters
        ----------
        x : ndarray, shape (n,)
            Strictly increasing abscissae, n >= 4.
        y : ndarray, shape (n,)
            Ordinates.

        Returns
        -------
        PiecewiseCubic

        Raises
        ------
        InputError
            If x is not strictly increasing, the shapes differ or n < 4.
        """
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
        if x.ndim != 1 or x.shape != y.shape or x.size < 4:
            raise InputError(f"spline abscissae and ordinates must be 1-d of equal length "
                             f">= 4, got shapes {x.shape} and {y.shape}")
        h = np.diff(x)
        if not np.all(h > 0):
            raise InputError("spline abscissae must be strictly increasing")
        m = np.diff(y) / h
        slopes = _not_a_knot_slopes(h, m)
        s0, s1 = slopes[:-1], slopes[1:]
        c = np.empty((4, x.size - 1))
        c[0] = (s0 + s1 - 2.0 * m) / (h * h)
        c[1] = (3.0 * m - 2.0 * s0 - s1) / h
        c[2] = s0
        c[3] = y[:-1]
        return cls(x=x, c=c)

    def _piece(self, u: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Piece index (n - 1 pieces, ends extended) and local coordinate of each u."""
        # searching the interior breakpoints gives the clipped index of the piece directly
        i = np.searchsorted(self.x[1:-1], u, side="right")
        return i, u - self.x[i]

    def __call__(self, u: FloatArray | float, nu: int = 0) -> FloatArray:
        """Value (``nu = 0``) or first derivative (``nu = 1``) at ``u`` (any shape)."""
        u = np.asarray(u, dtype=float)
        i, t = self._piece(u)
        c0, c1, c2, c3 = self.c[:, i]
        if nu == 0:
            return ((c0 * t + c1) * t + c2) * t + c3
        if nu == 1:
            return (3.0 * c0 * t + 2.0 * c1) * t + c2
        raise ConfigError("nu", nu, "0 (value) or 1 (first derivative)")

    def with_derivative(self, u: FloatArray | float) -> tuple[FloatArray, FloatArray]:
        """Value and first derivative at ``u`` (one search for both)."""
        u = np.asarray(u, dtype=float)
        i, t = self._piece(u)
        c0, c1, c2, c3 = self.c[:, i]
        return ((c0 * t + c1) * t + c2) * t + c3, (3.0 * c0 * t + 2.0 * c1) * t + c2

    def extremum(self, lo: float, hi: float, sign: float) -> tuple[float, float]:
        """Exact minimum (``sign = +1``) or maximum (``sign = -1``) on [lo, hi].

        The candidates are the two ends and every zero of the derivative (a quadratic per
        piece) inside the interval.

        Parameters
        ----------
        lo, hi : float
            Interval, lo <= hi.
        sign : float
            +1 for a minimum, -1 for a maximum.

        Returns
        -------
        (u, f(u)) : tuple of float
        """
        first = int(self._piece(np.asarray(float(lo)))[0])
        last = int(self._piece(np.asarray(float(hi)))[0])
        cands = [float(lo), float(hi)]
        for i in range(first, last + 1):
            a, b, cc = 3.0 * self.c[0, i], 2.0 * self.c[1, i], self.c[2, i]
            left = float(self.x[i])
            for t in _quadratic_roots(float(a), float(b), float(cc)):
                u = left + t
                if lo <= u <= hi:
                    cands.append(u)
        vals = self(np.array(cands))
        k = int(np.argmin(sign * vals))
        return cands[k], float(vals[k])

    def arrays(self) -> dict[str, FloatArray]:
        """``{"x": x, "c": c}`` (for storing in an ``.npz``)."""
        return {"x": self.x, "c": self.c}


def _not_a_knot_slopes(h: FloatArray, m: FloatArray) -> FloatArray:
    """First derivatives at the knots of the not-a-knot spline (tridiagonal solve).

    Parameters
    ----------
    h : ndarray, shape (n - 1,)
        Knot spacings.
    m : ndarray, shape (n - 1,)
        Secant slopes.

    Returns
    -------
    ndarray, shape (n,)
    """
    n = h.size + 1
    lower = np.empty(n)
    diag = np.empty(n)
    upper = np.empty(n)
    rhs = np.empty(n)
    # interior rows: continuity of the second derivative at x_i
    lower[1:-1] = h[1:]
    diag[1:-1] = 2.0 * (h[:-1] + h[1:])
    upper[1:-1] = h[:-1]
    rhs[1:-1] = 3.0 * (h[1:] * m[:-1] + h[:-1] * m[1:])
    # end rows: continuity of the third derivative at x_1 and x_{n-2}
    d0 = h[0] + h[1]
    diag[0], upper[0] = h[1], d0
    rhs[0] = ((h[0] + 2.0 * d0) * h[1] * m[0] + h[0] ** 2 * m[1]) / d0
    d1 = h[-1] + h[-2]
    lower[-1], diag[-1] = d1, h[-2]
    rhs[-1] = (h[-1] ** 2 * m[-2] + (2.0 * d1 + h[-1]) * h[-2] * m[-1]) / d1
    return _thomas(lower.tolist(), diag.tolist(), upper.tolist(), rhs.tolist())


def _thomas(lower: list[float], diag: list[float], upper: list[float], rhs: list[float]
            ) -> FloatArray:
    """Solve a tridiagonal system (row i: lower[i] s[i-1] + diag[i] s[i] + upper[i] s[i+1]).

    No pivoting: the not-a-knot system eliminates stably (every pivot stays positive for
    increasing knots). Plain Python floats: n = 20 000 takes about 10 ms.
    """
    n = len(diag)
    cp = [0.0] * n
    dp = [0.0] * n
    cp[0] = upper[0] / diag[0]
    dp[0] = rhs[0] / diag[0]
    for i in range(1, n):
        den = diag[i] - lower[i] * cp[i - 1]
        cp[i] = upper[i] / den
        dp[i] = (rhs[i] - lower[i] * dp[i - 1]) / den
    s = [0.0] * n
    s[-1] = dp[-1]
    for i in range(n - 2, -1, -1):
        s[i] = dp[i] - cp[i] * s[i + 1]
    return np.array(s)


def _quadratic_roots(a: float, b: float, c: float) -> list[float]:
    """Real roots of a t^2 + b t + c (a linear or constant one handled)."""
    if a == 0.0:
        return [] if b == 0.0 else [-c / b]
    disc = b * b - 4.0 * a * c
    if disc < 0.0:
        return []
    q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
    roots = [q / a]
    if q != 0.0:
        roots.append(c / q)
    return roots
