"""Likelihood evaluation at 61 channels, degree-7 log-polynomial + tanh (target <= 20 us).

Prints, for the compiled ("c") and the numpy tanh kernels side by side, the median time per
evaluation of
- eorinfer's GaussianLikelihood (one vector, and per vector in a batch of 32),
- the tanh model alone (its unchecked batch kernel, one vector),
- the foreground-marginalised likelihood: the fast path (fixed-Hessian Newton steps, adaptive
  importance correction; its compiled one-vector kernel in the "c" column when built) and the
  v0.1 path (Gauss-Newton + 64 importance draws on every call) side by side, per vector,
against a straightforward baseline in the same process: the public foreground and signal calls
(with their input checks; numpy tanh kernel) and scipy.stats.norm.logpdf, with the ratio
baseline / eorinfer, and the largest difference in ln L between the two kernels over random
parameter vectors. Process CPU time by default (``--wall`` for the wall clock).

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
from eorinfer.inference.marginal import C_AVAILABLE as marginal_c
from eorinfer.inference.marginal import MarginalLikelihood
from eorinfer.inference.model import ForegroundBasis, SkyModel
from eorinfer.inference.priors import Normal
from eorinfer.signal import tanh as tanh_module
from eorinfer.signal.tanh import TanhModel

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
    fb = ForegroundBasis(freq, "logpoly", 7, 75.0)
    kernels = ["c", "numpy"] if tanh_module.C_AVAILABLE else ["numpy"]
    sig = {k: TanhModel(kernel=k) for k in kernels}
    sky = {k: SkyModel(freq, fb, sig[k]) for k in kernels}
    phi = sig["numpy"].theta_from({})
    a = np.r_[np.log(3000.0), -2.6, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0]
    theta = np.r_[phi, a]
    t = sky["numpy"](theta)
    sigma = t * 2.7e-6
    data = t + sigma * np.random.default_rng(1).standard_normal(freq.size)
    like = {k: GaussianLikelihood(freq, data, sky[k], sigma_k=sigma) for k in kernels}
    batch = theta + 1e-6 * np.random.default_rng(2).standard_normal((32, theta.size))

    fg_public = make_foreground(load_config(None).foreground)
    sig_public = sig["numpy"]

    def baseline(th):
        model = fg_public(freq, th[9:]) + 1e-3 * sig_public(freq, th[:9])
        return stats.norm.logpdf(data, model, sigma).sum()

    n = 2000
    t_base = median_us(lambda: baseline(theta), n // 4, args.repeat)
    coef, cov = fb.least_squares(data, sigma)
    fg_prior = [Normal(c, 1000 * s) for c, s in zip(coef, np.sqrt(np.diag(cov)))]
    pb = np.tile(phi, (32, 1))
    res = {}
    for k in kernels:
        assert np.isclose(baseline(theta), like[k](theta), rtol=1e-10)
        marg = MarginalLikelihood(data, sky[k], sigma, fg_prior, 64,
                                  kernel="c" if k == "c" and marginal_c else "numpy")
        marg_ref = MarginalLikelihood(data, sky[k], sigma, fg_prior, 64, fast=False)
        lk, sg = like[k], sig[k]
        res[k] = {
            "one": median_us(lambda lk=lk: lk(theta), n, args.repeat),
            "batch": median_us(lambda lk=lk: lk(batch), n // 10, args.repeat) / 32,
            "sig": median_us(lambda sg=sg: sg._dtb(freq, phi[None]), n, args.repeat),
            "marg1": median_us(lambda m=marg: m(phi), n // 20, args.repeat),
            "marg": median_us(lambda m=marg: m(pb), n // 100, args.repeat) / 32,
            "mref1": median_us(lambda m=marg_ref: m(phi), n // 20, args.repeat),
            "mref": median_us(lambda m=marg_ref: m(pb), n // 100, args.repeat) / 32,
        }
        draws = phi * (1 + 0.2 * np.random.default_rng(4).standard_normal((64, phi.size)))
        draws = np.abs(draws)
        res[k]["mdiff"] = float(np.max(np.abs(marg(draws) - marg_ref(draws))))
    clock = "wall" if args.wall else "CPU"
    print(f"likelihood at 61 channels, degree-7 logpoly + tanh (median of {args.repeat} "
          f"repeats, {clock} time); default tanh kernel: {tanh_module.KERNEL!r}"
          + ("" if tanh_module.C_AVAILABLE else " (compiled kernel not built)"))
    print("  tanh kernel                              " + "".join(f"{k:>10}" for k in kernels))
    rows = [("GaussianLikelihood, one vector      [us]", "one"),
            ("  per vector in a batch of 32       [us]", "batch"),
            ("  of which the tanh model alone     [us]", "sig"),
            ("marginalised, fast path, single     [us]", "marg1"),
            ("  per vector in a batch of 32       [us]", "marg"),
            ("marginalised, GN + 64 IS (v0.1)     [us]", "mref1"),
            ("  per vector in a batch of 32       [us]", "mref")]
    for label, key in rows:
        print(f"  {label:41s}" + "".join(f"{res[k][key]:10.1f}" for k in kernels))
    print(f"  {'ratio baseline / eorinfer (one vector)':41s}"
          + "".join(f"{t_base / res[k]['one']:10.2f}" for k in kernels))
    print(f"  {'ratio GN + IS / fast path (single)':41s}"
          + "".join(f"{res[k]['mref1'] / res[k]['marg1']:10.2f}" for k in kernels))
    print(f"  {'ratio GN + IS / fast path (batch)':41s}"
          + "".join(f"{res[k]['mref'] / res[k]['marg']:10.2f}" for k in kernels))
    print(f"  {'max |ln Z fast - ln Z GN + IS| [nats]':41s}"
          + "".join(f"{res[k]['mdiff']:10.1e}" for k in kernels)
          + f"   (importance check: {marg.importance_check})")
    print(f"  baseline (public calls + scipy logpdf)  : {t_base:8.1f} us   "
          "(target: one vector <= 20 us)")
    if tanh_module.C_AVAILABLE:
        rng = np.random.default_rng(3)
        scale = np.r_[[5.0, 3.0, 1.0, 500.0, 3.0, 1.0, 0.0, 2.0, 0.5], np.full(8, 1e-6)]
        draws = theta + scale * rng.standard_normal((200, theta.size))
        draws[:, :9] = np.abs(draws[:, :9])  # inside the tanh parameters' domain
        lnl = like["numpy"](draws)
        d_batch = np.max(np.abs(like["c"](draws) - lnl))
        d_one = max(abs(like["c"](th) - like["numpy"](th)) for th in draws)
        print(f"  max |ln L(c) - ln L(numpy)| over {len(draws)} theta (ln L from "
              f"{lnl.min():.3g} to {lnl.max():.3g}): batch {d_batch:.2e}, one at a time "
              f"{d_one:.2e}")


if __name__ == "__main__":
    main()
