"""Background cosmology: the derived numbers of SIGNAL_MODEL.md section 2."""

import numpy as np
import pytest

from eorinfer.errors import ConfigError
from eorinfer.signal.cosmology import DELTA_NU_LW, J21_PHOTON, Cosmology


def test_derived_numbers_match_spec():
    c = Cosmology()
    assert c.y_he == pytest.approx(0.08126, rel=1e-4)
    assert c.n_H0 == pytest.approx(1.8894e-7, rel=5e-4)
    assert c.rho_b0 == pytest.approx(4.1897e-31, rel=5e-4)
    assert c.mean_baryon_mass == pytest.approx(2.0508e-24, rel=2e-4)
    # rho_b0 / (m_b n_H0) = 1 + y exactly
    assert c.rho_b0 / (c.mean_baryon_mass * c.n_H0) == pytest.approx(1 + c.y_he, rel=1e-12)
    assert DELTA_NU_LW == pytest.approx(8.2246e14, rel=1e-4)
    assert J21_PHOTON == pytest.approx(6.1166e-11, rel=1e-4)
    assert c.omega_r * c.h**2 == pytest.approx(2.47e-5 * (2.7255 / 2.725) ** 4 * 1.6917, rel=1e-3)


def test_hubble_limits():
    c = Cosmology()
    assert c.hubble(0.0) == pytest.approx(c.H0)
    # matter domination: H ~ H0 sqrt(Om) (1+z)^1.5 at high z without radiation
    z = 500.0
    assert c.hubble(z) / (c.H0 * np.sqrt(c.omega_m) * (1 + z) ** 1.5) == pytest.approx(1, rel=1e-6)
    # radiation raises H by sqrt(1 + Or (1+z)/Om), i.e. ~ (1+z)/z_eq / 2 at z >> 1
    ratio = c.hubble_rad(z) / c.hubble(z)
    assert ratio == pytest.approx(np.sqrt(1 + c.omega_r * (1 + z) / c.omega_m), rel=1e-4)
    assert 1.05 < ratio < 1.09


def test_validation():
    with pytest.raises(ConfigError, match="cosmology.h"):
        Cosmology(h=-1.0)
    with pytest.raises(ConfigError, match="cosmology.omega_b"):
        Cosmology(omega_b=0.5, omega_m=0.3)


def test_planck18_and_hashable_cache_key():
    p = Cosmology.planck18()
    assert p.omega_b * p.h**2 == pytest.approx(0.022383, rel=1e-3)
    assert hash(p) != hash(Cosmology()) and Cosmology() == Cosmology()
