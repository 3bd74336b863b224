import sys
from pathlib import Path

import numpy as np
import pytest
from scipy import stats
from scipy.special import logsumexp

sys.path.insert(0, str(Path(__file__).parent))
from toymodels import Trough  # noqa: E402

from eorinfer.errors import ConfigError, InputError  # noqa: E402
from eorinfer.inference.analytic import linear_gaussian_posterior  # noqa: E402
from eorinfer.inference.likelihood import GaussianLikelihood  # noqa: E402
from eorinfer.inference.marginal import MarginalLikelihood  # noqa: E402
from eorinfer.inference.model import ForegroundBasis, SkyModel  # noqa: E402
from eorinfer.inference.priors import Normal, Uniform  # noqa: E402

FREQ = np.arange(50.0, 111.0)


def _sky(family, degree):
    return SkyModel(FREQ, ForegroundBasis(FREQ, family, degree, 75.0), Trough())


def _data(model, theta, rel, rng):
    t = model(theta)
    return t + t * rel * rng.standard_normal(FREQ.size), t * rel


def test_gaussian_likelihood_is_the_normal_log_density(rng):
    sky = _sky("logpoly", 3)
    theta = np.array([-150.0, 72.0, 8.0, np.log(2000.0), -2.5, 0.05, 0.01])
    d, sig = _data(sky, theta, 1e-4, rng)
    like = GaussianLikelihood(FREQ, d, sky, sigma_k=sig)
    assert like(theta) == pytest.approx(stats.norm.logpdf(d, sky(theta), sig).sum(), rel=1e-12)
    batch = theta + np.outer(np.linspace(0, 1, 5), np.r_[10.0, 0, 0, 1e-4, 0, 0, 0])
    assert np.allclose(like(batch), [like(b) for b in batch], rtol=1e-12)
    # sigma from the model temperature: sigma(theta) = T(theta) Delta_rel, with -sum ln sigma
    rel = np.full(FREQ.size, 1e-4)
    lm = GaussianLikelihood(FREQ, d, sky, rel_noise=rel, temperature="model")
    ref = stats.norm.logpdf(d, sky(batch[2]), sky(batch[2]) * rel).sum()
    assert lm(batch[2]) == pytest.approx(ref, rel=1e-12)


def test_linear_marginal_is_the_analytic_evidence(rng):
    sky = _sky("linlog", 3)
    theta = np.array([-150.0, 72.0, 8.0, 1500.0, -40.0, 20.0, 5.0])
    d, sig = _data(sky, theta, 1e-4, rng)
    pri = [Normal(m, s) for m, s in zip([1500, -40, 20, 5], [10, 10, 10, 10])]
    ml = MarginalLikelihood(d, sky, sig, pri)
    for phi in ([-150.0, 72.0, 8.0], [-100.0, 65.0, 12.0]):
        y = d - 1e-3 * Trough()(FREQ, np.array(phi))
        exact = linear_gaussian_posterior(sky.foreground.matrix, y, sig,
                                          np.array([p.mean for p in pri]),
                                          np.array([p.sd for p in pri])).logz
        assert ml(np.array(phi)) == pytest.approx(exact, abs=1e-8)


def test_logpoly_marginal_matches_brute_force_integration(rng):
    """Degree 1 (two coefficients): integrate L(a) pi(a) on a fine grid around the mode."""
    sky = _sky("logpoly", 1)
    theta = np.array([-150.0, 72.0, 8.0, np.log(2000.0), -2.5])
    d, sig = _data(sky, theta, 3e-4, rng)
    fg = sky.foreground
    a_ls, cov = fg.least_squares(d, sig)
    pri = [Normal(a_ls[i] + 2 * np.sqrt(cov[i, i]), 30 * np.sqrt(cov[i, i])) for i in range(2)]
    phi = np.array([-120.0, 70.0, 9.0])
    ml = MarginalLikelihood(d, sky, sig, pri, importance_samples=256, seed=3)
    ml0 = MarginalLikelihood(d, sky, sig, pri, importance_samples=0)
    y = d - 1e-3 * Trough()(FREQ, phi)
    mean, c = ml.conditional_foreground(phi)
    sd = np.sqrt(np.diag(c))
    n = 401
    g0 = mean[0] + np.linspace(-8, 8, n) * sd[0]
    g1 = mean[1] + np.linspace(-8, 8, n) * sd[1]
    a0, a1 = np.meshgrid(g0, g1, indexing="ij")
    coeffs = np.stack([a0.ravel(), a1.ravel()], axis=1)
    t = fg(coeffs)
    lnl = stats.norm.logpdf(y[None, :], t, sig).sum(axis=1)
    lnp = pri[0].ln_prob(coeffs[:, 0]) + pri[1].ln_prob(coeffs[:, 1])
    brute = logsumexp(lnl + lnp) + np.log((g0[1] - g0[0]) * (g1[1] - g1[0]))
    assert ml(phi) == pytest.approx(brute, abs=2e-3)
    assert ml0(phi) == pytest.approx(brute, abs=2e-2)  # Laplace alone: linearisation error


