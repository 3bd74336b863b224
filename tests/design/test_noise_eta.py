"""eta_max (Appendix, Eq. eta_max) and Delta_rel: brute force, analytic limits, paper value."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from eorinfer.design.baselines import grid_indices
from eorinfer.design.noise import (
    SECONDS_PER_DAY,
    delta_rel,
    eta_max,
    eta_max_grad,
    eta_max_positions,
)
from eorinfer.design.pruning import prune
from eorinfer.errors import ConfigError, InputError
from tests.conftest import get_rng


def _eta_bruteforce(p, q, w, kept):
    """Direct transcription of the formula with explicit loops over ordered pairs."""
    n_kept = int(np.sum(kept))
    a, r = {}, {}
    for i, j in itertools.product(range(p.size), repeat=2):
        k = (int(p[i] - p[j]), int(q[i] - q[j]))
        a[k] = a.get(k, 0.0) + w[i] * w[j]
        if kept[i] and kept[j]:
            r[k] = r.get(k, 0) + 1
    total = sum(a[k] ** 2 / r[k] for k in a if k != (0, 0))
    return np.sqrt(1.0 / n_kept + total / np.sum(w**2) ** 2)


@settings(max_examples=20, deadline=None)
@given(s=st.sampled_from([3, 5, 7]), seed=st.integers(0, 2**31 - 1))
def test_eta_matches_bruteforce_and_pruning_only_raises_it(s, seed):
    rng = np.random.default_rng(seed)
    p, q = grid_indices(s)
    w = rng.normal(size=p.size)
    res = prune(p, q, "greedy", order="random", seed=seed)
    eta_pruned = eta_max(p, q, w, res.kept)
    assert eta_pruned == pytest.approx(_eta_bruteforce(p, q, w, res.kept), rel=1e-10)
    eta_full = eta_max(p, q, w)
    assert eta_full == pytest.approx(_eta_bruteforce(p, q, w, np.ones(p.size, bool)), rel=1e-10)
    assert eta_pruned >= eta_full * (1 - 1e-12)


def test_uniform_weights_full_array_gives_exactly_one():
    # A(k) = r(k) = |B(k)| for w = 1: eta^2 = sum_k |B(k)| / N^2 = N^2 / N^2
    for s in (3, 13, 31):
        p, q = grid_indices(s)
        assert eta_max(p, q, np.ones(p.size)) == pytest.approx(1.0, rel=1e-12)


def test_single_antenna_weight_gives_one():
    # only w(0,0) != 0: A(k) = 0 for k != 0, so eta^2 = 1/N with N = 25 kept
    p, q = grid_indices(5)
    w = np.zeros(25)
    w[12] = 1.0
    assert eta_max(p, q, w) == pytest.approx(1 / 5.0, rel=1e-12)


def test_multichannel_shape_and_line_array():
    rng = get_rng(1)
    p, q = grid_indices(7)
    w = rng.normal(size=(4, 49))
    out = eta_max(p, q, w)
    assert out.shape == (4,)
    assert out[2] == pytest.approx(eta_max(p, q, w[2]), rel=1e-12)
    # a 1 x 9 line (the paper's meridian array): grid indices p = 0
    ql = np.arange(-4, 5)
    wl = rng.normal(size=9)
    kept = prune(np.zeros(9, int), ql, "greedy").kept
    assert eta_max(np.zeros(9, int), ql, wl, kept) == pytest.approx(
        _eta_bruteforce(np.zeros(9, int), ql, wl, kept), rel=1e-10)


def test_gradient_matches_finite_differences():
    rng = get_rng(2)
    p, q = grid_indices(7)
    kept = prune(p, q, "greedy").kept
    w = rng.normal(size=(2, 49))
    eta, grad = eta_max_grad(p, q, w, kept)
    assert np.allclose(eta, eta_max(p, q, w, kept), rtol=1e-12)
    h = 1e-6
    for i in (0, 10, 24, 48):
        wp, wm = w.copy(), w.copy()
        wp[:, i] += h
        wm[:, i] -= h
        fd = (eta_max(p, q, wp, kept) - eta_max(p, q, wm, kept)) / (2 * h)
        assert np.allclose(grad[:, i], fd, rtol=1e-6, atol=1e-9)
    # eta is scale invariant: the gradient is orthogonal to w
    assert np.allclose(np.sum(grad * w, axis=1), 0.0, atol=1e-10)


def test_positions_version_agrees_on_a_grid_and_for_random_layouts():
    rng = get_rng(3)
    p, q = grid_indices(5)
    w = rng.normal(size=25)
    kept = prune(p, q, "greedy").kept
    assert eta_max_positions(1.5 * p, 1.5 * q, w, kept) == pytest.approx(
        eta_max(p, q, w, kept), rel=1e-10)
    # random positions: every baseline is its own group, r(k) = 1:
    # eta^2 = 1/N + (A0^2 - sum w^4) / A0^2
    x, y = rng.uniform(-17.5, 17.5, 40), rng.uniform(-17.5, 17.5, 40)
    w = rng.normal(size=40)
    a0 = np.sum(w**2)
    expected = np.sqrt(1 / 40 + (a0**2 - np.sum(w**4)) / a0**2)
    assert eta_max_positions(x, y, w) == pytest.approx(expected, rel=1e-10)
    with pytest.raises(InputError, match="miss"):
        eta_max_positions(x, y, w, np.arange(40) < 39)


def test_delta_rel_paper_number():
    # eta_max = 2.5, tau = 10 days, dnu = 1 MHz -> 2.7e-6 (the paper's value, 2.69e-6)
    value = delta_rel(2.5, 1e6, 10 * SECONDS_PER_DAY)
    assert value == pytest.approx(2.5 / np.sqrt(1e6 * 864000.0), rel=1e-14)
    assert round(value, 7) == 2.7e-6
    assert value < 1e-5


def test_bad_inputs():
    p, q = grid_indices(5)
    with pytest.raises(InputError, match="miss"):
        eta_max(p, q, np.ones(25), np.arange(25) < 3)
    with pytest.raises(InputError, match="shape"):
        eta_max(p, q, np.ones(24))
    with pytest.raises(InputError, match="zero"):
        eta_max(p, q, np.zeros(25))
    with pytest.raises(ConfigError, match="tau_s"):
        delta_rel(1.0, 1e6, -1.0)
    with pytest.raises(ConfigError, match="dnu_hz"):
        delta_rel(1.0, 0.0, 1.0)
