"""The fused compiled Gaussian ln L (eorinfer.signal.fused) against the numpy path."""

from __future__ import annotations

import math
import pickle
import types

import numpy as np
import pytest

from eorinfer.errors import InputError
from eorinfer.inference.likelihood import GaussianLikelihood
from eorinfer.inference.model import ForegroundBasis, SkyModel
from eorinfer.signal import profiles
from eorinfer.signal import tanh as tanh_module
from eorinfer.signal.flattened import FlattenedGaussianModel
from eorinfer.signal.gaussian import GaussianModel
from eorinfer.signal.tanh import TanhModel

FREQ = np.arange(50.0, 111.0)
SIGNALS = [(TanhModel, tanh_module.C_AVAILABLE), (GaussianModel, profiles.C_AVAILABLE),
           (FlattenedGaussianModel, profiles.C_AVAILABLE)]
FAMILIES = {"logpoly": 7, "linlog": 7, "edges_poly": 5, "edges_physical": 4}  # degree
SKY_K = 3000.0 * (FREQ / 75.0) ** (-2.6 + 0.05 * np.log(FREQ / 75.0))  # a curved power law


def _coeffs(fb):  # noqa: ANN001, ANN202 - the family's least-squares fit of SKY_K
    return fb.least_squares(SKY_K, 1e-3 * SKY_K)[0]


def _pair(cls, family, freq=FREQ):  # noqa: ANN001, ANN202 - the compiled and numpy likelihood
    fb = ForegroundBasis(freq, family, FAMILIES[family], 75.0)
    skies = {k: SkyModel(freq, fb, cls(kernel=k)) for k in ("c", "numpy")}
    phi = cls().theta_from({})
    theta = np.r_[phi, _coeffs(ForegroundBasis(FREQ, family, FAMILIES[family], 75.0))]
    t = skies["numpy"](theta)
    sigma = np.abs(t) * 1e-4 + 1e-3
    data = t + sigma * np.random.default_rng(1).standard_normal(freq.size)
    likes = {k: GaussianLikelihood(freq, data, skies[k], sigma_k=sigma) for k in skies}
    return likes, theta


@pytest.mark.parametrize("family", sorted(FAMILIES))
@pytest.mark.parametrize("cls, built", SIGNALS)
def test_fused_loglike_equals_the_numpy_path(cls, built, family):
    if not built:
        pytest.skip("compiled kernel not built")
    likes, theta = _pair(cls, family)
    assert likes["c"]._fused is not None and likes["numpy"]._fused is None
    rng = np.random.default_rng(5)
    draws = theta * (1.0 + 1e-3 * rng.standard_normal((100, theta.size)))
    draws[:, 0] = theta[0] if cls is GaussianModel else np.abs(draws[:, 0])
    for th in draws:
        lc, ln = likes["c"](th), likes["numpy"](th)
        assert lc == pytest.approx(ln, rel=1e-11, abs=1e-8)
    # the batch path is the sky model's (and agrees); a strided theta works
    np.testing.assert_allclose(likes["c"](draws), likes["numpy"](draws), rtol=1e-11, atol=1e-8)
    strided = np.asfortranarray(draws[:2])[0]  # a row of a Fortran-ordered array
    assert not strided.flags.c_contiguous
    assert likes["c"](strided) == pytest.approx(likes["numpy"](draws[0]), rel=1e-11)


@pytest.mark.skipif(not tanh_module.C_AVAILABLE, reason="_tanh_c not built")
def test_fused_path_keeps_the_checks_and_the_minus_inf():
    likes, theta = _pair(TanhModel, "logpoly")
    with pytest.raises(InputError, match="theta of shape"):
        likes["c"](theta[:-1])
    bad = theta.copy()
    bad[-8] = 1e6  # exp overflows: T = inf
    with np.errstate(over="ignore"):
        assert likes["c"](bad) == -math.inf == likes["numpy"](bad)
    bad[-8] = np.nan
    assert likes["c"](bad) == -math.inf == likes["numpy"](bad)
    clone = pickle.loads(pickle.dumps(likes["c"]))
    assert clone(theta) == likes["c"](theta)


