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
from eorinfer.errors import ConfigError
from eorinfer.foreground.base import Foreground, weighted_lstsq


class LinLogForeground(Foreground):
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
    is_linear = True

    def __init__(self, degree: int, ref_freq_mhz: float, beta: float = -2.5) -> None:
        super().__init__(degree, ref_freq_mhz)
        if not np.isfinite(beta):
            raise ConfigError("foreground.beta", beta, "a finite spectral index")
        self.beta = float(beta)

    def basis(self, freq_mhz: FloatArray) -> FloatArray:
        """Columns (nu/nu_0)^beta (ln(nu/nu_0))^i in K per unit a_i, shape (n_freq, n_coef)."""
        x = self.log_ratio(freq_mhz)
        return np.exp(self.beta * x)[:, None] * np.vander(x, self.n_coef, increasing=True)

    def __call__(self, freq_mhz: FloatArray, coeffs: FloatArray) -> FloatArray:
        """T in K, shape (n_freq,) or (n_batch, n_freq)."""
        return self.linear_part(freq_mhz, coeffs)

    def fit(self, freq_mhz: FloatArray, t_k: FloatArray,
            sigma_k: FloatArray | None = None) -> FloatArray:
        """Weighted linear least squares, minimising sum ((T - basis @ a) / sigma)^2.

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Frequencies in MHz.
        t_k : ndarray, shape (n_freq,)
            Temperatures in K.
        sigma_k : ndarray, shape (n_freq,), optional
            Noise standard deviation in K (None: unweighted).

        Returns
        -------
        ndarray, shape (degree + 1,)
        """
        freq, t = self._check_fit_inputs(freq_mhz, t_k)
        return weighted_lstsq(self.basis(freq), t, sigma_k)

    def describe(self) -> dict[str, object]:
        """Short description including the fixed spectral index."""
        out = super().describe()
        out["beta"] = self.beta
        return out
