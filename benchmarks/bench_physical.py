"""Benchmark of the physical 21 cm model: fast integrator vs the solve_ivp reference, and the
wall time of the ``eorinfer signal --set signal.model=physical --json`` command.

Run: python benchmarks/bench_physical.py [--n-single 200] [--n-ref 5] [--batch 1000]
     [--repeats 5] [--cli-runs 7] [--cli-only] [--batch-only]

Batch part (issue #12, item 5): the per-model CPU and wall time of a batch of ``--batch``
parameter vectors (default 1000) with the default kernel (the compiled one when built),
timed interleaved with the real baselines in the same process: the numpy batch integrator
(``kernel="numpy"``, the previous implementation; it shares this change's cheaper
observables, so main's code is no faster) and solve_ivp one vector at a time; the ratios;
and the agreement of the batch with the one-vector Python path, the numpy batch and
solve_ivp. A globalemu emulator (0.045 ms per model in the issue) is what a user would
otherwise pick; it installs (with tensorflow) but needs a trained network, which is not
available offline, so its figure is quoted and labelled as not measured.

Single part: the median time per evaluation at 61 channels (50-110 MHz) for one parameter
vector, the median time of the reference integration (solve_ivp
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
    cmd = [*cli_command(), "signal", "--set", "signal.model=physical", "--json"]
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


GLOBALEMU_MS = 0.045
"""Per-model time of a globalemu emulator quoted by issue #12 (not measured here: see below)."""


def batch_times(model: PhysicalModel, th: np.ndarray, repeats: int) -> tuple[float, float, object]:
    """Median wall and CPU seconds per model of ``repeats`` batch evaluations, and the output."""
    wall, cpu = [], []
    out = None
    for _ in range(repeats):
        w, c, out = timed(model, NU, th)
        wall.append(w / len(th))
        cpu.append(c / len(th))
    return float(np.median(wall)), float(np.median(cpu)), out


def bench_batch(conv: str, n_batch: int, repeats: int, n_ref: int, rng: np.random.Generator
                ) -> None:
    """The batch path (default kernel) against the previous numpy batch and solve_ivp."""
    fast = PhysicalModel(convention=conv)
    prev = PhysicalModel(convention=conv, kernel="numpy")
    ref = PhysicalModel(convention=conv, method="reference")
    th = draws(fast, n_batch, rng)
    fast(NU, th[:2])  # build the cached tables outside the timing
    prev(NU, th[:2])
    walls = {"fast": [], "prev": []}
    cpus = {"fast": [], "prev": []}
    outs = {}
    for _ in range(repeats):  # interleaved, so that machine load hits both alike
        for key, model in (("fast", fast), ("prev", prev)):
            w, c, outs[key] = batch_times(model, th, 1)
            walls[key].append(w)
            cpus[key].append(c)
    mf, mp = (np.median(cpus[k]) * 1e3 for k in ("fast", "prev"))
    lf, lp = (np.min(cpus[k]) * 1e3 for k in ("fast", "prev"))
    wf, wp = (np.median(walls[k]) * 1e3 for k in ("fast", "prev"))
    single = np.array([prev(NU, row) for row in th[:50]])  # Python-float one-vector path
    rw, rc, diffs = [], [], []
    for i in range(n_ref):
        w, c, out = timed(ref, NU, th[i])
        rw.append(w)
        rc.append(c)
        diffs.append(float(np.max(np.abs(out - outs["fast"][i]))))
    rc_ms = float(np.median(rc)) * 1e3
    print(f"[{conv}] batch of {n_batch} at {NU.size} channels, median of {repeats} "
          f"interleaved runs, CPU (wall) ms per model; load average "
          f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores:")
    print(f"[{conv}]   this path (kernel={fast.kernel}): {mf:.4f} ({wf:.4f}), least-loaded "
          f"run {lf:.4f}   target <= 0.1")
    print(f"[{conv}]   baseline, the numpy batch integrator (kernel=numpy): {mp:.4f} "
          f"({wp:.4f}), least-loaded run {lp:.4f}   ratio numpy/this: {mp / mf:.1f}x")
    print(f"[{conv}]   baseline, solve_ivp LSODA rtol 1e-8 one by one: {rc_ms:.0f} "
          f"(n={n_ref})   ratio: {rc_ms / mf:.0f}x")
    print(f"[{conv}]   globalemu emulator (issue #12's figure, NOT measured here): "
          f"{GLOBALEMU_MS:.3f}   ratio this/globalemu: {mf / GLOBALEMU_MS:.1f}x")
    print(f"[{conv}]   agreement: max |batch - one-vector Python path| = "
          f"{np.max(np.abs(outs['fast'][:50] - single)):.1e} mK (50 draws); "
          f"max |batch - previous numpy batch| = "
          f"{np.max(np.abs(outs['fast'] - outs['prev'])):.1e} mK; "
          f"max |batch - solve_ivp| = {max(diffs) if diffs else float('nan'):.4f} mK")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--n-single", type=int, default=200)
    ap.add_argument("--n-ref", type=int, default=5)
    ap.add_argument("--batch", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=5, help="timed runs of each batch path")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--cli-runs", type=int, default=7,
                    help="runs per mode of the CLI wall-time measurement (0: skip it)")
    ap.add_argument("--cli-only", action="store_true", help="only the CLI wall time")
    ap.add_argument("--batch-only", action="store_true", help="only the batch comparison")
    args = ap.parse_args()
    if args.cli_runs > 0 and not args.batch_only:
        bench_cli(args.cli_runs)
    if args.cli_only:
        return
    rng = as_rng(args.seed)
    print(f"physical model, {NU.size} channels {NU[0]:.0f}-{NU[-1]:.0f} MHz")
    print("globalemu (pip-installable with tensorflow) needs a trained network; none is "
          "available offline here and training one is out of scope, so its figure is the "
          "issue's, not a measurement.")
    for conv in ("ares", "consistent"):
        bench_batch(conv, args.batch, args.repeats, min(args.n_ref, 2), rng)
    if args.batch_only:
        return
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
        print(f"[{conv}] reference solve_ivp LSODA rtol 1e-8: median {rw:.0f} ms wall, "
              f"{rc:.0f} ms CPU (n={len(rwall)})")
        print(f"[{conv}] ratio reference/fast: {rw / mw:.0f}x wall, {rc / mc:.0f}x CPU; "
              f"max |fast - reference| = {max(diffs):.4f} mK")
        half = PhysicalModel(convention=conv, n_steps=2 * fast.n_steps)
        conv_diff = max(np.max(np.abs(half(NU, row) - fast(NU, row))) for row in th[:20])
        print(f"[{conv}] halving the step: max change {conv_diff:.4f} mK (20 draws)")


if __name__ == "__main__":
    main()
