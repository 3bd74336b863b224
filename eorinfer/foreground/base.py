"""The interface shared by foreground models that are polynomials in x = ln(nu/nu_0).

A :class:`Foreground` has ``n_coef = degree + 1`` coefficients ``a0 .. a<degree>`` and a
basis matrix ``basis(freq)`` of shape (n_freq, n_coef). Families come in two kinds:

- *linear* (``is_linear`` True): T = basis @ a, so a Gaussian likelihood can marginalise the
  coefficients analytically (e.g. :class:`~eorinfer.foreground.linlog.LinLogForeground`);
- *log-linear* (``is_linear`` False): ln T = basis @ a
  (:class:`~eorinfer.foreground.logpoly.LogPolyForeground`).

Least-squares fits go through a QR factorisation of the column-weighted basis, so their
accuracy is set by the conditioning of the *orthogonalised* problem; :meth:`Foreground.condition`
reports the condition number of the raw basis for reference.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError


def check_freqs(freq_mhz: FloatArray, field: str = "freq_mhz") -> FloatArray:
    """Return ``freq_mhz`` as a 1-D float array after checking it is finite and > 0 MHz.

    Raises
    ------
    ConfigError
        If a frequency is <= 0 or not finite, or the array is not 1-D and non-empty.
    """
    freq = np.asarray(freq_mhz, dtype=float)
    if freq.ndim != 1 or freq.size == 0:
        raise ConfigError(field, f"array of shape {freq.shape}", "a non-empty 1-D array of MHz")
    if not np.all(np.isfinite(freq)) or np.any(freq <= 0):
        bad = freq[~(np.isfinite(freq) & (freq > 0))][0]
        raise ConfigError(field, float(bad), "finite frequencies > 0 MHz")
    return freq


def equilibrated_lstsq(a: FloatArray, b: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Least squares argmin_x |a @ x - b|^2 and the covariance (a^T a)^-1 of x.

    The columns of ``a`` are scaled to unit norm before a QR step (equilibration), not solved
    through the normal equations: foreground bases over a narrow band are nearly collinear
    (condition numbers ~1e8), and the scaling makes the result independent of the columns'
    units. With more columns than rows the minimum-norm solution is returned.

    Parameters
    ----------
    a : ndarray, shape (n_data, n_coef)
        Noise-weighted design matrix (each row divided by its data point's sd).
    b : ndarray, shape (n_data,)
        Noise-weighted data.

    Returns
    -------
    coeffs : ndarray, shape (n_coef,)
    cov : ndarray, shape (n_coef, n_coef)
    """
    if a.shape[1] > a.shape[0]:
        cov = np.linalg.pinv(a.T @ a)
        return cov @ (a.T @ b), cov
    scale = np.linalg.norm(a, axis=0)
    scale[scale == 0] = 1.0
    q, r = np.linalg.qr(a / scale)
    r_inv = np.linalg.solve(r, np.eye(r.shape[0]))
    coeffs = (r_inv @ (q.T @ b)) / scale
    return coeffs, (r_inv @ r_inv.T) / np.outer(scale, scale)


def weighted_lstsq(basis: FloatArray, y: FloatArray, sigma: FloatArray | None) -> FloatArray:
    """Weighted linear least squares: argmin_a sum ((y - basis @ a) / sigma)^2.

    Solved by :func:`equilibrated_lstsq`, so the result does not depend on the scale of the
    basis functions.

    Parameters
    ----------
    basis : ndarray, shape (n_freq, n_coef)
    y : ndarray, shape (n_freq,)
    sigma : ndarray, shape (n_freq,), or None
        Standard deviations of ``y`` (None: unweighted).

    Returns
    -------
    ndarray, shape (n_coef,)
    """
    if sigma is None:
        w = np.ones_like(y)
    else:
        sigma = np.broadcast_to(np.asarray(sigma, dtype=float), y.shape)
        if not np.all(np.isfinite(sigma)) or np.any(sigma <= 0):
            raise InputError("sigma must be finite and > 0 in every channel")
        w = 1.0 / sigma
    return equilibrated_lstsq(basis * w[:, None], y * w)[0]


