"""The EDGES foreground forms: closed-form definitions, exact self-fits, marginalisability."""

import numpy as np
import pytest

from eorinfer.config import load_config
from eorinfer.config.models import ForegroundConfig
from eorinfer.errors import ConfigError
from eorinfer.foreground import EdgesPhysicalForeground, EdgesPolyForeground, make_foreground
from eorinfer.foreground.edges import linearised_coefficients, physical_closed_form
from eorinfer.inference.model import ForegroundBasis

NU = np.linspace(51.0, 99.0, 121)


def test_linear_polynomial_is_its_closed_form():
    a = np.array([1750.0, -40.0, 12.0, -3.0, 0.5])
    fg = EdgesPolyForeground(4, 75.0, beta=-2.5)
    direct = sum(a[i] * (NU / 75.0) ** (i - 2.5) for i in range(5))
    assert np.allclose(fg(NU, a), direct, rtol=1e-14, atol=0)
    assert fg.is_linear and fg.param_names == ("a0", "a1", "a2", "a3", "a4")


def test_physical_form_is_its_closed_form_and_the_first_order_physical_model():
    a = np.array([1750.0, -87.5, 35.0, -17.5, 1.0])
    fg = EdgesPhysicalForeground(4, 75.0)
    x = NU / 75.0
    lx = np.log(x)
    direct = (a[0] * x**-2.5 + a[1] * x**-2.5 * lx + a[2] * x**-2.5 * lx**2 + a[3] * x**-4.5
              + a[4] * x**-2.0)
    assert np.allclose(fg(NU, a), direct, rtol=1e-14, atol=0)
    # the linear form is the non-linear physical model to first order in b1, b2, b3
    errs = []
    for eps in (1e-2, 5e-3, 2.5e-3):
        b = np.array([1750.0, -5 * eps, 2 * eps, eps, 1.0])
        exact = physical_closed_form(NU, b, 75.0, -2.5)
        errs.append(np.max(np.abs(fg(NU, linearised_coefficients(b)) - exact)))
    assert errs[0] / errs[1] == pytest.approx(4.0, rel=0.1)  # the error is second order
    assert errs[1] / errs[2] == pytest.approx(4.0, rel=0.1)
    b0 = np.array([1750.0, 0.0, 0.0, 0.0, 3.0])  # no curvature, no absorption: exact
    assert np.allclose(physical_closed_form(NU, b0), fg(NU, linearised_coefficients(b0)),
                       rtol=1e-14)


@pytest.mark.parametrize("make, coeffs", [
    (lambda: EdgesPolyForeground(4, 75.0), [1750.0, -40.0, 12.0, -3.0, 0.5]),
    (lambda: EdgesPolyForeground(6, 75.0), [1750.0, -40.0, 12.0, -3.0, 0.5, 0.1, -0.02]),
    (lambda: EdgesPhysicalForeground(4, 75.0), [1750.0, -87.5, 35.0, -17.5, 1.0]),
])
def test_fit_of_own_noiseless_output_to_1e9(make, coeffs):
    fg = make()
    t = fg(NU, coeffs)
    res = fg.fit_result(NU, t, np.full(NU.size, 0.025))
    assert np.max(np.abs(res.residual_k)) < 1e-9
    assert np.allclose(res.coeffs, coeffs, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("family", ["edges_poly", "edges_physical"])
def test_inference_basis_matches_the_foreground_package_and_is_linear(family):
    fg = make_foreground(ForegroundConfig(model=family, degree=4))
    basis = ForegroundBasis(NU, family, 4, 75.0, -2.5)
    assert basis.is_linear
    assert np.array_equal(basis.matrix, fg.basis(NU))
    a = np.array([1700.0, -30.0, 10.0, -5.0, 2.0])
    assert np.allclose(basis(a), fg(NU, a), rtol=1e-14)
    coeffs, _ = basis.least_squares(basis(a), np.full(NU.size, 0.01))
    assert np.allclose(coeffs, a, rtol=1e-7)


def test_physical_form_has_five_terms_and_configs_accept_both():
    with pytest.raises(ConfigError, match="foreground.degree"):
        EdgesPhysicalForeground(3, 75.0)
    cfg = load_config(None, ['foreground.model="edges_physical"', "foreground.degree=4"])
    assert make_foreground(cfg.foreground).name == "edges_physical"
    with pytest.raises(ConfigError, match="foreground.model"):
        load_config(None, ['foreground.model="edges"'])