@pytest.mark.parametrize("bad", [np.nan, 0.0, -5.0])
def test_bad_temperatures_are_rejected(bad):
    sky = _sky("logpoly", 2)
    d = np.full(FREQ.size, 1000.0)
    d[10] = bad
    with pytest.raises(InputError, match="MHz"):
        GaussianLikelihood(FREQ, d, sky, sigma_k=np.ones(FREQ.size))


def _tanh_sky(kernel, freq=FREQ):
    from eorinfer.signal.tanh import TanhModel

    return SkyModel(freq, ForegroundBasis(freq, "logpoly", 7, 75.0), TanhModel(kernel=kernel))


def _kernels(module: str, extension: str) -> list:
    """["c", "numpy"], the compiled one skipped (saying so) where ``module`` lacks it."""
    built = __import__(module, fromlist=["C_AVAILABLE"]).C_AVAILABLE
    return [pytest.param("c", marks=pytest.mark.skipif(
        not built, reason=f"compiled kernel {extension} not built; numpy path tested")), "numpy"]


_TANH_KERNELS = _kernels("eorinfer.signal.tanh", "eorinfer.signal._tanh_c")


@pytest.mark.parametrize("kernel", _TANH_KERNELS)
def test_tanh_sky_likelihood_is_the_normal_log_density(kernel, rng):
    """61 channels, degree-7 logpoly + tanh (the benchmark's case), single and batched."""
    from eorinfer.signal.tanh import tanh_reference

    sky = _tanh_sky(kernel)
    phi = np.array([10.0, 20.0, 3.0, 1000.0, 8.0, 4.0, 1.0, 10.0, 2.0])
    a = np.r_[np.log(3000.0), -2.6, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0]
    theta = np.r_[phi, a]
    t_ref = np.exp(sky.foreground.matrix @ a) + 1e-3 * tanh_reference(FREQ, phi)
    np.testing.assert_allclose(sky(theta), t_ref, rtol=1e-14)
    d, sig = _data(sky, theta, 2.7e-6, rng)
    like = GaussianLikelihood(FREQ, d, sky, sigma_k=sig)
    step = np.r_[[1.0, 1.0, 0.3, 100.0, 1.0, 0.3, 0.0, 1.0, 0.2], np.full(8, 1e-7)]
    batch = theta + step * rng.standard_normal((6, theta.size))
    expect = [stats.norm.logpdf(d, np.exp(sky.foreground.matrix @ b[9:])
                                + 1e-3 * tanh_reference(FREQ, b[:9]), sig).sum() for b in batch]
    # ln L ~ 1e2-1e3 is a sum of terms ~1e2: compare to 1e-7 in absolute terms
    np.testing.assert_allclose(like(batch), expect, rtol=1e-12, atol=1e-7)
    np.testing.assert_allclose([like(b) for b in batch], expect, rtol=1e-12, atol=1e-7)
    assert isinstance(like(theta), float)
    assert like(list(theta)) == like(theta)
    rel = np.full(FREQ.size, 2.7e-6)
    lm = GaussianLikelihood(FREQ, d, sky, rel_noise=rel, temperature="model")
    t_b = sky(batch[1])
    assert lm(batch[1]) == pytest.approx(stats.norm.logpdf(d, t_b, t_b * rel).sum(), abs=1e-7)
    np.testing.assert_allclose(lm(batch)[1], lm(batch[1]), rtol=1e-12, atol=1e-7)


