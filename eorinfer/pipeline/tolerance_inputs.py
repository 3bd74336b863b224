"""Inputs of the tolerance study: the design, its channels and the drift-scan simulator.

Without ``design.file`` the study runs on a small analytic design,
:func:`gaussian_taper_design`.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.beam.base import Beam
from eorinfer.config import AnalysisConfig
from eorinfer.errors import ConfigError
from eorinfer.geometry import C_LIGHT_M_S
from eorinfer.products.design import DesignProduct


def gaussian_taper_design(size: int, spacing_m: float, freq_mhz: FloatArray,
                          theta_b_deg: float = 15.0) -> DesignProduct:
    """A small analytic design: s x s grid, real inverse-DFT weights of a Gaussian beam.

    The beam P ~ exp(-u^2 / (2 sigma_u^2)) in u = sin(theta) has the amplitude
    exp(-u^2 / (4 sigma_u^2)), whose inverse Fourier transform is a Gaussian taper
    w(r) = exp(-(2 pi sigma_u r / lambda)^2) (r the antenna's distance from the centre), with
    sigma_u = sin(theta_b). w(0, 0) = 1. This is a test design, not an optimised one.

    Parameters
    ----------
    size : int
        Odd grid size s.
    spacing_m : float
        Grid spacing in m.
    freq_mhz : ndarray, shape (n_freq,)
        Channels in MHz.
    theta_b_deg : float
        Target width in zenith angle, deg.

    Returns
    -------
    DesignProduct
    """
    if size < 1 or size % 2 != 1:
        raise ConfigError("array.size", size, "an odd integer >= 1")
    if spacing_m <= 0:
        raise ConfigError("array.spacing_m", spacing_m, "a value > 0 m")
    freq = np.atleast_1d(np.asarray(freq_mhz, dtype=float))
    half = size // 2
    p, q = np.meshgrid(np.arange(-half, half + 1), np.arange(-half, half + 1), indexing="ij")
    p, q = p.ravel(), q.ravel()
    x, y = spacing_m * p.astype(float), spacing_m * q.astype(float)
    lam = C_LIGHT_M_S / (freq * 1e6)
    sig_u = np.sin(np.radians(theta_b_deg))
    r2 = x**2 + y**2
    weights = np.exp(-((2 * np.pi * sig_u) ** 2) * r2[None, :] / lam[:, None] ** 2)
    return DesignProduct(freq_mhz=freq, weights=weights, x_m=x, y_m=y,
                         kept=np.ones(p.size, bool), eta_max=np.full(freq.size, np.nan),
                         p=p, q=q, layout="grid", size=size, spacing_m=spacing_m,
                         optimizer="idft-gaussian-taper")


def study_design(cfg: AnalysisConfig, freq: FloatArray) -> DesignProduct:
    """``design.file`` if set, else the analytic Gaussian-taper grid; checked against ``freqs``."""
    if cfg.design.file is not None:
        from eorinfer.products.design import read_design

        design = read_design(cfg.design.file)
    else:
        design = gaussian_taper_design(cfg.array.size, cfg.array.spacing_m, freq,
                                       cfg.design.theta_b_deg)
    return design


def check_channels(design: DesignProduct, freq: FloatArray) -> None:
    """Raise a ConfigError unless every channel of ``freq`` (MHz) is one of the design's."""
    missing = [f for f in freq if not np.any(np.abs(design.freq_mhz - f) < 1e-6)]
    if missing:
        raise ConfigError("freqs", [float(freq[0]), float(freq[-1])],
                          f"channels of the design (it lacks {missing[:3]} MHz)")


def drift_simulator(cfg: AnalysisConfig, freq: FloatArray) -> Callable[[Beam], FloatArray]:
    """beam -> drift-scan spectrum (K) on the configured sky and site.

    The 24 h average, shape (n_freq,); with ``likelihood.lst_bins`` = K >= 2 the K LST bins
    of the simulator (:func:`eorinfer.drift.drift_lst` with ``observation.
    lst_samples_per_bin`` instants per bin), shape (K, n_freq).
    """
    from eorinfer.drift import drift_average, drift_lst
    from eorinfer.sky import make_sky

    sky = make_sky(cfg.sky)
    n_bins = int(cfg.likelihood.lst_bins)

    def simulate_fn(beam: Beam) -> FloatArray:
        return drift_average(beam, sky, freq, cfg.site.latitude_deg)

    def simulate_lst(beam: Beam) -> FloatArray:
        return drift_lst(beam, sky, freq, cfg.site.latitude_deg, n_bins,
                         samples_per_bin=cfg.observation.lst_samples_per_bin)[1]

    return simulate_lst if n_bins >= 2 else simulate_fn
