"""``eorinfer config [CONFIG] [--set ...]``: print the resolved configuration as TOML.

Without CONFIG it prints the built-in default analysis: exactly what ``eorinfer run`` without a
file runs (:mod:`eorinfer.pipeline.defaults`).
"""

from __future__ import annotations

import argparse
import sys

import tomli_w

from eorinfer.cli.common import add_command_arguments
from eorinfer.config import config_to_dict


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``config`` sub-command."""
    parser = subparsers.add_parser("config", help="validate a configuration and print it "
                                   "resolved (defaults and overrides applied)")
    add_command_arguments(parser, out=False, json_flag=False, quiet=False)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate and print."""
    from eorinfer.pipeline.defaults import load_run_config

    cfg = load_run_config(args.config, list(args.overrides))
    sys.stdout.write(tomli_w.dumps(config_to_dict(cfg)))
    return 0
