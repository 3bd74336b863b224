"""The perturbed station beam's correlation coupling against a brute-force pair count."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.beam.antenna_errors import zero_errors
from eorinfer.beam.perturbed import PerturbedStationBeam, pair_coupling
from eorinfer.errors import InputError
from eorinfer.pipeline.tolerance_inputs import gaussian_taper_design

FREQ = np.array([55.0, 80.0, 105.0])


def _brute_coupling(x, y, w, kept):
    """c_ij = W(k) / r(k) by looping over every ordered pair (no grouping code)."""
    n = x.size
    idx = np.nonzero(kept)[0]
    out = np.empty((idx.size, idx.size))
    for a, i in enumerate(idx):
        for b, j in enumerate(idx):
            k = (x[i] - x[j], y[i] - y[j])
            same = [(m, p) for m in range(n) for p in range(n)
                    if abs(x[m] - x[p] - k[0]) < 1e-9 and abs(y[m] - y[p] - k[1]) < 1e-9]
            big_w = sum(w[m] * w[p] for m, p in same)
            r = sum(1 for m, p in same if kept[m] and kept[p])
            out[a, b] = big_w / r
    return out


def test_pair_coupling_is_the_kept_pair_mean_of_each_baseline():
    design = gaussian_taper_design(3, 1.5, FREQ, 15.0)
    kept = np.ones(9, bool)
    kept[(design.p == 0) & (design.q == 1)] = False  # every baseline vector survives
    pruned = design.replace(kept=kept)
    c = pair_coupling(pruned)
    assert c.shape == (FREQ.size, 8, 8)
    for f in range(FREQ.size):
        expect = _brute_coupling(design.x_m, design.y_m, design.weights[f], kept)
        assert np.allclose(c[f], expect, rtol=1e-13, atol=0)
    # a random (non-redundant) layout: every kept pair is its own group, c_ij = w_i w_j
    rng = np.random.default_rng(4)
    rand = design.replace(x_m=rng.uniform(-5, 5, 9), y_m=rng.uniform(-5, 5, 9),
                          kept=np.ones(9, bool))
    c = pair_coupling(rand)
    w = design.weights
    off = ~np.eye(9, dtype=bool)
    assert np.allclose(c[:, off], (w[:, :, None] * w[:, None, :])[:, off], rtol=1e-13)
    # the zero vector: W(0) = sum w^2 over all antennas, r(0) = n kept
    assert np.allclose(np.diagonal(c, axis1=1, axis2=2), (w**2).sum(1)[:, None] / 9)


def test_a_pruned_layout_missing_a_baseline_is_refused():
    from eorinfer.beam.analytic import GaussianBeam

    design = gaussian_taper_design(3, 1.5, FREQ, 15.0)
    corners = design.replace(kept=np.eye(9, dtype=bool)[0] | np.eye(9, dtype=bool)[8])
    with pytest.raises(InputError, match="baseline"):
        PerturbedStationBeam(GaussianBeam(30.0, 75.0, 0.0), corners, zero_errors(3, 9))
