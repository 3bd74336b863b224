"""False-alarm rate (and power) of the SBC verdict at the size of the slow sampler test.

Run: ``python benchmarks/bench_sbc_false_alarm.py [--repeats R] [--n N] [--sampler NAME]``.

The problem is the linear-Gaussian toy of ``tests/pipeline/test_sbc_samplers.py``: y_i = a +
b x_i + noise (sd 0.5) on 20 points in [-1, 1], priors N(0, 1) on a and b, so the posterior
is the conjugate Gaussian. Each repeat is one SBC of ``N`` simulations (default 100, the slow
test's) with ``n_post = 100`` ranks per fit, judged by
:func:`eorinfer.pipeline.sbc_verdict.sbc_verdict` (simultaneous ECDF bands and exact coverage
intervals, family-wise 2.5 % each): the share of repeats that fail is the false-alarm rate
with the true likelihood, the power with one whose sigma is 0.7 x the simulator's (the slow
test's wrong posterior). Rates are printed with their binomial sd sqrt(p (1 - p) / R) and
their exact (Clopper-Pearson) 95 % interval.

By default the fits are exact posterior draws (2 ms a simulation): ``R`` SBC studies through
a sampler cost R x N fits, about 1 s each for dynesty on this toy (4 h for R = 100 on one
core). ``--sampler dynesty`` (or any adapter name) runs them through the real adapter, with
the SBC defaults (:func:`eorinfer.pipeline.sbc.sbc_sampler`), for whoever has the hours.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass
from typing import Any

import numpy as np

from eorinfer.config import config_from_dict
from eorinfer.inference.priors import Normal, PriorSet
from eorinfer.pipeline.sbc import SbcProblem, run_sbc, sampler_posterior, sbc_sampler
from eorinfer.pipeline.sbc_verdict import clopper_pearson, sbc_verdict

X = np.linspace(-1.0, 1.0, 20)
SIGMA = 0.5
PRIORS = PriorSet(("a", "b"), {"a": Normal(0.0, 1.0), "b": Normal(0.0, 1.0)})


class LineLikelihood:
    """Gaussian ln L of a + b x with noise sd ``sigma``, batch (B, 2) -> (B,) or one (2,)."""

    param_names = ("a", "b")

    def __init__(self, y: np.ndarray, sigma: float) -> None:
        self.y, self.sigma = y, sigma

    def log_likelihood(self, theta: np.ndarray) -> Any:
        t = np.atleast_2d(np.asarray(theta, float))
        out = -0.5 * np.sum(((self.y - t[:, :1] - t[:, 1:2] * X) / self.sigma) ** 2, axis=1)
        return float(out[0]) if np.ndim(theta) == 1 else out


@dataclass(frozen=True)
class Toy:
    """One simulated data set: the likelihood the fit uses, the priors and the data."""

    likelihood: LineLikelihood
    priors: PriorSet
    y: np.ndarray


def toy(sigma_fit: float) -> SbcProblem:
    """SBC pieces: truths from the prior, data with sd SIGMA, fitted with sd ``sigma_fit``."""
    def simulate(theta: np.ndarray, rng: np.random.Generator) -> Toy:
        y = theta[0] + theta[1] * X + SIGMA * rng.standard_normal(X.size)
        return Toy(LineLikelihood(y, sigma_fit), PRIORS, y)

    return SbcProblem(lambda rng: PRIORS.sample(1, rng)[0], simulate, ("a", "b"))


def exact(problem: Toy, rng: np.random.Generator) -> np.ndarray:
    """100 draws of the conjugate Gaussian posterior of the problem's own likelihood."""
    design = np.stack([np.ones_like(X), X], axis=1)
    s2 = problem.likelihood.sigma ** 2
    cov = np.linalg.inv(design.T @ design / s2 + np.eye(2))
    return rng.multivariate_normal(cov @ (design.T @ problem.y) / s2, cov, size=100)


def flag_rate(sigma_fit: float, n: int, repeats: int, sampler: str | None,
              seed: int) -> tuple[int, float]:
    """Number of ``repeats`` SBC studies of ``n`` draws that fail, and the wall time (s)."""
    posterior = exact
    if sampler:
        cfg = config_from_dict({"name": "bench", "sbc": {"samplers": [sampler], "n_post": 100}})
        posterior = sampler_posterior(sbc_sampler(sampler, cfg), 100, sampler)
    prob = toy(sigma_fit)
    t0 = time.perf_counter()
    fails = 0
    for r in range(repeats):
        res = run_sbc(prob.draw_prior, prob.simulate, posterior, n, seed + r,
                      param_names=prob.param_names, n_post=100, sampler=sampler or "exact")
        fails += sbc_verdict([res])["verdict"] == "fail"
    return fails, time.perf_counter() - t0


def main() -> None:
    """Print the false-alarm rate and the power as a Markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=400, help="SBC studies per case (>= 100)")
    ap.add_argument("--n", type=int, default=100, help="simulations per study")
    ap.add_argument("--sampler", default=None, help="fit with this adapter (default: exact)")
    ap.add_argument("--seed", type=int, default=20261225)
    args = ap.parse_args()
    fits = args.sampler or "exact posterior draws"
    print(f"SBC verdict, linear-Gaussian toy, n = {args.n} simulations, n_post = 100, "
          f"{args.repeats} repeats, fits: {fits}")
    print("| likelihood sigma | flagged: rate +- binomial sd | 95 % interval | repeats | "
          "time (s) |")
    print("|---|---|---|---|---|")
    for label, factor, offset in (("true (false alarms)", 1.0, 0), ("0.7 x (power)", 0.7, 10**6)):
        k, wall = flag_rate(factor * SIGMA, args.n, args.repeats, args.sampler,
                            args.seed + offset)
        p = k / args.repeats
        sd = float(np.sqrt(p * (1 - p) / args.repeats))
        lo, hi = clopper_pearson(k, args.repeats, 0.05)
        print(f"| {label} | {100 * p:.1f} +- {100 * sd:.1f} % ({k} of {args.repeats}) | "
              f"{100 * lo:.1f}-{100 * hi:.1f} % | {args.repeats} | {wall:.1f} |", flush=True)


if __name__ == "__main__":
    main()
