"""Coverage primitives shared by the pruning strategies of :mod:`eorinfer.design.pruning`.

The greedy removal orders, the coverage checks (every baseline vector of the full layout keeps
at least one pair of kept antennas), one greedy removal pass, the exact per-antenna removal
losses and the full-square covering construction. :mod:`eorinfer.design.prune_search` and
:mod:`eorinfer.design.prune_budget` build on these, and :func:`eorinfer.design.pruning.prune`
dispatches to all three strategies; the public names are re-exported there.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from eorinfer.design.baselines import GridFrame, grid_frame, pair_counts
from eorinfer.design.noise import eta_max_grid
from eorinfer.errors import ConfigError, InputError
from eorinfer.utils.random import SeedLike, as_rng

ORDERS = ("paper", "centre_out", "outside_in", "linear", "linear_reverse", "spiral", "random")

# ----------------------------------------------------------------------------- orders

def antenna_order(p: ArrayLike, q: ArrayLike, order: str = "paper",
                  seed: SeedLike = 0) -> np.ndarray:
    """The order in which the greedy pass tries to remove antennas.

    Parameters
    ----------
    p, q : array_like of int, shape (n_ant,)
        Grid indices (centred on 0 for the paper's grid).
    order : str
        One of :data:`ORDERS`: ``paper`` / ``centre_out`` (ascending distance from (0, 0),
        ties by linear index), ``outside_in`` (descending distance, ties by linear index),
        ``linear`` / ``linear_reverse`` (the paper's linear index i = (p - p_min) L_q +
        q - q_min), ``spiral`` (square rings outwards, counter-clockwise from east), ``random``.
    seed : int or Generator
        Seed of ``random``.

    Returns
    -------
    ndarray of int, shape (n_ant,)
        A permutation of antenna positions in the input arrays.
    """
    if order not in ORDERS:
        raise ConfigError("prune.order", order, "one of " + ", ".join(ORDERS))
    frame = grid_frame(p, q)
    lin = frame.ip * frame.shape[1] + frame.iq
    r = np.hypot(frame.p, frame.q)
    if order in ("paper", "centre_out"):
        return np.lexsort((lin, r))
    if order == "outside_in":
        return np.lexsort((lin, -r))
    if order == "linear":
        return np.argsort(lin, kind="stable")
    if order == "linear_reverse":
        return np.argsort(-lin, kind="stable")
    if order == "spiral":
        ring = np.maximum(np.abs(frame.p), np.abs(frame.q))
        angle = np.mod(np.arctan2(frame.q, frame.p), 2 * np.pi)
        return np.lexsort((angle, ring))
    return as_rng(seed).permutation(frame.n_antennas)


# ----------------------------------------------------------------------------- coverage

def lower_bound(frame: GridFrame) -> int:
    """Smallest N with N (N - 1) >= number of non-zero directed vectors of the layout."""
    n_dir = int(np.count_nonzero(pair_counts(frame) > 0)) - 1
    return int(math.ceil((1 + math.sqrt(1 + 4 * n_dir)) / 2 - 1e-12))


def check_coverage(p: ArrayLike, q: ArrayLike, kept: ArrayLike) -> bool:
    """True when the kept antennas measure every baseline vector of the full layout.

    Parameters
    ----------
    p, q : array_like of int, shape (n_ant,)
        Grid indices of the full layout.
    kept : array_like of bool, shape (n_ant,)

    Returns
    -------
    bool
    """
    frame = grid_frame(p, q)
    k = np.asarray(kept, bool)
    if k.shape != (frame.n_antennas,):
        raise InputError(f"kept must have shape ({frame.n_antennas},), got {k.shape}")
    return _covers(frame, k)


def _covers(frame: GridFrame, kept: np.ndarray) -> bool:
    full = pair_counts(frame) > 0
    return bool(np.all(pair_counts(frame, kept)[full] > 0))


def _n_undirected(frame: GridFrame, kept: np.ndarray) -> int:
    return (int(np.count_nonzero(pair_counts(frame, kept) > 0)) - 1) // 2 + 1


def _through(frame: GridFrame, kgrid: np.ndarray, ia: int, ja: int) -> np.ndarray:
    """Ordered pairs (a, b) and (b, a) per lag for antenna a at box cell (ia, ja).

    ``kgrid`` is the kept mask on the bounding box without antenna a.
    """
    lp, lq = frame.shape
    cp, cq = frame.centre
    dec = np.zeros(frame.lag_shape, np.int64)
    dec[ia:ia + lp, ja:ja + lq] += kgrid[::-1, ::-1]
    dec[cp - ia:cp - ia + lp, cq - ja:cq - ja + lq] += kgrid
    return dec


# ----------------------------------------------------------------------------- greedy

def greedy_prune(frame: GridFrame, order: np.ndarray,
                 start: np.ndarray | None = None) -> np.ndarray:
    """One greedy removal pass.

    Parameters
    ----------
    frame : GridFrame
        The layout.
    order : ndarray of int
        Antennas to try, in order (antennas not kept in ``start`` are skipped).
    start : ndarray of bool, shape (n_ant,), optional
        Starting set (default all antennas); must cover every vector of the full layout.

    Returns
    -------
    ndarray of bool, shape (n_ant,)
        A cover from which no single antenna can be removed.
    """
    kept = np.ones(frame.n_antennas, bool) if start is None else start.copy()
    kgrid = frame.to_grid(kept.astype(np.int64))
    cnt = pair_counts(frame, kept)
    for a in order:
        if not kept[a]:
            continue
        ia, ja = frame.ip[a], frame.iq[a]
        kgrid[ia, ja] = 0
        dec = _through(frame, kgrid, ia, ja)
        touched = dec > 0
        if np.all(cnt[touched] > dec[touched]):
            cnt -= dec
            cnt[frame.centre] -= 1
            kept[a] = False
        else:
            kgrid[ia, ja] = 1
    return kept


# ----------------------------------------------------------------------------- search

def _losses(frame: GridFrame, kept: np.ndarray, cnt: np.ndarray, full: np.ndarray,
            weight: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Weighted directed vectors uncovered by removing each kept antenna (exact).

    Only vectors with at most two ordered pairs can be lost: with one pair (i, j) both i and
    j lose it; with two pairs, the antenna they share (the middle one of three equally spaced
    antennas) loses it. O(N^2) per call.
    """
    idx = np.flatnonzero(kept)
    n = idx.size
    lag = frame.lag_shape
    kp = frame.ip[idx][:, None] - frame.ip[idx][None, :] + frame.centre[0]
    kq = frame.iq[idx][:, None] - frame.iq[idx][None, :] + frame.centre[1]
    flat = (kp * lag[1] + kq).ravel()
    ii, jj = np.divmod(np.arange(n * n), n)
    off = ii != jj
    flat, ii, jj = flat[off], ii[off], jj[off]
    c = cnt.ravel()[flat]
    wt = (np.ones(lag[0] * lag[1]) if weight is None else weight.ravel()) * full.ravel()
    w_pair = wt[flat]
    one = c == 1
    loss = np.bincount(ii[one], w_pair[one], minlength=n) + \
        np.bincount(jj[one], w_pair[one], minlength=n)
    two = np.flatnonzero(c == 2)
    if two.size:
        order = two[np.argsort(flat[two], kind="stable")]
        i1, j1, i2, j2 = ii[order[0::2]], jj[order[0::2]], ii[order[1::2]], jj[order[1::2]]
        wv = w_pair[order[0::2]]
        shared = np.where(i1 == j2, i1, np.where(j1 == i2, j1, -1))
        ok = shared >= 0
        loss += np.bincount(shared[ok], wv[ok], minlength=n)
    return idx, loss


def l_antidiagonal(frame: GridFrame) -> np.ndarray | None:
    """A covering construction for a full square grid: an edge column, a row and a diagonal.

    The column q = q_min, the row p = p_max and the anti-diagonal joining their free ends
    (3 s - 2 antennas, one of them redundant).

    With the column q = q_min and the row p = p_max, the row-column pairs give every vector
    with dp >= 0, dq >= 0; an anti-diagonal antenna k steps from the corner gives, with the
    column, the vectors (d, -k) for d = 1..k and, with the row, (k, -d) for d = 1..k: these
    "hooks" tile the remaining quadrant exactly. Returns None for layouts that are not a full
    square.

    Parameters
    ----------
    frame : GridFrame

    Returns
    -------
    ndarray of bool, shape (n_ant,) or None
    """
    lp, lq = frame.shape
    if lp != lq or frame.n_antennas != lp * lq or lp < 2:
        return None
    n = lp - 1
    kept = (frame.iq == 0) | (frame.ip == n) | (frame.ip + frame.iq == n)
    return kept if _covers(frame, kept) else None


def _worst_eta(frame: GridFrame, weights: np.ndarray, kept: np.ndarray,
               full: np.ndarray) -> float:
    """max over channels of eta_max of the kept set."""
    return float(np.max(eta_max_grid(frame, weights, kept, full=full)))
