"""Benchmark of the tanh and Gaussian 21 cm models against straightforward implementations.

Run: ``python benchmarks/bench_tanh.py [--cpu]``. Prints, for the paper's 61 channels
(50-110 MHz): the cost of one numpy multiply (calibration: the numpy kernel is bound by the
per-call overhead of its ~16 array operations), then, for the compiled ("c") and the numpy
tanh kernels side by side, the median time of one evaluation (with and without input checks),
the per-evaluation time in a batch, and the ratio against the real baseline timed in the same
process: a plain numpy implementation a user would write (:func:`tanh_plain_numpy`: the
channels as one array through the package's public ``dark_ages_history`` and
``spin.delta_tb``, no caching), one vector at a time and for the whole batch. The per-channel
:func:`~eorinfer.signal.tanh.tanh_reference` loop is kept as the correctness reference only
(its time is printed as such): the maximum difference of each kernel and of the baseline from
it over random parameter vectors, and between the two kernels. The Gaussian model is
timed the same way against a one-line numpy expression. Target: tanh <= 50 us per
evaluation.
"""

from __future__ import annotations

import math
import os
import sys
import time

import numpy as np

from eorinfer.signal import tanh as tanh_module
from eorinfer.signal.base import NU21_MHZ
from eorinfer.signal.cosmology import DEFAULT_COSMOLOGY, J21_PHOTON
from eorinfer.signal.gaussian import GaussianModel
from eorinfer.signal.recombination import dark_ages_history
from eorinfer.signal.spin import delta_tb
from eorinfer.signal.tanh import TanhModel, tanh_reference

NU = np.arange(50.0, 111.0, 1.0)


CLOCK = time.perf_counter


def median_us(fn, n_inner: int, n_outer: int = 31) -> float:
    """Median over n_outer repeats of the mean time of n_inner calls, microseconds.

    The clock is :data:`CLOCK` (wall time by default; ``--cpu`` uses process CPU time,
    which is less inflated when other processes share the cores).
    """
    fn()  # warm caches
    times = []
    for _ in range(n_outer):
        t0 = CLOCK()
        for _ in range(n_inner):
            fn()
        times.append((CLOCK() - t0) / n_inner)
    return 1e6 * float(np.median(times))


def random_tanh(rng: np.random.Generator, n: int) -> np.ndarray:
    return np.column_stack([
        10 ** rng.uniform(-2, 3, n), rng.uniform(8, 35, n), rng.uniform(0.5, 10, n),
        10 ** rng.uniform(0, 4, n), rng.uniform(5, 25, n), rng.uniform(0.5, 10, n),
        np.ones(n), rng.uniform(5, 15, n), rng.uniform(0.5, 5, n)])


