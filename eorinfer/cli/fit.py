"""``eorinfer fit``: not implemented yet."""

from __future__ import annotations

import argparse

from eorinfer.errors import EorinferError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``fit`` sub-command."""
    parser = subparsers.add_parser("fit", help="(not implemented yet)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the command."""
    raise EorinferError("'eorinfer fit' is not implemented yet")
