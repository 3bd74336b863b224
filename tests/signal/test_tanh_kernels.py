"""The tanh model's two kernels (compiled C and numpy) against each other and the reference.

The compiled kernel is optional: its tests skip (saying why) where the extension was not
built, while the numpy kernel's always run.
"""

import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

from eorinfer.errors import ConfigError, InputError
from eorinfer.signal import tanh as tanh_mod
from eorinfer.signal.spin import KAPPA_EH, KAPPA_EH_T, KAPPA_HH, KAPPA_HH_T, kappa_eh, kappa_hh
from eorinfer.signal.tanh import TanhModel, tanh_reference
from tests.conftest import REPO, get_rng

NU_PAPER = np.arange(50.0, 111.0, 1.0)
# 40 MHz (z = 34) to 1400 MHz (z = 0.015): T_gas runs from ~30 K down to 0.02 K, so with
# T0 = 0 the kinetic temperature drops below the tables' 1 K and with T0 up to 1e9 K it
# exceeds both upper ends (1e4 K for kappa_HH, 2e4 K for kappa_eH).
NU_WIDE = np.concatenate([np.arange(40.0, 201.0, 1.0), np.geomspace(205.0, 1400.0, 40)])
RTOL, ATOL = 1e-12, 1e-9  # mK

KERNELS = [pytest.param("c", marks=pytest.mark.skipif(
    not tanh_mod.C_AVAILABLE,
    reason="compiled kernel eorinfer.signal._tanh_c not built (no C compiler at install); "
           "the numpy kernel is tested instead")), "numpy"]
needs_c = pytest.mark.skipif(
    not tanh_mod.C_AVAILABLE,
    reason="compiled kernel eorinfer.signal._tanh_c not built (no C compiler at install)")


def _prior_thetas(n, seed):
    """SIGNAL_MODEL.md section 12's suggested tanh priors."""
    rng = get_rng(seed)
    return np.column_stack([
        10 ** rng.uniform(-2, 3, n), rng.uniform(8, 35, n), rng.uniform(0.5, 10, n),
        10 ** rng.uniform(0, 4, n), rng.uniform(5, 25, n), rng.uniform(0.5, 10, n),
        np.ones(n), rng.uniform(5, 15, n), rng.uniform(0.5, 5, n)])


def _extreme_thetas(n, seed):
    """Wide draws plus hand-picked corners: J0 = T0 = x0 = 0, T_K far beyond the tables,
    steps 1e-3 wide (exponents up to ~1e5, clipped at 700), steps far outside the band."""
    rng = get_rng(seed)

    def amp(lo, hi):
        return np.where(rng.random(n) < 0.15, 0.0, 10 ** rng.uniform(lo, hi, n))

    rand = np.column_stack([
        amp(-3, 4), rng.uniform(0, 40, n), 10 ** rng.uniform(-3, 1.3, n),
        amp(-1, 9), rng.uniform(0, 40, n), 10 ** rng.uniform(-3, 1.3, n),
        rng.uniform(0, 1, n), rng.uniform(0, 40, n), 10 ** rng.uniform(-3, 1.3, n)])
    corners = np.array([
        [0.0, 20.0, 3.0, 0.0, 8.0, 4.0, 0.0, 10.0, 2.0],  # no coupling source but collisions
        [1e4, 60.0, 1e-3, 1e9, 60.0, 1e-3, 0.0, 10.0, 2.0],  # saturated, T_K = 1e9 K
        [1e3, 1e3, 1e-3, 1.5e4, 1e3, 1e-3, 0.5, 1e3, 1e-3],  # T_K in (1e4, 2e4) K
        [10.0, 0.0, 1e-3, 1e9, 0.0, 1e-3, 1.0, 0.0, 1e-3],  # all steps at z = 0, sharp
        [0.0, 20.0, 3.0, 1e9, 30.0, 20.0, 1.0, 6.0, 0.5],
    ])
    return np.vstack([rand, corners])


def test_union_table_reproduces_both_rate_interpolants():
    t = np.concatenate([np.geomspace(0.01, 1e6, 4001), KAPPA_HH_T, KAPPA_EH_T,
                        [1.0, 1e4, 1.5e4, 2e4, 3e4, 0.5]])
    w = np.interp(t, tanh_mod._KAPPA_T, tanh_mod._KAPPA_C)
    np.testing.assert_allclose(w.real, kappa_hh(t), rtol=1e-14, atol=0)
    np.testing.assert_allclose(w.imag, kappa_eh(t), rtol=1e-14, atol=0)
    # clamping: the end values below 1 K, kappa_HH from 1e4 K, kappa_eH only from 2e4 K
    assert np.all(w.real[t <= 1.0] == KAPPA_HH[0]) and np.all(w.imag[t <= 1.0] == KAPPA_EH[0])
    assert np.all(w.real[t >= 1e4] == KAPPA_HH[-1]) and np.all(w.imag[t >= 2e4] == KAPPA_EH[-1])
    mid = (t > 1.05e4) & (t < 1.95e4)
    assert np.all(w.imag[mid] != KAPPA_EH[-1]) and np.all(w.imag[mid] > 8.1e-9)


