"""Figures of the NEC element: E-/H-plane profiles and the element's frequency behaviour.

The first is the paper's element figure; the second shows zenith gain, half-power widths and
input impedance against frequency.

The profiles reuse :func:`eorinfer.report.simulate_plots.plot_beam_profiles`. Figures are built
on :class:`matplotlib.figure.Figure` directly and saved atomically.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.utils.io import atomic_write_with


def _save(fig: Any, path: str | os.PathLike[str]) -> Path:
    return atomic_write_with(path, lambda tmp: fig.savefig(tmp, format="png", dpi=120))


def half_power_width_deg(theta_deg: FloatArray, gain: FloatArray) -> FloatArray:
    """Full width at half maximum of zenith-peaked profiles, deg.

    Parameters
    ----------
    theta_deg : ndarray, shape (n_theta,)
        Zenith angles from 0, increasing.
    gain : ndarray, shape (n_freq, n_theta)
        Linear power along one plane.

    Returns
    -------
    ndarray, shape (n_freq,)
        2 x the zenith angle where the power first falls to half its zenith value (linear
        interpolation); NaN if it never does.
    """
    g = np.asarray(gain, float)
    out = np.full(g.shape[0], np.nan)
    for i, row in enumerate(g / g[:, :1]):
        below = np.nonzero(row < 0.5)[0]
        if below.size and below[0] > 0:
            j = below[0]
            t = (row[j - 1] - 0.5) / (row[j - 1] - row[j])
            out[i] = 2 * (theta_deg[j - 1] + t * (theta_deg[j] - theta_deg[j - 1]))
    return out


def plot_element_profiles(beam: Any, freqs: Sequence[float], path: str | os.PathLike[str],
                          title: str | None = None) -> Path:
    """E-plane (east-west, along the dipoles) and H-plane profiles of an element, in dB.

    Parameters
    ----------
    beam : Beam
        The element (e.g. :class:`eorinfer.beam.lpda.LPDABeam`).
    freqs : sequence of float
        Frequencies in MHz, one curve each.
    path : path
        PNG to write.
    title : str, optional
        Default: the beam label.

    Returns
    -------
    pathlib.Path
    """
    from eorinfer.report.simulate_plots import plot_beam_profiles

    fig = plot_beam_profiles(beam, np.asarray(freqs, float), title=title)
    return _save(fig, path)


def plot_element_spectrum(pattern: Any, path: str | os.PathLike[str],
                          title: str = "") -> Path:
    """Zenith gain, E-/H-plane half-power widths and input impedance against frequency.

    Parameters
    ----------
    pattern : NecPattern
        Full-azimuth grid pattern (:func:`eorinfer.beam.lpda.lpda_pattern`), phi from 0 to 360.
    path : path
        PNG to write.
    title : str
        Figure title.

    Returns
    -------
    pathlib.Path
    """
    from matplotlib.figure import Figure

    freq = np.asarray(pattern.freq_mhz, float)
    theta = np.asarray(pattern.theta_deg, float)
    phi = np.asarray(pattern.phi_deg, float)
    j_e = int(np.argmin(np.abs(phi - 0.0)))
    j_h = int(np.argmin(np.abs(phi - 90.0)))
    g = np.asarray(pattern.gain, float)
    zen_db = 10 * np.log10(np.maximum(g[:, 0, 0], 1e-30))
    fwhm_e = half_power_width_deg(theta, g[:, :, j_e])
    fwhm_h = half_power_width_deg(theta, g[:, :, j_h])
    z = np.asarray(pattern.impedance_ohm)
    fig = Figure(figsize=(10.0, 3.2), layout="constrained")
    ax1, ax2, ax3 = fig.subplots(1, 3)
    ax1.plot(freq, zen_db, "k-")
    ax1.set_ylabel("zenith gain [dBi]")
    ax2.plot(freq, fwhm_e, label="E-plane")
    ax2.plot(freq, fwhm_h, label="H-plane")
    ax2.set_ylabel("half-power width [deg]")
    ax2.legend(fontsize=7)
    ax3.plot(freq, z.real, label="R")
    ax3.plot(freq, z.imag, label="X")
    ax3.set_ylabel("input impedance [ohm]")
    ax3.set_yscale("symlog", linthresh=10.0)
    ax3.legend(fontsize=7)
    for ax in (ax1, ax2, ax3):
        ax.set_xlabel("frequency [MHz]")
        ax.grid(alpha=0.3)
    if title:
        fig.suptitle(title, fontsize=9)
    return _save(fig, path)
