"""Spin and brightness temperature: the worked numbers and limits of SIGNAL_MODEL §7."""

import numpy as np
import pytest

from eorinfer.signal.cosmology import J21_PHOTON, Cosmology
from eorinfer.signal.spin import (
    TAU_PREFACTOR,
    collisional_coupling,
    delta_tb,
    kappa_eh,
    kappa_hh,
    lya_coupling,
    lya_coupling_constant,
    saturated_amplitude,
    spin_temperature,
)

C = Cosmology()


def test_constants():
    assert TAU_PREFACTOR == pytest.approx(5.451e-14, rel=1e-3)
    assert lya_coupling_constant(C) == pytest.approx(1.8045e11, rel=1e-3)


def test_kappa_linear_and_clamped():
    assert kappa_hh(0.1) == kappa_hh(1.0) == pytest.approx(1.38e-13)
    assert kappa_hh(1e6) == pytest.approx(7.87e-10)
    assert kappa_eh(1e6) == pytest.approx(8.11e-9)
    assert kappa_hh(5.0) == pytest.approx(0.5 * (2.71e-13 + 6.60e-13))


def test_collisional_coupling_examples():
    assert collisional_coupling(20, 10, C.n_H(20), cosmo=C) == pytest.approx(2.10e-3, rel=5e-3)
    assert collisional_coupling(30, 20, C.n_H(30), cosmo=C) == pytest.approx(2.83e-2, rel=5e-3)


def test_saturated_amplitude_examples():
    got = saturated_amplitude(np.array([10.0, 15, 20, 30]), C)
    np.testing.assert_allclose(got, [27.97, 33.76, 38.68, 47.00], rtol=1e-3)


def test_saturated_limit_and_no_coupling_limit():
    z = np.linspace(8, 30, 12)
    tk = 1e6 * np.ones_like(z)
    ts, dtb = delta_tb(z, tk, 1e3 * J21_PHOTON * 1e4, x_ion=0.3, cosmo=C)
    # T_K >> T_gamma and saturated coupling: dTb -> T0 (1 - x)
    np.testing.assert_allclose(dtb, saturated_amplitude(z, C) * 0.7, rtol=1e-3)
    # no coupling at all: T_S = T_gamma, dTb = 0
    ts0 = spin_temperature(C.T_gamma(z), 5.0, 0.0, 0.0)
    np.testing.assert_allclose(ts0, C.T_gamma(z))


def test_spin_temperature_weighted_harmonic_mean_and_broadcasting():
    tg, tk = 50.0, 10.0
    ts = spin_temperature(tg, tk, 1.0, 0.0)
    assert ts == pytest.approx(2.0 / (1 / tg + 1 / tk))
    tk2 = np.full((3, 4), 10.0)
    ts2, dtb2 = delta_tb(np.linspace(10, 20, 4), tk2, 0.0, cosmo=C)
    assert ts2.shape == dtb2.shape == (3, 4)
    assert np.all(dtb2 < 0)
    assert lya_coupling(19.0, 20.0 * J21_PHOTON) == pytest.approx(
        1.8045e11 * 20 * 6.1166e-11 / 20, rel=1e-3)
