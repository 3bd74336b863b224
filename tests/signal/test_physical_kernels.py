"""The physical model's batch paths against the one-vector path and solve_ivp.

The compiled kernel (``_physical_c``) must reproduce the Python-float integrator vector by
vector to rounding (rtol 1e-12: the C build's compiler may contract or reorder floating-point
operations differently from CPython's, so a last-place difference per step can accumulate over
the integration; not bit for bit) for one vector and for a batch, including vectors whose steps
are halved; its grid source terms must equal
:meth:`SourceModel.rates`; the numpy batch fallback agrees with both to the integrator's
tolerance (it halves a step for the whole batch when one vector needs it).
"""

import os
import subprocess
import sys

import numpy as np
import pytest

from eorinfer.errors import ConfigError
from eorinfer.signal.physical import PhysicalModel, solver
from eorinfer.signal.physical.sources import SourceModel, SourceRates

NU = np.arange(50.0, 111.0, 1.0)
needs_c = pytest.mark.skipif(not solver.C_AVAILABLE,
                             reason="the compiled kernel _physical_c is not built")
CONVENTIONS = ["ares", "consistent"]
# xi parameterisation: (T_min, xi_LW, xi_X, xi_UV); both heat the IGM above 1e4 K, where the
# integrator halves its steps (the last one in both conventions)
HOT = [np.array([1e3, 1e4, 100.0, 40.0]), np.array([1e3, 1e4, 1e4, 40.0])]


def _draws(model: PhysicalModel, n: int, seed: int) -> np.ndarray:
    """Parameter vectors spread over the suggested priors, plus the hot corners."""
    rng = np.random.default_rng(seed)
    th = np.tile(model.theta_from(), (n, 1))
    th[:, 0] = 10 ** rng.uniform(2.5, 5.5, n)  # T_min: below and above the HMF floor
    th[:, 1] = 10 ** rng.uniform(-2.0, -0.3, n) if model.parameterisation == "direct" \
        else 10 ** rng.uniform(1.0, 4.0, n)
    th[:, 2 if model.parameterisation == "xi" else 3] = 10 ** rng.uniform(-2.0, 1.5, n)
    if model.parameterisation == "xi":
        th = np.vstack([th, *HOT])
    return th


def _substeps(model: PhysicalModel, xi_row: np.ndarray) -> bool:
    """Whether the one-vector integration of xi_row halves a step (counted in Python)."""
    calls = []
    orig = solver._advance_scalar

    def counting(*args, **kwargs):  # noqa: ANN002, ANN003, ANN202
        calls.append(args[-1])
        return orig(*args, **kwargs)

    solver._advance_scalar = counting
    try:
        grid = model._grid()
        rates = model.sources.rates(grid.z, xi_row[None, :])
        solver.integrate_fast(model.convention, model.cosmo, grid, rates, *model._initial(),
                              kernel="numpy")
    finally:
        solver._advance_scalar = orig
    return max(calls) > 0


@needs_c
@pytest.mark.parametrize("convention", CONVENTIONS)
def test_compiled_integrator_equals_python_float_path(convention):
    m = PhysicalModel(convention=convention, parameterisation="xi")
    xi = m.xi(_draws(m, 12, 1))
    assert _substeps(m, xi[-1]), "the test must cover a vector whose steps are halved"
    grid = m._grid()
    t0, x0 = m._initial()
    rates = m.sources.rates(grid.z, xi)
    batch = solver.integrate_fast(m.convention, m.cosmo, grid, rates, t0, x0, kernel="c")
    compiled = solver.integrate_compiled(m.convention, m.cosmo, grid,
                                         m.sources.node_rates_c(grid.z, xi), t0, x0)
    for i in range(xi.shape[0]):
        one = SourceRates(*(getattr(rates, f)[:, i:i + 1] for f in rates.__dataclass_fields__))
        ref = solver.integrate_fast(m.convention, m.cosmo, grid, one, t0, x0, kernel="numpy")
        one_c = solver.integrate_fast(m.convention, m.cosmo, grid, one, t0, x0, kernel="c")
        for key in ("Q", "x_HII", "x_e", "T_K"):
            # C against Python floats: two builds of the same arithmetic, equal to rounding
            # (rtol 1e-12, see the module docstring), never bit for bit
            r = getattr(ref, key)[:, 0]
            for other in (batch, compiled):
                np.testing.assert_allclose(getattr(other, key)[:, i], r, rtol=1e-12, atol=0)
            np.testing.assert_allclose(getattr(one_c, key)[:, 0], r, rtol=1e-12, atol=0)


