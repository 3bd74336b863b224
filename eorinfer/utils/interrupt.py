"""SIGINT / SIGTERM: stop cleanly, and checkpoint the running sampler first.

:func:`handle_termination` (the CLI runs every command inside it) turns SIGTERM into an
:class:`Interrupted` exception, as Python already turns SIGINT into ``KeyboardInterrupt``, so
both unwind the stack: atomic writers remove their temporary files, locks are released.

A long loop that can save its state wraps itself in :func:`checkpoint_on_interrupt`: when the
interrupt passes through, the given ``save()`` runs before the exception goes on, and the file
it wrote is recorded on the exception (the CLI prints it). The sampler adapters use it, so an
interrupted fit resumes from the moment it was stopped rather than from the last periodic
checkpoint.

A signal can arrive while Python code runs as a callback of C code (numba compiling through
llvmlite, which arviz triggers, is the case that was seen): there the raised exception is
printed as "Exception ignored" and dropped, and the run would go on as if nothing happened.
The handler therefore also records the signal as *pending*; :func:`raise_pending`, called at
safe points (every likelihood call of a sampler, between pipeline stages, when a command
returns), raises it again until it has really been delivered.
"""

from __future__ import annotations

import contextlib
import signal
import sys
import threading
from collections.abc import Callable, Iterator
from typing import Any


class Interrupted(BaseException):  # noqa: N818 - it is not an error, like KeyboardInterrupt
    """The process received SIGTERM (a BaseException, like ``KeyboardInterrupt``).

    Parameters
    ----------
    signal_name : str
        ``"SIGTERM"``.
    """

    def __init__(self, signal_name: str = "SIGTERM") -> None:
        super().__init__(signal_name)
        self.signal_name = signal_name
        self.checkpoints: list[str] = []


# the signal received but not yet seen to unwind the stack ("SIGINT" / "SIGTERM"), or None
_pending: str | None = None


def _exception_for(name: str) -> BaseException:
    """``KeyboardInterrupt`` for SIGINT (as Python raises it), :class:`Interrupted` otherwise."""
    return KeyboardInterrupt() if name == "SIGINT" else Interrupted(name)


def pending() -> str | None:
    """The name of a received signal whose exception has not been delivered yet, or None."""
    return _pending


def acknowledge() -> None:
    """Mark the pending signal delivered: its exception is unwinding the stack now."""
    global _pending
    _pending = None


def raise_pending() -> None:
    """Raise the interrupt again if its first exception was swallowed (see the module doc).

    Cheap (one global read) so that it can sit in every likelihood call.
    """
    if _pending is not None:
        name = _pending
        acknowledge()
        raise _exception_for(name)


@contextlib.contextmanager
def handle_termination() -> Iterator[None]:
    """Raise :class:`Interrupted` on SIGTERM (and ``KeyboardInterrupt`` on SIGINT) in the block.

    Both signals are also recorded as pending, so that :func:`raise_pending` repeats an
    exception that C code swallowed. Main thread only (elsewhere the block runs unchanged).
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def _raise(signum: int, frame: Any) -> None:
        global _pending
        _pending = signal.Signals(signum).name
        raise _exception_for(_pending)

    previous = {sig: signal.signal(sig, _raise) for sig in (signal.SIGTERM, signal.SIGINT)}
    acknowledge()
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


@contextlib.contextmanager
def checkpoint_on_interrupt(save: Callable[[], object]) -> Iterator[None]:
    """Call ``save()`` when SIGINT or SIGTERM interrupts the block, then let the interrupt go on.

    Parameters
    ----------
    save : callable
        Writes the checkpoint (atomically) and returns its path (or None). A failing save is
        reported on stderr and does not hide the interrupt.
    """
    try:
        yield
    except (KeyboardInterrupt, Interrupted) as exc:
        acknowledge()  # delivered: the save below must not see it again
        main = threading.current_thread() is threading.main_thread()
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN) if main else None
        try:  # a second Ctrl-C during the save is ignored
            path = save()
        except Exception as err:  # noqa: BLE001 - the interrupt must still propagate
            print(f"eorinfer: could not write a checkpoint on interrupt: {err}",
                  file=sys.stderr, flush=True)
            path = None
        finally:
            if main:
                signal.signal(signal.SIGINT, previous)
        if path is not None:
            saved = getattr(exc, "checkpoints", None)
            if saved is None:
                saved = []
                exc.checkpoints = saved  # type: ignore[union-attr]
            saved.append(str(path))
        raise
