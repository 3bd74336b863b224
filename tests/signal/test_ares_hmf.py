"""ARES's halo-mass-function table recipe (eorinfer.signal.ares_hmf), the ``ares`` convention's.

Three independent references: ARES's own f_coll table values (SIGNAL_MODEL.md 4.2), the
``hmf`` package run with ARES's settings (skipped without hmf), and a fresh CAMB build of the
shipped table (skipped without camb).
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pytest

from eorinfer.errors import ConfigError
from eorinfer.signal import ares_hmf, hmf
from eorinfer.signal.cosmology import DEFAULT_COSMOLOGY as C
from eorinfer.signal.physical import PhysicalModel
from eorinfer.signal.physical.conventions import ARES
from eorinfer.signal.shipped import shipped_paths
from eorinfer.signal.spline import PiecewiseCubic
from eorinfer.utils.cache import load_arrays

# ARES (hmf + CAMB, Sheth-Tormen, T_min = 1e4 K), as in tests/signal/test_hmf.py
FCOLL_ARES = {30: 9.97e-8, 25: 4.59e-6, 20: 1.267e-4, 15: 2.104e-3, 10: 2.112e-2, 6: 9.41e-2}
MASSES = (1e5, 1e6, 1e7, 1e8, 1e9, 1e10)  # M_sun


@pytest.mark.parametrize("z", sorted(FCOLL_ARES))
def test_ares_recipe_reproduces_ares_fcoll_table(z):
    """The full CAMB recipe is 0.15-8.5 % off ARES's table (test_hmf); ARES's recipe is not."""
    tab = hmf.hmf_tables(C, recipe="ares")
    assert (tab.source, tab.recipe) == ("camb", "ares")
    # the table values have 3-4 significant digits: 0.2 % covers their rounding
    assert float(tab.fcoll(z, 1e4)) / FCOLL_ARES[z] == pytest.approx(1.0, abs=2e-3)


def test_recipe_differences_have_the_documented_size_and_sign():
    full, ares = hmf.hmf_tables(C), hmf.hmf_tables(C, recipe="ares")
    ratio = np.array([float(ares.sigma(m) / full.sigma(m)) for m in MASSES])
    # CAMB stops at k = ln 100 Mpc^-1 and Eisenstein-Hu continues: more small-scale power
    np.testing.assert_allclose(ratio[:4], [1.0174, 1.0069, 1.0031, 1.0014], atol=3e-4)
    assert np.all(np.diff(ratio) < 0)
    # the 0.06 eV neutrino's growth: slower at low z, faster at high z than massless
    g = [float(ares.growth(z) / full.growth(z)) for z in (10.0, 20.0, 30.0)]
    np.testing.assert_allclose(g, [0.99961, 1.00011, 1.00051], atol=5e-5)


def test_conventions_pick_their_recipe():
    assert PhysicalModel(convention="ares").sources.tables.recipe == "ares"
    assert PhysicalModel(convention="consistent").sources.tables.recipe == "camb-growth"
    # a custom convention may take the other recipe; the history moves by ~1.5 mK (f_coll)
    nu = np.linspace(50.0, 110.0, 61)
    full = PhysicalModel(convention=dataclasses.replace(ARES, hmf_recipe="full"))
    d = PhysicalModel().evaluate(nu).dtb_mk - full.evaluate(nu).dtb_mk
    assert 0.5 < np.max(np.abs(d)) < 3.0


def test_recipe_is_validated():
    with pytest.raises(ConfigError, match="hmf_recipe.*full, ares, camb-growth"):
        hmf.hmf_tables(C, recipe="hmf")


def test_builtin_fallback_ignores_the_recipe():
    tab = hmf.hmf_tables(C, source="builtin", recipe="ares")
    assert (tab.source, tab.recipe) == ("builtin", "full")
    assert hmf.tables_cache_key(C, "builtin", "ares") == hmf.tables_cache_key(C, "builtin")
    keys = {hmf.tables_cache_key(C, "camb", r) for r in hmf.HMF_RECIPES}
    assert len(keys) == len(hmf.HMF_RECIPES)


def test_camb_growth_recipe_is_camb_growth_on_the_full_transfer_function():
    """The consistent convention's D(z) is CAMB's; its sigma(M) is the full recipe's."""
    full, cg = hmf.hmf_tables(C), hmf.hmf_tables(C, recipe="camb-growth")
    masses = np.array(MASSES)
    np.testing.assert_array_equal(cg.sigma(masses), full.sigma(masses))
    z = np.array([0.0, 1.0, 6.0, 10.0, 20.0, 30.0])
    ratio = cg.growth(z) / full.growth(z)
    # the same today and where radiation is negligible; the integral falls behind the
    # perturbation equations' growing mode as radiation matters (SIGNAL_MODEL 4.2's formula)
    assert ratio[0] == pytest.approx(1.0, abs=1e-12)
    assert ratio[1] == pytest.approx(1.0, abs=1e-3)
    np.testing.assert_allclose(ratio[2:], [1.00447, 1.00759, 1.01541, 1.02322], atol=2e-4)