@needs_c
@pytest.mark.parametrize("convention", CONVENTIONS)
@pytest.mark.parametrize("hmf_model", ["ST", "PS"])
def test_compiled_node_rates_equal_numpy_rates(convention, hmf_model):
    m = PhysicalModel(convention=convention, hmf_model=hmf_model, parameterisation="xi")
    # plus T_min = 0.01 K, below the HMF table's floor (M_min held at 1 M_sun)
    xi = np.vstack([m.xi(_draws(m, 40, 2)), [1e-2, 969.0, 0.1, 40.0]])
    grid = m._grid()
    for z in (grid.z, np.linspace(59.0, 6.0, 37)):
        ref = m.sources.rates(z, xi)
        got = m.sources.node_rates_c(z, xi)
        for k, name in enumerate(("ion_x", "heat_x", "k_cgm", "dfcoll_dt")):
            np.testing.assert_allclose(got[k], getattr(ref, name).T, rtol=1e-12, atol=0,
                                       err_msg=name)
        assert np.all(got[3] >= 0.0) and np.any(got[3] > 0.0)


@needs_c
@pytest.mark.parametrize("convention", CONVENTIONS)
def test_batch_equals_one_vector_path_to_rounding(convention):
    fast = PhysicalModel(convention=convention, parameterisation="xi")
    pure = PhysicalModel(convention=convention, parameterisation="xi", kernel="numpy")
    th = _draws(fast, 30, 3)
    batch = fast(NU, th)
    assert batch.shape == (th.shape[0], NU.size)
    scale = np.max(np.abs(batch))
    for row, th_i in zip(batch, th):
        np.testing.assert_allclose(row, fast(NU, th_i), rtol=0, atol=1e-12 * scale)
        np.testing.assert_allclose(row, pure(NU, th_i), rtol=0, atol=1e-9 * scale)


@pytest.mark.parametrize("convention", CONVENTIONS)
def test_numpy_batch_fallback_within_the_integrator_tolerance(convention):
    """The numpy batch halves steps batch-wide, so a vector's result depends on its batch
    mates (hot corners included here): within the 0.1 mK step-convergence bound."""
    pure = PhysicalModel(convention=convention, parameterisation="xi", kernel="numpy")
    th = _draws(pure, 20, 4)
    batch = pure(NU, th)
    single = np.array([pure(NU, row) for row in th])
    diff = np.max(np.abs(batch - single))
    print(f"{convention}: max |numpy batch - one-vector| = {diff:.2e} mK")
    assert diff < 0.1


def test_batch_matches_solve_ivp():
    """A batch of three distinct vectors against the reference integrator, vector by vector."""
    fast = PhysicalModel()
    ref = PhysicalModel(method="reference")
    th = np.array([fast.theta_from(), fast.theta_from({"T_min": 3e3, "f_X": 3.0}),
                   fast.theta_from({"T_min": 5e4, "f_star": 0.03, "f_esc": 0.3})])
    batch = fast(NU, th)
    for row, th_i in zip(batch, th):
        diff = np.max(np.abs(row - ref(NU, th_i)))
        print(f"max |batch - solve_ivp| = {diff:.4f} mK")
        assert diff < 0.1


def test_kernel_choice_is_validated():
    with pytest.raises(ConfigError, match="signal.kernel"):
        PhysicalModel(kernel="fortran")
    assert PhysicalModel(kernel="numpy").kernel == "numpy"
    if not solver.C_AVAILABLE:  # pragma: no cover - depends on the build
        with pytest.raises(ConfigError, match="not built"):
            PhysicalModel(kernel="c")


def test_pure_python_environment_selects_the_numpy_kernel():
    code = ("from eorinfer.signal.physical import solver, PhysicalModel;"
            "print(solver.KERNEL, PhysicalModel().kernel)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env={**os.environ, "EORINFER_PURE_PYTHON": "1"}
                         ).stdout.split()
    assert out == ["numpy", "numpy"]


def test_source_model_without_kernel_refuses_node_rates(monkeypatch):
    from eorinfer.signal.physical import sources

    monkeypatch.setattr(sources, "_physical_c", None)
    model = SourceModel.build(PhysicalModel().cosmo)
    with pytest.raises(ConfigError, match="not built"):
        model.node_rates_c(np.array([20.0, 10.0]), np.array([[1e4, 969.0, 0.1, 40.0]]))


