"""Antenna layouts and their weight parameterisations.

A :class:`Layout` holds antenna positions and a map from a vector of free parameters
``theta`` (shape ``(n_free,)``) to real antenna weights ``w`` (shape ``(n_ant,)``):

    w = w_fixed + M theta,

with one reference antenna held at weight 1 (the paper's w(0,0) = 1) and groups of antennas
sharing one free weight where a symmetry is imposed:

- ``grid``: s x s, w(p,q) = w(-p,q) = w(p,-q) (Eq. w_symmetry), (s+1)^2/4 - 1 free;
- ``grid_free``: s x s, unconstrained real weights, s^2 - 1 free (elements rotated by 45 deg);
- ``line``: 1 x s along the meridian (north-south), w(q) = w(-q), (s-1)/2 free;
- ``file`` / ``random_circle``: arbitrary positions, unconstrained weights, N - 1 free, with the
  antenna nearest the centre as reference.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from eorinfer._typing import FloatArray
from eorinfer.errors import ConfigError, InputError
from eorinfer.utils.random import SeedLike, as_rng

GRID_KINDS = ("grid", "grid_free", "line")


@dataclass(frozen=True, eq=False)
class Layout:
    """Antenna positions plus the weight parameterisation.

    Attributes
    ----------
    x_m, y_m : ndarray, shape (n_ant,)
        Positions east / north of the array centre in m.
    p, q : ndarray of int, shape (n_ant,) or None
        Grid indices (``x = d p``, ``y = d q``) for grid layouts, else None.
    kind : str
        ``grid``, ``grid_free``, ``line``, ``file`` or ``random_circle``.
    size : int
        Grid size s (0 for arbitrary layouts).
    spacing_m : float
        Grid spacing d in m (0 for arbitrary layouts).
    group : ndarray of int, shape (n_ant,)
        Free-parameter index of each antenna; -1 for the reference antenna (weight 1).
    symmetric : bool
        True when every weight vector is point-symmetric (w(-x) = w(x)), so that the array
        factor is real.
    """

    x_m: FloatArray
    y_m: FloatArray
    p: np.ndarray | None
    q: np.ndarray | None
    kind: str
    size: int
    spacing_m: float
    group: np.ndarray
    symmetric: bool

    @property
    def n_antennas(self) -> int:
        """Number of antennas."""
        return int(len(self.x_m))

    @property
    def n_free(self) -> int:
        """Number of free weight parameters per channel."""
        return int(self.group.max()) + 1

    @property
    def reference(self) -> int:
        """Index of the antenna whose weight is fixed to 1."""
        return int(np.nonzero(self.group < 0)[0][0])

    def expansion(self) -> FloatArray:
        """The matrix M of ``w = w_fixed + M theta``, shape (n_ant, n_free)."""
        m = np.zeros((self.n_antennas, self.n_free))
        free = self.group >= 0
        m[np.nonzero(free)[0], self.group[free]] = 1.0
        return m

    def fixed(self) -> FloatArray:
        """The vector w_fixed (1 at the reference antenna, else 0), shape (n_ant,)."""
        w = np.zeros(self.n_antennas)
        w[self.reference] = 1.0
        return w

    def expand(self, theta: FloatArray) -> FloatArray:
        """Antenna weights from free parameters.

        Parameters
        ----------
        theta : ndarray, shape (..., n_free)

        Returns
        -------
        ndarray, shape (..., n_ant)
        """
        theta = np.asarray(theta, float)
        padded = np.concatenate([theta, np.ones(theta.shape[:-1] + (1,))], axis=-1)
        return padded[..., self.group]  # group -1 picks the trailing 1

    def reduce(self, w: FloatArray) -> FloatArray:
        """Free parameters from antenna weights (group means, after scaling w_ref to 1).

        Parameters
        ----------
        w : ndarray, shape (..., n_ant)

        Returns
        -------
        ndarray, shape (..., n_free)
        """
        w = np.asarray(w, float)
        w = w / w[..., self.reference : self.reference + 1]
        m = self.expansion()
        return (w @ m) / m.sum(axis=0)


def _grid_indices(size: int) -> tuple[np.ndarray, np.ndarray]:
    h = (size - 1) // 2
    q, p = np.meshgrid(np.arange(-h, h + 1), np.arange(-h, h + 1), indexing="ij")
    return p.ravel().astype(np.int64), q.ravel().astype(np.int64)


def _check_grid(size: int, spacing_m: float) -> None:
    bad_type = isinstance(size, bool) or not isinstance(size, int | np.integer)
    if bad_type or size < 3 or size % 2 == 0:
        raise ConfigError("array.size", size, "an odd integer >= 3")
    if not np.isfinite(spacing_m) or spacing_m <= 0:
        raise ConfigError("array.spacing_m", spacing_m, "a spacing > 0 m")


def _groups(keys: list[tuple[int, ...]], ref_key: tuple[int, ...]) -> np.ndarray:
    uniq = sorted(set(keys) - {ref_key})
    index = {k: i for i, k in enumerate(uniq)}
    index[ref_key] = -1
    return np.array([index[k] for k in keys], dtype=np.int64)


def grid_layout(size: int, spacing_m: float, *, symmetric: bool = True) -> Layout:
    """The s x s grid of the paper (Eq. ant_xy), antennas at ``d (p e_x + q e_y)``.

    Parameters
    ----------
    size : int
        Grid size s (odd, >= 3).
    spacing_m : float
        Spacing d in m.
    symmetric : bool
        True: w(p,q) = w(-p,q) = w(p,-q) ((s+1)^2/4 - 1 free parameters). False: unconstrained
        real weights (s^2 - 1 free parameters, the rotated-element case).

    Returns
    -------
    Layout
    """
    _check_grid(size, spacing_m)
    p, q = _grid_indices(size)
    if symmetric:
        keys = [(abs(int(a)), abs(int(b))) for a, b in zip(p, q)]
    else:
        keys = [(int(a), int(b)) for a, b in zip(p, q)]
    return Layout(x_m=spacing_m * p.astype(float), y_m=spacing_m * q.astype(float), p=p, q=q,
                  kind="grid" if symmetric else "grid_free", size=size, spacing_m=spacing_m,
                  group=_groups(keys, (0, 0)), symmetric=symmetric)


def line_layout(size: int, spacing_m: float) -> Layout:
    """A 1 x s line along the meridian (north-south) with symmetric weights w(q) = w(-q).

    Parameters
    ----------
    size : int
        Number of antennas s (odd, >= 3).
    spacing_m : float
        Spacing d in m.

    Returns
    -------
    Layout
        (s - 1)/2 free parameters.
    """
    _check_grid(size, spacing_m)
    h = (size - 1) // 2
    q = np.arange(-h, h + 1, dtype=np.int64)
    p = np.zeros_like(q)
    keys = [(abs(int(b)),) for b in q]
    return Layout(x_m=np.zeros(size), y_m=spacing_m * q.astype(float), p=p, q=q, kind="line",
                  size=size, spacing_m=spacing_m, group=_groups(keys, (0,)), symmetric=True)


def positions_layout(x_m: FloatArray, y_m: FloatArray, kind: str = "file") -> Layout:
    """An arbitrary layout with unconstrained real weights.

    The antenna nearest the centroid is the reference (weight 1); positions are stored
    relative to that centroid.

    Parameters
    ----------
    x_m, y_m : ndarray, shape (n_ant,)
        Positions east / north in m.
    kind : str
        Label stored with the layout.

    Returns
    -------
    Layout
        n_ant - 1 free parameters.
    """
    x = np.asarray(x_m, float).ravel()
    y = np.asarray(y_m, float).ravel()
    if x.shape != y.shape or x.size < 2:
        raise InputError(f"layout: need at least 2 antennas with matching x and y, got "
                         f"{x.size} x and {y.size} y positions")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y))):
        raise InputError("layout: antenna positions must be finite numbers")
    x, y = x - x.mean(), y - y.mean()
    xy = np.round(np.stack([x, y], 1), 6)
    if len(np.unique(xy, axis=0)) != len(xy):
        raise InputError("layout: two antennas share the same position")
    ref = int(np.argmin(x**2 + y**2))
    group = np.arange(x.size, dtype=np.int64)
    group[ref + 1 :] -= 1
    group[ref] = -1
    return Layout(x_m=x, y_m=y, p=None, q=None, kind=kind, size=0, spacing_m=0.0, group=group,
                  symmetric=False)


def read_positions(path: str | Path) -> tuple[FloatArray, FloatArray]:
    """Read a text file with two columns ``x_m y_m`` (east, north, metres; ``#`` comments).

    Raises
    ------
    InputError
        If the file is missing or not two numeric columns.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"array.positions_file {str(p)!r} does not exist")
    try:
        data = np.loadtxt(p, comments="#", ndmin=2, delimiter=None)
    except ValueError as exc:
        raise InputError(f"array.positions_file {str(p)!r}: not numeric columns ({exc})") from exc
    if data.shape[1] < 2:
        raise InputError(f"array.positions_file {str(p)!r}: need two columns x_m y_m, "
                         f"got {data.shape[1]}")
    return data[:, 0], data[:, 1]


