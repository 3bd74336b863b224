"""The design objective, Eq. fobj, in a fast matrix form with its analytic Jacobian.

Normalisation (stated once, used by every optimiser so that objectives are comparable)
-------------------------------------------------------------------------------------
The station beam is P(n) = |g(n)|^2 |G_a(n)|^2 (element power times array factor power) and
is normalised to its zenith value,

    P~(n) = P(n) / P(zenith),   P(zenith) = |g(z)|^2 (sum_i w_i)^2,

and the target P_hat is normalised to 1 at the zenith as well. The objective of one channel is

    f(w) = sum_k Omega_k [P~(n_k; w) - P_hat(n_k)]^2     (sr),

a sum over HEALPix pixels of the upper hemisphere, Omega_k = 4 pi / N_pix (times the number of
mirror images when the quadrant fold below is used). It is Eq. fobj evaluated on the grid, and
it is invariant to a common scale of the weights, so fixing w(0,0) = 1 loses nothing.

Matrix form
-----------
With w = w_fixed + M theta (see :mod:`eorinfer.design.layouts`) and phases
phi_ka = 2 pi nu / c (x_a n_x,k + y_a n_y,k), Re G_a = C theta + c0 and Im G_a = S theta + s0
with C = cos(phi) M, S = sin(phi) M. For point-symmetric weights S = 0 and G_a is the cosine
sum of Eq. array_gain_grid_real. The Jacobian of the residual
r_k = sqrt(Omega_k) (P~_k - P_hat_k) is

    dr/dtheta = sqrt(Omega) [2 g2 (u C + v S) / (g2z c^2) - 2 P~ cz / c],

u = Re G_a, v = Im G_a, c = sum_i w_i, cz = column sums of M.

Quadrant fold
-------------
When the weights are symmetric under x -> -x and y -> -y separately (``grid`` and ``line``
layouts) and the element power is too, P is, and the sum needs only the pixels with
n_x >= 0, n_y >= 0 weighted by their number of mirror images (HEALPix is mirror symmetric):
an exact 4x saving that every optimiser shares.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.design.layouts import Layout
from eorinfer.geometry import C_LIGHT_M_S


@dataclass(frozen=True, eq=False)
class PixelSet:
    """Directions and integration weights of the objective sum.

    Attributes
    ----------
    n : ndarray, shape (n_pix, 3)
        Unit vectors (east, north, up).
    omega : ndarray, shape (n_pix,)
        Solid angle each pixel stands for, sr.
    """

    n: FloatArray
    omega: FloatArray

    @property
    def zenith_angle_rad(self) -> FloatArray:
        """Zenith angles in rad, shape (n_pix,)."""
        return np.arccos(np.clip(self.n[:, 2], -1.0, 1.0))


def full_pixels(n: FloatArray, domega_sr: float) -> PixelSet:
    """All pixels with equal weights (no fold)."""
    n = np.asarray(n, float)
    return PixelSet(n=n, omega=np.full(len(n), float(domega_sr)))


def fold_quadrant(n: FloatArray, domega_sr: float) -> tuple[PixelSet, np.ndarray]:
    """Fold mirror-image pixels (|n_x|, |n_y|, n_z) into one quadrant.

    Parameters
    ----------
    n : ndarray, shape (n_pix, 3)
        Hemisphere directions.
    domega_sr : float
        Solid angle of one pixel, sr.

    Returns
    -------
    PixelSet
        Representative pixels (those with n_x >= 0, n_y >= 0) and their multiplicity times
        ``domega_sr``.
    index : ndarray of int, shape (n_rep,)
        Index into ``n`` of each representative.
    """
    n = np.asarray(n, float)
    key = np.round(np.stack([np.abs(n[:, 0]), np.abs(n[:, 1]), n[:, 2]], 1), 9)
    _, first, counts = np.unique(key, axis=0, return_index=True, return_counts=True)
    rep = n[first]
    rep = np.stack([np.abs(rep[:, 0]), np.abs(rep[:, 1]), rep[:, 2]], 1)
    return PixelSet(n=rep, omega=counts * float(domega_sr)), first


@dataclass(frozen=True, eq=False)
class ChannelProblem:
    """Eq. fobj for one channel in matrix form (see the module docstring).

    Attributes
    ----------
    freq_mhz : float
        Channel frequency, MHz.
    cmat : ndarray, shape (n_pix, n_free)
        Re G_a = cmat theta + c0.
    c0 : ndarray, shape (n_pix,)
    smat : ndarray, shape (n_pix, n_free) or None
        Im G_a = smat theta + s0 (None for point-symmetric weights).
    s0 : ndarray, shape (n_pix,) or None
    cz : ndarray, shape (n_free,)
        G_a(zenith) = cz . theta + c0z.
    c0z : float
    g2 : ndarray, shape (n_pix,)
        Element power |g|^2 at the pixels (any scale).
    g2z : float
        Element power at the zenith (same scale).
    target : ndarray, shape (n_pix,)
        P_hat at the pixels, 1 at the zenith.
    sqrt_omega : ndarray, shape (n_pix,)
        Square root of the pixel solid angles, sr^(1/2).
    zenith_angle_rad : ndarray, shape (n_pix,)
    """

    freq_mhz: float
    cmat: FloatArray
    c0: FloatArray
    smat: FloatArray | None
    s0: FloatArray | None
    cz: FloatArray
    c0z: float
    g2: FloatArray
    g2z: float
    target: FloatArray
    sqrt_omega: FloatArray
    zenith_angle_rad: FloatArray

    @property
    def n_free(self) -> int:
        """Number of free parameters."""
        return int(self.cmat.shape[1])

    def beam(self, theta: FloatArray) -> FloatArray:
        """Normalised station beam P~ = P / P(zenith).

        Parameters
        ----------
        theta : ndarray, shape (n_free,) or (n_batch, n_free)

        Returns
        -------
        ndarray, shape (n_pix,) or (n_batch, n_pix)
        """
        theta = np.asarray(theta, float)
        u = theta @ self.cmat.T + self.c0
        amp = u * u
        if self.smat is not None:
            v = theta @ self.smat.T + self.s0
            amp = amp + v * v
        c = theta @ self.cz + self.c0z
        return self.g2 * amp / (self.g2z * np.asarray(c)[..., None] ** 2)

    def residuals(self, theta: FloatArray) -> FloatArray:
        """r = sqrt(Omega) (P~ - P_hat), shape (n_pix,) (or (n_batch, n_pix))."""
        return self.sqrt_omega * (self.beam(theta) - self.target)

    def objective(self, theta: FloatArray) -> FloatArray | float:
        """Eq. fobj: sum of squared residuals, sr; vectorised over a leading batch axis."""
        r = self.residuals(theta)
        return np.einsum("...k,...k->...", r, r)

    def jacobian(self, theta: FloatArray) -> FloatArray:
        """Analytic d r / d theta, shape (n_pix, n_free)."""
        theta = np.asarray(theta, float)
        u = self.cmat @ theta + self.c0
        c = float(self.cz @ theta + self.c0z)
        scale = self.sqrt_omega * self.g2 / (self.g2z * c * c)
        jac = (2 * scale * u)[:, None] * self.cmat
        amp = u * u
        if self.smat is not None:
            v = self.smat @ theta + self.s0
            jac += (2 * scale * v)[:, None] * self.smat
            amp = amp + v * v
        ptil = self.g2 * amp / (self.g2z * c * c)
        jac -= (2 * self.sqrt_omega * ptil / c)[:, None] * self.cz[None, :]
        return jac

    def max_dev_db(self, theta: FloatArray, main_lobe_db: float = -20.0) -> float:
        """Worst |P~ - P_hat| outside the main lobe, in dB (10 log10).

        The main lobe is where the target exceeds ``main_lobe_db`` (the pixels nearer the
        zenith than the first such crossing).
        """
        dev = np.abs(self.beam(theta) - self.target)
        level = 10 ** (main_lobe_db / 10)
        inside = self.target >= level
        edge = self.zenith_angle_rad[~inside].min() if np.any(~inside) else np.inf
        outside = self.zenith_angle_rad >= edge
        if not np.any(outside):
            return float("-inf")
        return float(10 * np.log10(max(dev[outside].max(), 1e-300)))


def phases(layout: Layout, freq_mhz: float, n: FloatArray) -> FloatArray:
    """phi = 2 pi nu / c (x n_x + y n_y), shape (n_pix, n_ant), rad."""
    k = 2 * np.pi * freq_mhz * 1e6 / C_LIGHT_M_S
    n = np.asarray(n, float)
    return k * (np.outer(n[:, 0], layout.x_m) + np.outer(n[:, 1], layout.y_m))


def build_problem(layout: Layout, freq_mhz: float, pixels: PixelSet, g2: FloatArray,
                  g2z: float, target: FloatArray) -> ChannelProblem:
    """Assemble :class:`ChannelProblem` for one channel.

    Parameters
    ----------
    layout : Layout
    freq_mhz : float
        Channel frequency, MHz.
    pixels : PixelSet
        Directions and weights of the sum.
    g2 : ndarray, shape (n_pix,)
        Element power at ``pixels.n``.
    g2z : float
        Element power at the zenith (same scale, > 0).
    target : ndarray, shape (n_pix,)
        Target power at ``pixels.n`` (1 at the zenith).

    Returns
    -------
    ChannelProblem
    """
    phi = phases(layout, freq_mhz, pixels.n)
    m = layout.expansion()
    wf = layout.fixed()
    cos = np.cos(phi)
    smat = s0 = None
    if not layout.symmetric:
        sin = np.sin(phi)
        smat, s0 = sin @ m, sin @ wf
    return ChannelProblem(freq_mhz=float(freq_mhz), cmat=cos @ m, c0=cos @ wf, smat=smat, s0=s0,
                          cz=m.sum(axis=0), c0z=float(wf.sum()),
                          g2=np.asarray(g2, float), g2z=float(g2z),
                          target=np.asarray(target, float), sqrt_omega=np.sqrt(pixels.omega),
                          zenith_angle_rad=pixels.zenith_angle_rad)


def array_factor(layout: Layout, weights: FloatArray, freq_mhz: float,
                 n: FloatArray) -> np.ndarray:
    """Brute-force complex array factor G_a = sum_i w_i exp(i phi_i) (Eq. array_gain_grid).

    Parameters
    ----------
    layout : Layout
    weights : ndarray, shape (n_ant,)
    freq_mhz : float
    n : ndarray, shape (n_dir, 3)

    Returns
    -------
    ndarray of complex, shape (n_dir,)
    """
    return np.exp(1j * phases(layout, freq_mhz, n)) @ np.asarray(weights, float)


def eta2_full(layout: Layout, weights: FloatArray) -> float:
    """eta_max^2 of the full (unpruned) array, for the optional design penalty.

    With every antenna kept, r(k) = |B(k)|, and eta_max^2 = sum_k R(k)^2 / r(k) / R(0)^2 over
    all baseline vectors k (the k = 0 term is the 1/N of DESIGN.md), R(k) = sum_{B(k)} w_i w_j.
    Baselines are grouped by their vector rounded to 1 mm, so arbitrary layouts work too.

    Parameters
    ----------
    layout : Layout
    weights : ndarray, shape (n_ant,)

    Returns
    -------
    float
    """
    w = np.asarray(weights, float)
    dx = np.round(1000 * (layout.x_m[:, None] - layout.x_m[None, :])).astype(np.int64).ravel()
    dy = np.round(1000 * (layout.y_m[:, None] - layout.y_m[None, :])).astype(np.int64).ravel()
    _, inv, counts = np.unique(np.stack([dx, dy], 1), axis=0, return_inverse=True,
                               return_counts=True)
    r = np.bincount(inv.ravel(), weights=np.outer(w, w).ravel())
    return float(np.sum(r * r / counts) / np.sum(w * w) ** 2)
