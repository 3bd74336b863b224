"""Greedy pruning: the paper's 37 antennas, full coverage for every order, clear errors."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eorinfer.design.baselines import (
    grid_frame,
    grid_indices,
    missing_baselines,
    n_distinct_baselines,
    pair_counts,
)
from eorinfer.design.pruning import (
    ORDERS,
    antenna_order,
    check_coverage,
    greedy_prune,
    lower_bound,
    prune,
)
from eorinfer.errors import ConfigError, InputError


def _vectors_bruteforce(p, q, kept):
    """Undirected non-zero baseline vectors by explicit enumeration of pairs."""
    out = set()
    idx = np.flatnonzero(kept)
    for i, j in itertools.combinations(idx, 2):
        d = (int(p[i] - p[j]), int(q[i] - q[j]))
        out.add(max(d, (-d[0], -d[1])))
    return out


def test_313_counts_undirected_vectors_with_zero():
    p, q = grid_indices(13)
    # 624 directed non-zero vectors, 312 up to sign, 313 with the zero vector
    assert n_distinct_baselines(13, directed=True, include_zero=False) == 624
    assert n_distinct_baselines(13, include_zero=False) == 312
    assert n_distinct_baselines(13) == 313
    assert len(_vectors_bruteforce(p, q, np.ones(p.size, bool))) + 1 == 313
    assert int(np.count_nonzero(pair_counts(grid_frame(p, q)) > 0)) == 625


def test_paper_order_keeps_37_antennas_for_s13():
    p, q = grid_indices(13)
    res = prune(p, q, "greedy", order="paper")
    assert res.n == 37
    assert res.coverage_ok and res.n_baselines == 313
    assert _vectors_bruteforce(p, q, res.kept) == _vectors_bruteforce(p, q, np.ones(169, bool))
    # an "open box": two opposite edges and the row joining them, 3 s - 2 antennas
    kp, kq = p[res.kept], q[res.kept]
    assert set(np.unique(kp[np.abs(kq) < 6])) <= {-6, 6} or \
        set(np.unique(kq[np.abs(kp) < 6])) <= {-6, 6}


@pytest.mark.parametrize("order, expected", [("centre_out", 37), ("spiral", 37),
                                             ("linear", 87), ("linear_reverse", 87),
                                             ("outside_in", 87)])
def test_documented_order_counts_s13(order, expected):
    p, q = grid_indices(13)
    assert prune(p, q, "greedy", order=order).n == expected


@pytest.mark.parametrize("s", [3, 5, 7, 9, 11, 15])
def test_paper_order_gives_open_box_3s_minus_2(s):
    p, q = grid_indices(s)
    assert prune(p, q, "greedy", order="paper").n == 3 * s - 2


@settings(max_examples=30, deadline=None)
@given(s=st.sampled_from([3, 5, 7, 9, 11, 13]), seed=st.integers(0, 2**31 - 1),
       order=st.sampled_from(ORDERS))
def test_greedy_keeps_every_baseline_and_is_minimal(s, seed, order):
    p, q = grid_indices(s)
    res = prune(p, q, "greedy", order=order, seed=seed)
    assert res.coverage_ok
    assert res.n_baselines == n_distinct_baselines(s)
    assert _vectors_bruteforce(p, q, res.kept) == _vectors_bruteforce(p, q, np.ones(s * s, bool))
    assert res.n >= lower_bound(grid_frame(p, q))
    # no single antenna can be removed any more (greedy is a local minimum)
    for a in np.flatnonzero(res.kept):
        trial = res.kept.copy()
        trial[a] = False
        assert not check_coverage(p, q, trial)


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 2**31 - 1), n_holes=st.integers(0, 6),
       shape=st.sampled_from([(1, 9), (3, 7), (5, 5), (4, 6)]))
def test_greedy_on_irregular_integer_layouts(seed, n_holes, shape):
    rng = np.random.default_rng(seed)
    pp, qq = np.meshgrid(np.arange(shape[0]), np.arange(shape[1]), indexing="ij")
    p, q = pp.ravel(), qq.ravel()
    keep = np.ones(p.size, bool)
    keep[rng.choice(p.size, min(n_holes, p.size - 2), replace=False)] = False
    p, q = p[keep], q[keep]
    frame = grid_frame(p, q)
    kept = greedy_prune(frame, rng.permutation(p.size))
    assert _vectors_bruteforce(p, q, kept) == _vectors_bruteforce(p, q, np.ones(p.size, bool))
    assert missing_baselines(frame, kept).shape == (0, 2)


def test_lower_bound_and_missing_vectors():
    p, q = grid_indices(13)
    frame = grid_frame(p, q)
    assert lower_bound(frame) == 26  # 26 * 25 = 650 >= 624 > 25 * 24
    kept = np.zeros(169, bool)
    kept[:13] = True  # one row p = -6: only vectors (0, dq)
    miss = missing_baselines(frame, kept)
    assert miss.shape[0] == 624 - 24
    assert not np.any(miss[:, 0] == 0)


def test_orders_are_permutations():
    p, q = grid_indices(7)
    for order in ORDERS:
        perm = antenna_order(p, q, order, seed=3)
        assert sorted(perm.tolist()) == list(range(49))
    # the paper's linear index i = (p + 3) 7 + q + 3 ascending
    assert np.array_equal(antenna_order(p, q, "linear"), np.arange(49))


def test_bad_inputs_name_the_problem():
    p, q = grid_indices(5)
    with pytest.raises(ConfigError, match="prune.strategy"):
        prune(p, q, "fastest")
    with pytest.raises(ConfigError, match="prune.order"):
        prune(p, q, "greedy", order="zigzag")
    with pytest.raises(ConfigError, match="prune.budget"):
        prune(p, q, "budget")
    with pytest.raises(ConfigError, match="at least 10"):
        prune(p, q, "budget", budget=5)  # 80 directed vectors: 10 * 9 = 90 >= 80 > 9 * 8
    with pytest.raises(ConfigError, match="at most the 25"):
        prune(p, q, "budget", budget=26)
    with pytest.raises(ConfigError, match="odd integer"):
        grid_indices(12)
    with pytest.raises(ConfigError, match="odd integer"):
        grid_indices(1)
    with pytest.raises(InputError, match="repeat"):
        prune([0, 0, 1], [0, 0, 1], "greedy")
    with pytest.raises(InputError, match="kept"):
        check_coverage(p, q, np.ones(3, bool))
