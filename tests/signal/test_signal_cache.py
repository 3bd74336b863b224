"""Disk cache of the theta-independent tables (HMF splines, dark-ages history) and the numpy
splines they are evaluated with: cached = fresh bit for bit, damaged files rebuilt, keys.

The cache machinery is the same for both table sources; these tests drive it with the
built-in (no-camb) recipes, which build in well under a second. The CAMB tables are tested in
test_camb_tables.py and test_signal_shipped.py."""

import math

import numpy as np
import pytest
from scipy.interpolate import CubicSpline

from eorinfer.errors import ConfigError, InputError
from eorinfer.signal import hmf, recombination
from eorinfer.signal.cosmology import Cosmology
from eorinfer.signal.spline import PiecewiseCubic
from eorinfer.utils.cache import cache_disabled, cache_key, cached_arrays

C = Cosmology()


# --- the numpy spline -------------------------------------------------------------------------
@pytest.mark.parametrize("n", [4, 7, 401])
def test_not_a_knot_spline_equals_scipy(n, rng):
    x = np.cumsum(rng.uniform(0.1, 1.0, n))
    y = np.sin(x) + 0.1 * rng.normal(size=n)
    ours, ref = PiecewiseCubic.not_a_knot(x, y), CubicSpline(x, y)
    u = np.linspace(x[0] - 1.0, x[-1] + 1.0, 2000)  # extrapolation included
    for nu in (0, 1):
        scale = np.max(np.abs(ref(u, nu)))
        np.testing.assert_allclose(ours(u, nu), ref(u, nu), rtol=0, atol=1e-13 * scale)
    np.testing.assert_array_equal(ours(x[:-1]), y[:-1])  # interpolates: c[3] = y
    assert ours(x[-1]) == pytest.approx(y[-1], rel=1e-13, abs=1e-13)


def test_spline_reproduces_a_cubic_and_finds_its_extrema_exactly():
    x = np.linspace(-2.0, 3.0, 11)
    f = lambda u: u**3 - 3.0 * u  # noqa: E731 - extrema at u = -1 (max 2) and u = +1 (min -2)
    sp = PiecewiseCubic.not_a_knot(x, f(x))
    np.testing.assert_allclose(sp(np.array([-1.7, 0.3, 2.9])), f(np.array([-1.7, 0.3, 2.9])),
                               atol=1e-12)
    np.testing.assert_allclose(sp(np.array([0.5]), 1), [3 * 0.25 - 3.0], atol=1e-12)
    u, v = sp.extremum(0.05, 1.95, +1.0)
    assert u == pytest.approx(1.0, abs=1e-12) and v == pytest.approx(-2.0, abs=1e-12)
    u, v = sp.extremum(-1.95, -0.05, -1.0)
    assert u == pytest.approx(-1.0, abs=1e-12) and v == pytest.approx(2.0, abs=1e-12)
    # monotonic on the interval: the end
    assert sp.extremum(1.5, 2.5, +1.0) == pytest.approx((1.5, f(1.5)))


def test_turning_points_are_refined_exactly_on_a_spline():
    from eorinfer.signal.turning import find_turning_points

    nodes = np.linspace(40.0, 120.0, 41)  # 2 MHz nodes; the spline reproduces a cubic exactly
    curve = lambda nu: -100.0 + 0.05 * (nu - 70.3) ** 2 + 1e-4 * (nu - 70.3) ** 3  # noqa: E731
    sp = PiecewiseCubic.not_a_knot(nodes, curve(nodes))
    grid = np.linspace(40.0, 120.0, 4001)
    nu_c, t_c = find_turning_points(grid, sp(grid), sp)["C"] or (None, None)
    assert nu_c == pytest.approx(70.3, abs=1e-9) and t_c == pytest.approx(-100.0, abs=1e-9)


def test_spline_rejects_bad_input():
    with pytest.raises(InputError, match="strictly increasing"):
        PiecewiseCubic.not_a_knot(np.array([0.0, 1, 1, 2]), np.zeros(4))
    with pytest.raises(InputError, match=">= 4"):
        PiecewiseCubic.not_a_knot(np.arange(3.0), np.zeros(3))
    with pytest.raises(ConfigError, match="nu = 2"):
        PiecewiseCubic.not_a_knot(np.arange(5.0), np.zeros(5))(0.5, 2)


