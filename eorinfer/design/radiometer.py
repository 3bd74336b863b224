"""The radiometer noise: the noise factor F(nu) and Delta_rel(nu).

sigma(nu) = T(nu) Delta_rel(nu), Delta_rel = F(nu) / sqrt(dnu tau) (Gu et al. 2023, Eq.
worst_delta_rel), with dnu = ``freqs.step_mhz`` (in Hz) and tau =
``observation.integration_days`` (in s). :class:`Radiometer` (the resolved settings) is the one
owner of both steps:

- :meth:`Radiometer.noise_factor` looks F up: ``noise.eta_max`` when set; else, from a design
  product (given, or the design.nc ``design.file`` names; its frequencies must cover the
  data): with ``noise.radiometer = "exact"`` (default) its exact ``noise_factor`` (sigma[S] /
  E[S_sky] from the voltage covariance, receiver noise included,
  :mod:`eorinfer.design.exact_noise`), with ``"appendix"`` the Appendix's ``eta_max``.
  Without a design, a single element (any beam kind except ``station``) has F = 1 + T_rcv / T
  (exact, T its sky spectrum) or 1 (appendix).
- :meth:`Radiometer.delta_rel` divides by sqrt(dnu tau) (:func:`eorinfer.design.noise.delta_rel`).

The configuration layer's :mod:`eorinfer.pipeline.assemble_noise` builds a :class:`Radiometer`
from a configuration (``noise_factor_for``, ``delta_rel_for``, ``relative_noise``).

The paper's numbers: eta_max = 2.5, tau = 10 days, dnu = 1 MHz give Delta_rel = 2.7e-6.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from eorinfer._typing import FloatArray
from eorinfer.config.inference import NoiseConfig
from eorinfer.design.noise import SECONDS_PER_DAY, delta_rel
from eorinfer.design.sky_covariance import ExactNoiseInputs
from eorinfer.errors import ConfigError
from eorinfer.products.design import DesignProduct, read_design


@dataclass(frozen=True)
class Radiometer:
    """The settings of the radiometer noise (resolved from a configuration).

    Attributes
    ----------
    noise : NoiseConfig
        The ``[noise]`` section (``eta_max``, ``radiometer``, ``receiver_temperature_k``).
    step_mhz : float
        Channel width dnu, MHz (``freqs.step_mhz``).
    integration_days : float
        Integration time tau, days (``observation.integration_days``).
    beam_kind : str
        ``beam.kind`` (a station beam needs a design or ``noise.eta_max``).
    design_file : str or None
        The design.nc ``design.file`` names (the default design, and the name in messages).
    exact : ExactNoiseInputs or None
        The settings of the exact noise, for a curve derived from a design's weights
        (``derive_missing``); None: such a curve cannot be derived.
    """

    noise: NoiseConfig
    step_mhz: float
    integration_days: float
    beam_kind: str
    design_file: str | os.PathLike[str] | None = None
    exact: ExactNoiseInputs | None = None

    def delta_rel(self, factor: ArrayLike, step_mhz: float | None = None) -> FloatArray:
        """Delta_rel(nu) = F(nu) / sqrt(dnu tau) for these channels and this integration.

        Parameters
        ----------
        factor : array_like, shape (n_freq,)
            Noise factor F (eta_max or the exact noise factor), dimensionless.
        step_mhz : float, optional
            Channel width in MHz instead of :attr:`step_mhz` (e.g. a measured spectrum's).

        Returns
        -------
        ndarray, shape (n_freq,)
        """
        dnu_hz = float(self.step_mhz if step_mhz is None else step_mhz) * 1e6
        tau_s = float(self.integration_days) * SECONDS_PER_DAY
        return np.atleast_1d(np.asarray(delta_rel(factor, dnu_hz, tau_s), float))

    def configured_design(self) -> DesignProduct | None:
        """The design product :attr:`design_file` names, or None."""
        return read_design(self.design_file) if self.design_file else None

    def _derived(self, design: DesignProduct, name: str) -> FloatArray:
        """The curve ``name`` computed from the design's weights and kept antennas."""
        from eorinfer.design.pruned import design_noise, eta_max_of

        if name == "eta_max":
            return eta_max_of(design, design.weights, design.kept)
        if self.exact is None:
            raise ConfigError("noise.radiometer", self.noise.radiometer,
                              f"a design with the exact {name}, or the exact-noise settings "
                              "to derive it from the weights")
        return np.asarray(design_noise(self.exact, design, design.weights, design.kept,
                                       design.freq_mhz)[name], float)

    def design_curve(self, design: DesignProduct, name: str, freq_mhz: FloatArray, *,
                     derive_missing: bool = False) -> FloatArray:
        """The design's ``name`` curve (``eta_max`` or ``noise_factor``) at ``freq_mhz``.

        Parameters
        ----------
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
            For a design without the curve (unless ``derive_missing``), or whose channels do
            not cover ``freq_mhz``.
        """
        freq = np.asarray(freq_mhz, float)
        src = self.design_file or "the design product"
        values = getattr(design, name)
        if derive_missing and (values is None or not np.all(np.isfinite(values))):
            values = self._derived(design, name)
        if values is None:
            raise ConfigError("noise.radiometer", self.noise.radiometer,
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

    def noise_factor(self, freq_mhz: FloatArray, t_k: FloatArray | None = None,
                     design: DesignProduct | None = None, *,
                     derive_missing: bool = False) -> FloatArray:
        """Noise factor F(nu) of the radiometer equation (see the module docstring).

        Parameters
        ----------
        freq_mhz : ndarray, shape (n_freq,)
        t_k : ndarray, shape (n_freq,), optional
            Sky spectrum of a single element (its antenna temperature), K, for the receiver
            term.
        design : DesignProduct, optional
            The design of a station beam (default: the one :attr:`design_file` names).
        derive_missing : bool
            Compute a curve the design lacks instead of raising (:meth:`design_curve`).

        Returns
        -------
        ndarray, shape (n_freq,)

        Raises
        ------
        ConfigError
            For a station beam without eta_max or design, or a design that cannot give F.
        """
        freq = np.asarray(freq_mhz, float)
        if self.noise.eta_max is not None:
            return np.full(freq.shape, float(self.noise.eta_max))
        exact = self.noise.radiometer == "exact"
        design = design if design is not None else self.configured_design()
        if design is not None:
            return self.design_curve(design, "noise_factor" if exact else "eta_max", freq,
                                     derive_missing=derive_missing)
        if self.beam_kind == "station":
            raise ConfigError("noise.eta_max", None, "a value, or design.file with eta_max, "
                              "for a station beam")
        if not exact or t_k is None:
            return np.ones(freq.shape)
        from eorinfer.design.exact_noise import receiver_temperature

        t_rcv = receiver_temperature(self.noise.receiver_temperature_k, freq)
        return 1.0 + t_rcv / np.asarray(t_k, float)

    def relative_noise(self, freq_mhz: FloatArray, t_k: FloatArray | None = None,
                       design: DesignProduct | None = None, *,
                       step_mhz: float | None = None) -> FloatArray:
        """Delta_rel(nu) = F(nu) / sqrt(dnu tau), shape (n_freq,).

        :meth:`noise_factor` then :meth:`delta_rel` (``step_mhz`` overrides dnu).
        """
        return self.delta_rel(self.noise_factor(freq_mhz, t_k, design), step_mhz)
