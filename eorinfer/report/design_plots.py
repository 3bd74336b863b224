"""Figures of an array design: weight maps, E/H-plane beam profiles, eta_max(nu), layout.

Every function returns a :class:`matplotlib.figure.Figure` built without pyplot (no global
state); :func:`write_design_figures` saves the four of them atomically.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.geometry import C_LIGHT_M_S
from eorinfer.utils.io import atomic_write_with


def _figure(width: float, height: float) -> Any:
    from matplotlib.figure import Figure

    return Figure(figsize=(width, height), layout="constrained")


def pick_channels(freq_mhz: FloatArray, n: int = 4) -> np.ndarray:
    """Indices of ``n`` channels spread evenly over the band (the paper shows 50/70/90/110)."""
    f = np.asarray(freq_mhz, float)
    want = np.linspace(f.min(), f.max(), min(n, f.size))
    return np.unique([int(np.argmin(np.abs(f - w))) for w in want])


def plot_weight_maps(product: Any, channels: np.ndarray | None = None) -> Any:
    """Weight maps at (by default) four channels.

    Grid layouts are drawn as s x s images (p east, q north); arbitrary layouts as scatter
    plots coloured by weight.

    Parameters
    ----------
    product : DesignProduct
    channels : ndarray of int, optional
        Channel indices (default :func:`pick_channels`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    idx = pick_channels(product.freq_mhz) if channels is None else np.asarray(channels)
    fig = _figure(3.2 * len(idx) + 0.8, 3.4)
    axes = fig.subplots(1, len(idx), squeeze=False)[0]
    w = np.asarray(product.weights)
    lim = float(np.max(np.abs(w[idx]))) or 1.0
    image = None
    for ax, i in zip(axes, idx):
        if product.p is not None and product.q is not None:
            p, q = np.asarray(product.p), np.asarray(product.q)
            grid = np.full((q.max() - q.min() + 1, p.max() - p.min() + 1), np.nan)
            grid[q - q.min(), p - p.min()] = w[i]
            image = ax.imshow(grid, origin="lower", cmap="RdBu_r", vmin=-lim, vmax=lim,
                              extent=(p.min() - 0.5, p.max() + 0.5, q.min() - 0.5,
                                      q.max() + 0.5))
            ax.set_xlabel("p (east)")
            ax.set_ylabel("q (north)")
        else:
            image = ax.scatter(product.x_m, product.y_m, c=w[i], cmap="RdBu_r", vmin=-lim,
                               vmax=lim, s=12)
            ax.set_aspect("equal")
            ax.set_xlabel("x (m, east)")
            ax.set_ylabel("y (m, north)")
        ax.set_title(f"{product.freq_mhz[i]:g} MHz")
    if image is not None:
        fig.colorbar(image, ax=list(axes), label="weight (w_ref = 1)", shrink=0.85)
    return fig


def beam_profiles(product: Any, element: Any, freq_index: int, plane: str,
                  zenith_deg: FloatArray) -> FloatArray:
    """Normalised station beam P/P(zenith) along a principal plane, shape (n_angle,).

    ``plane`` is ``"E"`` (the x-z plane, east-west) or ``"H"`` (the y-z plane, north-south);
    negative zenith angles are the west / south half.
    """
    th = np.deg2rad(np.asarray(zenith_deg, float))
    if plane == "E":
        n = np.stack([np.sin(th), np.zeros_like(th), np.cos(th)], 1)
    else:
        n = np.stack([np.zeros_like(th), np.sin(th), np.cos(th)], 1)
    f = float(product.freq_mhz[freq_index])
    k = 2 * np.pi * f * 1e6 / C_LIGHT_M_S
    phase = k * (np.outer(n[:, 0], product.x_m) + np.outer(n[:, 1], product.y_m))
    ga = np.exp(1j * phase) @ np.asarray(product.weights[freq_index], float)
    zen = np.array([[0.0, 0.0, 1.0]])
    g2 = element.power(np.array([f]), n)[0]
    g2z = element.power(np.array([f]), zen)[0, 0]
    ga_z = float(np.sum(product.weights[freq_index]))
    return g2 * np.abs(ga) ** 2 / (g2z * ga_z**2)


def plot_beam_profiles(product: Any, element: Any, channels: np.ndarray | None = None,
                       theta_b_deg: float | None = None) -> Any:
    """E- and H-plane profiles of the normalised station beam in dB (the paper's Fig. 5).

    Parameters
    ----------
    product : DesignProduct
    element : Beam
        The element pattern used in the design.
    channels : ndarray of int, optional
    theta_b_deg : float, optional
        Draw the Gaussian target of this width.

    Returns
    -------
    matplotlib.figure.Figure
    """
    idx = pick_channels(product.freq_mhz) if channels is None else np.asarray(channels)
    za = np.linspace(-89.5, 89.5, 359)
    fig = _figure(10, 4)
    axes = fig.subplots(1, 2, sharey=True)
    for ax, plane in zip(axes, ("E", "H")):
        for i in idx:
            pw = beam_profiles(product, element, int(i), plane, za)
            ax.plot(za, 10 * np.log10(np.maximum(pw, 1e-12)),
                    label=f"{product.freq_mhz[i]:g} MHz")
        if theta_b_deg:
            ax.plot(za, 10 * np.log10(np.maximum(np.exp(-0.5 * (za / theta_b_deg) ** 2),
                                                 1e-12)), "k--", lw=1, label="target")
        ax.set_title(f"{plane}-plane")
        ax.set_xlabel("zenith angle (deg)")
        ax.set_ylim(-80, 3)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("P / P(zenith) (dB)")
    axes[1].legend(fontsize=8)
    return fig


def plot_eta_max(product: Any) -> Any:
    """Noise factors against frequency, with the per-channel worst sidelobe deviation.

    eta_max (the Appendix's approximation) and, when the design carries them, the exact noise
    factor and the sky efficiency.
    """
    fig = _figure(6, 4)
    ax = fig.subplots()
    eta = np.asarray(product.eta_max, float)
    if np.any(np.isfinite(eta)):
        ax.plot(product.freq_mhz, eta, "o-", ms=3, label="eta_max (Appendix approximation)")
        ax.set_ylabel("noise factor")
    else:
        ax.text(0.5, 0.5, "eta_max not computed", ha="center", transform=ax.transAxes)
    exact = getattr(product, "noise_factor", None)
    if exact is not None:
        ax.plot(product.freq_mhz, exact, "s-", ms=3, label="exact noise factor")
        ax.plot(product.freq_mhz, product.sky_efficiency, "^--", ms=3,
                label="sky efficiency epsilon")
        if np.nanmax(exact) / max(np.nanmin(exact), 1e-300) > 100:
            ax.set_yscale("log")
        ax.legend(fontsize=7)
    ax.set_xlabel("frequency (MHz)")
    ax2 = ax.twinx()
    ax2.plot(product.freq_mhz, product.max_dev_db, "r.", ms=4)
    ax2.set_ylabel("worst deviation outside main lobe (dB)", color="r")
    ax.grid(alpha=0.3)
    return fig


def plot_layout(product: Any) -> Any:
    """The layout, kept antennas (measured) in blue and removed ones in red."""
    fig = _figure(5, 5)
    ax = fig.subplots()
    kept = np.asarray(product.kept, bool)
    ax.scatter(product.x_m[kept], product.y_m[kept], c="tab:blue", s=30,
               label=f"kept ({int(kept.sum())})")
    if np.any(~kept):
        ax.scatter(product.x_m[~kept], product.y_m[~kept], c="tab:red", s=30, marker="x",
                   label=f"removed ({int((~kept).sum())})")
    ax.set_aspect("equal")
    ax.set_xlabel("x (m, east)")
    ax.set_ylabel("y (m, north)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.12), ncol=2, fontsize=8)
    ax.set_title(f"{product.layout}: {product.n_antennas} antennas")
    return fig


def _save(fig: Any, path: Path) -> Path:
    return atomic_write_with(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))


def write_design_figures(product: Any, outdir: str | os.PathLike[str], *, element: Any,
                         theta_b_deg: float | None = None) -> list[Path]:
    """Write ``weights.png``, ``beam_profiles.png``, ``eta_max.png`` and ``layout.png``.

    Parameters
    ----------
    product : DesignProduct
    outdir : path
    element : Beam
    theta_b_deg : float, optional
        Target width to draw (default: read from the product's settings).

    Returns
    -------
    list of pathlib.Path
    """
    out = Path(outdir)
    if theta_b_deg is None:
        design = product.settings.get("design", {}) if isinstance(product.settings, dict) else {}
        if design.get("target", "gaussian") == "gaussian":
            theta_b_deg = design.get("theta_b_deg")
    figs = {"weights.png": plot_weight_maps(product),
            "beam_profiles.png": plot_beam_profiles(product, element, theta_b_deg=theta_b_deg),
            "eta_max.png": plot_eta_max(product), "layout.png": plot_layout(product)}
    return [_save(fig, out / name) for name, fig in figs.items()]
