"""Run one job in a second process beside the main one (the fit's dynesty and referee).

When a fit runs both samplers, emcee (the longest) stays in this process and dynesty, then
the referee, run in a forked child on the second core (:func:`start_beside`). Every sampler
has its own seed and its own generator, and the child writes its results through the same
atomic writers as the serial path, so the files are the same as when the samplers run one
after another; only the wall time changes. :func:`usable_cores` decides whether a second core
is there (``os.sched_getaffinity``: the cores this process may use). The child gets SIGTERM
when its parent dies, even by SIGKILL (it checkpoints and stops; no orphan writes on).
"""

from __future__ import annotations

import multiprocessing
import os
import pickle
from collections.abc import Callable
from typing import Any

from eorinfer.utils.interrupt import stop_signals_blocked, unblock_stop_signals


def usable_cores() -> int:
    """The CPU cores this process may run on (its affinity mask; ``os.cpu_count()`` else)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _die_with_parent(parent: int) -> None:
    """SIGTERM to this child when its parent dies (even by SIGKILL), so no orphan goes on.

    Linux's ``prctl(PR_SET_PDEATHSIG)`` where it exists, and a thread that checks the
    parent's pid every half second everywhere.
    """
    import ctypes
    import signal
    import threading
    import time

    try:
        ctypes.CDLL(None).prctl(1, int(signal.SIGTERM))  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux
        pass

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os.kill(os.getpid(), signal.SIGTERM)

    threading.Thread(target=watch, daemon=True).start()


def _child(job: Callable[[], object], conn: Any, parent: int) -> None:
    import signal

    unblock_stop_signals()  # the parent forked with them blocked
    _die_with_parent(parent)
    try:
        job()
    except BaseException as exc:  # noqa: BLE001 - handed to the parent, which raises it
        for sig in (signal.SIGINT, signal.SIGTERM):  # a second signal: no traceback here
            signal.signal(sig, signal.SIG_IGN)
        try:
            blob = pickle.dumps(exc)
            pickle.loads(blob)
        except Exception:  # noqa: BLE001 - an exception that does not pickle
            blob = pickle.dumps(RuntimeError(f"{type(exc).__name__}: {exc}"))
        conn.send(blob)
        return
    conn.send(None)


class Beside:
    """A job running in a forked child process; :meth:`wait` joins it and re-raises its error.

    Parameters
    ----------
    job : callable
        Called without arguments in the child; what it returns is dropped (it writes files).
    name : str
        What the job is, for the error message (e.g. ``"dynesty and the referee"``).
    """

    def __init__(self, job: Callable[[], object], name: str) -> None:
        ctx = multiprocessing.get_context("fork")
        self.name = name
        self._recv, send = ctx.Pipe(duplex=False)
        self._proc = ctx.Process(target=_child, args=(job, send, os.getpid()), daemon=True)
        try:
            with stop_signals_blocked():  # a signal in the fork's callbacks would be lost
                self._proc.start()
        finally:
            send.close()

    def wait(self) -> None:
        """Wait for the child; raise its exception here if it failed."""
        got: Any = None
        try:
            got = self._recv.recv()
        except EOFError:  # the child died without a word (killed)
            self._proc.join()
            raise RuntimeError(f"{self.name} (run in a second process) stopped with exit code "
                               f"{self._proc.exitcode}") from None
        self._proc.join()
        if got is not None:
            raise pickle.loads(got)

    def stop(self, into: BaseException | None = None) -> None:
        """Interrupt the child (SIGTERM: it checkpoints like the main process) and reap it.

        The checkpoints and remarks of the child's interrupt are added to those of ``into``
        (the interrupt of this process), so one message names them all.
        """
        if self._proc.is_alive():
            self._proc.terminate()
        self._proc.join(timeout=60)
        if self._proc.is_alive():
            self._proc.kill()
            self._proc.join()
        if into is not None and self._recv.poll():
            try:
                blob = self._recv.recv()
                if blob is None:  # the child finished its job before the interrupt
                    return
                got = pickle.loads(blob)
            except (EOFError, OSError, pickle.UnpicklingError):
                return
            for key in ("checkpoints", "remarks"):
                if getattr(got, key, None):
                    setattr(into, key, [*(getattr(into, key, None) or []), *getattr(got, key)])


def start_beside(job: Callable[[], object], name: str) -> Beside:
    """Start ``job`` in a forked child process (see :class:`Beside`)."""
    return Beside(job, name)
