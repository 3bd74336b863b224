"""The REACH-style physical foreground: the sky in N spectral-index regions seen through the beam.

After Anstey et al. (2021, MNRAS 506, 2041): the sky is split into N regions by the spectral
index of a base map (region r: the pixels p with beta_p in the r-th index interval); each
region's brightness is the base map restricted to it, scaled by its own power law, and seen
through the actual beam over the observation. With the sky model of
:meth:`eorinfer.sky.model.SkyModel.temperature` (T_p(nu) = (T_base,p - c) (nu/nu_b)^(-beta_p +
k x) + c, x = ln(nu / nu_b), c = T_CMB or 0, k the sky's curvature) and a beam-weighted average
T_ant(nu) = sum_p w_p(nu) T_p(nu) with sum_p w_p(nu) = 1 (the drift-scan weights), giving every
pixel of region r the index beta_r yields::

    T_fg(nu; beta_1..beta_N) = sum_r A_r(nu) exp(-beta_r x + k x^2) + c,
    A_r(nu) = sum_{p in r} w_p(nu) (T_base,p - c)                                  [K].

A_r, the beam-weighted base map of region r, holds everything the instrument contributes
(beam, site, drift, base map); it is computed once per configuration by
:mod:`eorinfer.pipeline.assemble_regions` (a one-off O(n_pix n_freq) drift reduction per
region) and handed here as :class:`RegionTemplates`. An evaluation for new indices then costs
O(N n_freq): no drift scan is redone. The parameters ``beta_1 .. beta_N`` (T ~ nu^-beta,
beta > 0, the literature's sign) are non-linear and sampled; the model is exact when every
region has one index (N = 1 on a uniform-index sky reproduces the beam-weighted power law to
rounding error).

The class registered as ``foreground.model = "regions"`` (:class:`RegionsForeground`) is built
like any family from (degree, ref_freq_mhz, beta) but can only be evaluated once bound to
templates (:meth:`RegionsForeground.from_templates`); :class:`RegionsBasis` is its form on the
data's channels for :class:`~eorinfer.inference.model.SkyModel`.

With ``foreground.regions_amplitude = "free"`` each region's template gets its own linear
amplitude a_r, a scale factor of the base map (after Pagano et al., arXiv:2211.10448):

    T_fg(nu; a, beta) = sum_r a_r A_r(nu) exp(-beta_r x + k x^2) + c,

a = 1 being the fixed model. :class:`RegionsBasis` with ``free_amplitude=True`` has the
parameters ``amp_1 .. amp_N, beta_1 .. beta_N``; the a_r enter linearly, so the pipeline
integrates them out analytically for every beta
(:class:`eorinfer.inference.marginal_regions.RegionsAmplitudeLikelihood`).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError
from eorinfer.foreground.base import Foreground, ForegroundFit, check_freqs

BETA_PRIOR = (2.3, 2.8)
"""Default uniform prior range of each region's index beta_r (T ~ nu^-beta): it spans the
published 45-408 MHz indices (about 2.45-2.65) and a margin either side."""


AMPLITUDE_PRIOR = (1.0, 0.1)
"""Default normal prior (mean, sd) of each region's amplitude a_r with
``foreground.regions_amplitude = "free"``: the base map's calibration known to about 10 %."""


def region_param_names(n_regions: int) -> tuple[str, ...]:
    """``("beta_1", ..., "beta_N")``."""
    return tuple(f"beta_{r + 1}" for r in range(n_regions))


def amplitude_names(n_regions: int) -> tuple[str, ...]:
    """``("amp_1", ..., "amp_N")``: the per-region amplitudes of the free-amplitude model."""
    return tuple(f"amp_{r + 1}" for r in range(n_regions))