def tangent(basis: FloatArray, t_k: FloatArray, is_linear: bool) -> FloatArray:
    """dT/da of a foreground family at T(nu), given its basis matrix.

    Parameters
    ----------
    basis : ndarray, shape (n_freq, n_coef)
        T = basis @ a (``is_linear``) or ln T = basis @ a.
    t_k : ndarray, shape (n_freq,)
        Foreground temperature in K where the model is linearised.
    is_linear : bool

    Returns
    -------
    ndarray, shape (n_freq, n_coef)
    """
    return basis if is_linear else basis * np.asarray(t_k, float)[:, None]


@dataclass(frozen=True)
class ForegroundFit:
    """A weighted least-squares foreground fit with its uncertainties.

    Attributes
    ----------
    coeffs : ndarray, shape (n_coef,)
        Best-fit coefficients a_0 .. a_n.
    cov : ndarray, shape (n_coef, n_coef)
        Their covariance (B^T W B)^-1 (for log-space families: to first order in sigma/T);
        meaningful in absolute terms only when ``sigma_k`` was given.
    model_k : ndarray, shape (n_freq,)
        Fitted foreground in K.
    residual_k : ndarray, shape (n_freq,)
        Data minus model in K.
    chi2 : float
        sum (residual / sigma)^2 (unit sigma when none was given).
    dof : int
        n_freq - n_coef.
    """

    coeffs: FloatArray
    cov: FloatArray
    model_k: FloatArray
    residual_k: FloatArray
    chi2: float
    dof: int

    @property
    def rms_k(self) -> float:
        """Root-mean-square residual in K."""
        return float(np.sqrt(np.mean(self.residual_k**2)))


