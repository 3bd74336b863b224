"""Cost of one LST-resolved joint likelihood call against the number of LST bins K.

The joint likelihood (:class:`eorinfer.inference.joint_lst.JointLSTLikelihood`) of K bins
is the sum of K per-bin foreground-marginalised likelihoods, so its cost should be K times
one bin's. Set-up: 61 channels (50-110 MHz), the Gaussian trough (A, nu0, sigma,
b), a degree-7 log-polynomial (``--family logpoly``, fast Newton path, importance correction
as measured) or linlog (``--family linlog``, closed form) foreground per bin, the index of
each bin's sky -2.45..-2.75 across the day, radiometer noise of 10 days / K per bin.

Printed for K = 1, 2, 4, 8, 16: the median time of a one-vector call and of a 64-vector batch
call (CPU time, ``time.process_time``; ``--repeats`` timings of ``--calls`` calls each,
the joint and its bins interleaved), the ratio to K x the K = 1 cost
(1.00 = exactly linear) and the ratio to the sum of the K bins' own costs, each bin's
likelihood timed alone (1.00 = no overhead of the joint). The per-bin cost itself depends on
the bin's noise (sigma grows as sqrt(K): the fixed-Hessian Newton iteration of a
log-polynomial bin then stops after fewer steps), so the first ratio can fall below 1.

    python benchmarks/bench_joint_lst.py [--family logpoly] [--calls 400] [--repeats 9]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from eorinfer.inference.joint_lst import JointLSTLikelihood
from eorinfer.inference.marginal import MarginalLikelihood
from eorinfer.inference.model import ForegroundBasis, SkyModel
from eorinfer.signal.registry import get_signal_model

FREQ = np.arange(50.0, 111.0)
X = np.log(FREQ / 75.0)


def joint(n_bins: int, family: str, rng: np.random.Generator) -> JointLSTLikelihood:
    """K per-bin marginal likelihoods on mock bins (index changing with LST)."""
    from eorinfer.inference.build import smooth_foreground_priors

    sig = get_signal_model("gaussian")
    fg = ForegroundBasis(FREQ, family, 7, 75.0, -2.5)
    sky = SkyModel(FREQ, fg, sig)
    t21 = 1e-3 * sig(FREQ, np.array([-150.0, 75.0, 10.0, 0.0]))
    bins = []
    for beta in np.linspace(-2.45, -2.75, n_bins) if n_bins > 1 else [-2.6]:
        t = 3000.0 * np.exp(beta * X + 0.05 * X**2) + t21
        sigma = t * 2.5 * np.sqrt(n_bins) / np.sqrt(1e6 * 10 * 86400)
        y = t + sigma * rng.standard_normal(FREQ.size)
        bins.append(MarginalLikelihood(y, sky, sigma, smooth_foreground_priors(fg, 1000.0)))
    return JointLSTLikelihood(bins, shared=sky.signal_names)


def per_call(fn, arg, calls: int) -> float:
    """CPU seconds per call of ``fn(arg)`` over ``calls`` calls (process time: the cost,
    not the waits of a loaded machine)."""
    t0 = time.process_time()
    for _ in range(calls):
        fn(arg)
    return (time.process_time() - t0) / calls


def timings(like: JointLSTLikelihood, theta: np.ndarray, calls: int,
            repeats: int) -> tuple[float, float]:
    """Median cost of the joint call and of the sum of its bins alone, interleaved."""
    like.log_likelihood(theta)  # warm
    joint_t, bins_t = [], []
    for _ in range(repeats):
        joint_t.append(per_call(like.log_likelihood, theta, calls))
        bins_t.append(sum(per_call(b.log_likelihood, theta, calls) for b in like.bins))
    return float(np.median(joint_t)), float(np.median(bins_t))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--family", default="logpoly", choices=("logpoly", "linlog"))
    ap.add_argument("--calls", type=int, default=400)
    ap.add_argument("--repeats", type=int, default=9)
    args = ap.parse_args()
    rng = np.random.default_rng(1)
    one = np.array([-150.0, 75.0, 10.0, 0.0])
    batch = np.column_stack([rng.uniform(-300, 0, 64), rng.uniform(65, 85, 64),
                             rng.uniform(5, 20, 64), np.zeros(64)])
    print(f"family {args.family}, degree 7, 61 channels; medians of {args.repeats} x "
          f"{args.calls} calls (one vector) and of {args.repeats} x {max(args.calls // 8, 10)}"
          " calls (64-vector batch)")
    print("ratio K1: to K x the K = 1 cost; ratio bins: to the sum of the K bins' own costs "
          "(each bin alone: the joint's overhead)")
    print(f"{'K':>3} {'1 vector (us)':>14} {'ratio K1':>9} {'ratio bins':>11} "
          f"{'64 batch (us)':>14} {'ratio K1':>9} {'ratio bins':>11}")
    base: tuple[float, float] | None = None
    for k in (1, 2, 4, 8, 16):
        like = joint(k, args.family, rng)
        row = [timings(like, one, args.calls, args.repeats),
               timings(like, batch, max(args.calls // 8, 10), args.repeats)]
        if base is None:
            base = (row[0][0], row[1][0])
        (t1, b1), (tb, bb) = row
        print(f"{k:>3} {1e6 * t1:>14.1f} {t1 / (k * base[0]):>9.2f} {t1 / b1:>11.2f} "
              f"{1e6 * tb:>14.1f} {tb / (k * base[1]):>9.2f} {tb / bb:>11.2f}")


if __name__ == "__main__":
    main()
