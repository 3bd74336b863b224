"""``eorinfer prune``: not implemented yet."""

from __future__ import annotations

import argparse

from eorinfer.errors import EorinferError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``prune`` sub-command."""
    parser = subparsers.add_parser("prune", help="(not implemented yet)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the command."""
    raise EorinferError("'eorinfer prune' is not implemented yet")
