"""Configuration sections of the spectral models: 21 cm signal and foreground."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from eorinfer.config.core import setting
from eorinfer.utils.registry import foregrounds, signals


@dataclass(frozen=True)
class SignalConfig:
    """Global 21 cm signal model and its (injected) parameters."""

    model: str = setting(
        "tanh", doc="21 cm model: physical, tanh, gaussian, flattened_gaussian, none, an "
        "eorinfer.signal_models entry point or 'package.module:Name'")
    convention: Literal["ares", "consistent"] = setting(
        "ares", doc="physical model conventions (see eorinfer.signal.physical)")
    params: dict[str, float] = setting(default_factory=dict,
                                       doc="parameter values (unset = model defaults)")
    nuisance: bool = setting(False, doc="tanh model: add the nuisance parameters s_T, b_T "
                                        "(mK), s_nu, b_nu (MHz) to theta")
    parameterisation: Literal["direct", "xi"] = setting(
        "direct", doc="physical model: 'direct' (T_min, f_star, N_lw, f_X, N_ion, f_esc) or "
                      "'xi' (T_min, xi_LW, xi_X, xi_UV)")
    hmf_model: Literal["ST", "PS"] = setting(
        "ST", doc="physical model: halo mass function (Sheth-Tormen or Press-Schechter)")

    def check(self, prefix: str) -> None:
        """A built-in model name (free), or a plug-in that imports and keeps the contract."""
        signals.validate(self.model, f"{prefix}.model" if prefix else "model")


@dataclass(frozen=True)
class ForegroundConfig:
    """Foreground model."""

    model: str = setting(
        "logpoly", doc="foreground family: logpoly, linlog, edges_poly (sum a_i "
        "(nu/nu_0)^(beta + i)), edges_physical (the linearised EDGES physical form, degree 4), "
        "maxsmooth, regions (the sky in foreground.regions index regions through the beam), "
        "an eorinfer.foregrounds entry point or 'package.module:Name'")
    degree: int = setting(7, doc="polynomial degree n (n + 1 coefficients)", ge=0, le=15)
    ref_freq_mhz: float = setting(75.0, doc="reference frequency nu_0", unit="MHz", gt=0)
    beta: float = setting(-2.5, doc="spectral index of 'linlog' and the EDGES forms")
    regions: int = setting(1, doc="'regions': number N of spectral-index regions of the sky "
                           "(parameters beta_1..beta_N; see docs/regions.md)", ge=1, le=64)
    regions_amplitude: Literal["fixed", "free"] = setting(
        "fixed", doc="'regions': 'free' gives each region's beam-weighted template its own "
        "linear amplitude amp_r (prior [priors.amp_<r>], default normal 1 +- 0.1), integrated "
        "out analytically when likelihood.marginalise_foreground, else sampled; 'fixed': 1")
    regions_index_map: str | None = setting(
        None, doc="'regions': the index map the regions are cut from (a construction name or a "
        "HEALPix FITS of alpha, as sky.index_map); unset: the sky's own index")

    def check(self, prefix: str) -> None:
        """A built-in family name (free), or a plug-in that imports and keeps the contract."""
        foregrounds.validate(self.model, f"{prefix}.model" if prefix else "model")
