"""The ``search`` pruning strategy: greedy passes, then a tabu repair at a fixed antenna count.

See :mod:`eorinfer.design.pruning` for the strategies; :func:`search_prune` finds a cover with
fewer antennas than one greedy pass (35 for the paper's 13 x 13 grid, against 37).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from eorinfer.design.baselines import GridFrame, pair_counts
from eorinfer.design.prune_cover import (
    _losses,
    _through,
    antenna_order,
    greedy_prune,
    l_antidiagonal,
    lower_bound,
)
from eorinfer.utils.random import SeedLike, as_rng


def _gains(frame: GridFrame, kept: np.ndarray, missing: np.ndarray) -> np.ndarray:
    """Approximate (weighted) number of missing directed vectors each antenna would cover."""
    from scipy.signal import fftconvolve

    kgrid = frame.to_grid(kept.astype(float))
    conv = fftconvolve(missing.astype(float), kgrid)
    cp, cq = frame.centre
    return conv[cp + frame.ip, cq + frame.iq]


def repair_at_fixed_n(frame: GridFrame, kept: np.ndarray, rng: np.random.Generator,
                      iterations: int, tabu: int = 10,
                      deadline: float | None = None) -> np.ndarray | None:
    """Tabu swap search with breakout weights for a cover of exactly ``kept.sum()`` antennas.

    Each swap drops the kept antenna whose removal uncovers the least weight of baseline
    vectors and adds the antenna that covers the most weight of missing vectors; the weight of
    every vector still missing grows by one per swap, so that persistent holes dominate.

    Parameters
    ----------
    frame : GridFrame
        The layout.
    kept : ndarray of bool, shape (n_ant,)
        Starting set (need not cover).
    rng : numpy.random.Generator
        Random tie-breaking.
    iterations : int
        Maximum number of swaps.
    tabu : int
        Swaps during which a moved antenna may not move back.
    deadline : float, optional
        ``time.perf_counter()`` value after which the search gives up.

    Returns
    -------
    ndarray of bool or None
        A cover of the same size, or None when none was found.
    """
    k = kept.copy()
    full = pair_counts(frame) > 0
    weight = np.ones(frame.lag_shape)
    n_all = frame.n_antennas
    banned_in = np.full(n_all, -1)
    banned_out = np.full(n_all, -1)
    cnt = pair_counts(frame, k)
    for it in range(iterations):
        missing = full & (cnt == 0)
        if not missing.any():
            return k
        if deadline is not None and it % 50 == 0 and time.perf_counter() > deadline:
            return None
        weight[missing] += 1.0
        idx, loss = _losses(frame, k, cnt, full, weight)
        score = loss + np.where(banned_in[idx] > it, np.inf, 0.0)
        ia = rng.choice(np.flatnonzero(score <= score.min()))
        a = idx[ia]
        k[a] = False
        cnt = cnt - _through(frame, frame.to_grid(k.astype(np.int64)), frame.ip[a], frame.iq[a])
        cnt[frame.centre] -= 1
        missing = full & (cnt == 0)
        gain = _gains(frame, k, missing * weight)
        gain[k] = -np.inf
        gain[a] = -np.inf
        gain[banned_out > it] -= 1e12
        b = rng.choice(np.flatnonzero(gain >= gain.max() - 1e-9))
        cnt = cnt + _through(frame, frame.to_grid(k.astype(np.int64)), frame.ip[b], frame.iq[b])
        cnt[frame.centre] += 1
        k[b] = True
        banned_out[a] = it + tabu
        banned_in[b] = it + tabu
    return k if np.all(pair_counts(frame, k)[full] > 0) else None


def _starts(frame: GridFrame, order: str, rng: np.random.Generator,
            restarts: int) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """The first greedy pass, the best of the random-order passes, and the two lineages."""
    first = greedy_prune(frame, antenna_order(frame.p, frame.q, order, rng))
    greedy_best = first
    for _ in range(restarts):
        cand = greedy_prune(frame, rng.permutation(frame.n_antennas))
        if cand.sum() < greedy_best.sum():
            greedy_best = cand
    # two lineages improved in turn: the best greedy pass and the construction
    lineages = [greedy_best]
    construction = l_antidiagonal(frame)
    if construction is not None:
        built = construction
        for _ in range(max(1, restarts // 2)):
            cand = greedy_prune(frame, rng.permutation(frame.n_antennas), start=construction)
            if cand.sum() < built.sum() or built is construction:
                built = cand
        lineages.append(built)
    return first, greedy_best, lineages


def _attempt(frame: GridFrame, lineages: list[np.ndarray], info: dict[str, Any],
             rng: np.random.Generator, iterations: int, bound: int, full: np.ndarray,
             deadline: float | None) -> bool:
    """One repair attempt with one antenna fewer; True (and the lineage updated) on success."""
    info["attempts"] += 1
    # every third attempt: greedy lineage, random drop; otherwise: construction lineage,
    # least-harmful drop (the mix that did best on 13 x 13 and 31 x 31)
    random_drop = info["attempts"] % 3 == 0
    line = 0 if random_drop or len(lineages) == 1 else 1
    start = lineages[line].copy()
    if start.sum() <= bound:
        return False
    if random_drop:
        start[rng.choice(np.flatnonzero(start))] = False
    else:  # drop one of the antennas whose removal uncovers the fewest vectors
        idx, loss = _losses(frame, start, pair_counts(frame, start), full)
        start[idx[rng.choice(np.flatnonzero(loss == loss.min()))]] = False
    found = repair_at_fixed_n(frame, start, rng, iterations, deadline=deadline)
    if found is None:
        return False
    lineages[line] = greedy_prune(frame, rng.permutation(frame.n_antennas), start=found)
    info["successes"] += 1
    return True


def search_prune(frame: GridFrame, order: str = "paper", seed: SeedLike = 0, *,
                 restarts: int = 8, attempts: int = 4, iterations: int = 1000,
                 time_limit_s: float | None = None) -> tuple[np.ndarray, dict[str, Any]]:
    """Greedy passes plus tabu repair: a cover with fewer antennas than one greedy pass.

    Two lineages of covers are improved in turn: the best of the greedy pass in ``order`` and
    ``restarts`` passes in random orders, and a greedy pass from the :func:`l_antidiagonal`
    construction (3 s - 3 antennas for a square grid). Two attempts in three drop, from the
    construction lineage, an antenna whose removal uncovers the fewest vectors; every third
    drops a random antenna of the greedy lineage. :func:`repair_at_fixed_n` then looks for a
    cover of that size; a success is followed by another greedy pass. The smallest cover is
    returned.

    Parameters
    ----------
    frame : GridFrame
        The layout.
    order : str
        Order of the first greedy pass.
    seed : int or Generator
        Seed (the result is reproducible for a given seed and budget).
    restarts : int
        Greedy passes in random orders besides the first.
    attempts : int
        Failed repair attempts allowed before the search stops.
    iterations : int
        Swaps per repair attempt.
    time_limit_s : float, optional
        Stop starting new attempts after this wall time (makes the result time dependent).

    Returns
    -------
    kept : ndarray of bool, shape (n_ant,)
    info : dict
        ``greedy_n`` (first pass), ``best_greedy_n`` (best random-order pass), ``start_n``
        (best start, including the construction), ``attempts``, ``successes``, ``time_s``.
    """
    rng = as_rng(seed)
    t0 = time.perf_counter()
    first, greedy_best, lineages = _starts(frame, order, rng, restarts)
    info: dict[str, Any] = {"greedy_n": int(first.sum()), "best_greedy_n": int(greedy_best.sum()),
                            "start_n": int(min(k.sum() for k in lineages)), "attempts": 0,
                            "successes": 0}
    bound = lower_bound(frame)
    full = pair_counts(frame) > 0
    deadline = None if time_limit_s is None else t0 + time_limit_s
    failures = 0
    while failures < attempts and min(k.sum() for k in lineages) > bound:
        if deadline is not None and time.perf_counter() > deadline:
            break
        if not _attempt(frame, lineages, info, rng, iterations, bound, full, deadline):
            failures += 1
    best = min(lineages, key=lambda k: int(k.sum()))
    info["time_s"] = time.perf_counter() - t0
    return best, info
