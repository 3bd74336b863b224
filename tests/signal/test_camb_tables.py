"""The CAMB-built tables (dark-ages history, transfer function behind sigma(M) and f_coll):
shipped tables against CAMB itself and CAMB's published numbers; the no-camb fallback, forced
(``source="builtin"``) and automatic (camb import blocked), marked ``camb_fallback``."""

import math
import sys

import numpy as np
import pytest

from eorinfer.errors import ConfigError
from eorinfer.signal import camb_backend, hmf, recombination
from eorinfer.signal.camb_backend import CambFallbackWarning, CambMissingError
from eorinfer.signal.cosmology import Cosmology
from eorinfer.signal.physical import PhysicalModel

C = Cosmology()
# CAMB/Recfast for ARES's 'user' cosmology, as published in SIGNAL_MODEL.md section 3 (rounded:
# compared to one unit of the last digit)
T_REF = {60: (70.31, 0.01), 30: (19.84, 0.01), 20: (9.323, 0.001), 10: (2.607, 0.001)}
XE_REF = {60: (2.46e-4, 0.01e-4), 20: (2.12e-4, 0.01e-4)}


def _m_of_r(radius_mpc: np.ndarray) -> np.ndarray:
    return 4.0 * math.pi / 3.0 * C.rho_m0_msun_mpc3 * radius_mpc**3


@pytest.fixture
def no_camb(monkeypatch):
    """``import camb`` fails (as on a machine without it); in-memory table caches cleared."""
    monkeypatch.setitem(sys.modules, "camb", None)
    hmf.hmf_tables.cache_clear()
    recombination.dark_ages_history.cache_clear()
    yield
    hmf.hmf_tables.cache_clear()
    recombination.dark_ages_history.cache_clear()


# --- the shipped tables, no camb needed ------------------------------------------------------
def test_shipped_dark_ages_give_the_published_camb_values():
    da = recombination.dark_ages_history(C)
    assert da.source == "camb"
    for z, (ref, unit) in T_REF.items():
        assert float(da.T_gas(z)) == pytest.approx(ref, abs=unit)
    for z, (ref, unit) in XE_REF.items():
        assert float(da.x_e(z)) == pytest.approx(ref, abs=unit)


def test_default_cosmology_runs_from_shipped_tables_without_camb(no_camb, recwarn):
    model = PhysicalModel()
    assert model.table_sources == {"dark_ages": "camb", "transfer": "camb"}
    assert not [w for w in recwarn if issubclass(w.category, CambFallbackWarning)]
    out = model.evaluate(np.arange(50.0, 121.0))
    nu_c, t_c = out.turning_points["C"]
    assert 68.5 < nu_c < 70.0 and -135.0 < t_c < -125.0


# --- against CAMB itself -------------------------------------------------------------------------
def test_shipped_dark_ages_reproduce_camb_to_0p05_percent(rng):
    pytest.importorskip("camb")
    da = recombination.dark_ages_history(C)
    grid = da.z_grid
    # between the nodes (worst case for the interpolation) and at random redshifts
    z = np.concatenate([0.5 * (grid[1:] + grid[:-1]), rng.uniform(0.0, 1700.0, 500)])
    t_camb, x_camb = camb_backend.thermal_history(C, z)
    assert np.max(np.abs(da.T_gas(z) / t_camb - 1.0)) < 5e-4
    assert np.max(np.abs(da.x_e(z) / x_camb - 1.0)) < 5e-4


@pytest.fixture(scope="module")
def camb_to_100():
    """CAMB's linear power to k = 100 Mpc^-1 (a few seconds): its own sigma(R) is converged
    to 0.02 % for R >= 0.03 Mpc (M >= 4e6 M_sun)."""
    pytest.importorskip("camb")
    return camb_backend.linear_results(C, kmax=100.0)


@pytest.mark.slow
def test_shipped_sigma_reproduces_camb_sigma8_and_sigma_r(camb_to_100):
    tab = hmf.hmf_tables(C)
    assert tab.source == "camb"
    radius = np.array([8.0 / C.h, 5.0, 2.0, 1.0, 0.5, 0.2, 0.1, 0.05, 0.03])
    ours = tab.sigma(_m_of_r(radius))
    ref = camb_backend.camb_sigma_r(camb_to_100, C, radius)
    np.testing.assert_allclose(ours, ref, rtol=1e-3)
    assert float(ours[0]) == pytest.approx(C.sigma8, rel=1e-4)
    assert float(ref[0]) == pytest.approx(C.sigma8, rel=1e-3)  # CAMB's sigma8 and its sigma(R)


@pytest.mark.slow
def test_shipped_hmf_table_equals_a_fresh_camb_build_and_small_scale_sigma(monkeypatch):
    """One CAMB run to K_MAX_CAMB (~20-60 s): the fresh build equals the shipped table to
    rounding (rtol 1e-12), and sigma(R) follows CAMB's own down to R = 5 kpc (M = 2e4 M_sun)."""
    pytest.importorskip("camb")
    from eorinfer.signal.shipped import shipped_paths
    from eorinfer.utils.cache import load_arrays

    res = camb_backend.linear_results(C)
    monkeypatch.setattr(camb_backend, "linear_results", lambda cosmo, kmax=None: res)
    fresh = hmf._build_arrays(C, "camb")
    got = load_arrays(shipped_paths()["hmf"], hmf._SPLINE_NAMES)
    # the shipped table was built on another machine (another CAMB/libm build): equal to
    # rounding, rtol 1e-12 (atol 1e-12 of the array's largest entry, for entries near zero),
    # not bit for bit
    for name in hmf._SPLINE_NAMES:
        np.testing.assert_allclose(got[name], fresh[name], rtol=1e-12,
                                   atol=1e-12 * np.max(np.abs(fresh[name])), err_msg=name)
    radius = np.array([0.02, 0.01, 0.005])
    ref = camb_backend.camb_sigma_r(res, C, radius)
    np.testing.assert_allclose(hmf.hmf_tables(C).sigma(_m_of_r(radius)), ref, rtol=1e-3)