# --- keys ---------------------------------------------------------------------------------------
def test_keys_change_with_every_input(monkeypatch):
    for src in ("camb", "builtin"):
        base = hmf.tables_cache_key(C, src)
        assert base == hmf.tables_cache_key(Cosmology(), src)
        assert hmf.tables_cache_key(Cosmology(sigma8=0.8159 + 1e-12), src) != base
        assert hmf.tables_cache_key(Cosmology.planck18(), src) != base
        dark = recombination.history_cache_key(C, source=src)
        assert recombination.history_cache_key(Cosmology(Y=0.25), source=src) != dark
    assert hmf.tables_cache_key(C, "camb") != hmf.tables_cache_key(C, "builtin")
    assert (recombination.history_cache_key(C, source="camb")
            != recombination.history_cache_key(C, source="builtin"))
    base = hmf.tables_cache_key(C, "builtin")
    dark = recombination.history_cache_key(C, source="builtin")
    assert recombination.history_cache_key(C, rtol=1e-6, source="builtin") != dark
    monkeypatch.setattr(hmf, "TABLE_VERSION", hmf.TABLE_VERSION + 1)
    assert hmf.tables_cache_key(C, "builtin") != base
    monkeypatch.setattr(recombination, "HISTORY_VERSION", recombination.HISTORY_VERSION + 1)
    assert recombination.history_cache_key(C, source="builtin") != dark
    camb_base, camb_dark = hmf.tables_cache_key(C), recombination.history_cache_key(C)
    monkeypatch.setattr(hmf, "CAMB_TABLE_VERSION", hmf.CAMB_TABLE_VERSION + 1)
    assert hmf.tables_cache_key(C) != camb_base
    monkeypatch.setattr(recombination, "CAMB_HISTORY_VERSION",
                        recombination.CAMB_HISTORY_VERSION + 1)
    assert recombination.history_cache_key(C) != camb_dark
    assert cache_key(1.0, "a") != cache_key(1.0 + 2**-52, "a")


# --- HMF tables ---------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def fresh_arrays():
    """The spline arrays of the default cosmology, built without any cache (~0.5 s)."""
    return hmf._build_arrays(C, "builtin")


def _spline_arrays(tab: hmf.HMFTables) -> list[np.ndarray]:
    return [tab._lnsigma.x, tab._lnsigma.c, tab._lngrowth.x, tab._lngrowth.c]


def test_cached_hmf_tables_equal_fresh_ones_bit_for_bit(cache, monkeypatch, fresh_arrays):
    first = hmf.hmf_tables(C, "PS", source="builtin")  # builds and stores
    files = list(cache.glob("hmf-*.npz"))
    assert [f.name for f in files] == [hmf.tables_cache_key(C, "builtin") + ".npz"]
    hmf.hmf_tables.cache_clear()

    def no_build(cosmo, source, recipe="full"):  # noqa: ANN001, ANN202
        raise AssertionError("the tables were rebuilt although they are cached")

    monkeypatch.setattr(hmf, "_build_arrays", no_build)
    loaded = hmf.hmf_tables(C, "ST", source="builtin")  # one file for both multiplicity fns
    fresh = [fresh_arrays[k] for k in ("lnsigma_x", "lnsigma_c", "lngrowth_x", "lngrowth_c")]
    for a, b, c in zip(fresh, _spline_arrays(first), _spline_arrays(loaded)):
        np.testing.assert_array_equal(a, b)
        np.testing.assert_array_equal(a, c)
    direct = hmf.HMFTables(C, "ST", PiecewiseCubic(*fresh[:2]), PiecewiseCubic(*fresh[2:]))
    z = np.linspace(5.0, 60.0, 111)
    for kind in ("total", "ares"):
        np.testing.assert_array_equal(loaded.dfcoll_dz(z, 3e4, kind),
                                      direct.dfcoll_dz(z, 3e4, kind))
    # the physics is the one tested in test_hmf: sigma_8 normalisation
    m8 = 4 * math.pi / 3 * C.rho_m0_msun_mpc3 * (8 / C.h) ** 3
    assert float(loaded.sigma(m8)) == pytest.approx(C.sigma8, rel=1e-4)


