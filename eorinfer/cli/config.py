"""``eorinfer config [CONFIG] [--set ...]``: print the resolved configuration as TOML."""

from __future__ import annotations

import argparse
import sys

import tomli_w

from eorinfer.cli.common import add_config_arguments, config_from_args
from eorinfer.config import config_to_dict


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``config`` sub-command."""
    parser = subparsers.add_parser("config", help="validate a configuration and print it "
                                   "resolved (defaults and overrides applied)")
    add_config_arguments(parser, out=False, json_flag=False)
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Validate and print."""
    cfg = config_from_args(args)
    sys.stdout.write(tomli_w.dumps(config_to_dict(cfg)))
    return 0
