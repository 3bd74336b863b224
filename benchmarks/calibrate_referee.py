"""The referee's MC errors against its seed-to-seed scatter on a run's own data.

Usage::

    eorinfer run models/paper_example.toml --out RUN     # or any fit folder
    python benchmarks/calibrate_referee.py --run RUN [--seeds 10] [--runs 4] [--draws 160000]

Reads ``RUN/fit/observed.nc`` (or ``RUN/observed.nc``) and the configuration that made it,
rebuilds the likelihood and priors (``eorinfer.inference.build.build_problem``) and runs the
referee with seeds 100, 101, ... Prints each run's verdict, Kish ESS, Pareto k, ln Z and wall
time, then, per parameter, the sd over seeds of the mean and sd estimates divided by their mean
quoted MC error: 1 for right errors (its own uncertainty is about 1 / sqrt(2 (seeds - 1))).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np


def _fit_folder(run: Path) -> Path:
    for cand in (run / "fit", run):
        if (cand / "observed.nc").is_file():
            return cand
    sys.exit(f"calibrate_referee: no observed.nc in {run} or {run / 'fit'}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--run", type=Path, required=True, help="an eorinfer run or fit folder")
    ap.add_argument("--seeds", type=int, default=10)
    ap.add_argument("--runs", type=int, default=None, help="sampler.referee.runs")
    ap.add_argument("--draws", type=int, default=None, help="sampler.referee.draws")
    args = ap.parse_args(argv)
    if args.seeds < 2:
        ap.error("--seeds: at least 2 (the scatter over seeds is the point)")

    from eorinfer.config import load_config
    from eorinfer.pipeline.observed_data import read_spectrum_data
    from eorinfer.pipeline.problem import build_problem
    from eorinfer.results.mcse import weighted_quantile
    from eorinfer.samplers.factory import from_config

    folder = _fit_folder(args.run)
    over = [f"sampler.referee.{k}={v}" for k, v in (("runs", args.runs), ("draws", args.draws))
            if v is not None]
    cfg = load_config(folder / "config_complete.toml", over)
    prob = build_problem(cfg, read_spectrum_data(folder / "observed.nc", cfg))
    referee = from_config("referee", cfg.sampler)
    print(f"referee: {referee.runs} run(s), {referee.n_draws} draws; {args.seeds} seeds on "
          f"{folder / 'observed.nc'}")
    logz, logzerr, means, sds, e_mean, e_sd = [], [], [], [], [], []
    for i in range(args.seeds):
        t0 = time.perf_counter()
        res = referee.run(prob.likelihood, prob.priors, seed=100 + i)
        mc = res.meta["mcse"]
        logz.append(res.logz)
        logzerr.append(res.logzerr)
        means.append(res.mean())
        sds.append(res.std())
        e_mean.append([mc[n]["mean"] for n in res.param_names])
        e_sd.append([mc[n]["sd"] for n in res.param_names])
        print(f"  seed {100 + i}: converged {res.meta['converged']}, Kish ESS "
              f"{res.meta['kish_ess']:.0f}, Pareto k {res.meta['pareto_k']:.2f}, ln Z "
              f"{res.logz:.3f} +- {res.logzerr:.3f}, {time.perf_counter() - t0:.1f} s",
              flush=True)
        q05 = [float(weighted_quantile(res.samples[:, j], res.weights, 0.05))
               for j in range(len(res.param_names))]
        print("    q05: " + ", ".join(f"{n} {q:.4g} +- {mc[n]['q05']:.2g}"
                                      for n, q in zip(res.param_names, q05, strict=True)),
              flush=True)
    names = prob.priors.free_names
    print(f"ln Z: sd over seeds {np.std(logz, ddof=1):.4f} / mean error "
          f"{np.mean(logzerr):.4f} = {np.std(logz, ddof=1) / np.mean(logzerr):.2f}")
    for label, est, err in (("mean", means, e_mean), ("sd", sds, e_sd)):
        ratio = np.std(est, axis=0, ddof=1) / np.mean(err, axis=0)
        print(f"{label:>4}: " + ", ".join(f"{n} {r:.2f}" for n, r in zip(names, ratio,
                                                                         strict=True)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
