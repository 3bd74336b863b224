"""One likelihood call, compiled path, for every closed-form signal model (issue #12 item 3).

61 channels (50-110 MHz), degree-7 log-polynomial foreground, fixed noise; signal tanh,
Gaussian or flattened Gaussian. Prints, per model, the median CPU time of one
``GaussianLikelihood`` call

- with the compiled kernels (``kernel="c"``: the fused ``loglike`` of
  :mod:`eorinfer.signal.fused`: one C call for foreground (from the basis matrix) + signal +
  residual + chi^2),
- with the numpy kernels (``kernel="numpy"``, the path without a compiler),

against the real baseline a user would write for speed: the same ln L as one numba
``@njit`` function (compiled once before timing, called from Python with the same arrays),
with the ratios and the largest relative |ln L| difference between the three over 200
random parameter vectors. The numba tanh baseline looks the collision rates up with
``np.interp`` (two per channel), as a user would; the C kernel warm-starts its search.
Target: <= 6 us per call (issue #12). numba is needed for the baseline only
(``pip install numba``; not a dependency of the package).

    PYTHONPATH=. python benchmarks/bench_compiled.py [--repeat 7] [--wall]

(``PYTHONPATH=.`` from a checkout other than the installed one, so that its code is timed.)
"""

import argparse
import time
import timeit

import numpy as np

from eorinfer.inference.likelihood import GaussianLikelihood
from eorinfer.inference.model import ForegroundBasis, SkyModel
from eorinfer.signal.flattened import FlattenedGaussianModel
from eorinfer.signal.gaussian import GaussianModel
from eorinfer.signal.tanh import _KAPPA_TABLE, TanhModel

try:
    import numba
except ImportError:  # the baseline is optional
    numba = None


def _numba_functions():
    """The baselines: ln L = c0 - 0.5 sum ((d - exp(a.M) - 1e-3 dT_b) / sigma)^2."""
    njit = numba.njit(cache=False, fastmath=False)

    @njit
    def foreground(mat_t, a):
        n_coef, nf = mat_t.shape
        lin = np.zeros(nf)
        for j in range(n_coef):
            for f in range(nf):
                lin[f] += a[j] * mat_t[j, f]
        return np.exp(lin)

    @njit
    def chi2(c0, data, inv, t):
        s = 0.0
        for f in range(data.size):
            z = (data[f] - t[f]) * inv[f]
            s += z * z
        return c0 - 0.5 * s

    @njit
    def tanh_ll(theta, grid, tab, mat_t, data, inv, c0):
        t = foreground(mat_t, theta[9:])
        kj, kt, kx = 2.0 / theta[2], 2.0 / theta[5], 2.0 / theta[8]
        for f in range(data.size):
            z = grid[0, f]
            s_j = theta[0] / (np.exp(min(z * kj - theta[1] * kj, 700.0)) + 1.0)
            t_k = theta[3] / (np.exp(min(z * kt - theta[4] * kt, 700.0)) + 1.0) + grid[1, f]
            q = -theta[6] / (np.exp(min(z * kx - theta[7] * kx, 700.0)) + 1.0) + 1.0
            hh = np.interp(t_k, tab[0], tab[1])
            eh = np.interp(t_k, tab[0], tab[2])
            x_tot = (grid[2, f] * hh + grid[3, f] * eh) + grid[4, f] * s_j
            t[f] += 1e-3 * ((grid[5, f] - grid[6, f] / t_k) * q * (x_tot / (1.0 + x_tot)))
        return chi2(c0, data, inv, t)

    @njit
    def gaussian_ll(theta, freq, mat_t, data, inv, c0):
        t = foreground(mat_t, theta[4:])
        k = np.sqrt(0.5) / theta[2]
        for f in range(data.size):
            u = (freq[f] - theta[1]) * k
            t[f] += 1e-3 * (theta[0] * np.exp(-(u * u)) + theta[3])
        return chi2(c0, data, inv, t)

    @njit
    def flattened_ll(theta, freq, mat_t, data, inv, c0):
        t = foreground(mat_t, theta[4:])
        a, nu0, w, tau = theta[0], theta[1], theta[2], theta[3]
        c = 4.0 * np.log(-np.log1p(0.5 * np.expm1(-tau)) / tau) / (w * w)
        amp = 1e-3 * a / -np.expm1(-tau)
        for f in range(data.size):
            d = freq[f] - nu0
            t[f] += np.expm1(-tau * np.exp(d * d * c)) * amp
        return chi2(c0, data, inv, t)

    return tanh_ll, gaussian_ll, flattened_ll


