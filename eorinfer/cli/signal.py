"""``eorinfer signal``: not implemented yet."""

from __future__ import annotations

import argparse

from eorinfer.errors import EorinferError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``signal`` sub-command."""
    parser = subparsers.add_parser("signal", help="(not implemented yet)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the command."""
    raise EorinferError("'eorinfer signal' is not implemented yet")
