"""The EDGES foreground forms (Bowman et al. 2018, Methods), both linear in their coefficients.

``edges_poly`` ("linear polynomial")
    T(nu) = sum_{i=0}^{n} a_i (nu/nu_0)^(beta + i), beta = -2.5 by default, a_i in K.

``edges_physical`` (the "physical" model, linearised)
    The physical model is
    T(nu) = b0 x^(beta + b1 + b2 ln x) exp(-b3 x^-2) + b4 x^-2,  x = nu/nu_0,
    a power law with spectral curvature (b1, b2) seen through an ionosphere that absorbs
    (optical depth b3 x^-2) and emits (b4 x^-2, electron temperature times optical depth).
    To first order in b1, b2, b3 it is the five-term linear form
    T(nu) = a0 x^beta + a1 x^beta ln x + a2 x^beta (ln x)^2 + a3 x^(beta - 2) + a4 x^-2
    with a = (b0, b0 b1, b0 b2, -b0 b3, b4) (:func:`linearised_coefficients`).

Both are linear in a, so the foreground coefficients can be marginalised exactly.

References
----------
Bowman J. D., Rogers A. E. E., Monsalve R. A., Mozdzen T. J., Mahesh N., 2018, Nature 555, 67
(Methods, equations 1 and 2 of the foreground models).
"""

from __future__ import annotations

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError
from eorinfer.foreground.base import FixedIndexLinearForeground

#: Degree (number of terms - 1) of the linearised physical form.
PHYSICAL_DEGREE = 4


class EdgesPolyForeground(FixedIndexLinearForeground):
    """EDGES "linear polynomial": T = sum_i a_i (nu/nu_0)^(beta + i) in K.

    Parameters
    ----------
    degree : int
        n >= 0 (n + 1 terms; EDGES used 5 terms, degree 4).
    ref_freq_mhz : float
        nu_0 in MHz (EDGES: 75 MHz).
    beta : float
        Spectral index of the first term (-2.5).

    Examples
    --------
    >>> fg = EdgesPolyForeground(1, 75.0)
    >>> float(fg(np.array([75.0]), [1000.0, 10.0])[0])
    1010.0
    """

    name = "edges_poly"

    def basis(self, freq_mhz: FloatArray) -> FloatArray:
        """Columns (nu/nu_0)^(beta + i), shape (n_freq, n_coef)."""
        x = self.log_ratio(freq_mhz)
        return np.exp(np.outer(x, self.beta + np.arange(self.n_coef)))


class EdgesPhysicalForeground(FixedIndexLinearForeground):
    """The linearised EDGES physical form (five terms; see the module docstring).

    Parameters
    ----------
    degree : int
        Must be 4 (the form has five terms).
    ref_freq_mhz : float
        nu_0 in MHz (EDGES: 75 MHz).
    beta : float
        Spectral index of the sky power law (-2.5).
    """

    name = "edges_physical"

    def __init__(self, degree: int = PHYSICAL_DEGREE, ref_freq_mhz: float = 75.0,
                 beta: float = -2.5) -> None:
        if degree != PHYSICAL_DEGREE:
            raise ConfigError("foreground.degree", degree,
                              f"{PHYSICAL_DEGREE} for 'edges_physical' (five fixed terms)")
        super().__init__(degree, ref_freq_mhz, beta)

    def basis(self, freq_mhz: FloatArray) -> FloatArray:
        """Columns x^beta, x^beta ln x, x^beta ln^2 x, x^(beta-2), x^-2; shape (n_freq, 5)."""
        x = self.log_ratio(freq_mhz)
        pw = np.exp(self.beta * x)
        return np.column_stack([pw, pw * x, pw * x * x, pw * np.exp(-2.0 * x),
                                np.exp(-2.0 * x)])


def physical_closed_form(freq_mhz: FloatArray, b: FloatArray, ref_freq_mhz: float = 75.0,
                         beta: float = -2.5) -> FloatArray:
    """The non-linear EDGES physical model in K.

    T = b0 x^(beta + b1 + b2 ln x) exp(-b3 x^-2) + b4 x^-2, x = nu / nu_0.

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    b : sequence of 5 floats
        b0 (K), b1, b2 (spectral curvature), b3 (ionospheric optical depth at nu_0),
        b4 (K, ionospheric emission at nu_0).
    ref_freq_mhz : float
        nu_0 in MHz.
    beta : float
        Spectral index.

    Returns
    -------
    ndarray, shape (n_freq,)
    """
    b0, b1, b2, b3, b4 = (float(v) for v in b)
    lx = np.log(np.asarray(freq_mhz, float) / ref_freq_mhz)
    return (b0 * np.exp((beta + b1 + b2 * lx) * lx) * np.exp(-b3 * np.exp(-2.0 * lx))
            + b4 * np.exp(-2.0 * lx))


def linearised_coefficients(b: FloatArray) -> FloatArray:
    """Coefficients a of the linear form matching the physical model to first order.

    a = (b0, b0 b1, b0 b2, -b0 b3, b4), shape (5,).
    """
    b0, b1, b2, b3, b4 = (float(v) for v in b)
    return np.array([b0, b0 * b1, b0 * b2, -b0 * b3, b4])