@dataclass(frozen=True)
class RegionTemplates:
    """The beam-weighted base map of each index region, on one frequency grid.

    Attributes
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Channels in MHz.
    base_k : ndarray, shape (N, n_freq)
        A_r(nu) = sum_{p in r} w_p(nu) (T_base,p - c) in K (see the module docstring).
    offset_k : ndarray, shape (n_freq,)
        The unscaled beam-weighted constant, c sum_p w_p(nu) (= c, T_CMB or 0) in K.
    ref_freq_mhz : float
        Frequency nu_b of the base map, MHz.
    curvature : float
        The sky's spectral curvature k (``sky.index_curvature``), shared by the regions.
    beta_mean : ndarray, shape (N,)
        Mean index of the base index map over each region's pixels (the start of a fit).
    beta_edges : ndarray, shape (N + 1,)
        The index intervals that define the regions.
    pixel_fraction : ndarray, shape (N,)
        Share of the sphere's pixels in each region.
    label : str
        Where the templates came from (sky, beam, site), for outputs.
    """

    freq_mhz: FloatArray
    base_k: FloatArray
    offset_k: FloatArray
    ref_freq_mhz: float
    curvature: float = 0.0
    beta_mean: FloatArray = field(default_factory=lambda: np.zeros(0))
    beta_edges: FloatArray = field(default_factory=lambda: np.zeros(0))
    pixel_fraction: FloatArray = field(default_factory=lambda: np.zeros(0))
    label: str = ""

    def __post_init__(self) -> None:
        freq = check_freqs(self.freq_mhz, "regions.freq_mhz")
        base = np.atleast_2d(np.asarray(self.base_k, dtype=float))
        if base.ndim != 2 or base.shape[1] != freq.size or base.shape[0] < 1:
            raise InputError(f"region templates: base_k has shape {base.shape}, expected "
                             f"(N >= 1, {freq.size})")
        if not np.all(np.isfinite(base)):
            raise InputError("region templates: base_k must be finite")
        offset = np.broadcast_to(np.asarray(self.offset_k, dtype=float), freq.shape).copy()
        n = base.shape[0]
        mean = np.asarray(self.beta_mean, dtype=float)
        object.__setattr__(self, "freq_mhz", freq)
        object.__setattr__(self, "base_k", base)
        object.__setattr__(self, "offset_k", offset)
        object.__setattr__(self, "beta_mean", mean if mean.size == n else
                           np.full(n, float(np.mean(BETA_PRIOR))))

    @property
    def n_regions(self) -> int:
        """Number of regions N."""
        return int(self.base_k.shape[0])

    @property
    def log_ratio(self) -> FloatArray:
        """x = ln(nu / nu_b), shape (n_freq,)."""
        return np.log(self.freq_mhz / self.ref_freq_mhz)

    def temperature(self, beta: FloatArray) -> FloatArray:
        """T_fg in K: beta shape (N,) -> (n_freq,), or (B, N) -> (B, n_freq).

        Cost O(B N n_freq).
        """
        b = np.asarray(beta, dtype=float)
        x = self.log_ratio
        scaled = self.base_k * np.exp(self.curvature * x * x)[None, :]
        return (np.exp(-b[..., :, None] * x) * scaled).sum(axis=-2) + self.offset_k

    def jacobian(self, beta: FloatArray) -> FloatArray:
        """dT_fg/dbeta_r at ``beta`` (N,), shape (n_freq, N), K per unit index."""
        b = np.asarray(beta, dtype=float)
        x = self.log_ratio
        terms = self.base_k * np.exp(-b[:, None] * x[None, :] + self.curvature * x * x)
        return (-x[None, :] * terms).T


