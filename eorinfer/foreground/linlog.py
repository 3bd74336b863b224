"""EDGES "LinLog" foreground, linear in its coefficients.

T(nu) = (nu/nu_0)^beta * sum_i a_i (ln(nu/nu_0))^i  (K), with a fixed spectral index beta.

Because T is linear in a, a Gaussian likelihood can marginalise the coefficients
analytically; this is the family to use when the samplers should explore only the 21 cm
parameters. For small departures from a power law it is the first-order expansion of the
log-polynomial: exp(beta x + c(x)) ~ (nu/nu_0)^beta (1 + c(x)).

References
----------
Bowman J. D. et al., 2018, Nature 555, 67 (Methods, "LinLog" foreground model).
"""

from __future__ import annotations

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.foreground.base import FixedIndexLinearForeground, check_freqs


class LinLogForeground(FixedIndexLinearForeground):
    """T = (nu/nu_0)^beta sum_i a_i (ln(nu/nu_0))^i in K; linear in a.

    Parameters
    ----------
    degree : int
        Polynomial degree n >= 0 (n + 1 coefficients, a0 in K at nu_0).
    ref_freq_mhz : float
        Reference frequency nu_0 in MHz.
    beta : float
        Fixed spectral index of the power-law envelope (e.g. -2.5).

    Examples
    --------
    >>> fg = LinLogForeground(2, 75.0, beta=-2.5)
    >>> nu = np.array([50.0, 75.0, 100.0])
    >>> bool(np.isclose(fg(nu, [1000.0, 0.0, 0.0])[1], 1000.0))
    True
    """

    name = "linlog"

    def basis(self, freq_mhz: FloatArray) -> FloatArray:
        """Columns (nu/nu_0)^beta (ln(nu/nu_0))^i in K per unit a_i, shape (n_freq, n_coef)."""
        freq = check_freqs(freq_mhz)
        x = np.log(freq / self.ref_freq_mhz)
        return ((freq / self.ref_freq_mhz) ** self.beta)[:, None] * np.vander(
            x, self.n_coef, increasing=True)
