"""``eorinfer compare [CONFIG]``: Bayes factors, BIC and AIC over the [compare] grid.

Without CONFIG it compares over the quick start's grid (what ``eorinfer config`` prints).
"""

from __future__ import annotations

import argparse

from eorinfer.cli.common import (
    add_command_arguments,
    claim,
    config_from_args,
    log,
    print_json,
)
from eorinfer.utils.outdir import default_outdir


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``compare`` sub-command."""
    parser = subparsers.add_parser(
        "compare", help="model comparison: dynesty evidences over seeds, ln Bayes factors, "
        "BIC/AIC", description="Runs dynesty for every model of the [compare] grid (21 cm "
        "models at the configured degree, foreground degrees with the configured 21 cm model), "
        "once per seed, on one mock data set; writes compare.csv, compare.md and compare.json "
        "into --out (default chains/<name>/compare/).")
    add_command_arguments(parser, out_default="compare")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the grid and print the table."""
    cfg = config_from_args(args)  # errors before heavy imports
    from eorinfer.pipeline.compare import compare_from_config
    from eorinfer.pipeline.preflight import check_memory

    check_memory(cfg, design=False, simulate=not cfg.data.file, steps=("compare",))
    outdir = args.out or default_outdir(cfg.name, "compare")
    claim(outdir, "compare")
    out = compare_from_config(cfg, outdir, progress=not args.quiet)
    if args.json:
        print_json(out)
    else:
        log(open(out["files"]["md"], encoding="utf-8").read())
        log("residual rms of the maximum-likelihood model [mK]: " + "; ".join(
            f"{r['model']}: {r['residual_rms_mk']:.3g}" for r in out["rows"]))
        if "bands" in out:
            log(open(out["files"]["bands"].replace(".json", ".md"), encoding="utf-8").read())
    return 0
