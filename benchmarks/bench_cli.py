"""Command start-up: wall time of the light CLI paths against the interpreter + numpy floor.

Run: ``python benchmarks/bench_cli.py [--runs 9]``

Times, as subprocesses interleaved so that machine load hits them alike,
``eorinfer --version``, ``eorinfer signal --set signal.model=tanh --json`` and
``eorinfer signal --set signal.model=physical --json`` (target <= 0.5 s each on an idle
machine), and the floor a user cannot go below: ``python -c "import numpy"``. Prints the
medians, the ratio to the floor, and whether scipy was imported on each path.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

PATHS = {
    "--version": ["--version"],
    "signal tanh --json": ["signal", "--set", "signal.model=tanh", "--json"],
    "signal physical --json": ["signal", "--set", "signal.model=physical", "--json"],
}


def _wall(cmd: list[str]) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return time.perf_counter() - t0


def _imports_scipy(argv: list[str]) -> bool:
    code = (f"import sys; from eorinfer.cli import main; main({argv!r}); "
            "print('scipy' in sys.modules, file=sys.stderr)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return out.stderr.strip().splitlines()[-1] == "True"


def main() -> None:
    """Time every path and the floor, interleaved, and print the medians."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=9)
    args = ap.parse_args()
    cmds = {"floor: python -c 'import numpy'": [sys.executable, "-c", "import numpy"]}
    cmds.update({k: [sys.executable, "-m", "eorinfer", *v] for k, v in PATHS.items()})
    for cmd in cmds.values():  # warm the file cache and the signal tables once
        _wall(cmd)
    times: dict[str, list[float]] = {k: [] for k in cmds}
    for _ in range(args.runs):
        for k, cmd in cmds.items():
            times[k].append(_wall(cmd))
    med = {k: statistics.median(v) for k, v in times.items()}
    floor = med["floor: python -c 'import numpy'"]
    print(f"CLI start-up, wall-clock medians of {args.runs} interleaved runs")
    print(f"  {'path':32s} {'median':>9s} {'x floor':>8s}  scipy imported")
    for k, v in med.items():
        scipy = "" if k.startswith("floor") else str(_imports_scipy(PATHS[k]))
        print(f"  {k:32s} {v:8.3f}s {v / floor:8.2f}  {scipy}")
    print("  target: <= 0.5 s for each eorinfer path on an idle machine")


if __name__ == "__main__":
    main()
