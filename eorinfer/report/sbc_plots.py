"""The SBC rank-ECDF-difference figure with its simultaneous band.

For ``n`` ranks on 0..n_post the ECDF at threshold k = 1..n_post is F_k = c_k / n, c_k the
number of ranks below k; under calibration n F_k ~ Binomial(n, z_k) with z_k = k / (n_post + 1).
The verdict of :mod:`eorinfer.pipeline.sbc_verdict` calls a parameter calibrated when every
threshold has ``2 min(P(X <= c_k), P(X >= c_k)) >= gamma``, gamma the adjusted pointwise level
of the simultaneous band (Saeilynoja, Buerkner & Vehtari 2022) stored in the verdict rows as
``ecdf_gamma``. :func:`ecdf_band` turns that same gamma and that same rule into the band's
edges, so the figure's band is the verdict's band: the ECDF difference leaves the drawn band
exactly where the verdict flags it.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.utils.io import atomic_write_with

#: ``gid`` of the lines drawn in every panel (tests and tools find them by it)
GID_DIFF, GID_LOWER, GID_UPPER = "ecdf_difference", "band_lower", "band_upper"


def ecdf_band(n: int, n_post: int, gamma: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The simultaneous band of the rank ECDF as ECDF minus uniform.

    Parameters
    ----------
    n : int
        Number of ranks (SBC draws that were ranked), >= 1.
    n_post : int
        Posterior draws per fit (ranks run 0..n_post).
    gamma : float
        Adjusted pointwise level (``ecdf_gamma`` of the verdict rows), in (0, 1].

    Returns
    -------
    z : ndarray, shape (n_post,)
        Fractional rank thresholds k / (n_post + 1), k = 1..n_post.
    lower, upper : ndarray, shape (n_post,)
        The band's edges in ECDF minus z: the smallest and largest count c with
        ``2 min(P(X <= c), P(X >= c)) >= gamma`` for X ~ Binomial(n, z), over n, minus z.
    """
    from scipy import stats

    k = np.arange(1, n_post + 1)
    z = k / (n_post + 1)
    c = np.arange(n + 1)[:, None]
    inside = 2 * np.minimum(stats.binom.cdf(c, n, z), stats.binom.sf(c - 1, n, z)) >= gamma
    lo = np.argmax(inside, axis=0)
    hi = n - np.argmax(inside[::-1], axis=0)
    return z, lo / n - z, hi / n - z


def ecdf_difference(ranks: np.ndarray, n_post: int) -> tuple[FloatArray, FloatArray]:
    """ECDF of ``ranks`` minus uniform at the thresholds k = 1..n_post.

    Parameters
    ----------
    ranks : ndarray of int, shape (n,)
    n_post : int

    Returns
    -------
    z : ndarray, shape (n_post,)
    difference : ndarray, shape (n_post,)
        c_k / n - z_k, c_k the number of ranks below k.
    """
    r = np.sort(np.asarray(ranks).ravel())
    k = np.arange(1, n_post + 1)
    z = k / (n_post + 1)
    return z, np.searchsorted(r, k, side="left") / max(r.size, 1) - z


def rank_ecdf_figure(ranks: Mapping[str, np.ndarray], n_post: int, gamma: float, *,
                     title: str = "", band_level: float | None = None) -> Any:
    """One panel per parameter: the rank ECDF minus uniform, its simultaneous band shaded.

    Parameters
    ----------
    ranks : mapping of str -> ndarray of int, shape (n,)
        Ranks of each parameter (0..n_post), all of the same length n.
    n_post : int
    gamma : float
        Adjusted pointwise level of the band (the verdict's ``ecdf_gamma``).
    title : str
    band_level : float, optional
        Simultaneous coverage of the band (for the legend), e.g. 0.99.

    Returns
    -------
    matplotlib.figure.Figure
        Each panel has three lines found by ``gid``: :data:`GID_DIFF` (the ECDF difference),
        :data:`GID_LOWER` and :data:`GID_UPPER` (the band's edges), all on the x values z.
    """
    from matplotlib.figure import Figure

    names = list(ranks)
    ncols = min(3, max(len(names), 1))
    nrows = max(1, -(-len(names) // ncols))
    fig = Figure(figsize=(3.3 * ncols, 2.7 * nrows + 0.5), layout="constrained")
    axes = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False)).ravel()
    level = f"{100 * band_level:.1f} % " if band_level is not None else ""
    for ax, name in zip(axes, names, strict=False):
        r = np.asarray(ranks[name])
        z, lower, upper = ecdf_band(r.size, n_post, gamma)
        _, diff = ecdf_difference(r, n_post)
        ax.fill_between(z, lower, upper, step="post", color="C0", alpha=0.2, lw=0,
                        label=f"{level}simultaneous band")
        ax.plot(z, lower, drawstyle="steps-post", color="C0", lw=0.6, gid=GID_LOWER)
        ax.plot(z, upper, drawstyle="steps-post", color="C0", lw=0.6, gid=GID_UPPER)
        ax.plot(z, diff, drawstyle="steps-post", color="k", lw=1.2, gid=GID_DIFF,
                label="ECDF - uniform")
        ax.axhline(0.0, color="0.5", lw=0.6)
        out = bool(np.any(diff < lower - 1e-12) or np.any(diff > upper + 1e-12))
        ax.set_title(f"{name}{' (leaves the band)' if out else ''}", fontsize=9)
        ax.set_xlabel("fractional rank")
        ax.set_ylabel("ECDF difference")
    for ax in axes[len(names):]:
        ax.set_axis_off()
    if names:
        axes[0].legend(fontsize=7, loc="lower left")
    if title:
        fig.suptitle(title, fontsize=10)
    return fig


def plot_rank_ecdf(ranks: Mapping[str, np.ndarray], n_post: int, gamma: float,
                   path: str | os.PathLike[str], *, title: str = "",
                   band_level: float | None = None) -> Path:
    """Draw :func:`rank_ecdf_figure` and save it atomically as PNG at ``path``."""
    fig = rank_ecdf_figure(ranks, n_post, gamma, title=title, band_level=band_level)
    return atomic_write_with(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
