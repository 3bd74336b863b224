"""Benchmark of the physical 21 cm model: fast integrator vs the solve_ivp reference, and the
wall time of the ``eorinfer signal --model physical --json`` command.

Run: python benchmarks/bench_physical.py [--n-single 200] [--n-ref 5] [--batch 100]
     [--cli-runs 7] [--cli-only]

Prints the median time per evaluation at 61 channels (50-110 MHz) for one parameter vector,
the per-model time in a batch, the median time of the reference integration (solve_ivp
LSODA, rtol 1e-8) run in the same process on the same parameter draws, their ratio, and the
largest |fast - reference| difference in mK. Wall-clock and CPU (process) times are both
shown, because the CPU may be shared.

The command part runs the CLI as a subprocess ``--cli-runs`` times in each of three modes,
interleaved so that machine load hits them alike: *cold* (an empty cache folder: the HMF
tables and the dark-ages history are built and stored), *warm* (read from the cache) and
*uncached* (``EORINFER_NO_CACHE=1``, what every run cost before the disk cache). It prints the
medians, the ratio uncached / warm, the floor of ``python -c "import numpy"``, and the largest
|warm - uncached| difference of delta T_b in mK (target: <= 1e-6 mK; the issue's target for
the warm run: well under 1 s).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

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


def cli_command() -> list[str]:
    """The ``eorinfer`` console script next to this interpreter, else ``python -m eorinfer``."""
    script = Path(sys.executable).with_name("eorinfer")
    if script.is_file() and os.access(script, os.X_OK):
        return [str(script)]
    return [sys.executable, "-m", "eorinfer"]


def run_cli(cmd: list[str], env: dict[str, str]) -> tuple[float, dict]:
    """Wall time of one subprocess run of ``cmd`` and its JSON output."""
    t0 = time.perf_counter()
    out = subprocess.run(cmd, capture_output=True, text=True, env=env, check=True)
    return time.perf_counter() - t0, json.loads(out.stdout) if out.stdout.strip() else {}


def bench_cli(n_runs: int) -> None:
    """Median wall time of the CLI command: cold cache, warm cache, cache disabled."""
    cmd = [*cli_command(), "signal", "--model", "physical", "--json"]
    floor = [sys.executable, "-c", "import numpy"]
    base = {k: v for k, v in os.environ.items() if k not in ("EORINFER_NO_CACHE",)}
    times: dict[str, list[float]] = {"cold": [], "warm": [], "uncached": [], "numpy": []}
    outputs: dict[str, dict] = {}
    with tempfile.TemporaryDirectory(prefix="eorinfer-bench-") as tmp:
        warm_dir, cold_dir = Path(tmp) / "warm", Path(tmp) / "cold"
        run_cli(cmd, {**base, "EORINFER_CACHE": str(warm_dir)})  # fill the warm cache
        for _ in range(n_runs):
            shutil.rmtree(cold_dir, ignore_errors=True)
            for mode, env in (("cold", {**base, "EORINFER_CACHE": str(cold_dir)}),
                              ("warm", {**base, "EORINFER_CACHE": str(warm_dir)}),
                              ("uncached", {**base, "EORINFER_CACHE": str(cold_dir),
                                            "EORINFER_NO_CACHE": "1"}),
                              ("numpy", base)):
                wall, out = run_cli(floor if mode == "numpy" else cmd, env)
                times[mode].append(wall)
                outputs.setdefault(mode, out)
    med = {k: float(np.median(v)) for k, v in times.items()}
    warm = outputs["warm"]
    diff = float(np.max(np.abs(np.array(warm["dtb_mk"]) - outputs["uncached"]["dtb_mk"])))
    print(f"CLI: {' '.join(cmd)}  (median of {n_runs} runs each, interleaved)")
    print(f"  warm cache: {med['warm']:.3f} s   cold cache (first run): {med['cold']:.3f} s   "
          f"cache disabled: {med['uncached']:.3f} s   ratio uncached/warm: "
          f"{med['uncached'] / med['warm']:.1f}x")
    print(f"  floor python -c 'import numpy': {med['numpy']:.3f} s; warm run in-process: "
          f"build {warm['build_s'] * 1e3:.1f} ms, evaluate {warm['evaluate_s'] * 1e3:.1f} ms")
    print(f"  max |warm - uncached| delta T_b = {diff:.2e} mK (target <= 1e-6 mK); "
          f"warm run target: well under 1 s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n-single", type=int, default=200)
    ap.add_argument("--n-ref", type=int, default=5)
    ap.add_argument("--batch", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--cli-runs", type=int, default=7,
                    help="runs per mode of the CLI wall-time measurement (0: skip it)")
    ap.add_argument("--cli-only", action="store_true", help="only the CLI wall time")
    args = ap.parse_args()
    if args.cli_runs > 0:
        bench_cli(args.cli_runs)
    if args.cli_only:
        return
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
