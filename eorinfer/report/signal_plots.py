"""Figure of one global 21 cm signal: the spectrum with its turning points and histories.

Builds a :class:`matplotlib.figure.Figure` directly (no pyplot state) and saves it
atomically; the format follows the file suffix (png, pdf, svg).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from eorinfer.errors import ConfigError
from eorinfer.signal.base import NU21_MHZ, SignalOutput
from eorinfer.utils.io import atomic_write_with

_TEMPERATURES = ("T_K", "T_S", "T_gamma", "T_gas")
_FRACTIONS = ("Q", "x_i", "x_e", "x_HII")
PLOT_FORMATS = ("png", "pdf", "svg")


def _f2z(x: np.ndarray) -> np.ndarray:
    """freq (MHz) -> z for the secondary axis, safe at 0."""
    x = np.asarray(x, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return NU21_MHZ / np.where(x > 0, x, np.nan) - 1.0


def _z2f(z: np.ndarray) -> np.ndarray:
    """z -> freq (MHz) for the secondary axis, safe at z = -1."""
    z = np.asarray(z, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        return NU21_MHZ / np.where(z > -1, 1.0 + z, np.nan)


def _panels(histories: dict[str, np.ndarray]) -> list[tuple[str, tuple[str, ...]]]:
    panels = []
    if "J_alpha" in histories:
        panels.append(("J_alpha", ("J_alpha",)))
    temps = tuple(k for k in _TEMPERATURES if k in histories)
    if temps:
        panels.append(("temperature", temps))
    fracs = tuple(k for k in _FRACTIONS if k in histories)
    if fracs:
        panels.append(("fraction", fracs))
    return panels


def plot_signal(output: SignalOutput, path: str | os.PathLike[str], *,
                title: str | None = None) -> Path:
    """Draw delta T_b(nu) with B, C, D marked and, when present, the histories.

    Parameters
    ----------
    output : SignalOutput
        From :meth:`eorinfer.signal.base.SignalModel.evaluate`.
    path : path
        Output file; its suffix (``.png``, ``.pdf``, ``.svg``) sets the format.
    title : str, optional
        Figure title (e.g. the model name and parameters).

    Returns
    -------
    pathlib.Path
        The written file.

    Raises
    ------
    ConfigError
        For an unsupported file suffix.
    """
    from matplotlib.figure import Figure

    fmt = Path(path).suffix.lstrip(".").lower()
    if fmt not in PLOT_FORMATS:
        raise ConfigError("--plot", str(path), "a file name ending in " +
                          ", ".join(f".{f}" for f in PLOT_FORMATS))
    hist = {k: np.asarray(v) for k, v in output.histories.items()}
    panels = _panels(hist) if "z" in hist else []
    fig = Figure(figsize=(7.0, 3.2 + 2.2 * len(panels)), layout="constrained")
    axes = np.atleast_1d(fig.subplots(1 + len(panels), 1, squeeze=False)[:, 0])
    ax = axes[0]
    ax.plot(output.freq_mhz, output.dtb_mk, color="k", lw=1.5)
    ax.axhline(0.0, color="0.7", lw=0.8)
    for label, point in output.turning_points.items():
        if point is not None:
            ax.plot(*point, "o", color="C3", ms=5)
            ax.annotate(label, point, textcoords="offset points", xytext=(4, 6))
    ax.set_xlabel("frequency [MHz]")
    ax.set_ylabel(r"$\delta T_b$ [mK]")
    note = [] if output.tau_e is None else [rf"$\tau_e$ = {output.tau_e:.4f}"]
    if note:
        ax.text(0.98, 0.05, "  ".join(note), transform=ax.transAxes, ha="right")
    if title:
        ax.set_title(title)
    top = ax.secondary_xaxis("top", functions=(_f2z, _z2f))
    top.set_xlabel("redshift z")
    lo, hi = float(_f2z(output.freq_mhz.max())), float(_f2z(output.freq_mhz.min()))
    top.set_xticks([z for z in (6, 8, 10, 12, 15, 20, 25, 30, 40, 50) if lo <= z <= hi])
    for axis, (kind, keys) in zip(axes[1:], panels):
        for key in keys:
            axis.plot(hist["z"], hist[key], label=key)
        axis.set_xlim(hi, lo)
        axis.set_xlabel("redshift z")
        if kind == "J_alpha":
            axis.set_ylabel(r"$J_\alpha$ [$J_{21}$]")
        elif kind == "temperature":
            axis.set_yscale("log")
            axis.set_ylabel("temperature [K]")
            axis.legend(fontsize="small")
        else:
            axis.set_ylabel("fraction")
            axis.set_yscale("log")
            axis.set_ylim(1e-6, 2.0)
            axis.legend(fontsize="small")
    return atomic_write_with(path, lambda tmp: fig.savefig(tmp, format=fmt, dpi=110))
