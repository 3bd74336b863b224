"""dynesty's MC-error replicates as a share of its sampling time: dynesty's loop against arrays.

Usage::

    eorinfer run models/default.toml --out RUN --no-plots \\
        --set 'run.stages=["design","prune","simulate","inject"]'      # the quick start's data
    python benchmarks/bench_replicate_cost.py --run RUN [--seeds 5] [--replicates 100] \
        [--set KEY=VALUE ...]

Rebuilds the quick start's likelihood and priors from ``RUN/data.nc`` and its
``config_complete.toml`` (:func:`eorinfer.pipeline.problem.build_problem`) and, for each seed,
runs dynesty with the configuration's own settings (:func:`eorinfer.samplers.factory.
from_config`). On each finished run (``res``, the dynesty Results, taken as the adapter
returns it) it times the MC errors from ``--replicates`` simulated replicates two ways:

- **old**: :func:`eorinfer.samplers.dynesty.replicate_errors_dynesty`, dynesty's
  ``jitter_run(resample_run(res))`` one replicate at a time (what 0.2.0 ran);
- **new**: :func:`eorinfer.samplers.dynesty.replicate_errors`, the same procedure for all
  replicates at once in arrays.

Printed per seed: the sampler's wall time (``meta["wall_s"]``: the sampling, without the
errors), each way's time and its share of that wall time, and the ratio of the two ways'
errors; then the median shares over the seeds (the issue's target: <= 5 %).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np


def _problem(run: Path, overrides: list[str]) -> tuple[Any, Any]:
    """(configuration, problem) of the data in ``run`` (``overrides``: ``--set`` strings)."""
    from eorinfer.config import load_config
    from eorinfer.pipeline.observed_data import read_spectrum_data
    from eorinfer.pipeline.problem import build_problem

    data, conf = run / "data.nc", run / "config_complete.toml"
    if not (data.is_file() and conf.is_file()):
        sys.exit(f"bench_replicate_cost: no data.nc with config_complete.toml in {run}")
    cfg = load_config(conf, ["sampler.progress=false", *overrides])
    return cfg, build_problem(cfg, read_spectrum_data(data, cfg))


def one_seed(cfg: Any, prob: Any, seed: int, n_rep: int) -> dict[str, float]:
    """One dynesty run and the two ways' replicate timings (s) and error ratios."""
    from eorinfer.samplers import dynesty as dy
    from eorinfer.samplers.factory import from_config

    captured: dict[str, Any] = {}
    inner = dy.replicate_errors

    def keep(res: Any, names: Any, n: int, s: int, run_id: Any = None) -> Any:
        captured.update(res=res, names=names, run_id=run_id)
        return inner(res, names, 2, s, run_id=run_id)  # the fit's own errors are not timed

    dy.replicate_errors = keep
    try:
        result = from_config("dynesty", cfg.sampler).run(prob.likelihood, prob.priors,
                                                         seed=seed)
    finally:
        dy.replicate_errors = inner
    res, names, run_id = captured["res"], captured["names"], captured["run_id"]
    t0 = time.perf_counter()
    old = dy.replicate_errors_dynesty(res, names, n_rep, seed)
    t_old = time.perf_counter() - t0
    t0 = time.perf_counter()
    new = dy.replicate_errors(res, names, n_rep, seed, run_id=run_id)
    t_new = time.perf_counter() - t0
    ratio = [new[n][k] / old[n][k] for n in names for k in new[n] if old[n][k] > 0]
    return {"wall_s": float(result.meta["wall_s"]), "old_s": t_old, "new_s": t_new,
            "n_points": float(len(res["logl"])), "ratio_lo": float(np.min(ratio)),
            "ratio_hi": float(np.max(ratio)), "runs": float(result.meta.get("runs", 1))}


def main(argv: list[str] | None = None) -> None:
    """Run the benchmark (see the module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--run", type=Path, required=True, help="folder with data.nc")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--first-seed", type=int, default=1)
    ap.add_argument("--replicates", type=int, default=100)
    ap.add_argument("--set", action="append", default=[], help="configuration override")
    args = ap.parse_args(argv)
    cfg, prob = _problem(args.run, args.set)
    kw = cfg.sampler.dynesty
    print(f"dynesty on {args.run} (nlive {kw.nlive}, runs {getattr(kw, 'runs', 1)}), "
          f"{args.replicates} replicates, seeds {args.first_seed}..."
          f"{args.first_seed + args.seeds - 1}")
    rows = []
    for seed in range(args.first_seed, args.first_seed + args.seeds):
        r = one_seed(cfg, prob, seed, args.replicates)
        rows.append(r)
        print(f"  seed {seed}: {r['n_points']:.0f} points, sampler {r['wall_s']:.1f} s; old "
              f"{r['old_s']:.2f} s ({100 * r['old_s'] / r['wall_s']:.1f} %), new "
              f"{r['new_s']:.3f} s ({100 * r['new_s'] / r['wall_s']:.2f} %), speed-up "
              f"{r['old_s'] / r['new_s']:.0f}x; new / old errors {r['ratio_lo']:.2f}-"
              f"{r['ratio_hi']:.2f}", flush=True)
    old = [100 * r["old_s"] / r["wall_s"] for r in rows]
    new = [100 * r["new_s"] / r["wall_s"] for r in rows]
    print(f"median share of the sampler's wall time over {len(rows)} seeds: old "
          f"{np.median(old):.1f} % ({min(old):.1f}-{max(old):.1f}), new {np.median(new):.2f} % "
          f"({min(new):.2f}-{max(new):.2f}); target <= 5 %")


if __name__ == "__main__":
    main()
