"""The generic turning-point finder on curves with known extrema."""

import numpy as np
import pytest

from eorinfer.signal.turning import find_turning_points, search_grid


def _curve(nu):
    # B: maximum near 45, C: trough at 80, D: emission at 120; analytic sum of Gaussians
    return (-150 * np.exp(-0.5 * ((nu - 80) / 10) ** 2) + 30 * np.exp(-0.5 * ((nu - 125) / 15) ** 2)
            - 20 * np.exp(-0.5 * ((nu - 20) / 8) ** 2))


def _brute(nu_lo, nu_hi, fun):
    fine = np.linspace(nu_lo, nu_hi, 200001)
    return fine, fun(fine)


def test_b_c_d_match_brute_force():
    grid = search_grid()
    tp = find_turning_points(grid, _curve(grid), _curve)
    fine, y = _brute(60, 100, _curve)
    assert tp["C"][0] == pytest.approx(fine[np.argmin(y)], abs=1e-3)
    assert tp["C"][1] == pytest.approx(y.min(), abs=1e-8)
    fine, y = _brute(100, 200, _curve)
    assert tp["D"][0] == pytest.approx(fine[np.argmax(y)], abs=1e-3)
    fine, y = _brute(25, 60, _curve)
    assert tp["B"][0] == pytest.approx(fine[np.argmax(y)], abs=1e-3)
    assert tp["B"][1] == pytest.approx(y.max(), abs=1e-8)


def test_parabolic_refinement_without_callable():
    grid = search_grid((20.0, 250.0, 0.5))
    tp = find_turning_points(grid, _curve(grid))
    assert tp["C"][0] == pytest.approx(80.0, abs=0.05)


def test_missing_points_are_none():
    grid = search_grid()
    # monotone rise: no extrema at all
    assert find_turning_points(grid, -1000 / grid) == {"B": None, "C": None, "D": None}
    # a single trough with underflowed flat tails: only C
    tp = find_turning_points(grid, -100 * np.exp(-0.5 * ((grid - 70) / 2) ** 2))
    assert tp["B"] is None and tp["D"] is None and tp["C"][0] == pytest.approx(70, abs=1e-3)
    # an extremum on the edge of the search range is not a turning point
    assert find_turning_points(grid, (grid - 20.0) ** 2 - 1)["C"] is None
    # emission only (no trough): B None, D reported
    tp = find_turning_points(grid, 10 * np.exp(-0.5 * ((grid - 150) / 10) ** 2))
    assert tp["C"] is None and tp["B"] is None and tp["D"][0] == pytest.approx(150, abs=1e-3)


def test_non_finite_spectrum_gives_none():
    grid = search_grid()
    y = _curve(grid)
    y[10] = np.nan
    assert find_turning_points(grid, y) == {"B": None, "C": None, "D": None}


def _brute_points(x, y):
    """B, C, D by plain neighbour comparison on a very fine grid."""
    inner = np.arange(1, x.size - 1)
    mins = inner[(y[inner] < y[inner - 1]) & (y[inner] <= y[inner + 1]) & (y[inner] < 0)]
    maxs = inner[(y[inner] > y[inner - 1]) & (y[inner] >= y[inner + 1])]
    if not mins.size:
        return None, None, None
    ic = mins[np.argmin(y[mins])]
    below, above = maxs[maxs < ic], maxs[maxs > ic]
    ib = below[-1] if below.size else None
    i_d = above[np.argmax(y[above])] if above.size else None
    return ib, ic, i_d


def test_tanh_turning_points_match_a_brute_force_fine_grid():
    """On random tanh histories the refined B, C, D agree with a 1 kHz brute-force scan."""
    from eorinfer.signal.tanh import TanhModel
    from tests.conftest import get_rng

    m = TanhModel()
    rng = get_rng(7)
    fine = np.arange(20.0, 250.0, 0.001)
    for _ in range(6):
        theta = m.theta_from({"J0": 10 ** rng.uniform(-1, 2), "zJ": rng.uniform(12, 25),
                              "dzJ": rng.uniform(1, 5), "T0": 10 ** rng.uniform(1.5, 3.5),
                              "zT": rng.uniform(6, 12), "dzT": rng.uniform(1, 5),
                              "zx": rng.uniform(6, 10), "dzx": rng.uniform(0.5, 3)})
        tp = m.turning_points(theta)
        y = m(fine, theta)
        for label, idx in zip("BCD", _brute_points(fine, y)):
            if idx is None:
                assert tp[label] is None
            else:
                assert tp[label][0] == pytest.approx(fine[idx], abs=2e-3)
                assert tp[label][1] == pytest.approx(y[idx], abs=1e-5)


def test_golden_section_finds_the_minimum_to_its_tolerance():
    """The scipy-free refinement: a skewed smooth minimum on a bracket of two grid steps."""
    from eorinfer.signal.turning import _golden_minimum

    calls = []

    def f(x):
        calls.append(x)
        return (x - 78.01234567) ** 2 + 0.3 * (x - 78.01234567) ** 3

    x, fx = _golden_minimum(f, 77.95, 78.05, 1e-6 * 78.0)
    assert abs(x - 78.01234567) < 1e-6 * 78.0
    assert fx == pytest.approx(f(x)) and fx < 1e-9
    assert len(calls) < 40
