"""Gaussian and flattened-Gaussian troughs: exact troughs, widths, limits, bad input."""

import numpy as np
import pytest

from eorinfer.errors import ConfigError, InputError
from eorinfer.signal.base import SignalModel
from eorinfer.signal.flattened import FlattenedGaussianModel
from eorinfer.signal.gaussian import GaussianModel

NU = np.arange(40.0, 200.5, 0.5)


def test_gaussian_trough_is_exactly_nu0_a_plus_b():
    g = GaussianModel()
    theta = g.theta_from({"A": -250.0, "nu0": 83.7, "sigma": 7.5, "b": 12.0})
    tp = g.turning_points(theta)
    assert tp == {"B": None, "C": (83.7, -238.0), "D": None}
    # the spectrum attains it at nu0, and nowhere lower
    assert g(np.array([83.7]), theta)[0] == pytest.approx(-238.0, abs=1e-12)
    assert g(NU, theta).min() >= -238.0


def test_gaussian_ares_defaults_and_half_width():
    g = GaussianModel()
    assert g.defaults == {"A": -100.0, "nu0": 70.0, "sigma": 10.0, "b": 0.0}
    theta = g.theta_from()
    # at nu0 +- sigma sqrt(2 ln 2) the trough is at half depth
    half = 10.0 * np.sqrt(2 * np.log(2))
    np.testing.assert_allclose(g(np.array([70 - half, 70 + half]), theta), -50.0, rtol=1e-12)


def test_generic_finder_agrees_with_the_analytic_gaussian_trough():
    g = GaussianModel()
    theta = np.array([-123.0, 91.234, 13.0, 4.0])
    generic = SignalModel.turning_points(g, theta)
    assert generic["B"] is None and generic["D"] is None
    assert generic["C"][0] == pytest.approx(91.234, abs=1e-4)
    assert generic["C"][1] == pytest.approx(-119.0, abs=1e-8)


def test_batch_equals_rows():
    g = GaussianModel()
    thetas = np.array([[-100.0, 70.0, 10.0, 0.0], [-50.0, 90.0, 5.0, 3.0]])
    out = g(NU, thetas)
    assert out.shape == (2, NU.size)
    for row, th in zip(out, thetas):
        np.testing.assert_allclose(row, g(NU, th), rtol=1e-13, atol=1e-12)


def test_flattened_trough_depth_and_exact_fwhm():
    f = FlattenedGaussianModel()
    for tau in (0.01, 1.0, 7.0, 30.0):
        theta = np.array([480.0, 77.0, 20.0, tau])
        assert f.turning_points(theta)["C"] == (77.0, -480.0)
        vals = f(np.array([77.0, 67.0, 87.0]), theta)
        np.testing.assert_allclose(vals, [-480.0, -240.0, -240.0], rtol=1e-10)


def test_flattened_tends_to_gaussian_of_same_fwhm_as_tau_to_zero():
    f = FlattenedGaussianModel()
    g = GaussianModel()
    w = 20.0
    sigma = w / (2 * np.sqrt(2 * np.log(2)))
    flat = f(NU, np.array([300.0, 75.0, w, 1e-8]))
    gauss = g(NU, np.array([-300.0, 75.0, sigma, 0.0]))
    np.testing.assert_allclose(flat, gauss, atol=1e-5)


def test_flattening_widens_the_bottom():
    f = FlattenedGaussianModel()
    nu = np.array([77.0 + 6.0])
    shallow = f(nu, np.array([500.0, 77.0, 19.0, 0.1]))[0]
    flat = f(nu, np.array([500.0, 77.0, 19.0, 7.0]))[0]
    assert flat < shallow < 0  # deeper (closer to -A) off-centre when flatter


@pytest.mark.parametrize("name, value", [("sigma", 0.0), ("sigma", -1.0), ("nu0", 0.0),
                                         ("A", 5.0)])
def test_gaussian_domain_errors(name, value):
    g = GaussianModel()
    with pytest.raises(ConfigError, match=f"signal.params.{name}"):
        g.theta_from({name: value})
    theta = g.theta_from()
    theta[g.param_names.index(name)] = value
    with pytest.raises(ConfigError, match=name):
        g(NU, theta)


def test_flattened_domain_and_shape_errors():
    f = FlattenedGaussianModel()
    with pytest.raises(ConfigError, match="w"):
        f.theta_from({"w": 0.0})
    with pytest.raises(ConfigError, match="tau_flat"):
        f.theta_from({"tau_flat": -1.0})
    with pytest.raises(ConfigError, match="freq_mhz"):
        f(np.array([0.0, 70.0]), f.theta_from())
    with pytest.raises(InputError, match="shape"):
        f(NU, np.ones(3))
    with pytest.raises(ConfigError, match="unknown|parameter of"):
        f.theta_from({"sigma": 3.0})



def test_flattened_one_vector_path_equals_the_batch_path(rng):
    """The scalar one-vector kernel agrees with the broadcast batch kernel to rounding."""
    model = FlattenedGaussianModel()
    freq = np.linspace(40.0, 200.0, 161)
    batch = np.column_stack([rng.uniform(0.0, 1000.0, 50), rng.uniform(45.0, 190.0, 50),
                             rng.uniform(1.0, 60.0, 50), rng.uniform(1e-6, 40.0, 50)])
    together = model(freq, batch)
    one = np.array([model(freq, row) for row in batch])
    np.testing.assert_allclose(one, together, rtol=1e-12, atol=1e-12 * np.abs(together).max())
