"""Dark-ages history against CAMB/Recfast values for ARES's 'user' cosmology (SIGNAL_MODEL §3)."""

import numpy as np
import pytest

from eorinfer.errors import ConfigError
from eorinfer.signal.cosmology import Cosmology
from eorinfer.signal.recombination import dark_ages_history

# Stated tolerances: T_K within 1 %, x_e within 10 % of CAMB (we get ~0.5 % and ~1.5 %).
T_REF = {60: 70.31, 30: 19.84, 20: 9.323, 10: 2.607}
XE_REF = {60: 2.46e-4, 20: 2.12e-4}


@pytest.mark.parametrize("z", sorted(T_REF))
def test_gas_temperature_matches_camb(z):
    da = dark_ages_history(Cosmology())
    assert float(da.T_gas(z)) == pytest.approx(T_REF[z], rel=0.01)


@pytest.mark.parametrize("z", sorted(XE_REF))
def test_residual_ionisation_matches_camb(z):
    da = dark_ages_history(Cosmology())
    assert float(da.x_e(z)) == pytest.approx(XE_REF[z], rel=0.10)


def test_physical_limits():
    c = Cosmology()
    da = dark_ages_history(c)
    # tightly Compton-coupled before z ~ 500: T_gas = T_gamma to 0.1 %
    assert float(da.T_gas(800.0)) == pytest.approx(float(c.T_gamma(800.0)), rel=1e-3)
    # after decoupling the gas cools adiabatically: T ~ (1+z)^2 between z = 20 and 10 within 10 %
    slope = np.log(da.T_gas(10.0) / da.T_gas(20.0)) / np.log(11.0 / 21.0)
    assert 1.8 < slope < 2.0
    # hydrogen recombination: half ionised near z ~ 1270, freeze-out x_e ~ 2e-4
    assert 0.3 < float(da.x_e(1270.0)) < 0.7
    assert np.all(np.diff(da.x_e_grid) >= -1e-12)  # x_e grows with z


def test_cached_per_cosmology_and_range_check():
    assert dark_ages_history(Cosmology()) is dark_ages_history(Cosmology())
    with pytest.raises(ConfigError, match="z"):
        dark_ages_history(Cosmology()).T_gas(5000.0)