@pytest.mark.slow
def test_camb_growth_spline_matches_camb_between_its_knots():
    camb_backend = pytest.importorskip("eorinfer.signal.camb_backend")
    pytest.importorskip("camb")
    zp1, d = camb_backend.camb_growth(C)
    tab = hmf.hmf_tables(C, recipe="camb-growth")  # the shipped table: equal to a fresh one
    fresh = hmf._growth_spline(C, "camb-growth")
    # the shipped table was built by another CAMB/libm build: equal to rounding (a last-place
    # difference or two), not bit for bit
    np.testing.assert_allclose(tab._lngrowth.x, fresh.x, rtol=1e-12, atol=0.0)
    np.testing.assert_allclose(tab._lngrowth.c, fresh.c, rtol=1e-12,
                               atol=1e-12 * np.max(np.abs(fresh.c)))
    np.testing.assert_allclose(tab.growth(zp1 - 1.0), d, rtol=1e-12)
    # between the knots: a spline through every other knot misses the skipped ones by
    # < 1e-5 (measured 5e-6), so the full spline (half the spacing, error ~ h^4) is good
    # to better than 1e-6
    half = PiecewiseCubic.not_a_knot(np.log(zp1[::2]), np.log(d[::2]))
    assert np.max(np.abs(half(np.log(zp1[1::2])) - np.log(d[1::2]))) < 1e-5


def test_shipped_ares_table_equals_a_fresh_build():
    pytest.importorskip("camb")
    fresh = hmf._build_arrays(C, "camb", "ares")
    got = load_arrays(shipped_paths()["hmf_ares"], hmf._SPLINE_NAMES)
    # the shipped table was built on another machine (another CAMB/libm build): equal to
    # rounding, rtol 1e-12 (atol 1e-12 of the array's largest entry, for entries near zero),
    # not bit for bit
    for name in hmf._SPLINE_NAMES:
        np.testing.assert_allclose(got[name], fresh[name], rtol=1e-12,
                                   atol=1e-12 * np.max(np.abs(fresh[name])), err_msg=name)


@pytest.mark.slow
def test_ares_recipe_matches_the_hmf_package_run_as_ares_runs_it():
    """hmf's MassFunction with ARES's settings (HaloMassFunction._MF, ARES defaults)."""
    camb = pytest.importorskip("camb")
    hmf_pkg = pytest.importorskip("hmf")
    params = camb.CAMBparams()
    params.set_matter_power(kmax=ares_hmf.ARES_CAMB_KMAX, k_per_logint=11)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mf = hmf_pkg.MassFunction(
            Mmin=4, Mmax=18, dlog10m=0.01, z=0.0, hmf_model="ST",
            cosmo_params={"Om0": C.omega_m, "Ob0": C.omega_b, "H0": 100.0 * C.h},
            growth_params={"dlna": 2e-6}, sigma_8=C.sigma8, n=C.ns, transfer_model="CAMB",
            transfer_params={"camb_params": params, "extrapolate_with_eh": True},
            dlnk=1e-2, lnk_min=-20.0, lnk_max=10.0)
        mass = mf.m / C.h  # hmf masses are M_sun / h
        tab = hmf.hmf_tables(C, recipe="ares")
        sig = np.interp(np.log(MASSES), np.log(mass), mf.sigma)
        np.testing.assert_allclose(tab.sigma(np.array(MASSES)), sig, rtol=4e-4)
        for z in (10.0, 20.0, 30.0):
            mf.update(z=z)
            assert float(tab.growth(z)) == pytest.approx(mf.growth_factor, rel=1e-4)
