"""The third-party nested samplers (UltraNest, nautilus) against dynesty on the EDGES-like problem.

The problem is ``models/measured_example.toml``: the bundled synthetic spectrum
``eorinfer/data/synthetic_edges_like.csv`` (120 channels in 51-99 MHz, flagged channels
dropped), the linearised EDGES physical foreground integrated out analytically, a flattened
Gaussian and a fitted noise level: 5 sampled parameters. Each sampler runs once per seed in
this process with its own settings (dynesty: those of the model file's ``[sampler.dynesty]``,
or ``--nlive``; UltraNest and nautilus: their ``default_kwargs``). Printed per adapter:

- **agreement with dynesty**: :func:`eorinfer.results.agreement.compare_pair` (mean, sd and
  the 5 % / 95 % quantiles of every parameter within their combined MC errors, family-wise
  alpha) and the largest |z| of the means;
- **cost**: wall time, process CPU time (every thread), likelihood calls, and the ratios to
  dynesty's; and the CPU ratio **at comparable precision**: an MC error scales as
  1 / sqrt(cost), so the adapter's CPU time is scaled by (its MC error / dynesty's)^2, the
  median over parameters of the MC errors of the posterior means;
- ln Z and its quoted error, and the verdict.

Needs ``pip install 'eorinfer[thirdparty]'``; an adapter whose package is missing is skipped
with the one-line reason.

    python benchmarks/bench_thirdparty.py [--seed 1] [--nlive 300] [--only ultranest nautilus]
"""

from __future__ import annotations

import argparse
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer.config import config_from_dict
from eorinfer.errors import ConfigError
from eorinfer.pipeline.measured_data import load_measured
from eorinfer.pipeline.problem import build_problem
from eorinfer.results.agreement import compare_pair
from eorinfer.samplers import from_config, get_sampler

MODEL = Path(__file__).resolve().parents[1] / "models" / "measured_example.toml"


def problem_of(nlive: int, seed: int) -> tuple[Any, Any]:
    """(configuration, Problem) of measured_example.toml with dynesty's live points ``nlive``."""
    raw = tomllib.loads(MODEL.read_text())
    raw["sampler"] = {**raw["sampler"], "name": "dynesty", "seed": seed, "progress": False}
    raw["sampler"]["dynesty"] = {**raw["sampler"]["dynesty"], "nlive": nlive}
    cfg = config_from_dict(raw, base_dir=MODEL.parent)
    return cfg, build_problem(cfg, load_measured(cfg))


def timed_run(adapter: Any, problem: Any, seed: int) -> tuple[Any, float, float]:
    """(Result, wall s, process CPU s) of one run."""
    w0, c0 = time.perf_counter(), time.process_time()
    res = adapter.run(problem.likelihood, problem.priors, seed=seed)
    return res, time.perf_counter() - w0, time.process_time() - c0


def mean_error(res: Any) -> np.ndarray:
    """The MC errors of the posterior means, one per parameter."""
    return np.array([res.meta["mcse"][n]["mean"] for n in res.param_names])


def row(name: str, res: Any, wall: float, cpu: float, ref: tuple[Any, float, float] | None
        ) -> str:
    """One table row (markdown)."""
    n_calls = int(res.meta["n_calls"])
    verdict = "converged" if res.meta["convergence"]["converged"] else "not converged"
    text = (f"| {name} | {wall:.1f} | {cpu:.1f} | {n_calls} | {res.logz:.2f} +- "
            f"{res.logzerr:.2f} | {verdict}")
    if ref is None:
        return text + " | - | - | - | - | - |"
    r, rw, rc = ref
    agree = compare_pair(res, r)
    z = max(abs(p["z_mean"]) for p in agree["per_parameter"].values())
    prec = float(np.median(mean_error(res) / mean_error(r)))
    return (text + f" | {agree['verdict']} (max abs z_mean {z:.1f}) | {wall / rw:.2f} | "
            f"{cpu / rc:.2f} | {prec:.2f} | {cpu / rc * prec**2:.2f} |")


def main() -> None:
    """Run dynesty and each adapter; print the markdown table."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--nlive", type=int, default=300, help="dynesty's live points")
    ap.add_argument("--only", nargs="+", default=["ultranest", "nautilus"])
    args = ap.parse_args()
    cfg, problem = problem_of(args.nlive, args.seed)
    print(f"EDGES-like problem: {problem.priors.ndim} sampled parameters "
          f"({', '.join(problem.priors.free_names)}), seed {args.seed}")
    dyn = timed_run(from_config("dynesty", cfg.sampler), problem, args.seed)
    lines = ["| sampler | wall s | CPU s | calls | ln Z | verdict | agreement with dynesty | "
             "wall ratio | CPU ratio | MC error ratio | CPU ratio at equal precision |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |",
             row(f"dynesty (nlive {args.nlive})", *dyn, None)]
    for name in args.only:
        try:
            adapter = get_sampler(name)()
        except ConfigError as exc:
            print(f"{name}: skipped ({exc})")
            continue
        res, wall, cpu = timed_run(adapter, problem, args.seed)
        lines.append(row(name, res, wall, cpu, dyn))
    print("\n".join(lines))


if __name__ == "__main__":
    main()