def test_tanh_kernels_give_the_same_likelihood(rng):
    from eorinfer.signal import tanh as tanh_mod

    if not tanh_mod.C_AVAILABLE:
        pytest.skip("compiled tanh kernel eorinfer.signal._tanh_c not built")
    sky_c, sky_n = _tanh_sky("c"), _tanh_sky("numpy")
    theta = np.r_[10.0, 20.0, 3.0, 1000.0, 8.0, 4.0, 1.0, 10.0, 2.0,
                  np.log(3000.0), -2.6, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0]
    d, sig = _data(sky_n, theta, 2.7e-6, rng)
    like_c = GaussianLikelihood(FREQ, d, sky_c, sigma_k=sig)
    like_n = GaussianLikelihood(FREQ, d, sky_n, sigma_k=sig)
    scale = np.r_[[5.0, 3.0, 1.0, 500.0, 3.0, 1.0, 0.0, 2.0, 0.5], np.zeros(8)]
    batch = theta + scale * rng.standard_normal((50, theta.size))
    batch[:, :9] = np.abs(batch[:, :9])
    np.testing.assert_allclose(like_c(batch), like_n(batch), rtol=1e-12, atol=1e-7)
    np.testing.assert_allclose([like_c(b) for b in batch], like_n(batch), rtol=1e-12,
                               atol=1e-7)
    np.testing.assert_allclose(sky_c.signal_k(batch[:, :9]), sky_n.signal_k(batch[:, :9]),
                               rtol=1e-12, atol=1e-15)


def test_sky_model_rejects_a_wrong_theta_length():
    sky = _tanh_sky("numpy")
    like = GaussianLikelihood(FREQ, np.full(FREQ.size, 1000.0), sky, sigma_k=np.ones(FREQ.size))
    for bad in (np.ones(16), np.ones((3, 18)), np.ones((2, 2, 17))):
        with pytest.raises(InputError, match="theta of shape"):
            like(bad)


@pytest.mark.parametrize("kernel", _TANH_KERNELS)
def test_tanh_likelihood_pickles_for_process_pools(kernel, rng):
    """Process pools pickle the likelihood: the sky model's bound signal adder included."""
    import pickle

    sky = _tanh_sky(kernel)
    theta = np.r_[sky.signal.theta_from(), np.log(3000.0), -2.6, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0]
    d, sig = _data(sky, theta, 2.7e-6, rng)
    like = GaussianLikelihood(FREQ, d, sky, sigma_k=sig)
    clone = pickle.loads(pickle.dumps(like))
    assert clone.model.signal.kernel == kernel
    assert clone(theta) == like(theta)
    np.testing.assert_array_equal(clone.model(theta), sky(theta))


def _radiometer_logpoly(rng, degree=7, rel=3e-7):
    from eorinfer.signal.tanh import TanhModel

    fg = ForegroundBasis(FREQ, "logpoly", degree, 75.0)
    sky = SkyModel(FREQ, fg, TanhModel())
    x = np.log(FREQ / 75.0)
    t = 1700.0 * np.exp(-2.55 * x + 0.05 * x**2 + 0.01 * x**3)
    phi = sky.signal.theta_from(None)
    t = t + 1e-3 * sky.signal(FREQ, phi)
    sig = rel * t
    d = t + sig * rng.standard_normal(FREQ.size)
    coef, cov = fg.least_squares(d, sig)
    pri = [Normal(c, 100 * s) for c, s in zip(coef, np.sqrt(np.diag(cov)))]
    return sky, d, sig, pri, phi


_MARGINAL_KERNELS = _kernels("eorinfer.inference.marginal", "eorinfer.inference._marginal_c")


