"""tanh model: textbook shape, analytic limits, reference cross-check, nuisance, tau_e, errors."""

import numpy as np
import pytest
from scipy.integrate import quad

from eorinfer.errors import ConfigError, InputError
from eorinfer.signal.base import z_to_freq
from eorinfer.signal.cosmology import C_LIGHT, DEFAULT_COSMOLOGY, SIGMA_T
from eorinfer.signal.recombination import dark_ages_history
from eorinfer.signal.spin import saturated_amplitude
from eorinfer.signal.tanh import TanhModel, tanh_reference
from tests.conftest import get_rng

NU = np.arange(40.0, 201.0, 1.0)
NU_PAPER = np.arange(50.0, 111.0, 1.0)


def _random_thetas(n, nuisance=False, seed=0):
    """Draws from SIGNAL_MODEL.md section 12's suggested tanh priors."""
    rng = get_rng(seed)
    cols = [10 ** rng.uniform(-2, 3, n), rng.uniform(8, 35, n), rng.uniform(0.5, 10, n),
            10 ** rng.uniform(0, 4, n), rng.uniform(5, 25, n), rng.uniform(0.5, 10, n),
            np.ones(n), rng.uniform(5, 15, n), rng.uniform(0.5, 5, n)]
    if nuisance:
        cols += [rng.uniform(0.8, 1.2, n), rng.uniform(-20, 20, n), rng.uniform(0.98, 1.02, n),
                 rng.uniform(-1, 1, n)]
    return np.column_stack(cols)


def test_ares_defaults_give_the_textbook_shape():
    m = TanhModel()
    assert m.defaults == {"J0": 10.0, "zJ": 20.0, "dzJ": 3.0, "T0": 1000.0, "zT": 8.0,
                          "dzT": 4.0, "x0": 1.0, "zx": 10.0, "dzx": 2.0}
    tp = m.turning_points(m.theta_from())
    nu_c, t_c = tp["C"]
    assert 60.0 < nu_c < 75.0 and t_c < -50.0
    nu_d, t_d = tp["D"]
    assert nu_d > 100.0 and t_d > 0.0
    assert tp["B"] is not None and tp["B"][0] < nu_c
    # the sampled spectrum agrees with the refined points
    dtb = m(NU, m.theta_from())
    assert dtb.min() == pytest.approx(t_c, abs=0.1)
    assert NU[np.argmin(dtb)] == pytest.approx(nu_c, abs=1.0)


def test_fast_path_matches_the_reference_implementation():
    m = TanhModel()
    thetas = _random_thetas(25)
    fast = m(NU, thetas)
    for th, row in zip(thetas, fast):
        np.testing.assert_allclose(row, tanh_reference(NU, th), rtol=1e-11, atol=1e-10)
        np.testing.assert_allclose(m(NU, th), row, rtol=1e-13, atol=1e-12)


def test_nuisance_matches_reference_and_its_definition():
    m = TanhModel(nuisance=True)
    thetas = _random_thetas(8, nuisance=True, seed=1)
    fast = m(NU_PAPER, thetas)
    base = TanhModel()
    for th, row in zip(thetas, fast):
        np.testing.assert_allclose(row, tanh_reference(NU_PAPER, th), rtol=1e-11, atol=1e-10)
        s_t, b_t, s_nu, b_nu = th[9:]
        direct = s_t * base(s_nu * NU_PAPER + b_nu, th[:9]) + b_t
        np.testing.assert_allclose(row, direct, rtol=1e-12, atol=1e-10)


def test_saturated_coupling_and_heating_limit():
    """x_alpha >> 1 and T_K >> T_gamma: delta T_b -> T_0(z) (1 - x_i), ARES's 27.97 mK at z=10."""
    m = TanhModel()
    theta = m.theta_from({"J0": 1e9, "zJ": 60.0, "dzJ": 0.5, "T0": 1e8, "zT": 60.0,
                          "dzT": 0.5, "x0": 0.0})
    z = np.array([10.0, 15.0, 20.0, 30.0])
    dtb = m(z_to_freq(z), theta)
    np.testing.assert_allclose(dtb, [27.97, 33.75, 38.67, 46.99], atol=0.01)
    np.testing.assert_allclose(dtb, saturated_amplitude(z), rtol=1e-5)


def test_saturated_coupling_without_heating_follows_t_gas():
    m = TanhModel()
    theta = m.theta_from({"J0": 1e9, "zJ": 60.0, "dzJ": 0.5, "T0": 0.0, "x0": 0.0})
    z = np.linspace(8.0, 30.0, 12)
    t_gas = dark_ages_history().T_gas(z)
    expect = saturated_amplitude(z) * (1.0 - DEFAULT_COSMOLOGY.T_gamma(z) / t_gas)
    np.testing.assert_allclose(m(z_to_freq(z), theta), expect, rtol=1e-6)


