"""Collapsed fraction: SIGNAL_MODEL §4 numbers and analytic cross-checks."""

import math

import numpy as np
import pytest
from scipy.integrate import quad

from eorinfer.errors import ConfigError
from eorinfer.signal.cosmology import Cosmology
from eorinfer.signal.hmf import (
    eh98_transfer,
    fcoll_of_nu,
    hmf_tables,
    m_min,
    multiplicity,
)

C = Cosmology()
# ARES (hmf + CAMB, Sheth-Tormen, T_min = 1e4 K) at z = 30 ... 6, and the ratios ours / ARES:
# with the Eisenstein-Hu fallback (the ratios the spec predicts: its 0.4-0.8 % sigma(M) excess
# over CAMB amplified by nu^2) and with the shipped CAMB transfer function. CAMB's f_coll is
# *below* ARES's table at high z: ARES's table is not a full CAMB transfer function (its hmf
# settings differ; docs/physical_model.md). Both ratio sets are required within 1 %.
FCOLL_ARES = {30: 9.97e-8, 25: 4.59e-6, 20: 1.267e-4, 15: 2.104e-3, 10: 2.112e-2, 6: 9.41e-2}
RATIO_EH = {30: 1.100, 25: 1.075, 20: 1.054, 15: 1.035, 10: 1.020, 6: 1.010}
RATIO_CAMB = {30: 0.915, 25: 0.944, 20: 0.968, 15: 0.984, 10: 0.994, 6: 0.9985}


def test_m_min_examples():
    np.testing.assert_allclose(m_min(1e4, np.array([30.0, 20, 10]), C),
                               [1.70e7, 3.06e7, 8.06e7], rtol=5e-3)
    # M_min ~ T_min^1.5
    assert m_min(1e5, 10.0, C) / m_min(1e4, 10.0, C) == pytest.approx(10**1.5)


@pytest.mark.parametrize("z", sorted(FCOLL_ARES))
def test_fcoll_from_shipped_camb_table_against_ares_table(z):
    tab = hmf_tables(C)
    assert tab.source == "camb"
    assert float(tab.fcoll(z, 1e4)) / FCOLL_ARES[z] == pytest.approx(RATIO_CAMB[z], abs=0.01)


@pytest.mark.camb_fallback
@pytest.mark.parametrize("z", sorted(FCOLL_ARES))
def test_fcoll_from_eisenstein_hu_fallback_against_ares_table(z):
    tab = hmf_tables(C, source="builtin")
    assert tab.source == "builtin"
    assert float(tab.fcoll(z, 1e4)) / FCOLL_ARES[z] == pytest.approx(RATIO_EH[z], abs=0.01)


def test_sheth_tormen_closed_form_matches_quadrature_and_limits():
    for nu in (0.5, 2.0, 5.0):
        num, _ = quad(multiplicity, nu, np.inf)
        assert fcoll_of_nu(nu) == pytest.approx(num, rel=1e-8)
        num_ps, _ = quad(lambda x: multiplicity(x, "PS"), nu, np.inf)
        assert fcoll_of_nu(nu, "PS") == pytest.approx(num_ps, rel=1e-8)
    assert fcoll_of_nu(1e-8) == pytest.approx(1.0, abs=2e-3)  # all mass collapsed
    assert fcoll_of_nu(1e-8, "PS") == pytest.approx(1.0)


def test_transfer_function_limits():
    assert eh98_transfer(np.array([1e-6]), C)[0] == pytest.approx(1.0, abs=1e-3)
    k = np.logspace(-4, 3, 200)
    t = eh98_transfer(k, C)
    assert np.all(t > 0) and np.all(t <= 1.0 + 1e-3)
    # small-scale slope: T ~ ln(k) / k^2
    assert -2.0 < np.log(t[-1] / t[-20]) / np.log(k[-1] / k[-20]) < -1.5


def test_sigma8_normalisation_and_growth():
    tab = hmf_tables(C)
    m8 = 4 * math.pi / 3 * C.rho_m0_msun_mpc3 * (8 / C.h) ** 3
    assert float(tab.sigma(m8)) == pytest.approx(C.sigma8, rel=1e-4)
    # matter era with radiation: D(z=20)/D(z=30) a little above 31/21 (radiation slows growth)
    ratio = float(tab.growth(20.0) / tab.growth(30.0))
    assert 1.47 < ratio < 1.50
    assert float(tab.growth(0.0)) == pytest.approx(1.0)


def test_derivative_conventions():
    tab = hmf_tables(C)
    z = np.array([30.0, 20, 10, 6])
    tot = tab.dfcoll_dz(z, 1e4)
    h = 1e-3
    fd = (tab.fcoll(z + h, 1e4) - tab.fcoll(z - h, 1e4)) / (2 * h)
    np.testing.assert_allclose(tot, fd, rtol=1e-5)
    ratio = tab.dfcoll_dz(z, 1e4, "ares") / tot
    # spec: 0.881 at z = 30 ... 0.863 at z = 6
    np.testing.assert_allclose(ratio, [0.881, 0.876, 0.868, 0.863], atol=3e-3)
    with pytest.raises(ConfigError, match="hmf_model"):
        hmf_tables(C, "Tinker")


def test_fcoll_table_matches_direct_and_is_cached():
    from eorinfer.signal.hmf import fcoll_table

    tab = fcoll_table(C, 1e4)
    assert tab is fcoll_table(C, 1e4)
    assert tab.z[0] == 0.0 and tab.z[-1] == pytest.approx(60.0)
    i = int(np.argmin(np.abs(tab.z - 20.0)))
    assert tab.fcoll[i] == pytest.approx(float(hmf_tables(C).fcoll(20.0, 1e4)), rel=1e-12)
    # the tabulated total derivative is the derivative of the tabulated f_coll
    grad = np.gradient(tab.fcoll, tab.z)
    np.testing.assert_allclose(grad[100:-100], tab.dfdz_total[100:-100], rtol=2e-3)
    with pytest.raises(ConfigError, match="t_min"):
        fcoll_table(C, -1.0)
