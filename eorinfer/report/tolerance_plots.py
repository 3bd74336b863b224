"""Figure of the instrument-tolerance study: bias against error level, per error kind.

Built on :class:`matplotlib.figure.Figure` directly (no pyplot state), saved atomically.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer.utils.io import atomic_write_with

_LABELS = {"gain": "gain amplitude rms", "phase": "phase rms (rad)",
           "cable": "cable length rms (m)", "pattern": "element-pattern rms",
           "bandpass": "spectrum calibration rms"}


def plot_tolerance(rows: Sequence[Mapping[str, Any]], summary: Sequence[Mapping[str, Any]],
                   path: str | os.PathLike[str], *, threshold: float = 1.0,
                   dof: int | None = None, title: str = "") -> Path:
    """Bias of the recovered 21 cm signal against instrument error level.

    Top row: max over the fitted quantities of |bias| / posterior sd for every draw (dots) and
    the median over draws (line), one panel per error kind, with the threshold drawn; the
    first level where the median crosses it is marked. Bottom row: chi^2 of the noiseless fit
    (the systematic misfit) with the number of degrees of freedom for reference.

    Parameters
    ----------
    rows : sequence of dict
        ``ToleranceResult.rows``.
    summary : sequence of dict
        ``ToleranceResult.summary``.
    path : path
        PNG to write.
    threshold : float
        Threshold in posterior sd.
    dof : int, optional
        Degrees of freedom of the fit.
    title : str
        Figure title.

    Returns
    -------
    pathlib.Path
    """
    from matplotlib.figure import Figure

    kinds = list(dict.fromkeys(s["kind"] for s in summary))
    if not kinds:
        raise ValueError("plot_tolerance: empty summary")
    fig = Figure(figsize=(3.2 * len(kinds), 5.6), layout="constrained")
    axes = fig.subplots(2, len(kinds), squeeze=False)
    floor = 1e-6
    for j, kind in enumerate(kinds):
        ax, ax2 = axes[0, j], axes[1, j]
        srows = [s for s in summary if s["kind"] == kind and s["level"] > 0]
        drows = [r for r in rows if r["kind"] == kind and r["level"] > 0]
        if srows:
            lv = np.array([s["level"] for s in srows])
            med = np.array([s["median_max_abs_z"] for s in srows])
            ax.scatter([r["level"] for r in drows],
                       np.maximum([r["max_abs_z"] for r in drows], floor), s=10, alpha=0.5,
                       color="C0")
            ax.plot(lv, np.maximum(med, floor), "o-", color="C1", label="median")
            cross = lv[med > threshold]
            if cross.size:
                ax.axvline(cross.min(), color="C3", ls=":", label=f"line: {cross.min():g}")
            ax2.scatter([r["level"] for r in drows],
                        np.maximum([r["chi2"] for r in drows], floor), s=10, color="C2")
            ax2.plot(lv, np.maximum([s["median_chi2"] for s in srows], floor), "o-", color="C2")
            for a in (ax, ax2):
                a.set_xlim(lv.min() / 3, lv.max() * 3)
                a.set_xscale("log")
        ax.axhline(threshold, color="k", lw=0.8, ls="--", label=f"{threshold:g} sd")
        ax.set_yscale("log")
        ax.set_title(kind)
        ax.set_ylabel("max |bias| / sd" if j == 0 else "")
        ax.legend(fontsize=7)
        if dof is not None:
            ax2.axhline(dof, color="k", lw=0.8, ls="--", label=f"dof = {dof}")
            ax2.legend(fontsize=7)
        ax2.set_yscale("log")
        ax2.set_xlabel(_LABELS.get(kind, kind))
        ax2.set_ylabel("chi2 (noiseless fit)" if j == 0 else "")
    if title:
        fig.suptitle(title, fontsize=9)
    return atomic_write_with(path, lambda tmp: fig.savefig(tmp, format="png", dpi=110))
