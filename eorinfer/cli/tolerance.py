"""``eorinfer tolerance``: not implemented yet."""

from __future__ import annotations

import argparse

from eorinfer.errors import EorinferError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``tolerance`` sub-command."""
    parser = subparsers.add_parser("tolerance", help="(not implemented yet)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the command."""
    raise EorinferError("'eorinfer tolerance' is not implemented yet")
