"""Figures of the end-to-end pipeline: chromaticity residuals, SBC ranks and coverage.

Every function builds a :class:`matplotlib.figure.Figure` directly (no pyplot state) and
saves it atomically as PNG.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.foreground.chromaticity import chromaticity_residuals  # noqa: F401 (re-export)
from eorinfer.foreground.logpoly import fit_logpoly
from eorinfer.utils.io import atomic_write_with


def _save(fig: object, path: str | os.PathLike[str]) -> Path:
    return atomic_write_with(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))


def _figure(nrows: int, ncols: int, size: tuple[float, float]) -> tuple[object, np.ndarray]:
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False))
    return fig, axes


def _scaled(residual_k: FloatArray) -> tuple[FloatArray, str]:
    peak = float(np.max(np.abs(residual_k))) if residual_k.size else 0.0
    if peak >= 1.0:
        return residual_k, "K"
    if peak >= 1e-5:
        return residual_k * 1e3, "mK"
    return residual_k * 1e6, "uK"


def plot_chromaticity(freq_mhz: FloatArray, spectra_k: Mapping[str, FloatArray],
                      path: str | os.PathLike[str], degrees: Sequence[int] = (3, 7)) -> Path:
    """The paper's chromaticity figure: residuals of degree-n fits, element against array.

    One row per spectrum (e.g. the single element and the designed array on the same sky),
    one column per degree; each panel's unit (K, mK, uK) follows its own residual, and its
    rms is written in the panel title.

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
        Frequencies, MHz.
    spectra_k : mapping of str -> ndarray, shape (n_freq,)
        Antenna temperatures, K.
    path : path
        PNG file to write.
    degrees : sequence of int

    Returns
    -------
    pathlib.Path
    """
    labels = list(spectra_k)
    fig, axes = _figure(len(labels), len(degrees), (4.2 * len(degrees), 2.6 * len(labels)))
    for i, label in enumerate(labels):
        for j, deg in enumerate(degrees):
            fit = fit_logpoly(freq_mhz, spectra_k[label], int(deg))
            res, unit = _scaled(fit.residual_k)
            ax = axes[i, j]
            ax.plot(freq_mhz, res, "-", lw=1.2)
            ax.axhline(0.0, color="0.6", lw=0.6)
            rms, runit = _scaled(np.array([fit.rms_k]))
            ax.set_title(f"{label}, degree {deg}: rms {rms[0]:.3g} {runit}", fontsize=9)
            ax.set_ylabel(f"residual [{unit}]")
            if i == len(labels) - 1:
                ax.set_xlabel("frequency [MHz]")
    return _save(fig, path)


def plot_rank_histograms(ranks: Mapping[str, np.ndarray], n_post: int,
                         path: str | os.PathLike[str], n_bins: int = 10,
                         title: str = "") -> Path:
    """SBC rank histograms with the 99 % band of a uniform histogram.

    Parameters
    ----------
    ranks : mapping of str -> ndarray of int, shape (n_draws,)
        Rank of the true value among ``n_post`` posterior draws, per parameter.
    n_post : int
        Posterior draws per fit (ranks are 0..n_post).
    path : path
    n_bins : int
    title : str

    Returns
    -------
    pathlib.Path
    """
    from scipy import stats

    names = list(ranks)
    ncol = min(4, len(names))
    nrow = int(np.ceil(len(names) / ncol))
    fig, axes = _figure(nrow, ncol, (3.2 * ncol, 2.4 * nrow))
    for k, ax in enumerate(axes.ravel()):
        if k >= len(names):
            ax.set_visible(False)
            continue
        r = np.asarray(ranks[names[k]])
        edges = np.linspace(0, n_post + 1, n_bins + 1)
        ax.hist(r, bins=edges, color="C0", alpha=0.8)
        expect = r.size / n_bins
        lo, hi = stats.binom.ppf([0.005, 0.995], r.size, 1.0 / n_bins)
        ax.axhspan(lo, hi, color="0.85", zorder=0)
        ax.axhline(expect, color="k", lw=0.8)
        ax.set_title(names[k], fontsize=9)
        ax.set_xlabel("rank")
    if title:
        fig.suptitle(title)
    return _save(fig, path)


def plot_coverage(levels: Sequence[float], coverage: Mapping[str, Sequence[float]],
                  errors: Mapping[str, Sequence[float]], path: str | os.PathLike[str],
                  title: str = "") -> Path:
    """Empirical coverage of central credible intervals against nominal, per parameter.

    Parameters
    ----------
    levels : sequence of float
        Nominal levels, e.g. (0.68, 0.95).
    coverage, errors : mapping of str -> sequence of float
        Empirical coverage and its binomial standard error, per parameter, at each level.
    path : path
    title : str

    Returns
    -------
    pathlib.Path
    """
    fig, axes = _figure(1, 1, (5.0, 4.0))
    ax = axes[0, 0]
    lv = np.asarray(levels, float)
    ax.plot([0, 1], [0, 1], "k--", lw=0.8)
    for k, name in enumerate(coverage):
        off = (k - len(coverage) / 2) * 0.004
        ax.errorbar(lv + off, coverage[name], yerr=errors[name], fmt="o", ms=4, label=name)
    ax.set_xlim(0.5, 1.0)
    ax.set_ylim(0.4, 1.02)
    ax.set_xlabel("nominal coverage")
    ax.set_ylabel("empirical coverage")
    ax.legend(fontsize=7, ncol=2)
    if title:
        ax.set_title(title)
    return _save(fig, path)


def plot_stage_times(times: Sequence[tuple[str, float]], path: str | os.PathLike[str]) -> Path:
    """Horizontal bar chart of the wall time of every stage, s."""
    fig, axes = _figure(1, 1, (5.5, 0.4 * len(times) + 1.2))
    ax = axes[0, 0]
    names = [t[0] for t in times]
    ax.barh(names, [t[1] for t in times], color="C2")
    ax.invert_yaxis()
    ax.set_xlabel("wall time [s]")
    return _save(fig, path)


def plot_eta_max(freq_mhz: FloatArray, eta: FloatArray, path: str | os.PathLike[str],
                 label: str = "") -> Path:
    """eta_max(nu) of the kept antennas (Appendix, Eq. eta_max)."""
    fig, axes = _figure(1, 1, (5.0, 3.2))
    ax = axes[0, 0]
    ax.plot(freq_mhz, eta, "o-", ms=2.5)
    ax.set_xlabel("frequency [MHz]")
    ax.set_ylabel(r"$\eta_{\max}$")
    if label:
        ax.set_title(label, fontsize=9)
    return _save(fig, path)


def plot_weight_maps(p: np.ndarray, q: np.ndarray, freq_mhz: FloatArray, weights: FloatArray,
                     path: str | os.PathLike[str], n_panels: int = 4) -> Path:
    """Antenna weights on the (p, q) grid at ``n_panels`` channels across the band."""
    size = int(np.max(np.abs(p))) * 2 + 1
    idx = np.unique(np.linspace(0, len(freq_mhz) - 1, n_panels).round().astype(int))
    fig, axes = _figure(1, len(idx), (3.0 * len(idx), 2.9))
    vmax = float(np.max(np.abs(weights[idx])))
    for ax, i in zip(axes[0], idx, strict=False):
        grid = np.full((size, size), np.nan)
        grid[np.asarray(q) + size // 2, np.asarray(p) + size // 2] = weights[i]
        im = ax.imshow(grid, origin="lower", cmap="RdBu_r", vmin=-vmax, vmax=vmax,
                       extent=(-size / 2, size / 2, -size / 2, size / 2))
        ax.set_title(f"{freq_mhz[i]:.0f} MHz", fontsize=9)
        ax.set_xlabel("p (east)")
    axes[0, 0].set_ylabel("q (north)")
    fig.colorbar(im, ax=axes[0, -1], shrink=0.8, label="weight")
    return _save(fig, path)


def plot_layout(x_m: FloatArray, y_m: FloatArray, kept: np.ndarray,
                path: str | os.PathLike[str]) -> Path:
    """Antenna layout: kept (filled) and removed (open) antennas after pruning."""
    fig, axes = _figure(1, 1, (4.2, 4.2))
    ax = axes[0, 0]
    kept = np.asarray(kept, bool)
    ax.plot(x_m[~kept], y_m[~kept], "o", mfc="none", mec="0.6", label="removed")
    ax.plot(x_m[kept], y_m[kept], "o", color="C3", label=f"kept ({int(kept.sum())})")
    ax.set_aspect("equal")
    ax.set_xlabel("east [m]")
    ax.set_ylabel("north [m]")
    ax.legend(fontsize=8, loc="upper right")
    return _save(fig, path)
