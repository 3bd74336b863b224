"""Likelihood evaluation at 61 channels, degree-7 log-polynomial + tanh (target <= 20 us).

Prints the median time per evaluation of
- eorinfer's GaussianLikelihood (one vector, and per vector in a batch of 32),
- a straightforward baseline in the same process: the public foreground and signal calls
  (with their input checks) and scipy.stats.norm.logpdf,
- the foreground-marginalised likelihood (Gauss-Newton + 64 importance draws), per vector,
and the ratio baseline / eorinfer. Process CPU time by default (``--wall`` for the wall clock).

    python benchmarks/bench_likelihood.py [--repeat 7] [--wall]
"""

import argparse
import time
import timeit

import numpy as np
from scipy import stats

from eorinfer.config import load_config
from eorinfer.foreground.factory import make_foreground
from eorinfer.inference.likelihood import GaussianLikelihood
from eorinfer.inference.marginal import MarginalLikelihood
from eorinfer.inference.model import ForegroundBasis, SkyModel
from eorinfer.inference.priors import Normal
from eorinfer.signal.registry import get_signal_model

TIMER = time.perf_counter


def median_us(fn, number, repeat):
    t = timeit.repeat(fn, number=number, repeat=repeat, timer=TIMER)
    return float(np.median(t) / number * 1e6)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--wall", action="store_true",
                    help="time with the wall clock (default: process CPU time, which is robust "
                         "on a machine shared with other jobs)")
    args = ap.parse_args()
    global TIMER
    TIMER = time.perf_counter if args.wall else time.process_time
    freq = np.arange(50.0, 111.0)
    sig = get_signal_model("tanh")
    phi = sig.theta_from({})
    fb = ForegroundBasis(freq, "logpoly", 7, 75.0)
    sky = SkyModel(freq, fb, sig)
    a = np.r_[np.log(3000.0), -2.6, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0]
    theta = np.r_[phi, a]
    t = sky(theta)
    sigma = t * 2.7e-6
    data = t + sigma * np.random.default_rng(1).standard_normal(freq.size)
    like = GaussianLikelihood(freq, data, sky, sigma_k=sigma)
    batch = theta + 1e-6 * np.random.default_rng(2).standard_normal((32, theta.size))

    fg_public = make_foreground(load_config(None).foreground)

    def baseline(th):
        model = fg_public(freq, th[9:]) + 1e-3 * sig(freq, th[:9])
        return stats.norm.logpdf(data, model, sigma).sum()

    assert np.isclose(baseline(theta), like(theta), rtol=1e-10)
    n = 2000
    t_like = median_us(lambda: like(theta), n, args.repeat)
    t_batch = median_us(lambda: like(batch), n // 10, args.repeat) / 32
    t_base = median_us(lambda: baseline(theta), n // 4, args.repeat)
    t_sig = median_us(lambda: sig._dtb(freq, phi[None]), n, args.repeat)
    coef, cov = fb.least_squares(data, sigma)
    marg = MarginalLikelihood(data, sky, sigma, [Normal(c, 1000 * s) for c, s in
                                                 zip(coef, np.sqrt(np.diag(cov)))], 64)
    pb = np.tile(phi, (32, 1))
    t_marg1 = median_us(lambda: marg(phi), n // 20, args.repeat)
    t_marg = median_us(lambda: marg(pb), n // 100, args.repeat) / 32
    clock = "wall" if args.wall else "CPU"
    print(f"likelihood at 61 channels, degree-7 logpoly + tanh (median of {args.repeat} "
          f"repeats, {clock} time)")
    print(f"  eorinfer GaussianLikelihood, one vector : {t_like:8.1f} us   (target <= 20 us)")
    print(f"  eorinfer, per vector in a batch of 32   : {t_batch:8.1f} us")
    print(f"  of which the tanh model alone           : {t_sig:8.1f} us")
    print(f"  baseline (public calls + scipy logpdf)  : {t_base:8.1f} us")
    print(f"  ratio baseline / eorinfer (one vector)  : {t_base / t_like:8.2f}")
    print(f"  marginalised (GN + 64 IS draws), single : {t_marg1:8.1f} us")
    print(f"  marginalised, per vector in batch of 32 : {t_marg:8.1f} us")


if __name__ == "__main__":
    main()
