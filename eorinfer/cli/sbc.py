"""``eorinfer sbc [CONFIG] [--set sbc.n=N]``: simulation-based calibration of both samplers.

Without CONFIG it calibrates the quick-start analysis (what ``eorinfer config`` prints).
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
    """Add the ``sbc`` sub-command."""
    parser = subparsers.add_parser(
        "sbc", help="simulation-based calibration: ranks and 68/95 %% coverage per parameter",
        description="Draws the 21 cm parameters from the prior, simulates data, fits with each "
        "sampler and ranks the truth among the posterior draws; writes sbc.csv/md/json and "
        "rank-histogram and coverage figures into --out (default chains/<name>/sbc/).")
    add_command_arguments(parser, plots=True, out_default="sbc")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run SBC and print the table."""
    cfg = config_from_args(args)  # errors before the heavy imports
    from eorinfer.pipeline.preflight import check_memory

    check_memory(cfg, design=False, simulate=not cfg.data.file, steps=("sbc",))
    from eorinfer.pipeline.sbc import sbc_from_config

    claim(args.out or default_outdir(cfg.name, "sbc"), "sbc")
    out = sbc_from_config(cfg, args.out or default_outdir(cfg.name, "sbc"), progress=not args.quiet,
                          plots=not args.no_plots)
    if args.json:
        print_json(out)
    else:
        log(open(out["files"]["md"], encoding="utf-8").read())
    return 0
