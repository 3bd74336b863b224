"""Figure of a fit to a measured spectrum: residuals with the posterior-predictive band."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer.utils.io import atomic_write_with


def plot_predictive(freq_mhz: np.ndarray, pp: Mapping[str, Any], path: str | os.PathLike[str],
                    flagged_mhz: list[float] | None = None, label: str = "") -> Path:
    """Residual T_obs - median model with the 68/95 % posterior-predictive bands (mK).

    Parameters
    ----------
    freq_mhz : ndarray, shape (n_freq,)
    pp : mapping
        From :func:`eorinfer.inference.residuals.posterior_predictive`.
    path : path
        PNG destination.
    flagged_mhz : list of float, optional
        Flagged channels, marked on the axis.
    label : str
        Sampler name for the title.

    Returns
    -------
    pathlib.Path
    """
    from matplotlib.figure import Figure

    model = np.asarray(pp["model_k"])
    med = np.median(model, axis=0)
    pred = (np.asarray(pp["predictive_k"]) - med[None, :]) * 1e3
    resid = np.asarray(pp["residual_k"]) * 1e3
    fig = Figure(figsize=(7.5, 4.2))
    ax = fig.subplots()
    for q, alpha in (((2.5, 97.5), 0.2), ((16, 84), 0.35)):
        lo, hi = np.percentile(pred, q, axis=0)
        ax.fill_between(freq_mhz, lo, hi, color="tab:blue", alpha=alpha,
                        label=f"posterior predictive {q[1] - q[0]:.0f} %")
    ax.plot(freq_mhz, resid, ".-", color="k", lw=0.7, ms=3, label="T_obs - median model")
    ax.axhline(0, color="0.5", lw=0.5)
    for f in flagged_mhz or []:
        ax.axvline(f, color="tab:red", lw=0.4, alpha=0.5)
    ax.set_xlabel("frequency [MHz]")
    ax.set_ylabel("residual [mK]")
    ax.set_title(f"{label} residuals: rms {pp['rms_k'] * 1e3:.3g} mK, chi^2/dof = "
                 f"{pp['chi2']:.1f}/{pp['dof']} = {pp['chi2_dof']:.2f}"
                 + (" (red: flagged channels)" if flagged_mhz else ""), fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return atomic_write_with(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
