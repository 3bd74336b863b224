"""``eorinfer fit [CONFIG] [--set sampler.name=emcee|dynesty|both] [--resume] [--out DIR]``.

Fits the configured foreground + 21 cm model to mock data (or ``--set data.file=FILE``) with
emcee, dynesty or both, and writes the results, summary, comparison and plots into ``--out``
(default ``chains/<name>/fit/``). Without CONFIG it fits the quick-start analysis (what
``eorinfer config`` prints). See :mod:`eorinfer.pipeline.fit` for the files.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from eorinfer.cli.common import (
    add_command_arguments,
    claim,
    config_from_args,
    log,
    print_json,
)
from eorinfer.utils.outdir import default_outdir


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``fit`` sub-command."""
    parser = subparsers.add_parser(
        "fit", help="fit foreground + 21 cm model with emcee and/or dynesty",
        description="Fit the configured model; writes <sampler>.nc, summary.csv, "
                    "comparison.csv, corner_<sampler>.png and recovery.png. The samplers are "
                    "sampler.name (--set sampler.name=emcee|dynesty|both); a measured "
                    "spectrum is data.file (--set data.file=FILE).")
    add_command_arguments(parser, plots=True, resume="flag", out_default="fit")
    parser.add_argument("--force", action="store_true",
                        help="overwrite an existing finished run")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the command."""
    cfg = config_from_args(args)  # a configuration error is reported before the heavy imports
    from eorinfer.pipeline.checks import check_sampling
    from eorinfer.pipeline.preflight import check_memory

    sampler = cfg.sampler.name
    outdir = args.out or default_outdir(cfg.name, "fit")
    measured = bool(cfg.data.file)
    if not measured:
        check_memory(cfg, design=cfg.beam.kind == "station" and not cfg.design.file, steps=("fit",))
    check_sampling(cfg, channels=not measured, warn=not measured)  # data: checked on read
    claim(outdir, "fit")
    from eorinfer.pipeline.fit import fit
    from eorinfer.results.edges import edge_lines
    from eorinfer.samplers.pool import is_master

    t0 = time.perf_counter()
    results = fit(cfg, sampler=sampler, outdir=outdir, resume=args.resume, force=args.force,
                  plots=not args.no_plots,
                  progress=cfg.sampler.progress and not (args.json or args.quiet))
    edges = edge_lines(results, cfg.priors) if is_master() else []
    if not is_master():
        return 0
    vpath = Path(outdir) / "verdicts.json"
    ver = json.loads(vpath.read_text(encoding="utf-8")) if vpath.is_file() else {}
    payload = {"outdir": str(outdir), "wall_s": time.perf_counter() - t0, "samplers": {},
               "converged": bool(ver.get("converged", False)),
               "agreement": ver.get("agreement"), "referee": ver.get("referee"),
               "remedy": ver.get("remedy")}
    for name, res in results.items():
        entry = ver.get("samplers", {}).get(name, {})
        payload["samplers"][name] = {
            "params": list(res.param_names), "mean": res.mean(), "sd": res.std(),
            "logz": res.logz, "logzerr": res.logzerr,
            **{k: res.meta.get(k) for k in ("wall_s", "n_calls", "acceptance")},
            "converged": bool(entry.get("converged", False)),
            "convergence": entry.get("convergence")}
    payload["prior_edges"] = edges
    res_path = Path(outdir) / "residuals.json"
    if res_path.is_file():  # measured data: the residual check of each sampler
        payload["residuals"] = json.loads(res_path.read_text(encoding="utf-8"))
    if args.json:
        print_json(payload)
    else:
        for line in ver.get("lines", []):
            log(line)
        for line in edges:
            log(line)
        for name, entry in payload["samplers"].items():
            log(f"{name}: wall {entry['wall_s'] or np.nan:.1f} s, {entry['n_calls']} "
                "likelihood calls"
                + (f", ln Z = {entry['logz']:.2f} +- {entry['logzerr']:.2f}"
                   if np.isfinite(entry["logz"]) else ""))
        for name, r in payload.get("residuals", {}).items():
            log(f"{name} residuals: rms {r['rms_mk']:.3g} mK, chi^2/dof = {r['chi2']:.1f}/"
                f"{r['dof']} = {r['chi2_dof']:.2f}: {r['verdict']}")
        log(f"results in {outdir}")
    return 0
