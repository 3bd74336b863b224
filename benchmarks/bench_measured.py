"""Measured-data likelihood: 120 channels, 5-term linear foreground marginalised, flattened
Gaussian, fitted noise (targets: one call <= 20 us; a dynesty fit <= 60 s on 2 cores).

The spectrum is the bundled synthetic sky (non-linear EDGES physical foreground, 500 mK
flattened-Gaussian trough, 25 mK noise / sqrt(weight)) on all 120 channels, fitted with the
five-term linearised EDGES physical form.

Prints the median time per call of eorinfer's NoiseMarginalLikelihood (one vector), beside a
plain numpy baseline of the same quantity in the same process: the public signal call, the
foreground precision B^T N B + C^-1 formed and solved for each call (numpy.linalg.slogdet and
solve), with the ratio baseline / eorinfer and the largest |difference| in ln Z over random
parameter vectors. Then one dynesty fit (nlive 300, rwalk, dlogz 0.1, the settings of
models/measured_example.toml) with its wall time, likelihood calls and the recovered
parameters. Process CPU time by default (``--wall`` for the wall clock).

    python benchmarks/bench_measured.py [--repeat 7] [--wall] [--no-fit]

(from a worktree that is not the installed checkout: ``PYTHONPATH=. python benchmarks/...``)
"""

import argparse
import math
import time

import bench_likelihood  # noqa: E402  (the same median timer; run from benchmarks/ or the root)
import numpy as np

from eorinfer.foreground.edges import physical_closed_form
from eorinfer.inference.model import ForegroundBasis, SkyModel
from eorinfer.inference.noisefit import NoiseMarginalLikelihood
from eorinfer.inference.priors import LogUniform, Normal, PriorSet, Uniform
from eorinfer.inference.synthetic import SyntheticTruth, synthetic_spectrum
from eorinfer.signal.flattened import FlattenedGaussianModel

LN2PI = math.log(2 * math.pi)
median_us = bench_likelihood.median_us


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--wall", action="store_true")
    ap.add_argument("--no-fit", action="store_true", help="skip the dynesty fit")
    args = ap.parse_args()
    bench_likelihood.TIMER = time.perf_counter if args.wall else time.process_time
    truth = SyntheticTruth()
    cols = synthetic_spectrum(truth)
    # 120 channels: the bundled file's sky with every channel kept (weight 1 where it flags)
    freq = cols["freq_mhz"]
    w = np.where(cols["weight"] > 0, cols["weight"], 1.0)
    noise = np.random.default_rng(truth.seed).standard_normal(freq.size) * truth.sigma0_k
    t = (physical_closed_form(freq, truth.foreground_b) + cols["t21_k"]
         + noise / np.sqrt(w))
    fb = ForegroundBasis(freq, "edges_physical", 4, 75.0, -2.5)
    sig = FlattenedGaussianModel()
    sky = SkyModel(freq, fb, sig)
    coef, cov = fb.least_squares(t, 0.025 / np.sqrt(w))
    pri = [Normal(float(c), float(1000 * s)) for c, s in zip(coef, np.sqrt(np.diag(cov)))]
    like = NoiseMarginalLikelihood(t, sky, w, pri, 75.0)
    basis = fb.matrix
    mu = np.array([p.mean for p in pri])
    cinv = np.diag([1 / p.sd**2 for p in pri])
    lnorm = float(sum(-0.5 * LN2PI - math.log(p.sd) for p in pri))

    def baseline(th):
        y = t - 1e-3 * sig(freq, th[:4])
        ninv = w / th[4] ** 2
        r = y - basis @ mu
        prec = basis.T @ (basis * ninv[:, None]) + cinv
        b = basis.T @ (ninv * r)
        _, logdet = np.linalg.slogdet(prec)
        quad = r @ (ninv * r) - b @ np.linalg.solve(prec, b)
        return (lnorm - 0.5 * freq.size * LN2PI + 0.5 * np.sum(np.log(ninv))
                - 0.5 * logdet + 0.5 * basis.shape[1] * LN2PI - 0.5 * quad)

    theta = np.array([*[truth.signal[n] for n in sig.param_names], truth.sigma0_k])
    rng = np.random.default_rng(3)
    diffs = []
    for _ in range(50):
        th = theta + rng.normal(0, [30, 1, 1, 1, 0.003])
        diffs.append(abs(like(th) - baseline(th)))
    n = 4000
    t_fast = median_us(lambda: like(theta), n, args.repeat)
    t_base = median_us(lambda: baseline(theta), n // 4, args.repeat)
    print(f"channels {freq.size}, foreground edges_physical (5 terms, marginalised), flattened "
          f"Gaussian, fitted sigma0 ({'wall' if args.wall else 'process CPU'} time, median of "
          f"{args.repeat})")
    print(f"  eorinfer NoiseMarginalLikelihood, one vector: {t_fast:8.1f} us")
    print(f"  baseline (plain numpy, solve per call):       {t_base:8.1f} us   ratio "
          f"{t_base / t_fast:.1f}x")
    print(f"  max |ln Z eorinfer - baseline| over 50 vectors: {max(diffs):.2e} (the baseline's "
          "r^T N r - b^T P^-1 b cancels two ~1e12 numbers; eorinfer's form matches exact "
          "rational arithmetic to 1e-6, tests/inference/test_noise_fit.py)")
    if args.no_fit:
        return
    from eorinfer.samplers.dynesty import DynestySampler

    priors = PriorSet(like.param_names, {"A": Uniform(0.0, 1500.0), "nu0": Uniform(60.0, 95.0),
                                         "w": Uniform(4.0, 40.0),
                                         "tau_flat": Uniform(0.5, 15.0),
                                         "sigma0_k": LogUniform(1e-4, 1.0)})
    t0 = time.perf_counter()
    res = DynestySampler(nlive=300, sample="rwalk", dlogz=0.1).run(like, priors, seed=1)
    wall = time.perf_counter() - t0
    mean = dict(zip(res.param_names, res.mean()))
    sd = dict(zip(res.param_names, res.std()))
    print(f"  dynesty fit (nlive 300, rwalk): wall {wall:.1f} s, "
          f"{res.meta.get('n_calls')} likelihood calls, ln Z = {res.logz:.2f} +- "
          f"{res.logzerr:.2f}")
    for p in like.param_names:
        true = truth.sigma0_k if p == "sigma0_k" else truth.signal[p]
        print(f"    {p:9s} {mean[p]:10.4g} +- {sd[p]:8.3g}   (true {true:g}, "
              f"{(mean[p] - true) / sd[p]:+.1f} sd)")


if __name__ == "__main__":
    main()
