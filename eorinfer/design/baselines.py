"""Baseline vectors and redundant-baseline groups, for grids and for arbitrary positions.

Counting conventions
--------------------
An s x s grid has antennas at integer indices (p, q), p, q in -(s-1)/2..(s-1)/2. A *directed*
baseline vector of the ordered pair (i, j) is k = (p_i - p_j, q_i - q_j); it takes
(2s - 1)^2 values, of which (2s - 1)^2 - 1 are non-zero (624 for s = 13). Up to sign there
are ((2s - 1)^2 - 1) / 2 = 2s(s - 1) non-zero *undirected* vectors (312 for s = 13); with the
zero vector (the auto-correlations) that makes 2s(s - 1) + 1 = **313** for s = 13, the number
quoted for the paper's array. A pair (i, j) measures k and its conjugate (j, i) measures -k, so
"every directed vector is present" and "every undirected vector is present" are the same
condition, and the zero vector is present as long as one antenna is kept.

Grids are handled as boolean masks on their bounding box (shape (L_p, L_q)); the number of
ordered pairs per directed vector is then the 2-D autocorrelation of the mask, an array of
shape (2 L_p - 1, 2 L_q - 1) whose centre element is the zero vector. Any integer layout works
(the square grid, the 1 x s line, a grid with holes).

Arbitrary positions (not on a grid) are redundant only where position differences coincide:
:func:`position_groups` rounds each difference to a tolerance and groups equal ones, so for a
random layout every baseline is its own group.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from eorinfer.errors import ConfigError, InputError
from eorinfer.geometry import PositionGroups, position_groups  # noqa: F401 (re-exported)


def grid_indices(size: int) -> tuple[np.ndarray, np.ndarray]:
    """Grid indices of the s x s grid in the paper's linear order.

    The paper's linear index is ``i = (p + (s-1)/2) s + q + (s-1)/2``: p varies slowest.

    Parameters
    ----------
    size : int
        Grid size s (odd, >= 3).

    Returns
    -------
    p, q : ndarray of int, shape (s*s,)
    """
    check_grid_size(size)
    h = (size - 1) // 2
    p, q = np.meshgrid(np.arange(-h, h + 1), np.arange(-h, h + 1), indexing="ij")
    return p.ravel().astype(np.int64), q.ravel().astype(np.int64)


def check_grid_size(size: object, field: str = "grid") -> int:
    """Validate a grid size: an odd integer >= 3.

    Parameters
    ----------
    size : object
        The value given.
    field : str
        Name used in the error message.

    Returns
    -------
    int
    """
    if isinstance(size, bool) or not isinstance(size, int | np.integer) or size < 3 \
            or size % 2 == 0:
        raise ConfigError(field, size, "an odd integer >= 3 (the grid size s)")
    return int(size)


def n_distinct_baselines(size: int, *, directed: bool = False, include_zero: bool = True) -> int:
    """Number of distinct baseline vectors of the full s x s grid.

    Parameters
    ----------
    size : int
        Grid size s.
    directed : bool
        Count k and -k separately.
    include_zero : bool
        Count the zero vector (auto-correlations).

    Returns
    -------
    int
        313 for s = 13 with the defaults; 624 directed non-zero; 312 undirected non-zero.
    """
    nonzero = (2 * size - 1) ** 2 - 1
    n = nonzero if directed else nonzero // 2
    return n + (1 if include_zero else 0)


@dataclass(frozen=True)
class GridFrame:
    """Integer antenna indices placed on their bounding box.

    Attributes
    ----------
    p, q : ndarray of int, shape (n_ant,)
        Grid indices of the antennas (any distinct integers).
    ip, iq : ndarray of int, shape (n_ant,)
        Row / column of each antenna in the bounding box (``p - p.min()``, ``q - q.min()``).
    shape : tuple of int
        Bounding-box shape (L_p, L_q).
    """

    p: np.ndarray
    q: np.ndarray
    ip: np.ndarray
    iq: np.ndarray
    shape: tuple[int, int]

    @property
    def n_antennas(self) -> int:
        """Number of antennas."""
        return int(self.p.size)

    @property
    def lag_shape(self) -> tuple[int, int]:
        """Shape (2 L_p - 1, 2 L_q - 1) of the baseline-vector (lag) arrays."""
        return (2 * self.shape[0] - 1, 2 * self.shape[1] - 1)

    @property
    def centre(self) -> tuple[int, int]:
        """Index of the zero vector in the lag arrays."""
        return (self.shape[0] - 1, self.shape[1] - 1)

    def to_grid(self, values: ArrayLike) -> np.ndarray:
        """Scatter per-antenna values onto the bounding box.

        Parameters
        ----------
        values : array_like, shape (..., n_ant)
            Values (bool or float); missing grid points become 0.

        Returns
        -------
        ndarray, shape (..., L_p, L_q)
        """
        v = np.asarray(values)
        out = np.zeros(v.shape[:-1] + self.shape, dtype=v.dtype)
        out[..., self.ip, self.iq] = v
        return out

    def lag_index(self) -> tuple[np.ndarray, np.ndarray]:
        """Lag-array index of the directed vector of every ordered pair (i, j).

        Returns
        -------
        kp, kq : ndarray of int, shape (n_ant, n_ant)
            ``(p_i - p_j, q_i - q_j)`` shifted so that the zero vector is at :attr:`centre`.
        """
        cp, cq = self.centre
        return (self.ip[:, None] - self.ip[None, :] + cp,
                self.iq[:, None] - self.iq[None, :] + cq)


def grid_frame(p: ArrayLike, q: ArrayLike) -> GridFrame:
    """Check integer antenna indices and place them on their bounding box.

    Parameters
    ----------
    p, q : array_like of int, shape (n_ant,)
        Grid indices.

    Returns
    -------
    GridFrame

    Raises
    ------
    InputError
        If the indices are not integers, differ in length, or repeat a position.
    """
    pa, qa = np.asarray(p), np.asarray(q)
    if pa.ndim != 1 or pa.shape != qa.shape or pa.size < 1:
        raise InputError(f"grid indices p, q must be 1-D of equal length, got shapes "
                         f"{pa.shape} and {qa.shape}")
    for name, a in (("p", pa), ("q", qa)):
        if not np.all(np.isfinite(a)) or not np.all(np.asarray(a, float) == np.round(a)):
            raise InputError(f"grid index {name} must hold integers")
    pa, qa = pa.astype(np.int64), qa.astype(np.int64)
    ip, iq = pa - pa.min(), qa - qa.min()
    shape = (int(ip.max()) + 1, int(iq.max()) + 1)
    if np.unique(ip * shape[1] + iq).size != pa.size:
        raise InputError("grid indices p, q repeat a position: every antenna needs its own")
    return GridFrame(p=pa, q=qa, ip=ip, iq=iq, shape=shape)


def autocorrelate(grid: np.ndarray) -> np.ndarray:
    """2-D autocorrelation over the last two axes, ``out[k] = sum_x g[x] g[x - k]``.

    Parameters
    ----------
    grid : ndarray, shape (..., L_p, L_q)
        Values on the bounding box (a mask or weights).

    Returns
    -------
    ndarray, shape (..., 2 L_p - 1, 2 L_q - 1)
        Lag array with the zero vector at ``(L_p - 1, L_q - 1)``. Integer input gives
        integer output (rounded from the FFT).
    """
    from scipy.signal import fftconvolve  # on use: scipy.signal costs ~0.8 s to import

    g = np.asarray(grid)
    flipped = g[..., ::-1, ::-1]
    out = fftconvolve(g.astype(float), flipped.astype(float), axes=(-2, -1))
    if g.dtype.kind in "biu":
        return np.rint(out).astype(np.int64)
    return out


def pair_counts(frame: GridFrame, kept: ArrayLike | None = None) -> np.ndarray:
    """Ordered antenna pairs per directed baseline vector.

    Parameters
    ----------
    frame : GridFrame
        The layout.
    kept : array_like of bool, shape (n_ant,), optional
        Antennas to count (default all).

    Returns
    -------
    ndarray of int, shape frame.lag_shape
        ``r(k)``: the centre element is the number of antennas counted.
    """
    mask = np.ones(frame.n_antennas, bool) if kept is None else np.asarray(kept, bool)
    return autocorrelate(frame.to_grid(mask.astype(np.int64)))


def missing_baselines(frame: GridFrame, kept: ArrayLike) -> np.ndarray:
    """Directed baseline vectors of the full layout with no pair among the kept antennas.

    Parameters
    ----------
    frame : GridFrame
    kept : array_like of bool, shape (n_ant,)

    Returns
    -------
    ndarray of int, shape (n_missing, 2)
        ``(dp, dq)`` of each missing directed vector (both signs are listed).
    """
    full = pair_counts(frame) > 0
    have = pair_counts(frame, kept) > 0
    kp, kq = np.nonzero(full & ~have)
    cp, cq = frame.centre
    return np.stack([kp - cp, kq - cq], axis=1)
