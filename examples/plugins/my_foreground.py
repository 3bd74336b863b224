"""A foreground-family plug-in: a power law times Legendre polynomials in ln(nu/nu_0).

T_fg(nu) = (nu/nu_0)^beta * sum_i a_i P_i(x / x_s),  x = ln(nu/nu_0),  x_s = ln 2,

with a_i in K. It is linear in the coefficients, so ``likelihood.marginalise_foreground``
integrates them out exactly. It spans the same functions as eorinfer's ``linlog`` family of the
same degree, in a better-conditioned basis (Legendre polynomials are orthogonal on [-1, 1]).

Put this folder on ``PYTHONPATH`` and name it in a configuration::

    [foreground]
    model = "my_foreground:LegendrePowerLaw"
    degree = 5
    beta = -2.5
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import legendre

from eorinfer.foreground.base import FixedIndexLinearForeground, check_freqs

X_SCALE = float(np.log(2.0))
"""x is divided by ln 2: an octave either side of nu_0 maps onto [-1, 1]."""


class LegendrePowerLaw(FixedIndexLinearForeground):
    """(nu/nu_0)^beta sum_i a_i P_i(ln(nu/nu_0) / ln 2), K; linear in a.

    Parameters
    ----------
    degree : int
        Highest Legendre order n (n + 1 coefficients a0..an, in K).
    ref_freq_mhz : float
        nu_0 in MHz.
    beta : float
        Fixed spectral index of the envelope.
    """

    name = "legendre_powerlaw"

    def basis(self, freq_mhz: np.ndarray) -> np.ndarray:
        """Basis matrix (n_freq, degree + 1): K per unit coefficient."""
        freq = check_freqs(freq_mhz)
        ratio = freq / self.ref_freq_mhz
        return ratio[:, None] ** self.beta * legendre.legvander(np.log(ratio) / X_SCALE,
                                                                self.degree)