class RegionsForeground(Foreground):
    """``foreground.model = "regions"``: N index regions through the beam (module docstring).

    Parameters
    ----------
    degree : int
        N - 1 (the family has N = degree + 1 parameters ``beta_1 .. beta_N``, as every family
        has degree + 1); taken from the templates when they are given.
    ref_freq_mhz : float
        nu_b, the base map's frequency, MHz (taken from the templates when given).
    beta : float
        Unused (the indices are the parameters); accepted for the common constructor.
    templates : RegionTemplates, optional
        The instrument's region templates. Without them the family cannot be evaluated: the
        templates depend on the beam, site and sky and are made by
        :func:`eorinfer.pipeline.assemble_regions.region_templates`.
    """

    name = "regions"
    is_linear = False

    def __init__(self, degree: int = 0, ref_freq_mhz: float = 408.0, beta: float = -2.5, *,
                 templates: RegionTemplates | None = None) -> None:
        if templates is not None:
            degree, ref_freq_mhz = templates.n_regions - 1, templates.ref_freq_mhz
        super().__init__(degree, ref_freq_mhz)
        self.templates = templates

    @classmethod
    def from_templates(cls, templates: RegionTemplates) -> RegionsForeground:
        """The family bound to ``templates`` (N = ``templates.n_regions``)."""
        return cls(templates=templates)

    @property
    def param_names(self) -> tuple[str, ...]:
        """``beta_1 .. beta_N``."""
        return region_param_names(self.n_coef)

    def _bound(self, freq_mhz: FloatArray) -> RegionTemplates:
        """The templates, after checking ``freq_mhz`` is their grid."""
        if self.templates is None:
            raise ConfigError("foreground.model", "regions", "region templates of the "
                              "instrument (built from the configuration's sky, beam and site "
                              "by eorinfer.pipeline.assemble_regions); this use of the "
                              "family has none")
        freq = check_freqs(freq_mhz)
        t = self.templates
        if freq.shape != t.freq_mhz.shape or not np.allclose(freq, t.freq_mhz, rtol=1e-12):
            raise InputError(f"the regions foreground was built on {t.freq_mhz.size} channels "
                             f"{t.freq_mhz[0]:g}-{t.freq_mhz[-1]:g} MHz; it cannot be "
                             f"evaluated on {freq.size} other channels")
        return t

    def basis(self, freq_mhz: FloatArray) -> FloatArray:
        """The local linear basis: dT_fg/dbeta at the regions' mean indices, (n_freq, N).

        The model itself is non-linear in beta; this is its tangent at ``beta_mean``.
        """
        t = self._bound(freq_mhz)
        return t.jacobian(t.beta_mean)

    def __call__(self, freq_mhz: FloatArray, coeffs: FloatArray) -> FloatArray:
        """T_fg in K for beta (N,) or (n_batch, N): shape (n_freq,) or (n_batch, n_freq)."""
        return self._bound(freq_mhz).temperature(self._coeffs(coeffs))

    def fit(self, freq_mhz: FloatArray, t_k: FloatArray,
            sigma_k: FloatArray | None = None) -> FloatArray:
        """Weighted non-linear least squares for beta_1..beta_N (Gauss-Newton, from beta_mean).

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
            The templates' channels, MHz.
        t_k : ndarray, shape (n_freq,)
            Temperatures in K.
        sigma_k : ndarray, shape (n_freq,), optional
            Noise sd in K (None: unweighted).

        Returns
        -------
        ndarray, shape (N,)
        """
        from scipy.optimize import least_squares

        freq, t = self._check_fit_inputs(freq_mhz, t_k)
        tpl = self._bound(freq)
        sig = np.ones_like(t) if sigma_k is None else np.broadcast_to(
            np.asarray(sigma_k, dtype=float), t.shape)
        if not np.all(np.isfinite(sig)) or np.any(sig <= 0):
            raise InputError("sigma must be finite and > 0 in every channel")
        res = least_squares(lambda b: (tpl.temperature(b) - t) / sig, tpl.beta_mean,
                            jac=lambda b: tpl.jacobian(b) / sig[:, None], method="lm",
                            xtol=1e-14, ftol=1e-14, gtol=1e-14)
        return np.asarray(res.x, dtype=float)

    def fit_result(self, freq_mhz: FloatArray, t_k: FloatArray,
                   sigma_k: FloatArray | None = None) -> ForegroundFit:
        """:meth:`fit` with the covariance (J^T W J)^-1 at the best fit, model and chi-square.

        Returns
        -------
        ForegroundFit
            ``dof`` = n_freq - N.
        """
        freq, t = self._check_fit_inputs(freq_mhz, t_k)
        beta = self.fit(freq, t, sigma_k)
        tpl = self._bound(freq)
        sig = np.ones_like(t) if sigma_k is None else np.broadcast_to(
            np.asarray(sigma_k, dtype=float), t.shape)
        model = tpl.temperature(beta)
        jac = tpl.jacobian(beta) / sig[:, None]
        resid = t - model
        return ForegroundFit(coeffs=beta, cov=np.linalg.pinv(jac.T @ jac), model_k=model,
                             residual_k=resid, chi2=float(np.sum((resid / sig) ** 2)),
                             dof=int(freq.size - self.n_coef))

    def describe(self) -> dict[str, object]:
        """Family, N, the base map frequency and (when bound) the regions' mean indices."""
        out = super().describe()
        out["n_regions"] = self.n_coef
        if self.templates is not None:
            out["beta_mean"] = [float(b) for b in self.templates.beta_mean]
            out["pixel_fraction"] = [float(f) for f in self.templates.pixel_fraction]
            out["templates"] = self.templates.label
        return out


