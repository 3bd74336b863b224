"""Are the samplers' Monte Carlo errors right? Repeated runs on a posterior with exact summaries.

The target is the peak + plateau posterior of the tests (80 % of the mass in a narrow peak of
sd 0.05, 20 % on a broad plateau of sd 2, uniform prior on [-8, 8]^2): a slowly mixing mass
between modes, as the paper example's dz_T has. For ``--runs`` seeds one sampler runs, and
for each published summary of x (mean, sd, 5 % and 95 % quantiles) z = (estimate - exact) /
MC error. Calibrated errors give sd(z) = 1 (with sampling error about 1 / sqrt(2 runs)).
Printed per error recipe:

- dynesty: the Kish-ESS formulas against the package's replicate-run errors;
- emcee: the ESS formulas alone against the package's errors (the larger of those and the
  half-ensemble spread);
- referee: the Kish-ESS formulas against the package's delta-method errors (runs with Pareto
  k > 0.7, which the verdict flags as unreliable, are counted apart).

    python benchmarks/calibrate_mcse.py --sampler dynesty --runs 30 [--dynesty-runs 4]
"""

import argparse
import time

import numpy as np
from scipy import optimize, stats

from eorinfer.inference.priors import PriorSet, Uniform
from eorinfer.results.agreement import effective_sizes, errors_of
from eorinfer.results.mcse import STATISTICS, ess_mcse, point_statistics

BOX = 8.0
PEAK, PLATEAU = (0.8, 0.0, 0.05), (0.2, 1.0, 2.0)  # weight, centre, sd per coordinate


class PeakPlateau:
    """The peak + plateau log-likelihood (a vectorised numpy function)."""

    param_names = ("x", "y")

    def log_likelihood(self, theta):
        th = np.atleast_2d(np.asarray(theta, float))
        terms = [np.log(w) - 0.5 * np.sum(((th - c) / s) ** 2, 1) - 2 * np.log(s)
                 for w, c, s in (PEAK, PLATEAU)]
        v = np.logaddexp(*terms)
        return float(v[0]) if np.ndim(theta) == 1 else v


def exact_summaries():
    """Exact mean, sd, 5 % and 95 % quantiles of x (the mixture truncated to the box)."""
    mass = [stats.norm.cdf(BOX, c, s) - stats.norm.cdf(-BOX, c, s) for _, c, s in (PEAK, PLATEAU)]
    wts = np.array([w * m**2 for (w, _, _), m in zip((PEAK, PLATEAU), mass, strict=True)])
    wts /= wts.sum()
    comps = [stats.truncnorm((-BOX - c) / s, (BOX - c) / s, c, s) for _, c, s in (PEAK, PLATEAU)]
    mean = sum(w * d.mean() for w, d in zip(wts, comps, strict=True))
    second = sum(w * (d.var() + d.mean() ** 2) for w, d in zip(wts, comps, strict=True))

    def cdf(x):
        return sum(w * d.cdf(x) for w, d in zip(wts, comps, strict=True))

    q = {f"q{int(100 * p):02d}": optimize.brentq(lambda x, p=p: cdf(x) - p, -BOX, BOX)
         for p in (0.05, 0.95)}
    return {"mean": mean, "sd": np.sqrt(second - mean**2), **q}


def one_run(sampler, seed, dynesty_runs=1):
    """(estimates, {recipe: errors}, flagged) of one run."""
    from eorinfer.samplers.dynesty import DynestySampler
    from eorinfer.samplers.emcee import EmceeSampler
    from eorinfer.samplers.referee import ImportanceReferee

    priors = PriorSet(("x", "y"), {"x": Uniform(-BOX, BOX), "y": Uniform(-BOX, BOX)})
    like = PeakPlateau()
    if sampler == "dynesty":
        res = DynestySampler(nlive=400, sample="rwalk", runs=dynesty_runs).run(like, priors,
                                                                              seed=seed)
    elif sampler == "emcee":
        res = EmceeSampler(walkers=8, steps=200000, check_every=400, independence=0.2,
                           independence_pilot=1000).run(like, priors, seed=seed)
    else:
        res = ImportanceReferee(n_draws=20000).run(like, priors, seed=seed)
    x, w = res.samples[:, 0], res.weights
    bulk, tail = effective_sizes(res)["x"]
    if res.is_weighted:
        kish = res.ess()
        simple = ess_mcse(x, w, kish, kish)
    else:
        simple = ess_mcse(x, w, bulk, tail)
    flagged = not res.meta["converged"]
    return point_statistics(x, w), {"ESS formulas": simple, "package": errors_of(res)["x"]}, \
        flagged


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sampler", choices=("dynesty", "emcee", "referee"), default="dynesty")
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--dynesty-runs", type=int, default=1,
                    help="sampler.dynesty.runs: independent runs of 400 / K live points each")
    args = ap.parse_args()
    truth = exact_summaries()
    z: dict[str, list[list[float]]] = {}
    flagged = 0
    t0 = time.perf_counter()
    for seed in range(args.runs):
        est, recipes, bad = one_run(args.sampler, seed, args.dynesty_runs)
        if bad:
            flagged += 1
            continue
        for name, err in recipes.items():
            z.setdefault(name, []).append([(est[k] - truth[k]) / err[k] for k in STATISTICS])
    print(f"{args.sampler} on the peak + plateau posterior: {args.runs} runs, {flagged} flagged "
          f"by their own verdict and left out, {time.perf_counter() - t0:.0f} s")
    for name, rows in z.items():
        arr = np.asarray(rows)
        sd = ", ".join(f"{k} {v:.2f}" for k, v in zip(STATISTICS, arr.std(0, ddof=1),
                                                        strict=True))
        print(f"  {name:13s}: sd(z) {sd}   (calibrated: 1 +- {1 / np.sqrt(2 * len(arr)):.2f})")


if __name__ == "__main__":
    main()
