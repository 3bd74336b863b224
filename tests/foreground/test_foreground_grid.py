"""The inference's foreground basis is the foreground package's; one chromaticity residual."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.foreground.base import weighted_lstsq
from eorinfer.foreground.chromaticity import chromaticity_residuals, residual_rms
from eorinfer.foreground.factory import FOREGROUND_MODELS, foreground_family
from eorinfer.foreground.grid import ForegroundBasis
from eorinfer.foreground.logpoly import fit_logpoly

NU = np.linspace(52.0, 108.0, 57)


@pytest.mark.parametrize("family", FOREGROUND_MODELS)
def test_basis_evaluation_and_tangent_are_the_family_s(family, rng):
    import eorinfer.inference as inference

    assert inference.ForegroundBasis is ForegroundBasis
    fam = foreground_family(family, 4, 75.0, -2.5)
    fg = ForegroundBasis(NU, family, 4, 75.0, -2.5)
    assert np.array_equal(fg.matrix, fam.basis(NU)) and fg.is_linear == fam.is_linear
    a = fam.fit(NU, 2000.0 * (NU / 75.0) ** -2.5)  # a sensible point for every family
    a = a + 1e-3 * np.abs(a).max() * rng.standard_normal(a.size)
    t = fg(a)
    assert np.allclose(t, fam(NU, a), rtol=1e-13)
    # tangent: the derivative of T_fg in each coefficient (central differences)
    h = 1e-6 * np.maximum(np.abs(a), 1.0)
    num = np.column_stack([(fg(a + h[i] * np.eye(a.size)[i]) - fg(a - h[i] * np.eye(a.size)[i]))
                           / (2 * h[i]) for i in range(a.size)])
    rounding = 1e-13 * np.abs(t).max() / h.min()  # of the central differences
    assert np.allclose(fg.tangent(t), num, rtol=1e-6, atol=rounding)
    # least squares on the basis is the package's weighted least squares
    sigma = 1e-3 * t
    coeffs, cov = fg.least_squares(t, sigma)
    y, sd = (t, sigma) if fam.is_linear else (np.log(t), sigma / t)
    # (the EDGES bases have condition numbers ~1e8: rounding of the weights shows at 1e-8)
    assert np.allclose(coeffs, weighted_lstsq(fam.basis(NU), y, sd), rtol=1e-6,
                       atol=1e-9 * np.abs(coeffs).max())
    a_w = fam.basis(NU) / sd[:, None]
    # against the normal equations, whose inverse is the less accurate of the two
    assert np.allclose(cov, np.linalg.inv(a_w.T @ a_w), rtol=1e-4)


def test_residual_rms_is_the_log_polynomial_residual_and_skips_exact_fits():
    t = 3000.0 * (NU / 75.0) ** -2.5 * (1 + 1e-3 * np.sin(NU / 3.0))
    rms = residual_rms(NU, t, (3, 7))
    assert rms == {3: fit_logpoly(NU, t, 3).rms_k, 7: fit_logpoly(NU, t, 7).rms_k}
    assert 0 < rms[7] < rms[3]
    few = NU[:8]
    assert residual_rms(few, t[:8], (3, 7)) == {3: fit_logpoly(few, t[:8], 3).rms_k}
    both = chromaticity_residuals(NU, {"a": t, "b": 2 * t})
    assert both["a"] == rms and both["b"][3] == pytest.approx(2 * rms[3], rel=1e-9)
