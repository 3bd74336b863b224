"""The radiometer noise of a configuration: the noise factor F(nu) and Delta_rel(nu).

sigma(nu) = T(nu) Delta_rel(nu), Delta_rel = F(nu) / sqrt(dnu tau) (Gu et al. 2023, Eq.
worst_delta_rel), with dnu = ``freqs.step_mhz`` (in Hz) and tau =
``observation.integration_days`` (in s). This module is the one owner of both steps:

- :func:`noise_factor_for` looks F up: ``noise.eta_max`` when set; else, from a design
  product (given, or the design.nc ``design.file`` names; its frequencies must cover the
  data): with ``noise.radiometer = "exact"`` (default) its exact ``noise_factor`` (sigma[S] /
  E[S_sky] from the voltage covariance, receiver noise included,
  :mod:`eorinfer.design.exact_noise`), with ``"appendix"`` the Appendix's ``eta_max``.
  Without a design, a single element (any beam kind except ``station``) has F = 1 + T_rcv / T
  (exact, T its sky spectrum) or 1 (appendix).
- :func:`delta_rel_for` divides by sqrt(dnu tau) (:func:`eorinfer.design.noise.delta_rel`).

The paper's numbers: eta_max = 2.5, tau = 10 days, dnu = 1 MHz give Delta_rel = 2.7e-6.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np
from numpy.typing import ArrayLike

from eorinfer._typing import FloatArray
from eorinfer.design.noise import SECONDS_PER_DAY, delta_rel
from eorinfer.errors import ConfigError
from eorinfer.products.design import DesignProduct, read_design

if TYPE_CHECKING:
    from eorinfer.config.design import ArrayConfig, DesignConfig
    from eorinfer.config.inference import NoiseConfig
    from eorinfer.config.simulate import (
        BeamConfig,
        FreqsConfig,
        ObservationConfig,
        SiteConfig,
        SkyConfig,
    )


class RadiometerSections(Protocol):
    """The sections the radiometer noise reads (a whole configuration has them).

    ``freqs.step_mhz``, ``observation.integration_days``, ``noise``, ``beam.kind`` and
    ``design.file``; a curve derived from a design's weights (``derive_missing``) reads the
    exact-noise sections too (``sky``, ``site``, ``design.nside``, ``array``,
    :meth:`~eorinfer.design.sky_covariance.ExactNoiseInputs.from_sections`).
    """

    @property
    def freqs(self) -> FreqsConfig: ...  # noqa: D102
    @property
    def observation(self) -> ObservationConfig: ...  # noqa: D102
    @property
    def noise(self) -> NoiseConfig: ...  # noqa: D102
    @property
    def beam(self) -> BeamConfig: ...  # noqa: D102
    @property
    def design(self) -> DesignConfig: ...  # noqa: D102
    @property
    def sky(self) -> SkyConfig: ...  # noqa: D102
    @property
    def site(self) -> SiteConfig: ...  # noqa: D102
    @property
    def array(self) -> ArrayConfig: ...  # noqa: D102


def delta_rel_for(cfg: RadiometerSections, factor: ArrayLike,
                  step_mhz: float | None = None) -> FloatArray:
    """Delta_rel(nu) = F(nu) / sqrt(dnu tau) for the channels and integration of ``cfg``.

    Parameters
    ----------
    cfg : RadiometerSections
        ``freqs.step_mhz`` (dnu) and ``observation.integration_days`` (tau).
    factor : array_like, shape (n_freq,)
        Noise factor F (eta_max or the exact noise factor), dimensionless.
    step_mhz : float, optional
        Channel width in MHz instead of ``freqs.step_mhz`` (e.g. a measured spectrum's).

    Returns
    -------
    ndarray, shape (n_freq,)
    """
    dnu_hz = float(cfg.freqs.step_mhz if step_mhz is None else step_mhz) * 1e6
    tau_s = float(cfg.observation.integration_days) * SECONDS_PER_DAY
    return np.atleast_1d(np.asarray(delta_rel(factor, dnu_hz, tau_s), float))


def configured_design(cfg: RadiometerSections) -> DesignProduct | None:
    """The design product ``design.file`` names, or None."""
    return read_design(cfg.design.file) if cfg.design.file else None


def _derived(cfg: RadiometerSections, design: DesignProduct, name: str) -> FloatArray:
    """The curve ``name`` computed from the design's weights and kept antennas."""
    from eorinfer.design.pruned import design_noise, eta_max_of

    if name == "eta_max":
        return eta_max_of(design, design.weights, design.kept)
    from eorinfer.design.sky_covariance import ExactNoiseInputs

    inputs = ExactNoiseInputs.from_sections(cfg.sky, cfg.site, cfg.beam, cfg.noise, cfg.design,
                                            cfg.array)
    return np.asarray(design_noise(inputs, design, design.weights, design.kept,
                                   design.freq_mhz)[name], float)


def design_curve(cfg: RadiometerSections, design: DesignProduct, name: str, freq_mhz: FloatArray,
                 *, derive_missing: bool = False) -> FloatArray:
    """The design's ``name`` curve (``eta_max`` or ``noise_factor``) at ``freq_mhz``.

    Parameters
    ----------
    cfg : RadiometerSections
    design : DesignProduct
    name : {"eta_max", "noise_factor"}
    freq_mhz : ndarray, shape (n_freq,)
        Interpolated linearly between the design's channels.
    derive_missing : bool
        Compute a curve the product lacks (or has NaN in) from its weights, instead of
        raising.

    Raises
    ------
    ConfigError
        For a design without the curve (unless ``derive_missing``), or whose channels do not
        cover ``freq_mhz``.
    """
    freq = np.asarray(freq_mhz, float)
    src = cfg.design.file or "the design product"
    values = getattr(design, name)
    if derive_missing and (values is None or not np.all(np.isfinite(values))):
        values = _derived(cfg, design, name)
    if values is None:
        raise ConfigError("noise.radiometer", cfg.noise.radiometer,
                          f"'appendix', or a design with the exact {name} ({src} predates "
                          "it: run eorinfer design again)")
    f_d = np.asarray(design.freq_mhz, float)
    eta = np.asarray(values, float)
    good = np.isfinite(eta)
    tol = 1e-6 * max(1.0, float(np.max(np.abs(f_d))))
    if not np.any(good) or freq.min() < f_d[good].min() - tol or \
            freq.max() > f_d[good].max() + tol:
        lo, hi = (f_d[good].min(), f_d[good].max()) if np.any(good) else (np.nan, np.nan)
        raise ConfigError("design.file", str(src),
                          f"a design whose {name} covers the data, {freq.min():g}-"
                          f"{freq.max():g} MHz (it covers {lo:g}-{hi:g} MHz)")
    return np.interp(freq, f_d[good], eta[good])


def noise_factor_for(cfg: RadiometerSections, freq_mhz: FloatArray, t_k: FloatArray | None = None,
                     design: DesignProduct | None = None, *,
                     derive_missing: bool = False) -> FloatArray:
    """Noise factor F(nu) of the radiometer equation (see the module docstring).

    Parameters
    ----------
    cfg : RadiometerSections
        ``noise.eta_max``, ``noise.radiometer``, ``noise.receiver_temperature_k``,
        ``beam.kind`` and ``design.file``.
    freq_mhz : ndarray, shape (n_freq,)
    t_k : ndarray, shape (n_freq,), optional
        Sky spectrum of a single element (its antenna temperature), for the receiver term.
    design : DesignProduct, optional
        The design of a station beam (default: the one ``design.file`` names).
    derive_missing : bool
        Compute a curve the design lacks instead of raising (:func:`design_curve`).

    Returns
    -------
    ndarray, shape (n_freq,)

    Raises
    ------
    ConfigError
        For a station beam without eta_max or design, or a design that cannot give F.
    """
    freq = np.asarray(freq_mhz, float)
    if cfg.noise.eta_max is not None:
        return np.full(freq.shape, float(cfg.noise.eta_max))
    exact = cfg.noise.radiometer == "exact"
    design = design if design is not None else configured_design(cfg)
    if design is not None:
        return design_curve(cfg, design, "noise_factor" if exact else "eta_max", freq,
                            derive_missing=derive_missing)
    if cfg.beam.kind == "station":
        raise ConfigError("noise.eta_max", None, "a value, or design.file with eta_max, for "
                          "a station beam")
    if not exact or t_k is None:
        return np.ones(freq.shape)
    from eorinfer.design.exact_noise import receiver_temperature

    t_rcv = receiver_temperature(cfg.noise.receiver_temperature_k, freq)
    return 1.0 + t_rcv / np.asarray(t_k, float)


def relative_noise(cfg: RadiometerSections, freq_mhz: FloatArray, t_k: FloatArray | None = None,
                   design: DesignProduct | None = None, *,
                   step_mhz: float | None = None) -> FloatArray:
    """Delta_rel(nu) = F(nu) / sqrt(dnu tau), shape (n_freq,).

    :func:`noise_factor_for` then :func:`delta_rel_for` (``step_mhz`` overrides dnu).
    """
    return delta_rel_for(cfg, noise_factor_for(cfg, freq_mhz, t_k, design), step_mhz)
