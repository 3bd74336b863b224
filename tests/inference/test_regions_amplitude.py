"""Free per-region amplitudes of the regions foreground (issue #25 item 3), integrated out in
closed form: the exact linear-Gaussian evidence, and the calibration freedom it buys.

The posterior of the 21 cm amplitude is found by maximising ln L + ln prior over (A, beta_1,
beta_2) and inverting the Hessian there (Laplace): at sigma = 10 mK on a sky of thousands of K
the posterior is Gaussian to high accuracy, and a fit takes well under a second.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.optimize import minimize

from eorinfer.config import config_from_dict
from eorinfer.config.simulate import SkyConfig
from eorinfer.drift import drift_average
from eorinfer.errors import ConfigError
from eorinfer.inference.analytic import linear_gaussian_posterior
from eorinfer.pipeline.assemble_design import make_beam
from eorinfer.pipeline.assemble_regions import split_regions
from eorinfer.pipeline.problem import build_problem
from eorinfer.products.observed import ObservedSpectrum
from eorinfer.signal.registry import signal_from_config
from eorinfer.sky import make_sky

TRUTH = {"A": -150.0, "nu0": 75.0, "sigma": 10.0, "b": 0.0}


@pytest.fixture(scope="module")
def two_index(tmp_path_factory):
    """The analytic sky (nside 8) with beta = 2.5 on its brighter half, 2.6 on the rest, and
    the FITS index map the fits cut their two regions from."""
    import healpy as hp

    sky = make_sky(SkyConfig(nside=8))
    order = np.argsort(sky.t_ref_k, kind="stable")
    alpha = np.full(sky.npix, -2.6)
    alpha[order[sky.npix // 2:]] = -2.5
    path = tmp_path_factory.mktemp("amp") / "two.fits"
    hp.write_map(str(path), alpha, coord="C", dtype=np.float64)
    return dataclasses.replace(sky, index=alpha), alpha, str(path)


def _cfg(path: str, amplitude: str, marginalise: bool = True, priors: dict | None = None):
    return config_from_dict({
        "sky": {"nside": 8, "index_map": path}, "beam": {"kind": "gaussian", "width_index": 0.5},
        "freqs": {"step_mhz": 5.0}, "noise": {"sigma_k": 0.01},
        "signal": {"model": "gaussian", "params": TRUTH},
        "foreground": {"model": "regions", "regions": 2, "regions_amplitude": amplitude},
        "likelihood": {"marginalise_foreground": marginalise},
        "priors": {"A": {"dist": "uniform", "min": -400.0, "max": 0.0},
                   **{k: {"dist": "fixed", "value": v} for k, v in TRUTH.items() if k != "A"},
                   **(priors or {})}})


def _simulate(two_index, factors, seed: int = 20251225) -> ObservedSpectrum:
    """The drift scan of the sky whose region r has its base map (less c) scaled by factors[r],
    plus the 150 mK Gaussian trough and seeded noise of 10 mK."""
    sky, alpha, path = two_index
    cfg = _cfg(path, "fixed")
    freq = cfg.freqs.grid()
    labels, _ = split_regions(alpha, 2, sky.npix)
    t_ref = sky.offset_k + np.asarray(factors)[labels] * (sky.t_ref_k - sky.offset_k)
    t_fg = drift_average(make_beam(cfg), dataclasses.replace(sky, t_ref_k=t_ref), freq,
                         cfg.site.latitude_deg)
    model, theta = signal_from_config(cfg.signal)
    sigma = np.full(freq.size, 0.01)
    noise = sigma * np.random.default_rng(seed).standard_normal(freq.size)
    return ObservedSpectrum(freq_mhz=freq, t_k=t_fg + 1e-3 * np.asarray(model(freq, theta))
                            + noise, sigma_k=sigma)


def _laplace(problem, x0, scale) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mode and sd of the sampled parameters (Laplace, in units of ``scale``)."""
    lnl, pri = problem.likelihood.log_likelihood, problem.priors

    def neg(u):
        x = x0 + u * scale
        lp = float(pri.ln_prob(x))
        v = lnl(pri.full(x)) + lp if np.isfinite(lp) else -np.inf
        return -v if np.isfinite(v) else 1e300

    u = minimize(neg, np.zeros(x0.size), method="Powell",
                 options={"xtol": 1e-8, "ftol": 1e-12, "maxfev": 20000}).x
    u = minimize(neg, u, method="Nelder-Mead",
                 options={"xatol": 1e-8, "fatol": 1e-10, "maxfev": 20000}).x
    n, h = u.size, 1e-2
    hess = np.zeros((n, n))
    for i in range(n):
        for j in range(n):
            di, dj = np.eye(n)[i] * h, np.eye(n)[j] * h
            hess[i, j] = (neg(u + di + dj) - neg(u + di - dj) - neg(u - di + dj)
                          + neg(u - di - dj)) / (4 * h * h)
    cov = np.linalg.inv(hess) * np.outer(scale, scale)
    return x0 + u * scale, np.sqrt(np.diag(cov))


