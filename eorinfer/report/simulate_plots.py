"""Figures of the instrument simulator: spectra, residuals and beam profiles.

The spectrum with its log-polynomial residuals, and E-/H-plane beam profiles (the paper's
element and array-beam figures).

Only :mod:`eorinfer.report` imports matplotlib; figures are built on
:class:`matplotlib.figure.Figure` directly (no pyplot state) and saved atomically.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.foreground.logpoly import fit_logpoly
from eorinfer.utils.io import atomic_write_with


def plot_spectrum(freq_mhz: FloatArray, t_k: FloatArray, *, degrees: Sequence[int] = (3, 7),
                  title: str = "", t_lst_k: FloatArray | None = None,
                  lst_hours: FloatArray | None = None) -> Any:
    """Spectrum and the residuals of degree-n fits of (ln nu, ln T).

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    t_k : ndarray, shape (n_freq,)
        24 h average antenna temperature in K.
    degrees : sequence of int
        Polynomial degrees; one residual panel each (skipped when n_freq <= degree + 1).
    title : str
        Figure title (e.g. sky and beam labels).
    t_lst_k : ndarray, shape (n_lst, n_freq), optional
        LST-resolved spectra, drawn thin behind the average.
    lst_hours : ndarray, shape (n_lst,), optional
        Their LSTs (for the colour scale).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    freq = np.asarray(freq_mhz, float)
    t = np.asarray(t_k, float)
    usable = [d for d in degrees if freq.size > d + 1]
    fig = Figure(figsize=(7.0, 2.6 * (1 + len(usable))), constrained_layout=True)
    axes = fig.subplots(1 + len(usable), 1, sharex=True, squeeze=False)[:, 0]
    ax = axes[0]
    if t_lst_k is not None:
        import matplotlib as mpl

        cmap = mpl.colormaps["twilight"]
        hours = np.arange(len(t_lst_k)) if lst_hours is None else np.asarray(lst_hours)
        for h, row in zip(hours, np.asarray(t_lst_k)):
            ax.plot(freq, row, lw=0.5, color=cmap((h % 24) / 24.0), alpha=0.7)
    ax.plot(freq, t, "k-", lw=1.5, label="24 h average")
    ax.set_yscale("log")
    ax.set_ylabel("T_ant [K]")
    ax.legend(loc="upper right")
    if title:
        ax.set_title(title, fontsize=9)
    for ax, deg in zip(axes[1:], usable):
        fit = fit_logpoly(freq, t, deg)
        res = fit.residual_k
        scale, unit = (1e3, "mK") if np.max(np.abs(res)) < 1.0 else (1.0, "K")
        ax.plot(freq, res * scale, "o-", ms=2.5, lw=0.8)
        ax.axhline(0.0, color="0.6", lw=0.6)
        ax.set_ylabel(f"residual [{unit}]")
        ax.set_title(f"degree-{deg} log-polynomial fit: rms {fit.rms_k * scale:.3g} {unit}",
                     fontsize=9)
    axes[-1].set_xlabel("frequency [MHz]")
    return fig


def _plane_directions(theta_rad: FloatArray, azimuth_rad: float) -> FloatArray:
    """Unit vectors at zenith angles theta (may be negative) in the plane of one azimuth."""
    az = azimuth_rad + np.where(theta_rad < 0, np.pi, 0.0)
    th = np.abs(theta_rad)
    return np.stack([np.sin(th) * np.cos(az), np.sin(th) * np.sin(az), np.cos(th)], axis=-1)


def beam_profiles(beam: Any, freq_mhz: FloatArray, theta_deg: FloatArray | None = None
                  ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """E-plane (east-west) and H-plane (north-south) cuts of a beam, in dB of its peak.

    Parameters
    ----------
    beam : Beam
        Any :class:`eorinfer.beam.base.Beam`.
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies in MHz.
    theta_deg : ndarray, shape (n_theta,), optional
        Zenith angles, negative towards west / south (default -89.5..89.5 deg).

    Returns
    -------
    theta_deg : ndarray, shape (n_theta,)
    e_plane_db, h_plane_db : ndarray, shape (n_freq, n_theta)
        10 log10(P / max P) with the maximum over both cuts at each frequency.
    """
    theta = np.linspace(-89.5, 89.5, 359) if theta_deg is None else np.asarray(theta_deg, float)
    freq = np.atleast_1d(np.asarray(freq_mhz, float))
    e = beam.power(freq, _plane_directions(np.radians(theta), 0.0))
    h = beam.power(freq, _plane_directions(np.radians(theta), np.pi / 2))
    peak = np.maximum(e.max(axis=1), h.max(axis=1))[:, None]
    tiny = np.finfo(float).tiny
    return theta, 10 * np.log10(np.maximum(e / peak, tiny)), 10 * np.log10(
        np.maximum(h / peak, tiny))


def plot_beam_profiles(beam: Any, freqs: Sequence[float] | FloatArray, *,
                       theta_deg: FloatArray | None = None, floor_db: float = -60.0,
                       title: str | None = None) -> Any:
    """E-plane and H-plane profiles in dB, one curve per frequency (the paper's element figure).

    Parameters
    ----------
    beam : Beam
        The beam to draw.
    freqs : sequence of float
        Frequencies in MHz.
    theta_deg : ndarray, optional
        Zenith angles (see :func:`beam_profiles`).
    floor_db : float
        Lower limit of the dB axis.
    title : str, optional
        Figure title (default the beam label).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    theta, e_db, h_db = beam_profiles(beam, np.asarray(freqs, float), theta_deg)
    fig = Figure(figsize=(9.0, 3.6), constrained_layout=True)
    axes = fig.subplots(1, 2, sharey=True)
    for ax, prof, name in zip(axes, (e_db, h_db), ("E-plane (east-west)",
                                                   "H-plane (north-south)")):
        for f, row in zip(np.atleast_1d(freqs), prof):
            ax.plot(theta, row, lw=1.0, label=f"{f:g} MHz")
        ax.set_title(name, fontsize=9)
        ax.set_xlabel("zenith angle [deg]")
        ax.set_ylim(floor_db, 3.0)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("P / P_max [dB]")
    axes[1].legend(fontsize=7, loc="lower center")
    fig.suptitle(title if title is not None else getattr(beam, "label", ""), fontsize=9)
    return fig


def save_figure(fig: Any, path: str | os.PathLike[str], dpi: int = 120) -> Path:
    """Save a figure atomically (format from the suffix)."""
    return atomic_write_with(path, lambda tmp: fig.savefig(tmp, dpi=dpi))
