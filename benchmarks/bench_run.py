"""Wall time of the built-in default `eorinfer run`, per stage, and of resuming it.

Usage: python benchmarks/bench_run.py [--config models/paper_example.toml] [--set KEY=VALUE]

Runs the pipeline in a fresh temporary folder (target: <= 600 s for the default on 2 cores,
<= 1800 s for the paper example), then runs the same command again: every stage is skipped
(resume), and the ratio of the two wall times is printed. Stage times come from stages.json.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from eorinfer.pipeline.defaults import load_run_config
from eorinfer.pipeline.run import run_pipeline


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--config", default=None)
    ap.add_argument("--set", dest="overrides", action="append", default=[])
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    cfg = load_run_config(args.config, args.overrides)
    out = Path(args.out or tempfile.mkdtemp(prefix="bench_run_")) / cfg.name
    t0 = time.perf_counter()
    res = run_pipeline(cfg, out, progress=False)
    full = time.perf_counter() - t0
    t1 = time.perf_counter()
    run_pipeline(cfg, out, progress=False)
    resume = time.perf_counter() - t1
    ledger = json.loads((out / "stages.json").read_text())
    print(f"configuration: {args.config or 'built-in default'}  ->  {out}")
    for s in ledger["stages"]:
        print(f"  {s['name']:<9s} {s['wall_s']:8.1f} s")
    target = 600.0 if args.config is None else 1800.0
    print(f"full run      {full:8.1f} s   (target <= {target:.0f} s: "
          f"{'met' if full <= target else 'NOT met'})")
    print(f"resumed rerun {resume:8.2f} s   ratio full/resume = {full / resume:.0f}x")
    summ = res["summaries"]
    pr, sim = summ.get("prune", {}), summ.get("simulate", {}).get("residual_rms_k", {})
    print(f"antennas kept {pr.get('n_kept')}, eta_max(first channel) "
          f"{pr.get('eta_max_first', float('nan')):.3f}, Delta_rel(max) "
          f"{pr.get('delta_rel_max', float('nan')):.3g}")
    for lab, r in sim.items():
        print(f"degree-3 / degree-7 residual rms, {lab}: {r['3'] * 1e3:.3g} / "
              f"{r['7'] * 1e3:.3g} mK")


if __name__ == "__main__":
    main()