def _a_posterior(two_index, data, amplitude):
    prob = build_problem(_cfg(two_index[2], amplitude), data)
    assert prob.param_names == ("A", "beta_1", "beta_2")
    assert prob.marginalised == (amplitude == "free")
    mode, sd = _laplace(prob, np.array([-150.0, 2.5, 2.6]), np.array([10.0, 1e-4, 1e-4]))
    return mode[0], sd[0]


def test_free_amplitudes_recover_the_signal_of_a_miscalibrated_sky(two_index):
    """Regions scaled by 1.03 and 0.96: with free amplitudes A is within 3 sd of -150 mK, the
    fixed-amplitude fit (which must absorb the 3-4 % errors in beta and A) is > 5 sd off.
    Measured: free A = -139.0 +- 23.4 mK, fixed A = -38.8 +- 10.4 mK (10.7 sd off)."""
    data = _simulate(two_index, [1.03, 0.96])
    free, sd_free = _a_posterior(two_index, data, "free")
    fixed, sd_fixed = _a_posterior(two_index, data, "fixed")
    msg = f"free A = {free:.1f} +- {sd_free:.1f}, fixed A = {fixed:.1f} +- {sd_fixed:.1f} mK"
    assert abs(free - TRUTH["A"]) < 3.0 * sd_free, msg
    assert abs(fixed - TRUTH["A"]) > 5.0 * sd_fixed, msg


def test_with_true_amplitudes_the_free_posterior_holds_the_truth_and_is_wider(two_index):
    """Factors all 1: both fits hold the truth within 3 sd; the amplitudes' freedom (two more
    parameters, partly degenerate with the trough) cannot narrow the posterior of A.
    Measured: free A = -141.2 +- 23.4 mK, fixed A = -154.1 +- 10.4 mK."""
    data = _simulate(two_index, [1.0, 1.0])
    free, sd_free = _a_posterior(two_index, data, "free")
    fixed, sd_fixed = _a_posterior(two_index, data, "fixed")
    msg = f"free A = {free:.1f} +- {sd_free:.1f}, fixed A = {fixed:.1f} +- {sd_fixed:.1f} mK"
    assert abs(free - TRUTH["A"]) < 3.0 * sd_free and abs(fixed - TRUTH["A"]) < 3.0 * sd_fixed
    assert sd_free >= sd_fixed, msg