@pytest.mark.parametrize("kernel", KERNELS)
def test_kernel_matches_reference_on_prior_draws(kernel):
    m = TanhModel(kernel=kernel)
    thetas = _prior_thetas(40, seed=11)
    batch = m(NU_PAPER, thetas)
    for th, row in zip(thetas, batch):
        ref = tanh_reference(NU_PAPER, th)
        np.testing.assert_allclose(row, ref, rtol=RTOL, atol=ATOL)
        np.testing.assert_allclose(m(NU_PAPER, th), row, rtol=RTOL, atol=ATOL)
        np.testing.assert_allclose(m(NU_PAPER, th, check=False), row, rtol=RTOL, atol=ATOL)


@pytest.fixture(scope="module")
def extremes():
    thetas = _extreme_thetas(40, seed=12)
    return thetas, np.array([tanh_reference(NU_WIDE, th) for th in thetas])


@pytest.mark.parametrize("kernel", KERNELS)
def test_kernel_matches_reference_at_extremes(kernel, extremes):
    """The reference's 1 + tanh(x) loses relative precision in the far tail (S ~ 1e-9 has
    ~1e-8 relative error there; the kernels' 1 / (1 + exp) does not), hence rtol 1e-7."""
    thetas, refs = extremes
    m = TanhModel(kernel=kernel)
    out = m(NU_WIDE, thetas)
    assert np.all(np.isfinite(out))
    np.testing.assert_allclose(out, refs, rtol=1e-7, atol=ATOL)
    for th, ref in zip(thetas[::5], refs[::5]):
        np.testing.assert_allclose(m(NU_WIDE, th), ref, rtol=1e-7, atol=ATOL)


def test_zero_coupling_sources_leave_the_collisional_signal():
    """J0 = 0 and T0 = 0: x_tot = x_c only, on T_K = T_gas below 1 K at low z (clamped)."""
    m = TanhModel(kernel="numpy")
    theta = np.array([0.0, 20.0, 3.0, 0.0, 8.0, 4.0, 0.0, 10.0, 2.0])
    np.testing.assert_allclose(m(NU_WIDE, theta), tanh_reference(NU_WIDE, theta),
                               rtol=RTOL, atol=ATOL)


