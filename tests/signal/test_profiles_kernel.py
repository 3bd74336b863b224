"""The compiled kernel of the Gaussian and flattened-Gaussian profiles against their numpy code."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys

import numpy as np
import pytest

from eorinfer.errors import ConfigError
from eorinfer.inference.model import ForegroundBasis, SkyModel
from eorinfer.signal import profiles
from eorinfer.signal.flattened import FlattenedGaussianModel
from eorinfer.signal.gaussian import GaussianModel

needs_c = pytest.mark.skipif(not profiles.C_AVAILABLE, reason="_profiles_c not built")
NU = np.linspace(40.0, 200.0, 161)
# (model class, lower and upper corners of the draws: A, nu0, width, b or tau)
CASES = [(GaussianModel, [-500.0, 50.0, 2.0, -10.0], [0.0, 120.0, 40.0, 10.0]),
         (FlattenedGaussianModel, [0.0, 50.0, 2.0, 0.01], [1000.0, 120.0, 40.0, 30.0])]


def _draws(lo: list[float], hi: list[float], n: int = 200) -> np.ndarray:
    return np.random.default_rng(7).uniform(lo, hi, (n, 4))


@needs_c
@pytest.mark.parametrize("cls, lo, hi", CASES)
def test_compiled_profile_equals_numpy_to_rounding(cls, lo, hi):
    th = _draws(lo, hi)
    c, n = cls("c"), cls("numpy")
    batch = c._dtb(NU, th)
    np.testing.assert_allclose(batch, n._dtb(NU, th), rtol=1e-12, atol=1e-11)
    one = np.array([n._dtb(NU, t[None])[0] for t in th])
    np.testing.assert_allclose(batch, one, rtol=1e-12, atol=1e-11)
    # the public call (checked) and a strided theta give the same numbers
    np.testing.assert_array_equal(c(NU, th[3]), batch[3])
    wide = np.zeros((th.shape[0], 6))
    wide[:, 1:5] = th
    np.testing.assert_array_equal(c._dtb(NU, wide[:, 1:5]), batch)


@pytest.mark.parametrize("kernel", ["c", "numpy"])
@pytest.mark.parametrize("cls, lo, hi", CASES)
def test_adder_adds_scaled_profile_for_one_vector_and_a_batch(cls, lo, hi, kernel):
    if kernel == "c" and not profiles.C_AVAILABLE:
        pytest.skip("_profiles_c not built")
    model = cls(kernel)
    th = _draws(lo, hi, 5)
    ref = cls("numpy")._dtb(NU, th)
    add = model.dtb_adder(NU)
    base = np.linspace(1.0, 2.0, NU.size)
    out = base.copy()
    add(out, th[0], 1e-3)
    np.testing.assert_allclose(out, base + 1e-3 * ref[0], rtol=1e-13, atol=1e-14)
    outb = np.tile(base, (5, 1))
    add(outb, th, 2.0)
    np.testing.assert_allclose(outb, base + 2.0 * ref, rtol=1e-12, atol=1e-11)
    # picklable (samplers' process pools), rebuilt from the model
    np.testing.assert_array_equal(pickle.loads(pickle.dumps(add)).freq, add.freq)


@pytest.mark.parametrize("cls, lo, hi", CASES)
def test_sky_model_uses_the_adder_and_equals_the_public_sum(cls, lo, hi):
    fb = ForegroundBasis(NU, "logpoly", 3, 75.0)
    model = cls()
    sky = SkyModel(NU, fb, model)
    assert sky._adder is not None
    phi = _draws(lo, hi, 1)[0]
    a = np.array([np.log(3000.0), -2.5, 0.01, 0.0])
    expect = fb(a) + 1e-3 * model(NU, phi)
    np.testing.assert_allclose(sky(np.r_[phi, a]), expect, rtol=1e-13)


def test_kernel_is_validated_and_pickled():
    with pytest.raises(ConfigError, match="signal.kernel"):
        GaussianModel("fortran")
    assert FlattenedGaussianModel("numpy").kernel == "numpy"
    m = pickle.loads(pickle.dumps(GaussianModel("numpy")))
    assert m.kernel == "numpy"
    assert GaussianModel().kernel == profiles.KERNEL


def test_pure_python_environment_selects_numpy():
    code = ("from eorinfer.signal.gaussian import GaussianModel; "
            "print(GaussianModel().kernel)")
    env = {**os.environ, "EORINFER_PURE_PYTHON": "1"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True, cwd=os.getcwd()).stdout.strip()
    assert out == "numpy"


@needs_c
def test_compiled_kernel_checks_its_buffers():
    fn = profiles.compiled("gaussian")
    out = np.empty(NU.size)
    with pytest.raises(ValueError, match="4 parameters"):
        fn(NU, np.ones(5), out)
    with pytest.raises(ValueError, match="n_batch"):
        fn(NU, np.ones((2, 4)), out)
    with pytest.raises(TypeError, match="float64"):
        fn(NU.astype(np.float32), np.ones(4), out)
    with pytest.raises(TypeError):
        fn(NU, np.ones(4))