@pytest.mark.parametrize("kernel", _MARGINAL_KERNELS)
def test_fast_marginal_equals_the_reference_laplace_path(kernel, rng):
    """Fixed-Hessian Newton steps against the full Gauss-Newton Laplace path, 300 vectors."""
    sky, d, sig, pri, phi = _radiometer_logpoly(rng)
    fast = MarginalLikelihood(d, sky, sig, pri, importance_samples=64, kernel=kernel)
    assert fast.kernel == kernel
    ref = MarginalLikelihood(d, sky, sig, pri, importance_samples=0, fast=False)
    # at radiometer noise the importance correction is measured negligible and skipped
    assert fast.importance_check["applied"] is False
    assert abs(fast.importance_check["delta_ln_z"]) < 1e-6
    draws = np.abs(phi * (1 + 0.3 * rng.standard_normal((300, phi.size))))
    lf, lr = fast(draws), ref(draws)
    assert np.all(np.isfinite(lr)) and np.ptp(lr) > 50  # a range of fits, not one point
    np.testing.assert_allclose(lf, lr, rtol=0, atol=1e-5)
    # one vector at a time: the same to the round-off of chi^2 (y - t cancels ~7 digits at
    # sigma / T = 3e-7, so ln L itself is only defined to ~1e-7 nats)
    one = np.array([fast(th) for th in draws[:25]])
    np.testing.assert_allclose(one, lf[:25], rtol=0, atol=1e-6)


@pytest.mark.parametrize("kernel", _MARGINAL_KERNELS)
def test_fast_marginal_falls_back_when_the_model_moves_far(kernel, rng):
    """A spectrum 5 % off the linearisation point takes the reference path (same answer)."""
    sky, d, sig, pri, phi = _radiometer_logpoly(rng, rel=1e-4)
    fast = MarginalLikelihood(d * 1.05, sky, sig, pri, importance_samples=0, kernel=kernel)
    ref = MarginalLikelihood(d * 1.05, sky, sig, pri, importance_samples=0, fast=False)
    calls = []
    original = fast._logpoly
    fast._logpoly = lambda y: (calls.append(y.shape), original(y))[1]
    fast._t0 = fast._t0 / 1.05  # pretend the linearisation point was the unscaled data
    assert fast(phi) == pytest.approx(ref(phi), abs=1e-8)
    assert calls, "the far vector should have taken the reference path"


def test_importance_correction_is_applied_when_it_matters(rng):
    """At a large noise level the measured correction exceeds the tolerance and is applied."""
    sky = _sky("logpoly", 1)
    theta = np.array([-150.0, 72.0, 8.0, np.log(2000.0), -2.5])
    d, sig = _data(sky, theta, 3e-2, rng)
    fg = sky.foreground
    a_ls, cov = fg.least_squares(d, sig)
    pri = [Normal(a_ls[i], 30 * np.sqrt(cov[i, i])) for i in range(2)]
    phi = np.array([-120.0, 70.0, 9.0])
    always = MarginalLikelihood(d, sky, sig, pri, 256, seed=3, importance_tolerance=0.0)
    assert always.importance_check["applied"] is True
    ref = MarginalLikelihood(d, sky, sig, pri, 256, seed=3, fast=False)
    assert always(phi) == pytest.approx(ref(phi), abs=1e-12)
    auto = MarginalLikelihood(d, sky, sig, pri, 256, seed=3)
    delta = auto.importance_check["delta_ln_z"]
    assert auto.importance_check["applied"] == (abs(delta) >= 1e-3)


@pytest.mark.skipif(not __import__("eorinfer.inference.marginal",
                                   fromlist=["C_AVAILABLE"]).C_AVAILABLE,
                    reason="compiled kernel eorinfer.inference._marginal_c not built")
def test_compiled_marginal_kernel_equals_numpy_one_vector(rng):
    """The C one-vector kernel and the numpy path: the same algebra, summation order aside."""
    sky, d, sig, pri, phi = _radiometer_logpoly(rng)
    box = [Uniform(float(p.mean) - 50 * p.sd, float(p.mean) + 50 * p.sd) for p in pri]
    for fg_pri in (pri, box):
        c = MarginalLikelihood(d, sky, sig, fg_pri, importance_samples=0, kernel="c")
        n = MarginalLikelihood(d, sky, sig, fg_pri, importance_samples=0, kernel="numpy")
        draws = np.abs(phi * (1 + 0.3 * rng.standard_normal((100, phi.size))))
        vc = np.array([c(th) for th in draws])
        vn = np.array([n(th) for th in draws])
        assert np.all(np.isfinite(vn))
        np.testing.assert_allclose(vc, vn, rtol=0, atol=1e-6)
    with pytest.raises(ConfigError, match="kernel"):
        MarginalLikelihood(d, sky, sig, pri, kernel="fortran")
