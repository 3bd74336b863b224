"""Pruning benchmark: greedy (paper order) vs search, and eta_max evaluation speed.

Run: ``python benchmarks/bench_pruning.py [--repeat N] [--search-31-limit SECONDS]``.
Prints medians of wall time, the antennas kept, and the ratios against the baseline run side
by side in the same process (greedy pass in the paper order for pruning; a brute-force loop
over ordered pairs for eta_max).
"""

from __future__ import annotations

import argparse
import functools
import itertools
import statistics
import time

import numpy as np

from eorinfer.design.baselines import grid_frame, grid_indices
from eorinfer.design.noise import eta_max
from eorinfer.design.pruning import lower_bound, prune


def _median_time(fn, repeat):
    times, out = [], None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def _eta_loop(p, q, w, kept):
    a, r = {}, {}
    for i, j in itertools.product(range(p.size), repeat=2):
        k = (p[i] - p[j], q[i] - q[j])
        a[k] = a.get(k, 0.0) + w[i] * w[j]
        if kept[i] and kept[j]:
            r[k] = r.get(k, 0) + 1
    return np.sqrt(sum(a[k] ** 2 / r[k] for k in a) / np.sum(w**2) ** 2)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--search-31-limit", type=float, default=55.0,
                    help="wall-time cap of the 31 x 31 search in s (target: < 60 s)")
    args = ap.parse_args()

    for s in (13, 31):
        p, q = grid_indices(s)
        t_g, g = _median_time(functools.partial(prune, p, q, "greedy", order="paper"),
                              args.repeat)
        print(f"{s}x{s} greedy (paper order): median {t_g:.4f} s over {args.repeat}, "
              f"kept {g.n} antennas, {g.n_baselines} baseline vectors (incl. zero), "
              f"lower bound {lower_bound(grid_frame(p, q))}")
    for s, kwargs in ((13, {"attempts": 1000, "iterations": 1500, "time_limit_s": 20.0}),
                      (31, {"attempts": 1000, "iterations": 2500,
                            "time_limit_s": args.search_31_limit})):
        p, q = grid_indices(s)
        t0 = time.perf_counter()
        res = prune(p, q, "search", seed=0, search_kwargs=kwargs)
        dt = time.perf_counter() - t0
        print(f"{s}x{s} search (seed 0, {kwargs}): {dt:.1f} s, kept {res.n} antennas "
              f"(greedy pass {res.info['greedy_n']}, best random greedy "
              f"{res.info['best_greedy_n']}), coverage {res.coverage_ok}, "
              f"{res.info['successes']} successful repairs in {res.info['attempts']} attempts")
        print(f"  antennas [p, q]: {res.antennas()}")

    rng = np.random.default_rng(0)
    for s in (13, 31):
        p, q = grid_indices(s)
        kept = prune(p, q, "greedy").kept
        w = rng.normal(size=(61, p.size))
        t_fft, eta = _median_time(functools.partial(eta_max, p, q, w, kept), args.repeat)
        line = f"eta_max {s}x{s}, 61 channels (FFT): median {t_fft * 1e3:.2f} ms"
        if s == 13:
            t_loop, eta0 = _median_time(functools.partial(_eta_loop, p, q, w[0], kept), 1)
            assert abs(eta0 - eta[0]) < 1e-9 * eta0
            line += (f"; brute-force pair loop, 1 channel: {t_loop * 1e3:.0f} ms -> "
                     f"ratio {61 * t_loop / t_fft:.0f}x per 61 channels")
        print(line)


if __name__ == "__main__":
    main()