def random_circle_positions(n_antennas: int, diameter_m: float, rng: SeedLike = None, *,
                            min_separation_m: float = 0.0,
                            max_tries: int = 200_000) -> tuple[FloatArray, FloatArray]:
    """N antennas uniformly at random in a circle, with an optional minimum separation.

    Sequential random placement: each candidate is drawn uniformly in the disc and rejected
    if it comes closer than ``min_separation_m`` to an antenna already placed.

    Parameters
    ----------
    n_antennas : int
        Number of antennas N (>= 2).
    diameter_m : float
        Diameter D of the circle in m.
    rng : int or Generator
        Seed or generator.
    min_separation_m : float
        Minimum distance between antennas in m.
    max_tries : int
        Give up (InputError) after this many candidates.

    Returns
    -------
    (ndarray, ndarray), each shape (n_antennas,)
        East and north positions in m.
    """
    if n_antennas < 2:
        raise ConfigError("array.n_antennas", n_antennas, "an integer >= 2")
    if not diameter_m > 0:
        raise ConfigError("array.diameter_m", diameter_m, "a diameter > 0 m")
    gen = as_rng(rng)
    r = diameter_m / 2
    pts = np.empty((0, 2))
    tries = 0
    while len(pts) < n_antennas:
        batch = 4 * (n_antennas - len(pts)) + 16
        tries += batch
        if tries > max_tries:
            raise ConfigError("array.min_separation_m", min_separation_m,
                              f"a separation that lets {n_antennas} antennas fit in a "
                              f"{diameter_m} m circle")
        rad = r * np.sqrt(gen.random(batch))
        ang = 2 * np.pi * gen.random(batch)
        for c in np.stack([rad * np.cos(ang), rad * np.sin(ang)], 1):
            if len(pts) == n_antennas:
                break
            if len(pts) == 0 or np.min(np.hypot(*(pts - c).T)) >= min_separation_m:
                pts = np.vstack([pts, c])
    return pts[:, 0], pts[:, 1]