@needs_c
def test_c_kernel_equals_numpy_kernel_single_and_batch():
    c, n = TanhModel(kernel="c"), TanhModel(kernel="numpy")
    thetas = np.vstack([_prior_thetas(100, seed=13), _extreme_thetas(100, seed=14)])
    for nu in (NU_PAPER, NU_WIDE):
        bc, bn = c(nu, thetas), n(nu, thetas)
        np.testing.assert_allclose(bc, bn, rtol=RTOL, atol=ATOL)
        for th, row in zip(thetas[::7], bn[::7]):
            np.testing.assert_allclose(c(nu, th), row, rtol=RTOL, atol=ATOL)
            np.testing.assert_allclose(n(nu, th), row, rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("kernel", KERNELS)
def test_strided_theta_and_nuisance(kernel):
    """theta as a column slice of a wider array (as the sky model passes it); nuisance."""
    m = TanhModel(kernel=kernel)
    thetas = _prior_thetas(6, seed=15)
    wide = np.hstack([thetas, np.ones((6, 8))])
    np.testing.assert_array_equal(m(NU_PAPER, wide[:, :9]), m(NU_PAPER, thetas))
    np.testing.assert_array_equal(m(NU_PAPER, np.asfortranarray(thetas)), m(NU_PAPER, thetas))
    mn = TanhModel(nuisance=True, kernel=kernel)
    rng = get_rng(16)
    nuis = np.column_stack([thetas, rng.uniform(0.8, 1.2, 6), rng.uniform(-20, 20, 6),
                            rng.uniform(0.98, 1.02, 6), rng.uniform(-1, 1, 6)])
    for th, row in zip(nuis, mn(NU_PAPER, nuis)):
        np.testing.assert_allclose(row, tanh_reference(NU_PAPER, th), rtol=RTOL, atol=ATOL)


@pytest.mark.parametrize("kernel", KERNELS)
def test_dtb_adder_adds_the_scaled_signal(kernel):
    m = TanhModel(kernel=kernel)
    add = m.dtb_adder(NU_PAPER)
    thetas = _prior_thetas(5, seed=17)
    base = get_rng(18).uniform(100.0, 200.0, (5, NU_PAPER.size))
    out = base.copy()
    add(out, thetas, 1e-3)
    np.testing.assert_allclose(out, base + 1e-3 * m(NU_PAPER, thetas), rtol=1e-15, atol=0)
    one = base[0].copy()
    add(one, thetas[0], 1e-3)
    np.testing.assert_allclose(one, out[0], rtol=1e-15, atol=0)
    with pytest.raises(ConfigError, match="freq_mhz"):
        m.dtb_adder(np.array([50.0, -1.0]))


@needs_c
def test_c_kernel_rejects_bad_buffers():
    m = TanhModel(kernel="c")
    g = m._grid(NU_PAPER)
    theta = m.theta_from()
    out = np.empty(NU_PAPER.size)
    dtb, table = tanh_mod._tanh_c.dtb, tanh_mod._KAPPA_TABLE
    dtb(g.packed, table, theta, out)
    np.testing.assert_allclose(out, m(NU_PAPER, theta), rtol=1e-15)
    with pytest.raises(ValueError, match="9 tanh parameters"):
        dtb(g.packed, table, theta[:5], out)
    with pytest.raises(ValueError, match="n_batch \\* n_freq"):
        dtb(g.packed, table, theta, np.empty(10))
    with pytest.raises(ValueError, match="1-D or 2-D"):
        dtb(g.packed, table, theta.reshape(1, 1, 9), out)
    with pytest.raises(TypeError, match="float64"):
        dtb(g.packed, table, theta.astype(np.float32), out)
    with pytest.raises(TypeError, match="float64"):
        dtb(g.packed, table, np.arange(9), out)
    with pytest.raises(TypeError):
        dtb(g.packed, table, theta)
    with pytest.raises(ValueError, match="read-only"):
        dtb(g.packed, table, theta, np.broadcast_to(out, out.shape))


def test_forced_numpy_kernel_and_default_switch(monkeypatch):
    assert TanhModel(kernel="numpy").kernel == "numpy"
    monkeypatch.setattr(tanh_mod, "KERNEL", "numpy")
    m = TanhModel()
    assert m.kernel == "numpy" and m._kern is tanh_mod._dtb_numpy
    with pytest.raises(ConfigError, match="signal.kernel"):
        TanhModel(kernel="fortran")


def test_missing_extension_falls_back_to_numpy(monkeypatch):
    """Simulated with the module switch: no extension -> 'c' refused, pickles load as numpy."""
    theta = _prior_thetas(1, seed=19)[0]
    expect = TanhModel(kernel="numpy")(NU_PAPER, theta)
    blob = pickle.dumps(TanhModel(kernel=tanh_mod.KERNEL))
    monkeypatch.setattr(tanh_mod, "_tanh_c", None)
    monkeypatch.setattr(tanh_mod, "KERNEL", "numpy")
    with pytest.raises(ConfigError, match="not built"):
        TanhModel(kernel="c")
    clone = pickle.loads(blob)
    assert clone.kernel == "numpy"
    np.testing.assert_allclose(clone(NU_PAPER, theta), expect, rtol=RTOL, atol=ATOL)
    np.testing.assert_allclose(TanhModel()(NU_PAPER, theta), expect, rtol=0, atol=0)


def _run_python(code, **env):
    full = {**os.environ, **env, "PYTHONPATH": str(REPO)}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env=full, cwd=REPO, timeout=120)
    assert res.returncode == 0, res.stderr
    return res.stdout.split()


def test_environment_switch_and_unimportable_extension():
    """EORINFER_PURE_PYTHON=1 selects numpy; so does an extension that fails to import."""
    probe = ("import numpy as np; from eorinfer.signal import tanh; "
             "m = tanh.TanhModel(); th = m.theta_from(); nu = np.arange(50., 111.); "
             "d = np.max(np.abs(m(nu, th) - tanh.tanh_reference(nu, th))); "
             "print(tanh.KERNEL, m.kernel, tanh.C_AVAILABLE, d < 1e-9)")
    assert _run_python(probe, EORINFER_PURE_PYTHON="1")[:2] == ["numpy", "numpy"]
    blocked = "import sys; sys.modules['eorinfer.signal._tanh_c'] = None; " + probe
    assert _run_python(blocked) == ["numpy", "numpy", "False", "True"]


def test_bad_parameters_are_still_rejected_by_both_kernels():
    for kernel in ["numpy"] + (["c"] if tanh_mod.C_AVAILABLE else []):
        m = TanhModel(kernel=kernel)
        theta = m.theta_from()
        for i, bad in [(2, 0.0), (0, -1.0), (6, 1.5), (3, 2e9), (4, np.nan), (8, -np.inf)]:
            th = theta.copy()
            th[i] = bad
            with pytest.raises(ConfigError, match=f"signal.params.{m.param_names[i]}"):
                m(NU_PAPER, th)
            with pytest.raises(ConfigError, match=m.param_names[i]):
                m(NU_PAPER, np.vstack([theta, th]))
        with pytest.raises(InputError, match="shape"):
            m(NU_PAPER, np.ones((2, 8)))