class RegionsBasis:
    """The regions foreground on the data's channels, for the inference ``SkyModel``.

    The interface of :class:`~eorinfer.foreground.grid.ForegroundBasis` that a non-linear
    family can keep (no ``matrix``: the compiled Gaussian path does not apply).

    Parameters
    ----------
    templates : RegionTemplates
        Built on the data's channels.
    free_amplitude : bool
        Give each region a linear amplitude a_r (parameters ``amp_1 .. amp_N`` before the
        indices; the module docstring). False: a_r = 1, the parameters are the indices.

    Attributes
    ----------
    model : RegionsForeground
        The bound family.
    freq_mhz : ndarray, shape (n_freq,)
    family : str
        ``"regions"``.
    degree : int
        N - 1.
    """

    is_linear = False
    family = "regions"

    def __init__(self, templates: RegionTemplates, free_amplitude: bool = False) -> None:
        self.templates = templates
        self.free_amplitude = bool(free_amplitude)
        self.model = RegionsForeground.from_templates(templates)
        self.freq_mhz = templates.freq_mhz
        self.degree = self.model.degree
        self.ref_freq_mhz = self.model.ref_freq_mhz
        self.beta = 0.0
        x = templates.log_ratio
        self._x = x
        self._scaled = templates.base_k * np.exp(templates.curvature * x * x)[None, :]
        self._offset = templates.offset_k

    @property
    def n_regions(self) -> int:
        """N."""
        return self.templates.n_regions

    @property
    def param_names(self) -> tuple[str, ...]:
        """``("beta_1", ..., "beta_N")``, after ``("amp_1", ..., "amp_N")`` when free."""
        if self.free_amplitude:
            return amplitude_names(self.n_regions) + self.model.param_names
        return self.model.param_names

    @property
    def offset_k(self) -> FloatArray:
        """The constant c sum_p w_p(nu) in K, shape (n_freq,)."""
        return self._offset

    def columns(self, beta: FloatArray) -> FloatArray:
        """The region columns A_r(nu) exp(-beta_r x + k x^2) in K: (..., N) -> (..., N, n_freq).

        T_fg = sum_r a_r column_r + ``offset_k``; O(N n_freq) per vector.
        """
        e = np.exp(np.asarray(beta, dtype=float)[..., :, None] * -self._x)
        e *= self._scaled
        return e

    def __call__(self, coeffs: FloatArray) -> FloatArray:
        """T_fg in K, beta shape (..., N) -> (..., n_freq) (a new array); O(N n_freq) each.

        With free amplitudes ``coeffs`` is (a_1..a_N, beta_1..beta_N), shape (..., 2N).
        """
        b = np.asarray(coeffs, dtype=float)
        if self.free_amplitude:
            n = self.n_regions
            out = np.einsum("...r,...rf->...f", b[..., :n], self.columns(b[..., n:]))
            out += self._offset
            return out
        e = np.exp(b[..., :, None] * -self._x)
        e *= self._scaled
        out = e.sum(axis=-2)
        out += self._offset
        return out

    def jacobian(self, coeffs: FloatArray) -> FloatArray:
        """dT_fg/dbeta at beta (N,), shape (n_freq, N).

        With free amplitudes, dT_fg/d(a, beta) at (a, beta) (2N,), shape (n_freq, 2N).
        """
        if not self.free_amplitude:
            return self.templates.jacobian(coeffs)
        c = np.asarray(coeffs, dtype=float)
        n = self.n_regions
        cols = self.columns(c[n:])
        return np.concatenate([cols.T, (-self._x[None, :] * c[:n, None] * cols).T], axis=1)

    def least_squares(self, t_k: FloatArray, sigma_k: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Best-fit beta (N,) to the data ``t_k`` and its covariance (N, N), to first order.

        With free amplitudes, (a, beta) at a = 1 (2N,) and the betas' covariance with a held
        (the amplitudes' rows and columns zero).
        """
        fit = self.model.fit_result(self.freq_mhz, t_k, sigma_k)
        if not self.free_amplitude:
            return fit.coeffs, fit.cov
        n = self.n_regions
        cov = np.zeros((2 * n, 2 * n))
        cov[n:, n:] = fit.cov
        return np.concatenate([np.ones(n), fit.coeffs]), cov
