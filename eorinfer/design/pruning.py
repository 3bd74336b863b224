"""Redundant-baseline pruning: keep few antennas while every baseline vector stays measured.

The correlation paradigm needs one correlation per baseline vector of the full layout
(:mod:`eorinfer.design.baselines`); every redundant copy beyond the first only lowers the noise.
Three strategies:

``greedy``
    The paper's procedure: try each antenna in a given order and remove it when every baseline
    vector keeps at least one pair among the remaining antennas. Incremental pair counts make a
    pass O(n_ant * n_lags). The order ``paper`` (= ``centre_out``: by distance from the centre,
    ties by the paper's linear index i = (p + (s-1)/2) s + q + (s-1)/2) reproduces the paper's
    37 antennas for s = 13: it leaves two opposite edges and the row joining them (an "open box",
    3 s - 2 antennas). The linear orders (ascending / descending index) and ``outside_in`` keep
    87 antennas for s = 13.
``search``
    Better than one greedy pass: greedy from the paper order and from random orders, then a
    seeded tabu search at a fixed antenna count N (swap moves: drop the antenna whose removal
    uncovers the fewest vectors, add the one that covers the most missing vectors) that tries
    to repair a cover with one antenna fewer, repeated while it succeeds.
``budget``
    Keep exactly N antennas (e.g. a 40-input correlator): start from the search's cover, add
    antennas one at a time choosing the one that lowers max over channels of eta_max most, then
    try best exchanges (drop the least useful removable antenna, add the best) and random swaps
    that keep the coverage and lower it further.

Coverage is always verified before a result is returned. This module holds the result type
and :func:`prune`, which dispatches to the strategies; the orders, the coverage checks and the
greedy pass they share are :mod:`eorinfer.design.prune_cover` (re-exported here), ``search`` is
:mod:`eorinfer.design.prune_search`, ``budget`` :mod:`eorinfer.design.prune_budget`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from eorinfer.design.baselines import grid_frame, pair_counts
from eorinfer.design.prune_budget import budget_prune
from eorinfer.design.prune_cover import (
    ORDERS,
    _covers,
    _n_undirected,
    _worst_eta,
    antenna_order,
    check_coverage,
    greedy_prune,
    l_antidiagonal,
    lower_bound,
)
from eorinfer.design.prune_search import search_prune
from eorinfer.errors import ConfigError, InputError
from eorinfer.utils.random import SeedLike

__all__ = [
    "DEFAULT_STRATEGY", "ORDERS", "STRATEGIES", "PruneResult", "antenna_order", "check_coverage",
    "greedy_prune", "l_antidiagonal", "lower_bound", "prune",
]

STRATEGIES = ("greedy", "search", "budget")
DEFAULT_STRATEGY = "search"


@dataclass(frozen=True)
class PruneResult:
    """A pruned layout.

    Attributes
    ----------
    kept : ndarray of bool, shape (n_ant,)
        True for kept antennas, in the order of the ``p``, ``q`` given to :func:`prune`.
    n : int
        Number of kept antennas.
    strategy : str
        ``greedy``, ``search`` or ``budget``.
    order : str
        Removal order of the greedy pass (the starting pass for ``search`` / ``budget``).
    n_baselines : int
        Distinct baseline vectors, up to sign and including the zero vector, measured by the
        kept antennas (313 for the full 13 x 13 grid).
    coverage_ok : bool
        True when every baseline vector of the full layout is measured (always true for a
        returned result).
    p, q : ndarray of int, shape (n_ant,)
        Grid indices of the full layout.
    lower_bound : int
        Smallest N with N (N - 1) >= number of non-zero directed vectors.
    eta_worst : float
        max over channels of eta_max for the weights given (NaN without weights).
    info : dict
        Strategy-specific numbers (greedy count, iterations, time).
    """

    kept: np.ndarray
    n: int
    strategy: str
    order: str
    n_baselines: int
    coverage_ok: bool
    p: np.ndarray
    q: np.ndarray
    lower_bound: int
    eta_worst: float = float("nan")
    info: dict[str, Any] = field(default_factory=dict)

    def antennas(self) -> list[list[int]]:
        """Grid indices ``[p, q]`` of the kept antennas."""
        return [[int(a), int(b)] for a, b in zip(self.p[self.kept], self.q[self.kept])]


# ----------------------------------------------------------------------------- entry point

def prune(p: ArrayLike, q: ArrayLike, strategy: str = DEFAULT_STRATEGY, *,
          order: str = "paper", budget: int | None = None, weights: ArrayLike | None = None,
          seed: SeedLike = 0, search_kwargs: dict[str, Any] | None = None) -> PruneResult:
    """Prune redundant baselines of a grid layout.

    Parameters
    ----------
    p, q : array_like of int, shape (n_ant,)
        Grid indices of the full layout.
    strategy : str
        ``greedy``, ``search`` (default, the best available) or ``budget``.
    order : str
        Greedy removal order, one of :data:`ORDERS` (``paper`` gives 37 antennas for s = 13).
    budget : int, optional
        Antennas to keep (``budget`` strategy only; required there).
    weights : array_like, shape (n_ant,) or (n_freq, n_ant), optional
        Weights for eta_max (``budget`` minimises its worst channel; default uniform weights).
        With weights, every strategy reports ``eta_worst``.
    seed : int or Generator
        Seed of the randomised strategies.
    search_kwargs : dict, optional
        Passed to :func:`~eorinfer.design.prune_search.search_prune` (``restarts``,
        ``attempts``, ``iterations``, ``time_limit_s``).

    Returns
    -------
    PruneResult

    Raises
    ------
    ConfigError
        Unknown strategy or order; a missing or impossible budget.
    InputError
        Bad grid indices or weights.
    """
    if strategy not in STRATEGIES:
        raise ConfigError("prune.strategy", strategy, "one of " + ", ".join(STRATEGIES))
    if order not in ORDERS:
        raise ConfigError("prune.order", order, "one of " + ", ".join(ORDERS))
    frame = grid_frame(p, q)
    w = None
    if weights is not None:
        w = np.asarray(weights, float)
        w = w[None, :] if w.ndim == 1 else w
        if w.ndim != 2 or w.shape[1] != frame.n_antennas or not np.all(np.isfinite(w)):
            raise InputError(f"weights must be finite with shape (n_freq, {frame.n_antennas}),"
                             f" got {np.shape(weights)}")
    if strategy == "budget":
        if budget is None:
            raise ConfigError("prune.budget", budget, "a number of antennas for strategy "
                              "'budget'")
        wb = np.ones((1, frame.n_antennas)) if w is None else w
        kept, info = budget_prune(frame, budget, wb, seed, search_kwargs=search_kwargs)
        if w is None:
            info["weights"] = "uniform"
    elif strategy == "search":
        kept, info = search_prune(frame, order, seed, **(search_kwargs or {}))
    else:
        t0 = time.perf_counter()
        kept = greedy_prune(frame, antenna_order(frame.p, frame.q, order, seed))
        info = {"time_s": time.perf_counter() - t0}
    ok = _covers(frame, kept)
    if not ok:  # pragma: no cover - a bug, never a user error
        raise RuntimeError(f"pruning strategy {strategy!r} returned a set that misses baselines")
    eta_worst = float("nan")
    if w is not None:
        eta_worst = _worst_eta(frame, w, kept, pair_counts(frame) > 0)
    elif strategy == "budget":
        eta_worst = float(info["eta_worst"])
    return PruneResult(kept=kept, n=int(kept.sum()), strategy=strategy, order=order,
                       n_baselines=_n_undirected(frame, kept), coverage_ok=ok, p=frame.p,
                       q=frame.q, lower_bound=lower_bound(frame), eta_worst=eta_worst,
                       info=info)