def test_full_ionization_erases_the_signal():
    m = TanhModel()
    theta = m.theta_from({"x0": 1.0, "zx": 100.0, "dzx": 0.5})
    np.testing.assert_allclose(m(NU, theta), 0.0, atol=1e-12)


def test_batch_and_cache_on_several_grids():
    m = TanhModel()
    thetas = _random_thetas(4, seed=2)
    a = m(NU, thetas)
    b = m(NU_PAPER, thetas)
    np.testing.assert_array_equal(m(NU, thetas), a)
    for th, row_a, row_b in zip(thetas, a, b):
        np.testing.assert_allclose(row_a, tanh_reference(NU, th), rtol=1e-11, atol=1e-10)
        np.testing.assert_allclose(row_b, tanh_reference(NU_PAPER, th), rtol=1e-11,
                                   atol=1e-10)


def test_histories_reproduce_the_spectrum():
    """delta T_b from the T_S and Q histories equals the model at nu(z)."""
    m = TanhModel()
    theta = m.theta_from()
    h = m.histories(theta)
    assert set(h) >= {"z", "J_alpha", "T_K", "T_S", "Q", "x_e"}
    z = h["z"]
    expect = saturated_amplitude(z) * (1 - h["Q"]) * (1 - h["T_gamma"] / h["T_S"])
    np.testing.assert_allclose(m(z_to_freq(z), theta), expect, rtol=1e-9, atol=1e-9)
    assert np.all(np.diff(h["J_alpha"]) <= 0)  # J_alpha grows towards low z
    np.testing.assert_allclose(h["T_K"] - h["T_gas"], 1000.0 / (1 + np.exp(2 * (z - 8) / 4)),
                               rtol=1e-10, atol=1e-9)


def test_tau_e_against_brute_force_and_planck():
    m = TanhModel()
    c = DEFAULT_COSMOLOGY
    theta = m.theta_from({"zx": 7.7, "dzx": 0.01})

    def integrand(z, extra):
        return C_LIGHT * SIGMA_T * c.n_H(z) * (1 + c.y_he + extra) / ((1 + z) * c.hubble(z))

    brute = quad(integrand, 0, 3, args=(c.y_he,))[0] + quad(integrand, 3, 7.7, args=(0.0,))[0]
    assert m.tau_e(theta) == pytest.approx(brute, rel=2e-3)
    # instantaneous reionization at z = 7.7 is Planck 2018's tau_e = 0.054
    assert m.tau_e(theta) == pytest.approx(0.054, abs=0.002)
    assert m.evaluate(NU).tau_e == pytest.approx(m.tau_e(m.theta_from()))


@pytest.mark.parametrize("name", ["dzJ", "dzT", "dzx"])
def test_step_widths_must_be_positive(name):
    m = TanhModel()
    with pytest.raises(ConfigError, match=f"signal.params.{name}.*\\(0.0, inf\\]"):
        m.theta_from({name: 0.0})
    theta = m.theta_from()
    theta[m.param_names.index(name)] = -1.0
    with pytest.raises(ConfigError, match=name):
        m(NU, theta)


def test_other_bad_inputs():
    m = TanhModel()
    theta = m.theta_from()
    with pytest.raises(ConfigError, match="x0"):
        m.theta_from({"x0": 1.5})
    with pytest.raises(ConfigError, match="J0"):
        m.theta_from({"J0": -1.0})
    with pytest.raises(ConfigError, match="freq_mhz"):
        m(np.array([-5.0, 50.0]), theta)
    with pytest.raises(ConfigError, match="freq_mhz"):
        m(np.array([50.0, 2000.0]), theta)
    with pytest.raises(ConfigError, match="parameter of the 'tanh' model"):
        m.theta_from({"s_T": 1.1})  # nuisance not enabled
    with pytest.raises(InputError, match="shape"):
        m(NU, theta[:5])
    with pytest.raises(ConfigError, match="nan"):
        m(NU, np.where(np.arange(9) == 3, np.nan, theta))


def test_model_pickles_for_process_pools():
    import pickle

    m = TanhModel(nuisance=True)
    theta = m.theta_from({"b_T": 3.0})
    expect = m(NU_PAPER, theta)
    clone = pickle.loads(pickle.dumps(m))
    np.testing.assert_array_equal(clone(NU_PAPER, theta), expect)
    assert clone.param_names == m.param_names
