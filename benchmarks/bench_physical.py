"""Benchmark of the physical 21 cm model: fast integrator vs the solve_ivp reference.

Run: python benchmarks/bench_physical.py [--n-single 200] [--n-ref 5] [--batch 100]

Prints the median time per evaluation at 61 channels (50-110 MHz) for one parameter vector,
the per-model time in a batch, the median time of the reference integration (solve_ivp
LSODA, rtol 1e-8) run in the same process on the same parameter draws, their ratio, and the
largest |fast - reference| difference in mK. Wall-clock and CPU (process) times are both
shown, because the CPU may be shared.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from eorinfer.signal.physical import PhysicalModel
from eorinfer.utils.random import as_rng

NU = np.arange(50.0, 111.0, 1.0)  # 61 channels, the paper's band


def draws(model: PhysicalModel, n: int, rng: np.random.Generator) -> np.ndarray:
    """Parameter vectors spread over the suggested priors (SIGNAL_MODEL.md section 12)."""
    th = np.tile(model.theta_from(), (n, 1))
    th[:, 0] = 10 ** rng.uniform(3.0, 5.0, n)  # T_min
    th[:, 1] = 10 ** rng.uniform(-2.0, -0.3, n)  # f_star
    th[:, 3] = 10 ** rng.uniform(-1.0, 1.0, n)  # f_X
    th[:, 5] = rng.uniform(0.05, 0.5, n)  # f_esc
    return th


def timed(fn, *args) -> tuple[float, float, object]:  # noqa: ANN001
    w0, c0 = time.perf_counter(), time.process_time()
    out = fn(*args)
    return time.perf_counter() - w0, time.process_time() - c0, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n-single", type=int, default=200)
    ap.add_argument("--n-ref", type=int, default=5)
    ap.add_argument("--batch", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    rng = as_rng(args.seed)
    print(f"physical model, {NU.size} channels {NU[0]:.0f}-{NU[-1]:.0f} MHz")
    for conv in ("ares", "consistent"):
        fast = PhysicalModel(convention=conv)
        ref = PhysicalModel(convention=conv, method="reference")
        fast(NU, fast.theta_from())  # build the cached tables outside the timing
        th = draws(fast, args.n_single, rng)
        wall, cpu = [], []
        for row in th:
            w, c, _ = timed(fast, NU, row)
            wall.append(w)
            cpu.append(c)
        wb, cb, _ = timed(fast, NU, th[: args.batch])
        rwall, rcpu, diffs = [], [], []
        for row in th[: args.n_ref]:
            w, c, out = timed(ref, NU, row)
            rwall.append(w)
            rcpu.append(c)
            diffs.append(np.max(np.abs(out - fast(NU, row))))
        mw, mc = np.median(wall) * 1e3, np.median(cpu) * 1e3
        rw, rc = np.median(rwall) * 1e3, np.median(rcpu) * 1e3
        print(f"[{conv}] fast single: median {mw:.2f} ms wall, {mc:.2f} ms CPU "
              f"(n={len(th)}; target <= 10 ms)")
        print(f"[{conv}] fast batch of {min(args.batch, len(th))}: {wb / args.batch * 1e3:.3f} ms"
              f" wall, {cb / args.batch * 1e3:.3f} ms CPU per model")
        print(f"[{conv}] reference solve_ivp LSODA rtol 1e-8: median {rw:.0f} ms wall, "
              f"{rc:.0f} ms CPU (n={len(rwall)})")
        print(f"[{conv}] ratio reference/fast: {rw / mw:.0f}x wall, {rc / mc:.0f}x CPU; "
              f"max |fast - reference| = {max(diffs):.4f} mK")
        half = PhysicalModel(convention=conv, n_steps=2 * fast.n_steps)
        conv_diff = max(np.max(np.abs(half(NU, row) - fast(NU, row))) for row in th[:20])
        print(f"[{conv}] halving the step: max change {conv_diff:.4f} mK (20 draws)")


if __name__ == "__main__":
    main()
