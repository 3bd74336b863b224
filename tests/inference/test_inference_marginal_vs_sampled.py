"""Integrating the foreground out analytically gives the same 21 cm posterior as sampling it."""

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from toymodels import Trough  # noqa: E402

from eorinfer.inference.likelihood import GaussianLikelihood  # noqa: E402
from eorinfer.inference.marginal import MarginalLikelihood  # noqa: E402
from eorinfer.inference.model import ForegroundBasis, SkyModel  # noqa: E402
from eorinfer.inference.priors import Fixed, Normal, PriorSet, Uniform  # noqa: E402
from eorinfer.samplers.emcee import EmceeSampler  # noqa: E402


def setup_problem(rng, degree=2):
    freq = np.arange(50.0, 111.0)
    fg = ForegroundBasis(freq, "logpoly", degree, 75.0)
    sky = SkyModel(freq, fg, Trough())
    a_true = np.r_[np.log(2500.0), -2.55, 0.08, 0.02, -0.01][: degree + 1]
    theta = np.r_[-150.0, 72.0, 8.0, a_true]
    t = sky(theta)
    sigma = 5e-5 * t
    data = t + sigma * rng.standard_normal(freq.size)
    coef, cov = fg.least_squares(data, sigma)
    fg_pri = [Normal(c, 30 * s) for c, s in zip(coef, np.sqrt(np.diag(cov)))]
    sig_pri = {"A": Uniform(-400.0, 0.0), "nu0": Uniform(60.0, 90.0), "w": Fixed(8.0)}
    return sky, data, sigma, fg_pri, sig_pri


def test_marginal_posterior_equals_sampled_posterior(rng):
    sky, data, sigma, fg_pri, sig_pri = setup_problem(rng)
    full = GaussianLikelihood(sky.freq_mhz, data, sky, sigma_k=sigma)
    pri_full = PriorSet(sky.param_names, {**sig_pri, **dict(zip(("a0", "a1", "a2"), fg_pri))})
    sampled = EmceeSampler(walkers=24, steps=2500).run(full, pri_full, seed=1)
    marg = MarginalLikelihood(data, sky, sigma, fg_pri, importance_samples=32, seed=2)
    margd = EmceeSampler(walkers=12, steps=1500).run(marg, PriorSet(marg.param_names, sig_pri),
                                                     seed=2)
    for name in ("A", "nu0"):
        xs, xm = sampled.column(name), margd.column(name)
        tau_s = max(sampled.meta["tau"])
        tau_m = max(margd.meta["tau"])
        ess = min(xs.size * sampled.meta["thin"] / tau_s, xm.size * margd.meta["thin"] / tau_m)
        sd = 0.5 * (xs.std() + xm.std())
        err = sd * np.sqrt(2.0 / ess)
        assert abs(xs.mean() - xm.mean()) < 0.2 * sd + 3 * err, (name, xs.mean(), xm.mean(), sd)
        assert abs(xs.std() / xm.std() - 1) < 0.15 + 3 / np.sqrt(ess)
    # and the marginalised run needed far fewer likelihood calls
    assert margd.meta["n_calls"] < sampled.meta["n_calls"] / 2
