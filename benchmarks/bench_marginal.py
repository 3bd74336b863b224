"""Analytic foreground marginalisation against sampling the coefficients (target >= 5x fewer calls).

The same data (degree-5 log-polynomial foreground (``--degree``), a Gaussian absorption
trough, radiometer noise for 10 days with eta_max = 2.5) and the same priors are
sampled by emcee twice:
(a) all 9 parameters (3 signal + 6 coefficients) with the plain Gaussian likelihood,
(b) the 3 signal parameters with the coefficients integrated out.
Printed: likelihood calls, wall time, the effective sample size of the signal parameters
(chain length x walkers / tau), calls and seconds per effective sample, the ratios, and the
posterior means / sds of the signal parameters in both runs (they must agree). With the
degree-7 foreground and 1000-sd coefficient priors of the paper example, emcee on all 11
parameters did not find the posterior from its start (it stalled in a local optimum at the
prior edge), so the default is a problem where both runs reach the same posterior.

    python benchmarks/bench_marginal.py [--steps-full 6000] [--steps-marg 1500]
"""

import argparse
import time

import numpy as np

from eorinfer.inference.likelihood import GaussianLikelihood
from eorinfer.inference.marginal import MarginalLikelihood
from eorinfer.inference.model import ForegroundBasis, SkyModel
from eorinfer.inference.priors import Fixed, Normal, PriorSet, Uniform
from eorinfer.samplers.emcee import EmceeSampler
from eorinfer.signal.registry import get_signal_model


def ess_signal(res, names):
    idx = [res.param_names.index(n) for n in names]
    tau = np.asarray(res.meta["tau"])[idx]
    kept = (res.meta["n_steps"] - res.meta["burn"]) * res.meta["walkers"]
    return float(kept / np.max(tau))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps-full", type=int, default=6000)
    ap.add_argument("--steps-marg", type=int, default=1500)
    ap.add_argument("--degree", type=int, default=5)
    ap.add_argument("--width", type=float, default=1000.0,
                    help="coefficient prior sd in least-squares sd")
    args = ap.parse_args()
    freq = np.arange(50.0, 111.0)
    sig = get_signal_model("gaussian")
    fg = ForegroundBasis(freq, "logpoly", args.degree, 75.0)
    sky = SkyModel(freq, fg, sig)
    x = np.log(freq / 75.0)
    t_fg = 1700.0 * np.exp(-2.55 * x + 0.05 * x**2)  # inside the model family: no bias
    phi = np.array([-150.0, 75.0, 10.0, 0.0])
    t = t_fg + 1e-3 * sig(freq, phi)
    sigma = t * 2.5 / np.sqrt(1e6 * 10 * 86400)
    data = t + sigma * np.random.default_rng(1).standard_normal(freq.size)
    coef, cov = fg.least_squares(data, sigma)
    fg_pri = [Normal(c, args.width * s) for c, s in zip(coef, np.sqrt(np.diag(cov)))]
    sig_pri = {"A": Uniform(-300.0, 0.0), "nu0": Uniform(65.0, 85.0),
               "sigma": Uniform(5.0, 20.0), "b": Fixed(0.0)}
    names = ("A", "nu0", "sigma")

    full = GaussianLikelihood(freq, data, sky, sigma_k=sigma)
    pri_full = PriorSet(sky.param_names, {**sig_pri, **dict(zip(fg.param_names, fg_pri))})
    t0 = time.perf_counter()
    r_full = EmceeSampler(walkers=32, steps=args.steps_full).run(full, pri_full, seed=1)
    w_full = time.perf_counter() - t0
    marg = MarginalLikelihood(data, sky, sigma, fg_pri, importance_samples=64)
    t0 = time.perf_counter()
    r_marg = EmceeSampler(walkers=16, steps=args.steps_marg).run(
        marg, PriorSet(marg.param_names, sig_pri), seed=2)
    w_marg = time.perf_counter() - t0

    print("emcee on the same posterior: sampled coefficients vs analytic marginalisation")
    rows = []
    for label, res, wall in ((f"sampled ({3 + args.degree + 1} par)", r_full, w_full),
                             ("marginal (3 par)", r_marg, w_marg)):
        ess = ess_signal(res, names)
        calls = res.meta["n_calls"]
        rows.append((calls / ess, wall / ess))
        print(f"  {label}: {calls:8d} calls, {wall:7.1f} s, ESS(signal) {ess:7.0f}, "
              f"{calls / ess:8.1f} calls/ESS, {1e3 * wall / ess:7.2f} ms/ESS, "
              f"converged={res.meta['converged']}")
        print("     mean " + ", ".join(f"{n}={res.mean()[res.param_names.index(n)]:.3f}"
                                       for n in names)
              + " | sd " + ", ".join(f"{res.std()[res.param_names.index(n)]:.3f}"
                                     for n in names))
    print(f"  ratio calls per effective sample (sampled / marginal): {rows[0][0] / rows[1][0]:.1f}"
          "  (target >= 5)")
    print(f"  ratio wall time per effective sample (sampled / marginal): "
          f"{rows[0][1] / rows[1][1]:.1f}")


if __name__ == "__main__":
    main()
