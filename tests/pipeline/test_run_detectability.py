"""detectability(): the part of a signal a foreground model cannot absorb."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.config.models import ForegroundConfig
from eorinfer.pipeline.run import detectability

F = np.arange(50.0, 111.0)
T = 5000.0 * (F / 75.0) ** -2.5
SIGMA = 1e-6 * T


def test_signal_inside_the_foreground_span_is_undetectable():
    # d T / d a_2 of the log-polynomial: a signal of that shape is absorbed exactly
    sig = 1e-4 * T * np.log(F / 75.0) ** 2
    d = detectability(F, T, sig, SIGMA, ForegroundConfig(degree=3))
    assert d["snr_raw"] > 10 and d["snr_after_foreground"] < 1e-6 * d["snr_raw"]


def test_more_terms_absorb_more_and_snr_scales_with_noise():
    sig = -0.1 * np.exp(-0.5 * ((F - 70.0) / 8.0) ** 2)
    snr = [detectability(F, T, sig, SIGMA, ForegroundConfig(degree=n))["snr_after_foreground"]
           for n in (2, 3, 5, 7)]
    assert all(a >= b for a, b in zip(snr, snr[1:], strict=False))
    d1 = detectability(F, T, sig, SIGMA, ForegroundConfig(degree=5))
    d2 = detectability(F, T, sig, 2 * SIGMA, ForegroundConfig(degree=5))
    assert d2["snr_after_foreground"] == pytest.approx(d1["snr_after_foreground"] / 2)
    assert d1["snr_raw"] == pytest.approx(np.sqrt(np.sum((sig / SIGMA) ** 2)))
