"""A foreground family on a fixed frequency grid: the basis the likelihoods evaluate.

:class:`ForegroundBasis` computes the basis matrix of a
:class:`~eorinfer.foreground.base.Foreground` (built by
:func:`~eorinfer.foreground.factory.foreground_family`) once for the data's channels, so that an
evaluation of T_fg(nu; a) is one matrix product (and an exponential for ``logpoly``). The
families:

``logpoly``
    ln T_fg = sum_i a_i (ln(nu/nu_0))^i (the paper's; non-linear in a).
``linlog``
    T_fg = (nu/nu_0)^beta sum_i a_i (ln(nu/nu_0))^i, a_i in K (linear in a).
``edges_poly``, ``edges_physical``
    The EDGES linear polynomial and linearised physical forms
    (:mod:`eorinfer.foreground.edges`; linear in a).
"""

from __future__ import annotations

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.config.models import ForegroundConfig
from eorinfer.foreground.base import equilibrated_lstsq, tangent
from eorinfer.foreground.factory import FOREGROUND_MODELS, foreground_family

#: Foreground families (see the module docstring).
FAMILIES = FOREGROUND_MODELS


class ForegroundBasis:
    """A foreground family evaluated on a fixed frequency grid.

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    family : {"logpoly", "linlog", "edges_poly", "edges_physical"}
        Foreground family (see the module docstring).
    degree : int
        Polynomial degree n (n + 1 coefficients).
    ref_freq_mhz : float
        nu_0 in MHz.
    beta : float
        Spectral index of the linear families.

    Attributes
    ----------
    model : Foreground
        The family itself (grid-free).
    matrix : ndarray, shape (n_freq, n + 1)
        Its basis on ``freq_mhz``: T_fg = matrix @ a, or ln T_fg = matrix @ a for ``logpoly``.
    """

    def __init__(self, freq_mhz: FloatArray, family: str = "logpoly", degree: int = 7,
                 ref_freq_mhz: float = 75.0, beta: float = -2.5) -> None:
        self.model = foreground_family(family, degree, ref_freq_mhz, beta)
        self.freq_mhz = np.asarray(freq_mhz, float)
        self.family = family
        self.degree = self.model.degree
        self.ref_freq_mhz = self.model.ref_freq_mhz
        self.beta = float(beta)
        self.matrix = self.model.basis(self.freq_mhz)
        self._matrix_t = np.ascontiguousarray(self.matrix.T)

    @classmethod
    def from_config(cls, freq_mhz: FloatArray, cfg: ForegroundConfig) -> ForegroundBasis:
        """The basis a ``[foreground]`` section describes, on ``freq_mhz`` (MHz)."""
        return cls(freq_mhz, cfg.model, cfg.degree, cfg.ref_freq_mhz, cfg.beta)

    @property
    def is_linear(self) -> bool:
        """True when T_fg is linear in the coefficients (every family but ``logpoly``)."""
        return self.model.is_linear

    @property
    def param_names(self) -> tuple[str, ...]:
        """``("a0", ..., "an")``."""
        return self.model.param_names

    def __call__(self, coeffs: FloatArray) -> FloatArray:
        """T_fg in K, coeffs shape (..., n + 1) -> (..., n_freq) (a new C-contiguous array)."""
        lin = np.dot(coeffs, self._matrix_t)  # np.dot: less call overhead than @ here
        return np.exp(lin, out=lin) if not self.is_linear else lin

    def tangent(self, t_fg_k: FloatArray) -> FloatArray:
        """dT_fg/da at the foreground spectrum ``t_fg_k`` (K), shape (n_freq, n + 1)."""
        return tangent(self.matrix, t_fg_k, self.is_linear)

    def least_squares(self, t_k: FloatArray, sigma_k: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Weighted least-squares coefficients and their covariance for data ``t_k``.

        ``logpoly`` is fitted to ln T with sd sigma/T (first order), the linear families to T.

        Returns
        -------
        coeffs : ndarray, shape (n + 1,)
        cov : ndarray, shape (n + 1, n + 1)
        """
        t = np.asarray(t_k, float)
        s = np.asarray(sigma_k, float)
        if self.is_linear:
            y, sd = t, s
        else:
            y, sd = np.log(t), s / t
        return equilibrated_lstsq(self.matrix / sd[:, None], y / sd)