def test_transfer_continuation_meets_camb_at_both_ends():
    k_c = np.logspace(-3.0, 1.0, 1500)
    t_c = hmf.eh98_transfer(k_c, C) * 0.97  # a CAMB-like table, 3 % below the shape
    k = np.logspace(-5.0, 3.0, 400)
    out = camb_backend.transfer_on(k, k_c, t_c, lambda q: hmf.eh98_transfer(q, C))
    outside = (k < k_c[0]) | (k > k_c[-1])
    assert outside.sum() > 100 and (~outside).sum() > 100
    np.testing.assert_allclose(out[outside], 0.97 * hmf.eh98_transfer(k[outside], C),
                               rtol=1e-12)  # exact continuation
    np.testing.assert_allclose(out[~outside], 0.97 * hmf.eh98_transfer(k[~outside], C),
                               rtol=1e-5)  # spline of the table


# --- the fallback --------------------------------------------------------------------------
@pytest.mark.camb_fallback
def test_forced_builtin_dark_ages_within_their_documented_accuracy():
    da = recombination.dark_ages_history(C, source="builtin")
    assert da.source == "builtin"
    ref = recombination.dark_ages_history(C)  # the shipped CAMB table
    z = np.array([10.0, 20.0, 30.0, 60.0])
    dt = da.T_gas(z) / ref.T_gas(z) - 1.0
    dx = da.x_e(z) / ref.x_e(z) - 1.0
    assert np.all((dt < -0.003) & (dt > -0.0055))  # 0.3-0.5 % low
    assert np.all((dx < -0.010) & (dx > -0.016))  # 1-1.5 % low


@pytest.mark.camb_fallback
def test_forced_builtin_sigma_within_its_documented_accuracy():
    eh, ref = hmf.hmf_tables(C, source="builtin"), hmf.hmf_tables(C)
    assert eh.source == "builtin"
    m = np.array([1e6, 1e7, 1e8])
    ratio = eh.sigma(m) / ref.sigma(m) - 1.0
    assert np.all((ratio > 0.004) & (ratio < 0.013))  # 0.5-1.2 % high


@pytest.mark.camb_fallback
def test_missing_camb_falls_back_with_a_warning(cache, no_camb):
    other = Cosmology(h=0.70)
    with pytest.warns(CambFallbackWarning, match=r'pip install "eorinfer\[camb\]"'):
        da = recombination.dark_ages_history(other)
    assert da.source == "builtin"
    with pytest.warns(CambFallbackWarning, match="Eisenstein-Hu"):
        tab = hmf.hmf_tables(other)
    assert tab.source == "builtin"
    # what was built is the built-in recipe, cached under its own key
    assert {p.name for p in cache.glob("*.npz")} == {
        recombination.history_cache_key(other, source="builtin") + ".npz",
        hmf.tables_cache_key(other, "builtin") + ".npz"}
    with pytest.raises(CambMissingError, match=r'needs camb.*pip install "eorinfer\[camb\]"'):
        recombination.dark_ages_history(Cosmology(h=0.71), source="camb")
    with pytest.raises(CambMissingError, match="matter power spectrum"):
        hmf.hmf_tables(Cosmology(h=0.71), source="camb")


@pytest.mark.camb_fallback
def test_forced_builtin_physical_model_and_bad_source():
    model = PhysicalModel(tables="builtin")
    assert model.table_sources == {"dark_ages": "builtin", "transfer": "builtin"}
    # the previous implementation's documented default turning point C
    nu_c, t_c = model.turning_points(model.theta_from())["C"]
    assert nu_c == pytest.approx(68.71, abs=0.02) and t_c == pytest.approx(-129.8, abs=0.1)
    with pytest.raises(ConfigError, match="signal.tables"):
        PhysicalModel(tables="hmf")
    with pytest.raises(ConfigError, match="signal.tables"):
        recombination.dark_ages_history(C, source="CAMB")


def test_camb_build_for_a_new_cosmology_is_cached(cache):
    """With camb: a non-default cosmology's dark-ages history is built with CAMB and cached."""
    pytest.importorskip("camb")
    other = Cosmology(omega_b=0.05)
    da = recombination.dark_ages_history(other)
    assert da.source == "camb"
    assert (cache / (recombination.history_cache_key(other) + ".npz")).is_file()
    t_camb, _ = camb_backend.thermal_history(other, np.array([20.0]))
    assert float(da.T_gas(20.0)) == pytest.approx(float(t_camb[0]), rel=1e-6)


def test_cli_reports_the_table_sources(capsys):
    import json

    from eorinfer.cli import main

    assert main(["signal", "--set", "signal.model=physical", "--json"]) in (0, None)
    assert json.loads(capsys.readouterr().out)["tables"] == {"dark_ages": "camb",
                                                             "transfer": "camb"}
    assert main(["signal", "--set", "signal.model=tanh"]) in (0, None)
    assert "tables: dark_ages from camb" in capsys.readouterr().out
