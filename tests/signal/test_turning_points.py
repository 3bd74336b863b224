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
