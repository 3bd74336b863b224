"""Command-line interface: ``eorinfer <command> ...``.

Each command lives in its own module of this package with two functions:
``register(subparsers)`` adds its parser (and sets ``func``), ``run(args) -> int`` does the
work. Nothing here runs on import.
"""

from __future__ import annotations

import argparse
import importlib
import sys

from eorinfer._version import __version__
from eorinfer.errors import EorinferError

COMMANDS = ("simulate", "sky", "design", "prune", "signal", "fit", "run", "compare",
            "tolerance", "sbc", "config", "export")


def build_parser(only: str | None = None) -> argparse.ArgumentParser:
    """The top-level parser with every sub-command registered.

    Parameters
    ----------
    only : str, optional
        Register just this sub-command (its module alone is imported, so a light command
        does not pay for the imports of the heavy ones).
    """
    parser = argparse.ArgumentParser(
        prog="eorinfer",
        description="Global 21 cm signal detection with a dense digital-beamforming array.")
    parser.add_argument("--version", action="version", version=f"eorinfer {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS if only is None else (only,):
        module = importlib.import_module(f"eorinfer.cli.{name}")
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``eorinfer`` console script.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit status: 0 on success, 2 on bad input, 130 on interruption.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv == ["--version"]:  # no command module imported: instant
        print(f"eorinfer {__version__}")
        return 0
    parser = build_parser(argv[0] if argv and argv[0] in COMMANDS else None)
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    from eorinfer.utils.console import quiet_console
    from eorinfer.utils.interrupt import Interrupted, handle_termination, raise_pending
    from eorinfer.utils.outdir import release_all

    try:
        with quiet_console(), handle_termination():
            status = int(args.func(args) or 0)
            raise_pending()  # a swallowed interrupt is not a success
            return status
    except EorinferError as exc:
        print(f"eorinfer {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except (KeyboardInterrupt, Interrupted) as exc:
        how = getattr(exc, "signal_name", "SIGINT")
        saved = getattr(exc, "checkpoints", None)
        note = f"; checkpoint written: {', '.join(saved)}" if saved else ""
        print(f"eorinfer {args.command}: interrupted ({how}){note}", file=sys.stderr)
        return 130 if how == "SIGINT" else 143
    finally:
        release_all()


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
