"""Explicit random-number handling: every stochastic function takes a Generator."""

from __future__ import annotations

import numpy as np

SeedLike = int | np.random.Generator | np.random.SeedSequence | None


def as_rng(seed: SeedLike = None) -> np.random.Generator:
    """Turn a seed (or an existing generator) into a :class:`numpy.random.Generator`.

    Parameters
    ----------
    seed : int, Generator, SeedSequence or None
        An existing Generator is returned unchanged; anything else seeds a new PCG64.

    Returns
    -------
    numpy.random.Generator
    """
    if isinstance(seed, np.random.Generator):
        return seed
    return np.random.default_rng(seed)


def spawn(seed: SeedLike, n: int) -> list[np.random.Generator]:
    """Independent child generators, e.g. one per channel or per worker.

    Parameters
    ----------
    seed : int, Generator, SeedSequence or None
        Parent seed.
    n : int
        Number of children.

    Returns
    -------
    list of numpy.random.Generator
    """
    if isinstance(seed, np.random.Generator):
        return list(seed.spawn(n))
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return [np.random.default_rng(child) for child in ss.spawn(n)]