def median_us(fn, number, repeat, timer):
    return float(np.median(timeit.repeat(fn, number=number, repeat=repeat, timer=timer))
                 / number * 1e6)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--number", type=int, default=20000)
    ap.add_argument("--wall", action="store_true", help="wall clock (default: CPU time)")
    args = ap.parse_args()
    timer = time.perf_counter if args.wall else time.process_time
    freq = np.arange(50.0, 111.0)
    fb = ForegroundBasis(freq, "logpoly", 7, 75.0)
    a = np.r_[np.log(3000.0), -2.6, 0.01, 0.0, 0.0, 0.0, 0.0, 0.0]
    mat_t = np.ascontiguousarray(fb.matrix.T)
    baselines = _numba_functions() if numba is not None else (None, None, None)
    clock = "wall" if args.wall else "CPU"
    print(f"one GaussianLikelihood call, 61 channels, degree-7 logpoly, median of "
          f"{args.repeat} x {args.number} calls, {clock} time [us]; target <= 6 us")
    print(f"  {'signal':20s}{'compiled':>10}{'numpy':>10}{'numba':>10}"
          f"{'c/numba':>10}{'numpy/c':>10}{'rel dlnL':>12}")
    rng = np.random.default_rng(3)
    for cls, base in zip((TanhModel, GaussianModel, FlattenedGaussianModel), baselines):
        sky = {k: SkyModel(freq, fb, cls(kernel=k)) for k in ("c", "numpy")}
        theta = np.r_[sky["c"].signal.theta_from({}), a]
        t = sky["numpy"](theta)
        sigma = t * 2.7e-6
        data = t + sigma * np.random.default_rng(1).standard_normal(freq.size)
        like = {k: GaussianLikelihood(freq, data, sky[k], sigma_k=sigma) for k in sky}
        res = {k: median_us(lambda lk=like[k], th=theta: lk(th), args.number, args.repeat,
                            timer) for k in like}
        draws = theta * (1.0 + 1e-3 * rng.standard_normal((200, theta.size)))
        rel = lambda x, y: abs(x - y) / max(abs(y), 1.0)  # noqa: E731
        diff = max(rel(like["c"](th), like["numpy"](th)) for th in draws)
        if base is not None:
            inv, c0 = like["c"]._inv_sigma, like["c"]._const
            if cls is TanhModel:
                grid = sky["c"].signal._grid(freq).packed
                extra = (grid, np.ascontiguousarray(_KAPPA_TABLE[:3]))
            else:
                extra = (freq,)
            tail = (mat_t, data, inv, c0)
            call = lambda th, b=base, e=extra + tail: b(th, *e)  # noqa: E731
            call(theta)  # compile
            res["numba"] = median_us(lambda c=call, th=theta: c(th), args.number, args.repeat,
                                     timer)
            diff = max(diff, max(rel(call(th), like["c"](th)) for th in draws))
        nb = res.get("numba", float("nan"))
        print(f"  {cls.name:20s}{res['c']:10.2f}{res['numpy']:10.2f}{nb:10.2f}"
              f"{res['c'] / nb:10.2f}{res['numpy'] / res['c']:10.2f}{diff:12.1e}")
    if numba is None:
        print("  numba is not installed: no baseline (pip install numba)")


if __name__ == "__main__":
    main()