def test_the_marginal_is_the_linear_gaussian_evidence_of_the_full_model(two_index):
    """At any (A, beta): ln Z equals eorinfer.inference.analytic's closed form on the design of
    the region columns (priors normal 1 +- 0.1 and one explicit normal) to its round-off, its
    conditional mean
    and covariance are that posterior's, and ln Z = ln L(a*) + ln pi(a*) + N/2 ln 2 pi -
    1/2 ln det P of the sampled-amplitude problem (an independent evaluation of the model)."""
    sky, alpha, path = two_index
    data = _simulate(two_index, [1.02, 0.99])
    pri = {"amp_2": {"dist": "normal", "mean": 0.98, "sd": 0.05}}
    marg = build_problem(_cfg(path, "free", priors=pri), data)
    full = build_problem(_cfg(path, "free", marginalise=False, priors=pri), data)
    assert full.param_names == ("A", "amp_1", "amp_2", "beta_1", "beta_2")
    assert marg.resolved_priors["amp_1"] == {"dist": "normal", "mean": 1.0, "sd": 0.1}
    fg = marg.sky_model.foreground
    for a_mk, b1, b2 in ((-150.0, 2.5, 2.6), (-90.0, 2.501, 2.598)):
        phi = marg.priors.full(np.array([a_mk, b1, b2]))
        x = fg.columns(np.array([b1, b2])).T
        y = data.t_k - fg.offset_k - marg.sky_model.signal_k(phi[None, :4])[0]
        exact = linear_gaussian_posterior(x, y, data.sigma_k, [1.0, 0.98], [0.1, 0.05])
        lnz = marg.likelihood.log_likelihood(phi)
        # analytic.py forms r^T N r - b^T S b, a difference of numbers ~1e8 here: measured
        # 1.7e-5 nats off a 50-digit evaluation at the first point, where this form is 4e-11
        assert lnz == pytest.approx(exact.logz, abs=1e-4)
        mean, cov = marg.likelihood.conditional_foreground(phi)
        np.testing.assert_allclose(mean, exact.mean, rtol=1e-9)
        np.testing.assert_allclose(cov, exact.cov, rtol=1e-6)
        theta = np.concatenate([phi[:4], mean, phi[4:]])
        ln_pi = sum(full.priors.priors[f"amp_{r + 1}"].ln_prob(mean[r]) for r in range(2))
        laplace = (full.likelihood.log_likelihood(theta) + ln_pi + np.log(2 * np.pi)
                   + 0.5 * np.linalg.slogdet(cov)[1])
        assert lnz == pytest.approx(laplace, abs=1e-6)
        batch = marg.likelihood.log_likelihood(np.stack([phi, phi]))
        assert batch.shape == (2,) and batch[0] == pytest.approx(lnz, abs=1e-9)


def test_fixed_amplitudes_are_todays_model(two_index):
    """The default is 'fixed' and builds the same problem bit for bit; the free basis at
    a = 1 is the fixed one."""
    path = two_index[2]
    data = _simulate(two_index, [1.0, 1.0])
    base = _cfg(path, "fixed")
    assert config_from_dict({"foreground": {"model": "regions"}}).foreground.regions_amplitude \
        == "fixed"
    today = build_problem(base, data)
    assert today.param_names == ("A", "beta_1", "beta_2") and not today.marginalised
    full = build_problem(_cfg(path, "free", marginalise=False), data)
    for beta in ([2.5, 2.6], [2.45, 2.62]):
        want = today.sky_model.foreground(np.array(beta))
        got = full.sky_model.foreground(np.array([1.0, 1.0, *beta]))
        np.testing.assert_allclose(got, want, rtol=1e-13)


def test_the_free_basis_jacobian_is_its_derivative(two_index):
    """dT_fg/d(a, beta) of the free basis equals central differences of its evaluation."""
    prob = build_problem(_cfg(two_index[2], "free", marginalise=False),
                         _simulate(two_index, [1.0, 1.0]))
    fg = prob.sky_model.foreground
    c = np.array([1.02, 0.97, 2.51, 2.59])
    jac = fg.jacobian(c)
    assert jac.shape == (fg.freq_mhz.size, 4)
    for j, h in enumerate((1e-6, 1e-6, 1e-7, 1e-7)):
        step = np.eye(4)[j] * h
        num = (fg(c + step) - fg(c - step)) / (2 * h)
        np.testing.assert_allclose(jac[:, j], num, rtol=1e-6)


@pytest.mark.parametrize(("cfg_extra", "message"), [
    ({"priors": {"amp_1": {"dist": "log_uniform", "min": 0.5, "max": 2.0}}},
     "priors.amp_1.dist"),
    ({"noise": {"sigma_k": None, "temperature": "model", "eta_max": 2.5}},
     "noise.temperature = 'model' is not allowed"),
    ({"foreground": {"regions_amplitude": "fixed"},
      "priors": {"amp_1": {"dist": "normal", "mean": 1.0, "sd": 0.1}}}, "priors.amp_1"),
])
def test_what_the_free_amplitudes_refuse(two_index, cfg_extra, message):
    """A prior the closed form cannot integrate, a model-dependent sigma, an amplitude prior
    without free amplitudes: one ConfigError naming the key."""
    from eorinfer.config import config_to_dict

    raw = config_to_dict(_cfg(two_index[2], "free"))
    for key, value in cfg_extra.items():
        raw[key] = {**raw.get(key, {}), **value}
    if raw["noise"].get("sigma_k") is None:
        raw["noise"].pop("sigma_k", None)
    with pytest.raises(ConfigError, match=message):
        build_problem(config_from_dict(raw), _simulate(two_index, [1.0, 1.0]))
