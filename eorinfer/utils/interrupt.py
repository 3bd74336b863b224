"""SIGINT / SIGTERM: stop cleanly, and checkpoint the running sampler first.

:func:`handle_termination` (the CLI runs every command inside it) turns SIGTERM into an
:class:`Interrupted` exception, as Python already turns SIGINT into ``KeyboardInterrupt``, so
both unwind the stack: atomic writers remove their temporary files, locks are released.

A long loop that can save its state wraps itself in :func:`checkpoint_on_interrupt`: when the
interrupt passes through, the given ``save()`` runs before the exception goes on, and the file
it wrote is recorded on the exception (the CLI prints it). The sampler adapters use it, so an
interrupted fit resumes from the moment it was stopped rather than from the last periodic
checkpoint.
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


@contextlib.contextmanager
def handle_termination() -> Iterator[None]:
    """Raise :class:`Interrupted` on SIGTERM inside the block (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def _raise(signum: int, frame: Any) -> None:
        raise Interrupted(signal.Signals(signum).name)

    previous = signal.signal(signal.SIGTERM, _raise)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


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