def make_layout(array_cfg: object) -> Layout:
    """Build the layout described by an :class:`~eorinfer.config.design.ArrayConfig`.

    Parameters
    ----------
    array_cfg : ArrayConfig

    Returns
    -------
    Layout
    """
    kind = array_cfg.layout
    if kind == "grid":
        return grid_layout(array_cfg.size, array_cfg.spacing_m, symmetric=True)
    if kind == "grid_free":
        return grid_layout(array_cfg.size, array_cfg.spacing_m, symmetric=False)
    if kind == "line":
        return line_layout(array_cfg.size, array_cfg.spacing_m)
    if kind == "file":
        if not array_cfg.positions_file:
            raise ConfigError("array.positions_file", None, "a text file of x_m y_m columns "
                              "when array.layout = 'file'")
        return positions_layout(*read_positions(array_cfg.positions_file), kind="file")
    if kind == "random_circle":
        x, y = random_circle_positions(array_cfg.n_antennas, array_cfg.diameter_m,
                                       array_cfg.seed,
                                       min_separation_m=getattr(array_cfg, "min_separation_m",
                                                                0.0))
        return positions_layout(x, y, kind="random_circle")
    raise ConfigError("array.layout", kind, "one of 'grid', 'grid_free', 'line', 'file', "
                      "'random_circle'")
