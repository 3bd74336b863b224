"""Figure of a pruned layout: kept vs removed antennas on the grid, and the uv coverage."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from eorinfer.utils.io import atomic_write_with


def pruning_figure(p: ArrayLike, q: ArrayLike, kept: ArrayLike, title: str = "") -> object:
    """Two panels: the grid (kept filled, removed open) and the baseline-vector coverage.

    Parameters
    ----------
    p, q : array_like of int, shape (n_ant,)
        Grid indices of the full layout.
    kept : array_like of bool, shape (n_ant,)
        Kept antennas.
    title : str
        Figure title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    from eorinfer.design.baselines import grid_frame, pair_counts

    frame = grid_frame(p, q)
    k = np.asarray(kept, bool)
    fig = Figure(figsize=(10, 4.6), constrained_layout=True)
    ax_grid, ax_uv = fig.subplots(1, 2)
    ax_grid.scatter(frame.p[~k], frame.q[~k], s=30, facecolors="none", edgecolors="0.6",
                    label=f"removed ({int((~k).sum())})")
    ax_grid.scatter(frame.p[k], frame.q[k], s=40, color="C3", label=f"kept ({int(k.sum())})")
    ax_grid.set_aspect("equal")
    ax_grid.set_xlabel("p (east, grid units)")
    ax_grid.set_ylabel("q (north, grid units)")
    ax_grid.legend(loc="upper center", bbox_to_anchor=(0.5, -0.13), ncol=2, fontsize=8)
    ax_grid.set_title("antennas")

    r = pair_counts(frame, k).astype(float)
    full = pair_counts(frame) > 0
    img = np.where(full, r, np.nan)
    cp, cq = frame.centre
    extent = (-cp - 0.5, cp + 0.5, -cq - 0.5, cq + 0.5)
    from matplotlib.colors import LogNorm

    im = ax_uv.imshow(img.T, origin="lower", extent=extent, cmap="viridis", interpolation="none",
                      norm=LogNorm(vmin=1, vmax=max(2.0, float(np.nanmax(img)))))
    missing = full & (r == 0)
    if missing.any():
        mp, mq = np.nonzero(missing)
        ax_uv.scatter(mp - cp, mq - cq, marker="x", color="red", s=12, label="missing")
        ax_uv.legend(loc="upper right", fontsize=8)
    ax_uv.set_aspect("equal")
    ax_uv.set_xlabel("dp")
    ax_uv.set_ylabel("dq")
    ax_uv.set_title("kept pairs r(k) per baseline vector")
    fig.colorbar(im, ax=ax_uv, label="r(k) (log scale)")
    if title:
        fig.suptitle(title)
    return fig


def save_pruning_figure(path: str | os.PathLike[str], p: ArrayLike, q: ArrayLike,
                        kept: ArrayLike, title: str = "") -> Path:
    """Write :func:`pruning_figure` to ``path`` atomically (format from the suffix).

    Parameters
    ----------
    path : path
        Destination, e.g. ``pruning.png``.
    p, q, kept, title
        As for :func:`pruning_figure`.

    Returns
    -------
    pathlib.Path
    """
    fig = pruning_figure(p, q, kept, title)
    return atomic_write_with(path, lambda tmp: fig.savefig(tmp, dpi=120))