class Foreground(ABC):
    """A foreground family polynomial in x = ln(nu/nu_0).

    Parameters
    ----------
    degree : int
        Polynomial degree n >= 0 (n + 1 coefficients).
    ref_freq_mhz : float
        Reference frequency nu_0 in MHz (> 0); a value inside the band keeps the basis
        well conditioned.
    """

    name: str = "foreground"
    is_linear: bool = False

    def __init__(self, degree: int, ref_freq_mhz: float) -> None:
        if isinstance(degree, bool) or not isinstance(degree, int | np.integer) or degree < 0:
            raise ConfigError("foreground.degree", degree, "an integer >= 0")
        if not (np.isfinite(ref_freq_mhz) and ref_freq_mhz > 0):
            raise ConfigError("foreground.ref_freq_mhz", ref_freq_mhz, "a value > 0 MHz")
        self.degree = int(degree)
        self.ref_freq_mhz = float(ref_freq_mhz)

    @property
    def n_coef(self) -> int:
        """Number of coefficients, degree + 1."""
        return self.degree + 1

    @property
    def param_names(self) -> tuple[str, ...]:
        """Coefficient names ``a0 .. a<degree>``."""
        return tuple(f"a{i}" for i in range(self.n_coef))

    def log_ratio(self, freq_mhz: FloatArray) -> FloatArray:
        """x = ln(nu / nu_0), shape (n_freq,)."""
        return np.log(check_freqs(freq_mhz) / self.ref_freq_mhz)

    def powers(self, freq_mhz: FloatArray) -> FloatArray:
        """Columns x^i for i = 0..degree, shape (n_freq, n_coef)."""
        return np.vander(self.log_ratio(freq_mhz), self.n_coef, increasing=True)

    @abstractmethod
    def basis(self, freq_mhz: FloatArray) -> FloatArray:
        """Basis matrix, shape (n_freq, n_coef): T = basis @ a (linear) or ln T = basis @ a."""

    def _coeffs(self, coeffs: FloatArray) -> FloatArray:
        c = np.asarray(coeffs, dtype=float)
        if c.shape[-1:] != (self.n_coef,) or c.ndim > 2:
            raise InputError(f"{self.name} foreground of degree {self.degree} needs coefficients "
                             f"of shape ({self.n_coef},) or (n_batch, {self.n_coef}); "
                             f"got {c.shape}")
        return c

    def linear_part(self, freq_mhz: FloatArray, coeffs: FloatArray) -> FloatArray:
        """basis @ a for one coefficient vector (n_freq,) or a batch (n_batch, n_freq)."""
        c = self._coeffs(coeffs)
        return c @ self.basis(freq_mhz).T

    def tangent(self, freq_mhz: FloatArray, t_k: FloatArray) -> FloatArray:
        """dT/da at a foreground T(nu): the basis (linear families) or T x basis (ln T = basis @ a).

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Frequencies in MHz.
        t_k : ndarray, shape (n_freq,)
            The foreground spectrum in K at which the model is linearised (any values for a
            linear family).

        Returns
        -------
        ndarray, shape (n_freq, n_coef)
        """
        return tangent(self.basis(freq_mhz), t_k, self.is_linear)

    @abstractmethod
    def __call__(self, freq_mhz: FloatArray, coeffs: FloatArray) -> FloatArray:
        """Foreground temperature in K, shape (n_freq,) or (n_batch, n_freq)."""

    @abstractmethod
    def fit(self, freq_mhz: FloatArray, t_k: FloatArray,
            sigma_k: FloatArray | None = None) -> FloatArray:
        """Weighted least-squares coefficients, shape (n_coef,)."""

    def fit_result(self, freq_mhz: FloatArray, t_k: FloatArray,
                   sigma_k: FloatArray | None = None) -> ForegroundFit:
        """:meth:`fit` plus covariance, model, residual and chi-square.

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            Frequencies in MHz.
        t_k : ndarray, shape (n_freq,)
            Temperatures in K.
        sigma_k : ndarray, shape (n_freq,), optional
            Noise standard deviation in K.

        Returns
        -------
        ForegroundFit
        """
        freq, t = self._check_fit_inputs(freq_mhz, t_k)
        coeffs = self.fit(freq, t, sigma_k)
        model = self(freq, coeffs)
        sig = np.ones_like(t) if sigma_k is None else np.broadcast_to(
            np.asarray(sigma_k, dtype=float), t.shape)
        a = self.tangent(freq, model) / sig[:, None]
        _, r = np.linalg.qr(a)
        r_inv = np.linalg.solve(r, np.eye(r.shape[0]))
        resid = t - model
        return ForegroundFit(coeffs=coeffs, cov=r_inv @ r_inv.T, model_k=model,
                             residual_k=resid, chi2=float(np.sum((resid / sig) ** 2)),
                             dof=int(freq.size - self.n_coef))

    def condition(self, freq_mhz: FloatArray) -> float:
        """2-norm condition number of the raw (unweighted, unscaled) basis on ``freq_mhz``."""
        return float(np.linalg.cond(self.basis(freq_mhz)))

    def conditioned_basis(self, freq_mhz: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Thin QR factors of the basis: ``basis = q @ r``.

        ``q`` (n_freq, n_coef) has orthonormal columns (condition number 1); a likelihood
        can work with ``q`` and map back with ``a = solve(r, b)``.

        Returns
        -------
        q : ndarray, shape (n_freq, n_coef)
        r : ndarray, shape (n_coef, n_coef)
            Upper triangular.
        """
        q, r = np.linalg.qr(self.basis(freq_mhz))
        return q, r

    def _check_fit_inputs(self, freq_mhz: FloatArray, t_k: FloatArray) -> tuple[FloatArray,
                                                                              FloatArray]:
        freq = check_freqs(freq_mhz)
        t = np.asarray(t_k, dtype=float)
        if t.shape != freq.shape:
            raise InputError(f"t_k has shape {t.shape} but freq_mhz has shape {freq.shape}")
        if not np.all(np.isfinite(t)):
            raise InputError("t_k must be finite in every channel")
        if self.n_coef > freq.size:
            raise ConfigError("foreground.degree", self.degree,
                              f"at most n_freq - 1 = {freq.size - 1} for {freq.size} channels")
        return freq, t

    def describe(self) -> dict[str, object]:
        """Short description for JSON output and provenance."""
        return {"model": self.name, "degree": self.degree, "ref_freq_mhz": self.ref_freq_mhz,
                "param_names": list(self.param_names), "is_linear": self.is_linear}


class FixedIndexLinearForeground(Foreground):
    """A linear family with a fixed spectral index beta: T = basis(nu) @ a in K.

    Shared by :class:`~eorinfer.foreground.linlog.LinLogForeground` and the EDGES forms
    (:mod:`eorinfer.foreground.edges`); subclasses define :meth:`basis`.

    Parameters
    ----------
    degree : int
        Polynomial degree n >= 0 (n + 1 coefficients).
    ref_freq_mhz : float
        Reference frequency nu_0 in MHz.
    beta : float
        Fixed spectral index (e.g. -2.5).
    """

    is_linear = True

    def __init__(self, degree: int, ref_freq_mhz: float, beta: float = -2.5) -> None:
        super().__init__(degree, ref_freq_mhz)
        if not np.isfinite(beta):
            raise ConfigError("foreground.beta", beta, "a finite spectral index")
        self.beta = float(beta)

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
