"""``eorinfer run [CONFIG] [--out DIR] [--force] [--quiet] [--json]``: the pipeline, resumable."""

from __future__ import annotations

import argparse

from eorinfer.cli.common import (
    add_command_arguments,
    add_verbose_argument,
    config_from_args,
    log,
    print_json,
)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``run`` sub-command."""
    parser = subparsers.add_parser(
        "run", help="design -> prune -> simulate -> inject -> fit -> report (resumable)",
        description="Run the whole chain into chains/<name>/ (or --out). With no CONFIG the "
        "built-in quick-start analysis runs (no data, no network). A rerun of the same "
        "configuration resumes after the last finished stage.")
    add_command_arguments(parser, plots=True, resume="default", out_default="")
    parser.add_argument("--force", action="store_true",
                        help="start over in a folder that holds a run of another configuration")
    add_verbose_argument(parser)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the pipeline and print where the report is."""
    cfg = config_from_args(args)  # errors before heavy imports
    from eorinfer.pipeline.run import run_pipeline

    result = run_pipeline(cfg, args.out, force=args.force, progress=not args.quiet,
                          verbose=args.verbose and not args.quiet,
                          log=None if not args.quiet else (lambda m: None),
                          plots=not args.no_plots)
    if args.json:
        from eorinfer.pipeline.checks import prior_warnings  # a prior that excludes the truth

        print_json({**result, "warnings": [] if cfg.data.file else prior_warnings(cfg)})
    else:
        log(f"eorinfer run: report in {result['report'] or result['outdir']}")
        for name, wall in result["stages"].items():
            log(f"  {name:<9s} {wall:8.1f} s")
        for line in result.get("summaries", {}).get("fit", {}).get("verdict_lines", []):
            log(f"  {line}")
    return 0