def tanh_plain_numpy(freq: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """The tanh model as a user would write it in numpy: all channels at once, no caching.

    theta (9,) -> (n_freq,) or (n_batch, 9) -> (n_batch, n_freq) by broadcasting, mK.
    """
    th = np.asarray(theta, dtype=float)
    j0, zj, dzj, t0, zt, dzt, x0, zx, dzx = (th[..., i, None] for i in range(9))
    z = NU21_MHZ / np.asarray(freq, dtype=float) - 1.0
    hist = dark_ages_history(DEFAULT_COSMOLOGY)
    j_alpha = j0 * 0.5 * (1.0 + np.tanh((zj - z) / dzj))
    t_k = t0 * 0.5 * (1.0 + np.tanh((zt - z) / dzt)) + hist.T_gas(z)
    x_i = x0 * 0.5 * (1.0 + np.tanh((zx - z) / dzx))
    _, dtb = delta_tb(z, t_k, j_alpha * J21_PHOTON, x_HII=0.0, x_e=hist.x_e(z), x_ion=x_i,
                      cosmo=DEFAULT_COSMOLOGY)
    return dtb


def gaussian_plain_numpy(freq: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """The Gaussian absorption as a user would write it: one numpy expression (mK)."""
    a, nu0, sigma, b = (np.asarray(theta, dtype=float)[..., i, None] for i in range(4))
    return a * np.exp(-((freq - nu0) ** 2) / (2.0 * sigma**2)) + b


def gaussian_reference(freq: np.ndarray, theta: np.ndarray) -> np.ndarray:
    a, nu0, sigma, b = (float(v) for v in theta)
    return np.array([a * math.exp(-((f - nu0) ** 2) / (2 * sigma**2)) + b for f in freq])


def bench_tanh_kernel(kernel: str, theta: np.ndarray, batch: np.ndarray,
                      thetas: np.ndarray, refs: np.ndarray) -> dict[str, float]:
    model = TanhModel(kernel=kernel)
    return {
        "one": median_us(lambda: model(NU, theta), 500),
        "raw": median_us(lambda: model(NU, theta, check=False), 500),
        "batch": median_us(lambda: model(NU, batch), 3, 11) / batch.shape[0],
        "diff": max(float(np.max(np.abs(model(NU, th) - ref))) for th, ref in zip(thetas, refs)),
    }


def main() -> None:
    global CLOCK
    if "--cpu" in sys.argv[1:]:
        CLOCK = time.process_time
    print(f"clock: {CLOCK.__name__}; load average {os.getloadavg()[0]:.2f} on "
          f"{os.cpu_count()} cores")
    x = np.linspace(1.0, 2.0, NU.size)
    print(f"calibration: one numpy multiply of 61 floats  median "
          f"{median_us(lambda: x * x, 2000):6.2f} us")
    rng = np.random.default_rng(2023)
    theta = TanhModel(kernel="numpy").theta_from()
    thetas = random_tanh(rng, 200)
    batch = random_tanh(rng, 1000)
    refs = [tanh_reference(NU, th) for th in thetas]
    t_ref = median_us(lambda: tanh_reference(NU, theta), 3, 11)
    t_base = median_us(lambda: tanh_plain_numpy(NU, theta), 200)
    t_base_batch = median_us(lambda: tanh_plain_numpy(NU, batch), 3, 11) / batch.shape[0]
    d_base = max(float(np.max(np.abs(tanh_plain_numpy(NU, th) - ref)))
                 for th, ref in zip(thetas, refs))

    kernels = ["c", "numpy"] if tanh_module.C_AVAILABLE else ["numpy"]
    res = {k: bench_tanh_kernel(k, theta, batch, thetas, refs) for k in kernels}
    print(f"tanh, {NU.size} channels (50-110 MHz); default kernel: {tanh_module.KERNEL!r}"
          + ("" if tanh_module.C_AVAILABLE else " (compiled kernel not built)"))
    print("  kernel                              " + "".join(f"{k:>12}" for k in kernels))
    rows = [("one evaluation, checked     [us]", "one", "{:12.1f}"),
            ("one evaluation, check=False [us]", "raw", "{:12.1f}"),
            (f"batch of {batch.shape[0]}, per evaluation [us]", "batch", "{:12.2f}"),
            ("max |kernel - reference|    [mK]", "diff", "{:12.2e}")]
    for label, key, fmt in rows:
        print(f"  {label:36s}" + "".join(fmt.format(res[k][key]) for k in kernels))
    print(f"  {'baseline/kernel, one (checked)':36s}"
          + "".join(f"{t_base / res[k]['one']:11.1f}x" for k in kernels))
    print(f"  {'baseline/kernel, batch':36s}"
          + "".join(f"{t_base_batch / res[k]['batch']:11.1f}x" for k in kernels))
    print(f"  baseline, plain numpy (all channels at once): one median {t_base:9.1f} us, "
          f"batch of {batch.shape[0]} {t_base_batch:7.2f} us per evaluation; "
          f"max |baseline - reference| = {d_base:.2e} mK")
    print(f"  correctness reference only (per-channel loop): median {t_ref:9.1f} us "
          f"(target <= 50 us checked)")
    if tanh_module.C_AVAILABLE:
        c_model, np_model = TanhModel(kernel="c"), TanhModel(kernel="numpy")
        both = np.vstack([thetas, batch])
        d_batch = float(np.max(np.abs(c_model(NU, both) - np_model(NU, both))))
        d_one = max(float(np.max(np.abs(c_model(NU, th) - np_model(NU, th)))) for th in thetas)
        print(f"  max |c - numpy| over {both.shape[0]} theta (batch): {d_batch:.2e} mK; "
              f"one at a time over {len(thetas)}: {d_one:.2e} mK")

    gauss = GaussianModel()
    g_theta = gauss.theta_from()
    g_batch = np.column_stack([rng.uniform(-500, 0, 1000), rng.uniform(40, 200, 1000),
                               rng.uniform(1, 50, 1000), np.zeros(1000)])
    g_one = median_us(lambda: gauss(NU, g_theta), 1000)
    g_bat = median_us(lambda: gauss(NU, g_batch), 10, 11) / g_batch.shape[0]
    g_ref = median_us(lambda: gaussian_reference(NU, g_theta), 100, 11)
    g_base = median_us(lambda: gaussian_plain_numpy(NU, g_theta), 1000)
    g_base_bat = median_us(lambda: gaussian_plain_numpy(NU, g_batch), 10, 11) / g_batch.shape[0]
    g_base_diff = float(np.max(np.abs(gaussian_plain_numpy(NU, g_batch) - gauss(NU, g_batch))))
    g_diff = max(float(np.max(np.abs(gauss(NU, th) - gaussian_reference(NU, th))))
                 for th in g_batch[:200])
    print(f"gaussian, {NU.size} channels")
    print(f"  one evaluation, checked     median {g_one:9.1f} us")
    print(f"  batch of {g_batch.shape[0]}, per evaluation   {g_bat:9.2f} us")
    print(f"  baseline, plain numpy: one median {g_base:9.1f} us, batch {g_base_bat:7.2f} us per "
          f"evaluation; ratio baseline/model one {g_base / g_one:.2f}x, batch "
          f"{g_base_bat / g_bat:.2f}x; max |model - baseline| = {g_base_diff:.2e} mK")
    print(f"  correctness reference only (math.exp loop): median {g_ref:9.1f} us")
    print(f"  max |fast - reference| over 200 random theta: {g_diff:.2e} mK")


if __name__ == "__main__":
    main()
