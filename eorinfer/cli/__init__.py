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
        Exit status: 0 on success, 2 on bad input, 130 on SIGINT, 143 on SIGTERM (called
        as the process's entry point, ``argv`` None, an interrupted command ends the process
        at once with that status: :func:`_leave_now`).
    """
    entry = argv is None  # the process's entry point (not a call from Python code)
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv == ["--version"]:  # no command module imported: instant
        print(f"eorinfer {__version__}")
        return 0
    if argv and argv[0] in COMMANDS:  # an option removed in 0.2.0: say what replaced it
        from eorinfer.cli.common import refuse_removed_flags

        try:
            refuse_removed_flags(argv[0], argv[1:])
        except EorinferError as exc:
            print(f"eorinfer {argv[0]}: error: {exc}", file=sys.stderr)
            return 2
    parser = build_parser(argv[0] if argv and argv[0] in COMMANDS else None)
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    from eorinfer.utils.console import quiet_console
    from eorinfer.utils.interrupt import (
        Interrupted,
        handle_termination,
        interrupt_line,
        raise_pending,
    )
    from eorinfer.utils.outdir import release_all

    held: dict[int, object] = {}
    try:
        with quiet_console(bars=not getattr(args, "json", False)), handle_termination():
            status = int(args.func(args) or 0)
            raise_pending()  # a swallowed interrupt is not a success
            return status
    except EorinferError as exc:
        print(f"eorinfer {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except BaseException as raised:
        exc = _interrupt_in(raised, (KeyboardInterrupt, Interrupted))
        if exc is None:
            raise
        held = _hold_signals()  # a second signal now: still one line, no traceback
        print(interrupt_line(args.command, exc), file=sys.stderr)
        code = 130 if getattr(exc, "signal_name", "SIGINT") == "SIGINT" else 143
        if entry:
            _leave_now(code)
        return code
    finally:
        release_all()
        _restore_signals(held)


def _interrupt_in(exc: BaseException, kinds: tuple[type, ...]) -> BaseException | None:
    """The interrupt among ``exc`` and the exceptions it was raised from or while handling.

    A signal that arrives inside library code can come out wrapped: an extension module
    imported at that moment fails with ``ImportError: initialization failed`` raised from it,
    or a clean-up raises while the interrupt unwinds. It is still the user's stop (one line,
    no traceback), never a crash.
    """
    seen: set[int] = set()
    while exc is not None and id(exc) not in seen:
        if isinstance(exc, kinds):
            return exc
        seen.add(id(exc))
        exc = exc.__cause__ or exc.__context__
    return None


def _leave_now(code: int) -> None:
    """End the interrupted process at once, without the interpreter's slow teardown.

    Unloading numpy, scipy, astropy, matplotlib and the samplers takes up to a second on a
    loaded machine, which would push the stop past the 2 s a signal is promised. By now every
    product was written atomically and closed, checkpoints are saved and a second process of
    the fit is reaped; the locks are released and the streams flushed here.
    """
    import logging
    import os

    from eorinfer.utils.outdir import release_all

    release_all()
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):
            pass
    os._exit(code)


def _hold_signals() -> dict[int, object]:
    """Ignore SIGINT / SIGTERM (main thread only); the handlers they had, to restore."""
    import signal
    import threading

    if threading.current_thread() is not threading.main_thread():
        return {}
    return {sig: signal.signal(sig, signal.SIG_IGN) for sig in (signal.SIGINT, signal.SIGTERM)}


def _restore_signals(held: dict[int, object]) -> None:
    """Put back the handlers :func:`_hold_signals` replaced."""
    import signal

    for sig, handler in held.items():
        signal.signal(sig, handler)  # type: ignore[arg-type]


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