@pytest.mark.parametrize("damage", ["garbage", "truncated", "flipped", "empty", "wrong_key"])
def test_damaged_hmf_cache_file_is_rebuilt(cache, damage, monkeypatch, fresh_arrays):
    builds = []

    def build(cosmo, source, recipe="full"):  # noqa: ANN001, ANN202 - real output, counted
        builds.append(cosmo)
        return {k: v.copy() for k, v in fresh_arrays.items()}

    monkeypatch.setattr(hmf, "_build_arrays", build)
    hmf.hmf_tables(C, "ST", source="builtin")
    hmf.hmf_tables.cache_clear()
    path = cache / (hmf.tables_cache_key(C, "builtin") + ".npz")
    data = path.read_bytes()
    if damage == "garbage":
        path.write_bytes(b"not a zip file at all")
    elif damage == "truncated":
        path.write_bytes(data[: len(data) // 2])
    elif damage == "flipped":  # one bit in the middle of the growth-spline coefficients
        buf = bytearray(data)
        buf[len(buf) // 2] ^= 0x10
        path.write_bytes(bytes(buf))
    elif damage == "empty":
        path.write_bytes(b"")
    else:  # a valid file stored under another key (e.g. copied by hand)
        with np.load(path) as stored:
            arrays = {k: stored[k] for k in stored.files}
        arrays["_key"] = np.str_("hmf-someotherkey")
        np.savez(path, **arrays)
    rebuilt = hmf.hmf_tables(C, "ST", source="builtin")
    assert len(builds) == 2  # the damaged file was not used
    np.testing.assert_array_equal(rebuilt._lngrowth.c, fresh_arrays["lngrowth_c"])
    with np.load(path) as stored:  # and the file is whole again
        np.testing.assert_array_equal(stored["lngrowth_c"], fresh_arrays["lngrowth_c"])
        assert str(stored["_key"]) == hmf.tables_cache_key(C, "builtin")
    hmf.hmf_tables.cache_clear()
    hmf.hmf_tables(C, "ST", source="builtin")
    assert len(builds) == 2  # the repaired file is used


def test_inconsistent_arrays_are_rejected_and_rebuilt(cache, monkeypatch, fresh_arrays):
    monkeypatch.setattr(hmf, "_build_arrays", lambda *args: dict(fresh_arrays))
    hmf.hmf_tables(C, "ST", source="builtin")
    hmf.hmf_tables.cache_clear()
    path = cache / (hmf.tables_cache_key(C, "builtin") + ".npz")
    with np.load(path) as stored:
        arrays = {k: stored[k] for k in stored.files}
    arrays["lnsigma_c"] = arrays["lnsigma_c"].copy()
    arrays["lnsigma_c"][0, 3] = np.nan
    np.savez(path, **arrays)
    tab = hmf.hmf_tables(C, "ST", source="builtin")
    assert np.all(np.isfinite(tab._lnsigma.c))


def test_no_cache_env_and_unwritable_folder(cache, monkeypatch, tmp_path, fresh_arrays):
    monkeypatch.setattr(hmf, "_build_arrays", lambda *args: dict(fresh_arrays))
    monkeypatch.setenv("EORINFER_NO_CACHE", "1")
    assert cache_disabled()
    hmf.hmf_tables(C, "ST", source="builtin")
    assert not cache.exists()
    monkeypatch.setenv("EORINFER_NO_CACHE", "0")
    assert not cache_disabled()
    # a cache root that is a file: nothing can be written, the tables are still built
    blocker = tmp_path / "blocker"
    blocker.write_text("x")
    monkeypatch.setenv("EORINFER_CACHE", str(blocker))
    out = cached_arrays("signal", "k", ("a",), lambda: {"a": np.arange(3.0)})
    np.testing.assert_array_equal(out["a"], [0.0, 1.0, 2.0])


# --- dark ages ----------------------------------------------------------------------------------
def test_cached_dark_ages_equal_fresh_and_damage_is_rebuilt(cache, monkeypatch):
    fresh = recombination.dark_ages_history(C, use_cache=False, source="builtin")
    first = recombination.dark_ages_history(C, source="builtin")
    path = cache / (recombination.history_cache_key(C, source="builtin") + ".npz")
    assert path.is_file()
    recombination.dark_ages_history.cache_clear()
    real_build = recombination._build_arrays
    monkeypatch.setattr(recombination, "_build_arrays", lambda *a: pytest.fail("rebuilt"))
    loaded = recombination.dark_ages_history(C, source="builtin")
    z = np.linspace(0.0, 1700.0, 3401)
    for da in (first, loaded):
        np.testing.assert_array_equal(da.z_grid, fresh.z_grid)
        np.testing.assert_array_equal(da.T_gas_grid, fresh.T_gas_grid)
        np.testing.assert_array_equal(da.x_e_grid, fresh.x_e_grid)
        np.testing.assert_array_equal(da.T_gas(z), fresh.T_gas(z))
    # CAMB value of test_recombination, from the cached table
    assert float(loaded.T_gas(30.0)) == pytest.approx(19.84, rel=0.01)
    path.write_bytes(path.read_bytes()[:1000])
    recombination.dark_ages_history.cache_clear()
    monkeypatch.setattr(recombination, "_build_arrays", real_build)
    rebuilt = recombination.dark_ages_history(C, source="builtin")
    np.testing.assert_array_equal(rebuilt.T_gas(z), fresh.T_gas(z))


# --- the physical model -------------------------------------------------------------------------
def test_model_from_cached_tables_equals_model_without_cache(cache, monkeypatch):
    from eorinfer.signal.physical import PhysicalModel

    nu = np.arange(40.0, 201.0)
    theta = np.array([3e4, 0.05, 9690.0, 3.0, 4000.0, 0.2])
    monkeypatch.setenv("EORINFER_NO_CACHE", "1")
    plain = PhysicalModel(convention="consistent", tables="builtin").evaluate(nu, theta)
    hmf.hmf_tables.cache_clear()
    recombination.dark_ages_history.cache_clear()
    monkeypatch.delenv("EORINFER_NO_CACHE")
    PhysicalModel(convention="consistent", tables="builtin")  # writes the cache
    hmf.hmf_tables.cache_clear()
    recombination.dark_ages_history.cache_clear()
    cached = PhysicalModel(convention="consistent", tables="builtin").evaluate(nu, theta)
    assert len(list(cache.glob("*.npz"))) == 2
    np.testing.assert_array_equal(cached.dtb_mk, plain.dtb_mk)
    assert cached.turning_points == plain.turning_points
    assert cached.tau_e == plain.tau_e
    assert np.min(plain.dtb_mk) < -50.0  # a real absorption trough, not an empty spectrum