def test_pickle_keeps_the_kernel_or_falls_back(monkeypatch):
    import pickle

    from eorinfer.signal.physical import model as model_mod

    m = PhysicalModel(kernel="numpy")
    assert pickle.loads(pickle.dumps(m)).kernel == "numpy"
    state = dict(m.__dict__, kernel="c")
    monkeypatch.setattr(model_mod, "C_AVAILABLE", False)
    restored = PhysicalModel.__new__(PhysicalModel)
    restored.__setstate__(state)
    assert restored.kernel == "numpy"
    np.testing.assert_allclose(restored(NU, restored.theta_from()), m(NU, m.theta_from()))


@needs_c
def test_rates_c_equals_rates():
    m = PhysicalModel(parameterisation="xi")
    xi = m.xi(_draws(m, 10, 5))
    z = np.linspace(40.0, 6.0, 23)
    ref, got = m.sources.rates(z, xi), m.sources.rates_c(z, xi)
    for name in ref.__dataclass_fields__:
        np.testing.assert_allclose(getattr(got, name), getattr(ref, name), rtol=1e-12, atol=0)


@needs_c
def test_compiled_kernel_checks_its_buffers():
    from eorinfer.signal.physical import _physical_c

    dt = np.ones(4)
    with pytest.raises(ValueError, match="nodes"):
        _physical_c.integrate(np.ones((5, 4)), dt, np.ones((3, 1, 5)), np.ones((3, 1, 5)),
                              (0.0,) * 16)
    with pytest.raises(ValueError, match="params must hold 16"):
        _physical_c.integrate(np.ones((5, 5)), dt, np.ones((3, 1, 5)), np.ones((3, 1, 5)),
                              (0.0,) * 3)
    with pytest.raises(TypeError, match="float64"):
        _physical_c.integrate(np.ones((5, 5), np.float32), dt, np.ones((3, 1, 5)),
                              np.ones((3, 1, 5)), (0.0,) * 16)
    with pytest.raises(ValueError, match="inconsistent"):
        _physical_c.node_rates(np.ones(4), np.ones((4, 3)), np.ones((10, 2)), np.ones((3, 1)),
                               (0.0,) * 9, np.ones((4, 1, 3)))


@needs_c
@pytest.mark.parametrize("convention", CONVENTIONS)
def test_compiled_lanes_keep_each_vector_its_own_steps(convention):
    """The kernels run vectors side by side in lanes of solver-defined width: a vector whose
    steps are halved, placed inside a full lane group next to vectors that are not, and
    batches of every size around the lane width, give each vector bit for bit its one-vector
    integration and source terms."""
    m = PhysicalModel(convention=convention, parameterisation="xi")
    cool = m.xi(_draws(m, 12, 6))[:7]
    halved = [HOT[1], np.array([2e3, 1e4, 3e4, 40.0])]  # both halve steps in both conventions
    xi = np.vstack([cool[:1], halved[0], cool[1:5], halved[1], cool[5:]])  # lanes 1 and 6
    assert _substeps(m, xi[1]) and _substeps(m, xi[6])
    grid = m._grid()
    t0, x0 = m._initial()
    single = [solver.integrate_compiled(m.convention, m.cosmo, grid,
                                        m.sources.node_rates_c(grid.z, row[None, :]), t0, x0)
              for row in xi]
    for n in range(1, xi.shape[0] + 1):
        src = m.sources.node_rates_c(grid.z, xi[:n])
        for i in range(n):
            np.testing.assert_array_equal(
                src[:, i], m.sources.node_rates_c(grid.z, xi[i:i + 1])[:, 0])
        batch = solver.integrate_compiled(m.convention, m.cosmo, grid, src, t0, x0)
        for key in ("Q", "x_HII", "T_K"):
            np.testing.assert_array_equal(getattr(batch, key),
                                          np.hstack([getattr(s, key) for s in single[:n]]))


def test_row_gather_of_transposed_arrays_equals_fancy_indexing():
    from eorinfer.signal.physical.model import _take_rows

    vals = np.random.default_rng(7).normal(size=(3, 9, 11))[1]  # a C-ordered (9, 11)
    rows = np.array([10, 3, 3, 0])
    for arr in (vals.T, vals.T.copy(), vals[:, :1], vals.T[:, :1]):
        got = _take_rows(arr, rows % arr.shape[0])
        np.testing.assert_array_equal(got, arr[rows % arr.shape[0]])