def test_no_fused_path_where_it_does_not_apply():
    fb = ForegroundBasis(FREQ, "logpoly", 7, 75.0)
    sky = SkyModel(FREQ, fb, TanhModel(nuisance=True))
    t = sky(np.r_[sky.signal.theta_from({}), _coeffs(fb)])
    assert GaussianLikelihood(FREQ, t, sky, sigma_k=np.full(FREQ.size, 0.1))._fused is None
    fg_only = SkyModel(FREQ, fb, None)
    assert GaussianLikelihood(FREQ, t, fg_only, sigma_k=np.full(FREQ.size, 0.1))._fused is None
    model_t = GaussianLikelihood(FREQ, t, SkyModel(FREQ, fb, GaussianModel()),
                                 rel_noise=np.full(FREQ.size, 1e-4), temperature="model")
    assert model_t._fused is None


@pytest.mark.skipif(not profiles.C_AVAILABLE, reason="_profiles_c not built")
def test_fused_foreground_beyond_the_stack_buffer():
    """701 channels: the model temperature is allocated on the heap (FUSED_STACK = 512)."""
    freq = np.linspace(50.0, 110.0, 701)
    likes, theta = _pair(GaussianModel, "logpoly", freq)
    assert likes["c"]._fused is not None
    for th in theta * (1.0 + 1e-4 * np.random.default_rng(2).standard_normal((5, theta.size))):
        assert likes["c"](th) == pytest.approx(likes["numpy"](th), rel=1e-11, abs=1e-8)


@pytest.mark.skipif(not profiles.C_AVAILABLE, reason="_profiles_c not built")
def test_fused_kernel_checks_its_arguments():
    likes, theta = _pair(GaussianModel, "linlog")
    fn = profiles._profiles_c.gaussian_loglike_fg
    basis_t = np.ascontiguousarray(likes["c"].model.foreground.matrix.T)
    data, inv = likes["c"].t_obs_k, likes["c"]._inv_sigma
    assert fn(FREQ, basis_t, False, data, inv, 0.0, theta) == pytest.approx(
        likes["c"](theta) - likes["c"]._const, rel=1e-12)
    with pytest.raises(ValueError, match="n_signal"):
        fn(FREQ, basis_t, False, data, inv, 0.0, theta[:-1])  # one coefficient short
    with pytest.raises(ValueError, match="basis_t"):
        fn(FREQ, np.ascontiguousarray(basis_t[:, :-1]), False, data, inv, 0.0, theta)
    with pytest.raises(ValueError, match="contiguous"):
        fn(FREQ, basis_t[:, :-1], False, data, inv, 0.0, theta)
    with pytest.raises(TypeError, match="float64"):
        fn(FREQ, basis_t, False, data, inv, 0.0, theta.astype(np.float32))
    with pytest.raises(TypeError):
        fn(FREQ, basis_t, False, data, inv, 0.0)


@pytest.mark.parametrize("cls, module, names", [
    (TanhModel, tanh_module, ("dtb",)),
    (GaussianModel, profiles, ("gaussian", "flattened")),
])
def test_extension_built_before_the_fused_foreground_falls_back(cls, module, names,
                                                                 monkeypatch):
    """A stale build (its loglike took T_fg; no ``*_loglike_fg``) gives the numpy path."""
    ext = getattr(module, "_tanh_c" if module is tanh_module else "_profiles_c")
    if ext is None:
        pytest.skip("compiled kernel not built")
    stale = types.SimpleNamespace(**{n: getattr(ext, n) for n in names})
    monkeypatch.setattr(module, "_tanh_c" if module is tanh_module else "_profiles_c", stale)
    likes, theta = _pair(cls, "logpoly")
    assert likes["c"]._fused is None
    # the compiled signal kernel against numpy's: equal to rounding (rtol 1e-11 as above, two
    # builds of the same arithmetic), not bit for bit
    assert likes["c"](theta) == pytest.approx(likes["numpy"](theta), rel=1e-11, abs=1e-8)
