"""The ``budget`` pruning strategy: exactly N antennas with a low worst-channel eta_max.

Start from the search's cover (:func:`eorinfer.design.prune_search.search_prune`), repair it
down to N if it is larger, add antennas one at a time choosing the one that lowers max over
channels of eta_max most, then try best exchanges and random swaps that keep the coverage and
lower it further.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from eorinfer.design.baselines import GridFrame, pair_counts
from eorinfer.design.prune_cover import _covers, _worst_eta, lower_bound
from eorinfer.design.prune_search import repair_at_fixed_n, search_prune
from eorinfer.errors import ConfigError
from eorinfer.utils.random import SeedLike, as_rng

#: candidates tried per exchange step on large grids
_SAMPLE = 60


def _check_budget(frame: GridFrame, budget: int) -> None:
    if isinstance(budget, bool) or not isinstance(budget, int | np.integer):
        raise ConfigError("prune.budget", budget, "an integer number of antennas")
    bound = lower_bound(frame)
    if budget < bound:
        raise ConfigError("prune.budget", budget,
                          f"at least {bound}: N (N - 1) must reach the "
                          f"{int(np.count_nonzero(pair_counts(frame) > 0)) - 1} directed "
                          "baseline vectors")
    if budget > frame.n_antennas:
        raise ConfigError("prune.budget", budget,
                          f"at most the {frame.n_antennas} antennas of the layout")


def _shrink(frame: GridFrame, kept: np.ndarray, budget: int,
            rng: np.random.Generator) -> np.ndarray:
    """A cover of ``budget`` antennas repaired from random drops of ``kept`` (4 tries)."""
    found = None
    for _ in range(4):
        trial = kept.copy()
        while trial.sum() > budget:
            on = np.flatnonzero(trial)
            trial[rng.choice(on)] = False
        found = repair_at_fixed_n(frame, trial, rng, 3000)
        if found is not None:
            break
    if found is None:
        raise ConfigError("prune.budget", budget,
                          f"a number of antennas >= {int(kept.sum())}, the smallest cover "
                          "the search found (no cover with fewer antennas was found)")
    return found


def _best_addition(frame: GridFrame, weights: np.ndarray, kept: np.ndarray, full: np.ndarray,
                   cand: np.ndarray) -> tuple[int, float]:
    """Index into ``cand`` of the antenna whose addition lowers the worst eta_max most."""
    scores = np.empty(cand.size)
    for i, b in enumerate(cand):
        kept[b] = True
        scores[i] = _worst_eta(frame, weights, kept, full)
        kept[b] = False
    j = int(np.argmin(scores)) if cand.size else -1
    return j, float(scores[j]) if j >= 0 else np.inf


def _exchange(frame: GridFrame, weights: np.ndarray, kept: np.ndarray, full: np.ndarray,
              current: float, rng: np.random.Generator) -> float | None:
    """One best exchange in place; the new worst eta_max, or None (``kept`` unchanged)."""
    # drop the removable antenna that raises the worst eta_max least, then add the antenna
    # that lowers it most (candidates sampled on large grids)
    on = np.flatnonzero(kept)
    on = on if on.size <= _SAMPLE else rng.choice(on, _SAMPLE, replace=False)
    best_drop, best_value = -1, np.inf
    for a in on:
        kept[a] = False
        if _covers(frame, kept):
            value = _worst_eta(frame, weights, kept, full)
            if value < best_value:
                best_drop, best_value = a, value
        kept[a] = True
    if best_drop < 0:
        return None
    kept[best_drop] = False
    off = np.flatnonzero(~kept)
    off = off[off != best_drop]
    off = off if off.size <= _SAMPLE else rng.choice(off, _SAMPLE, replace=False)
    j, score = _best_addition(frame, weights, kept, full, off)
    if j >= 0 and score < current - 1e-12:
        kept[off[j]] = True
        return score
    kept[best_drop] = True
    return None


def _swaps(frame: GridFrame, weights: np.ndarray, kept: np.ndarray, full: np.ndarray,
           current: float, rng: np.random.Generator, swaps: int) -> tuple[float, int]:
    """Random swaps kept when they keep the coverage and lower the worst eta_max."""
    accepted = 0
    for _ in range(swaps):
        a = rng.choice(np.flatnonzero(kept))
        b = rng.choice(np.flatnonzero(~kept))
        kept[a], kept[b] = False, True
        if _covers(frame, kept):
            value = _worst_eta(frame, weights, kept, full)
            if value < current:
                current = value
                accepted += 1
                continue
        kept[a], kept[b] = True, False
    return current, accepted


def budget_prune(frame: GridFrame, budget: int, weights: np.ndarray, seed: SeedLike = 0, *,
                 start: np.ndarray | None = None, exchanges: int = 5, swaps: int = 200,
                 search_kwargs: dict[str, Any] | None = None
                 ) -> tuple[np.ndarray, dict[str, Any]]:
    """Exactly ``budget`` antennas covering every vector, with a low worst-channel eta_max.

    Parameters
    ----------
    frame : GridFrame
        The layout.
    budget : int
        Number of antennas to keep.
    weights : ndarray, shape (n_freq, n_ant)
        Weights of the full layout.
    seed : int or Generator
        Seed of the search and of the swap proposals.
    start : ndarray of bool, optional
        A cover to start from (default: :func:`search_prune`).
    exchanges : int
        Best-exchange steps (drop the least useful removable antenna, add the best one) in
        the improvement phase; they stop at the first that does not lower the worst eta_max.
    swaps : int
        Random swap proposals after the exchanges.
    search_kwargs : dict, optional
        Passed to :func:`search_prune`.

    Returns
    -------
    kept : ndarray of bool, shape (n_ant,)
    info : dict
        ``cover_n`` (start), ``eta_worst_start``, ``eta_worst``, ``exchanges_accepted``,
        ``swaps_accepted``.
    """
    rng = as_rng(seed)
    n_ant = frame.n_antennas
    _check_budget(frame, budget)
    full = pair_counts(frame) > 0
    if start is None:
        start, _ = search_prune(frame, seed=rng, **(search_kwargs or {}))
    kept = start.copy()
    info: dict[str, Any] = {"cover_n": int(kept.sum())}
    if kept.sum() > budget:
        kept = _shrink(frame, kept, budget, rng)
    info["eta_worst_start"] = _worst_eta(frame, weights, kept, full)
    while kept.sum() < budget:
        cand = np.flatnonzero(~kept)
        kept[cand[_best_addition(frame, weights, kept, full, cand)[0]]] = True
    current = _worst_eta(frame, weights, kept, full)
    exchanges_done = 0
    for _ in range(exchanges if budget < n_ant else 0):
        value = _exchange(frame, weights, kept, full, current, rng)
        if value is None:
            break
        current, exchanges_done = value, exchanges_done + 1
    current, accepted = _swaps(frame, weights, kept, full, current, rng,
                               swaps if budget < n_ant else 0)
    info["eta_worst"] = current
    info["exchanges_accepted"] = exchanges_done
    info["swaps_accepted"] = accepted
    return kept, info
