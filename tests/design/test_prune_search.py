"""Search and budget pruning: fewer antennas than one greedy pass; exact budgets; low eta_max."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eorinfer.design.baselines import grid_frame, grid_indices, n_distinct_baselines
from eorinfer.design.noise import eta_max
from eorinfer.design.pruning import check_coverage, lower_bound, prune

FAST = {"attempts": 2, "iterations": 400, "restarts": 2}


def _taper_weights(p, q, widths=(2.0, 3.0, 5.0)):
    """Symmetric Gaussian tapers, one channel per width (shape (n_freq, n_ant))."""
    return np.exp(-(p**2 + q**2)[None, :] / (2 * np.asarray(widths)[:, None] ** 2))


def test_search_beats_one_greedy_pass_s7():
    p, q = grid_indices(7)
    greedy = prune(p, q, "greedy", order="paper")
    res = prune(p, q, "search", seed=0, search_kwargs=FAST)
    assert greedy.n == 19
    assert res.n < greedy.n
    assert res.n >= lower_bound(grid_frame(p, q)) == 14
    assert res.coverage_ok and res.n_baselines == n_distinct_baselines(7)
    assert check_coverage(p, q, res.kept)


def test_search_is_reproducible_for_a_seed():
    p, q = grid_indices(5)
    a = prune(p, q, "search", seed=7, search_kwargs=FAST)
    b = prune(p, q, "search", seed=7, search_kwargs=FAST)
    assert np.array_equal(a.kept, b.kept)


@pytest.mark.slow
def test_search_beats_paper_greedy_s13():
    p, q = grid_indices(13)
    res = prune(p, q, "search", seed=0, search_kwargs={"attempts": 4, "iterations": 1500})
    assert res.n < 37
    assert res.coverage_ok and res.n_baselines == 313


@settings(max_examples=6, deadline=None)
@given(s=st.sampled_from([3, 5]), seed=st.integers(0, 1000))
def test_every_strategy_keeps_every_baseline(s, seed):
    p, q = grid_indices(s)
    w = _taper_weights(p, q)
    small = {"attempts": 1, "iterations": 100, "restarts": 1}
    for strategy, budget in (("greedy", None), ("search", None), ("budget", s * s - 1)):
        res = prune(p, q, strategy, budget=budget, weights=w, seed=seed, search_kwargs=small)
        assert res.coverage_ok and check_coverage(p, q, res.kept)
        assert res.n_baselines == n_distinct_baselines(s)
        if budget is not None:
            assert res.n == budget


def test_budget_keeps_exactly_n_and_lowers_worst_eta():
    p, q = grid_indices(7)
    w = _taper_weights(p, q)
    quick = {"attempts": 0, "restarts": 2}
    cover = prune(p, q, "search", seed=1, search_kwargs=quick)
    res = prune(p, q, "budget", budget=cover.n + 4, weights=w, seed=1, search_kwargs=quick)
    assert res.n == cover.n + 4 and res.coverage_ok
    assert res.eta_worst == pytest.approx(np.max(eta_max(p, q, w, res.kept)), rel=1e-12)
    # more antennas can only lower eta_max; the budget choice beats random additions
    assert res.eta_worst < np.max(eta_max(p, q, w, cover.kept))
    rng = np.random.default_rng(5)
    random_worst = []
    for _ in range(20):
        k = cover.kept.copy()
        k[rng.choice(np.flatnonzero(~k), 4, replace=False)] = True
        random_worst.append(np.max(eta_max(p, q, w, k)))
    assert res.eta_worst <= min(random_worst)


def test_budget_of_all_antennas_gives_full_array_eta():
    p, q = grid_indices(5)
    w = _taper_weights(p, q)
    res = prune(p, q, "budget", budget=25, weights=w, search_kwargs={"attempts": 0})
    assert res.kept.all()
    assert res.eta_worst == pytest.approx(np.max(eta_max(p, q, w)), rel=1e-12)


def test_budget_without_weights_uses_uniform_weights():
    p, q = grid_indices(5)
    res = prune(p, q, "budget", budget=15, search_kwargs={"attempts": 0})
    assert res.n == 15 and res.info["weights"] == "uniform"
    assert res.eta_worst == pytest.approx(eta_max(p, q, np.ones(25), res.kept), rel=1e-12)


@pytest.mark.parametrize("s", [5, 9, 13])
def test_l_antidiagonal_construction_covers_with_3s_minus_2(s):
    from eorinfer.design.pruning import greedy_prune, l_antidiagonal

    p, q = grid_indices(s)
    frame = grid_frame(p, q)
    k = l_antidiagonal(frame)
    assert k is not None and k.sum() == 3 * s - 2 and check_coverage(p, q, k)
    assert greedy_prune(frame, np.arange(s * s), start=k).sum() <= 3 * s - 3
    assert l_antidiagonal(grid_frame(np.zeros(5, int), np.arange(5))) is None


def test_removal_losses_match_brute_force():
    from eorinfer.design.baselines import pair_counts
    from eorinfer.design.prune_cover import _losses, greedy_prune

    rng = np.random.default_rng(4)
    p, q = grid_indices(7)
    frame = grid_frame(p, q)
    full = pair_counts(frame) > 0
    k = greedy_prune(frame, rng.permutation(49))
    k[rng.choice(np.flatnonzero(~k), 4, replace=False)] = True
    cnt = pair_counts(frame, k)
    weight = rng.uniform(1, 3, frame.lag_shape)
    idx, loss = _losses(frame, k, cnt, full, weight)
    for a, value in zip(idx, loss):
        t = k.copy()
        t[a] = False
        lost = full & (pair_counts(frame, t) == 0) & (cnt > 0)
        assert value == pytest.approx(np.sum(weight[lost]), rel=1e-12)
