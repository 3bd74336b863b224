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

A loop whose state is only consistent between its steps (a nested sampler between two
iterations) runs inside :func:`deferred`: there a signal is recorded and nothing is raised
until the loop calls :func:`safe_point` at the end of a step, so the checkpoint written on
the interrupt is the one a periodic checkpoint would have written, and a resume gives the
products of an uninterrupted run. If no step ends within ``max_wait_s`` (a slow likelihood),
the exception is raised where the code is, marked ``mid_step = True``; the adapter then keeps
its last periodic checkpoint rather than saving a state it could not resume exactly, and says
so (``exc.remarks``, printed on the CLI's one line).
"""

from __future__ import annotations

import _thread
import contextlib
import os
import signal
import sys
import threading
import time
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
        self.remarks: list[str] = []


#: Longest wait (s) of a :func:`deferred` block for the end of a step before the interrupt is
#: raised mid-step: short enough that every stage stops within 2 s of the signal.
DEFER_MAX_S = 0.8

# the signal received but not yet seen to unwind the stack ("SIGINT" / "SIGTERM"), or None
_pending: str | None = None
# monotonic time at which the pending signal arrived, while a deferred block holds it back
_received_at: float | None = None
# True once the pending signal's exception has been raised: it stays pending (raise_pending
# repeats it, also inside a deferred block) until a handler that caught it acknowledges it,
# since an exception raised inside a callback (a weakref finaliser run by the garbage
# collector, an after-fork hook) is printed as "Exception ignored" and dropped
_delivered: bool = False
# the open deferred blocks, innermost last: (max_wait_s, mute)
_deferring: list[tuple[float, bool]] = []
# (sys.stdout, sys.stderr) saved while a mid-step interrupt unwinds through library code
_muted: list[tuple[Any, Any]] = []


def _exception_for(name: str, mid_step: bool = False) -> BaseException:
    """``KeyboardInterrupt`` for SIGINT (as Python raises it), :class:`Interrupted` otherwise.

    ``mid_step`` is recorded on the exception (True: raised inside a :func:`deferred` step).
    """
    exc: BaseException = KeyboardInterrupt() if name == "SIGINT" else Interrupted(name)
    exc.mid_step = mid_step  # type: ignore[attr-defined]
    if not hasattr(exc, "remarks"):
        exc.remarks = []  # type: ignore[attr-defined]
    return exc


def _overdue() -> bool:
    """True when a deferred block has held the pending signal longer than it may."""
    return (_received_at is not None and bool(_deferring)
            and time.monotonic() - _received_at >= _deferring[-1][0])


def _deliver(mid_step: bool) -> BaseException:
    """The exception of the pending signal, marked delivered (and output muted if mid-step).

    The signal stays pending until the handler that catches the exception acknowledges it
    (:func:`checkpoint_on_interrupt`, the end of :func:`handle_termination`), so that one
    swallowed by a callback is raised again at the next :func:`raise_pending`.
    """
    global _received_at, _delivered
    name = _pending or "SIGTERM"
    _delivered = True
    _received_at = None
    if mid_step and _deferring and _deferring[-1][1] and not _muted:
        # the library the step runs in prints a traceback of what passes through it
        _muted.append((sys.stdout, sys.stderr))
        sink = open(os.devnull, "w", encoding="utf-8")  # noqa: SIM115 - closed on unmute
        sys.stdout = sys.stderr = sink
    return _exception_for(name, mid_step=mid_step)


def _unmute() -> None:
    """Give back the stdout / stderr that a mid-step interrupt muted."""
    if _muted:
        out, err = _muted.pop()
        sink = sys.stdout
        sys.stdout, sys.stderr = out, err
        sink.close()


def pending() -> str | None:
    """The name of a received signal whose exception has not been delivered yet, or None."""
    return _pending


def acknowledge() -> None:
    """Mark the pending signal delivered: its exception is unwinding the stack now."""
    global _pending, _delivered
    _pending = None
    _delivered = False


def raise_pending() -> None:
    """Raise the interrupt again if its first exception was swallowed (see the module doc).

    Cheap (one global read) so that it can sit in every likelihood call. Inside a
    :func:`deferred` block it raises only once the block's wait is over (mid-step).
    """
    if _pending is not None:
        if _deferring and not _delivered and not _overdue():
            return
        raise _deliver(mid_step=bool(_deferring))


def safe_point() -> None:
    """Raise the pending interrupt here, at the end of a step of a :func:`deferred` loop."""
    if _pending is not None:
        raise _deliver(mid_step=False)


@contextlib.contextmanager
def deferred(max_wait_s: float = DEFER_MAX_S, mute: bool = True) -> Iterator[None]:
    """Hold SIGINT / SIGTERM back until the block's loop calls :func:`safe_point`.

    Parameters
    ----------
    max_wait_s : float
        Longest wait (s) for a safe point after the signal; then the exception is raised
        where the code is, with ``mid_step = True``.
    mute : bool
        Send stdout and stderr to ``os.devnull`` while a mid-step interrupt unwinds to the
        end of the block (the library around the step prints a traceback of it otherwise).

    Notes
    -----
    A signal still pending when the block ends normally is raised there (the work is done:
    the end of the block is a safe point). Without :func:`handle_termination` around it,
    signals are not recorded and the block changes nothing; outside the main thread (where
    Python never runs signal handlers) it changes nothing either, so that a sampler running
    in a thread cannot hold back the main thread's signals.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    _deferring.append((float(max_wait_s), bool(mute)))
    try:
        yield
    except BaseException:
        _deferring.pop()
        _unmute()
        raise
    _deferring.pop()
    _unmute()
    safe_point()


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
        global _pending, _received_at, _delivered
        if _deferring:  # held back until a safe point, or raised mid-step when overdue
            if _pending is None or _received_at is None:
                _pending = signal.Signals(signum).name
                _received_at = time.monotonic()
                _delivered = False
                _arm_deadline(_deferring[-1][0], signum)
            elif _overdue():
                raise _deliver(mid_step=True)
            else:  # early (or a second signal): the deadline must still come, so re-arm it
                _arm_deadline(_deferring[-1][0] - (time.monotonic() - _received_at), signum)
            return
        _pending = signal.Signals(signum).name
        raise _exception_for(_pending)

    global _received_at
    previous = {sig: signal.signal(sig, _raise) for sig in (signal.SIGTERM, signal.SIGINT)}
    acknowledge()
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        acknowledge()  # delivered (or the block is over): nothing is pending outside it
        _received_at = None


#: SIGINT and SIGTERM, the signals :func:`stop_signals_blocked` holds back.
_STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM)


@contextlib.contextmanager
def stop_signals_blocked() -> Iterator[None]:
    """Block SIGINT / SIGTERM in the block (a fork), and deliver one that came once it is over.

    A signal that lands while a child process is forked runs its handler inside the fork's
    own callbacks (logging's after-fork lock release was seen in CI): Python prints
    "Exception ignored" and drops the exception, and a parent that then waits for the child
    would wait for the whole job. Blocked, the signal stays with the kernel until the fork is
    over and is delivered where its exception unwinds normally. The forked child inherits the
    mask and calls :func:`unblock_stop_signals` first.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = signal.pthread_sigmask(signal.SIG_BLOCK, _STOP_SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before)
    raise_pending()  # one whose exception a callback swallowed all the same


def unblock_stop_signals() -> None:
    """In a child forked inside :func:`stop_signals_blocked`: receive SIGINT / SIGTERM again."""
    signal.pthread_sigmask(signal.SIG_UNBLOCK, _STOP_SIGNALS)


def _arm_deadline(wait_s: float, signum: int) -> None:
    """Re-enter the handler in the main thread once ``wait_s`` has passed (if still pending)."""
    def fire() -> None:
        if _pending is not None and _received_at is not None:
            _thread.interrupt_main(signum)

    timer = threading.Timer(max(wait_s, 0.0) + 0.01, fire)
    timer.daemon = True
    timer.start()


def _hold(signum: int, frame: Any) -> None:
    """A handler that only records the signal (used while a checkpoint is written)."""


@contextlib.contextmanager
def checkpoint_on_interrupt(save: Callable[[], object], *,
                            mid_step: Callable[[], str] | None = None,
                            remark: Callable[[], str | None] | None = None) -> Iterator[None]:
    """Call ``save()`` when SIGINT or SIGTERM interrupts the block, then let the interrupt go on.

    Parameters
    ----------
    save : callable
        Writes the checkpoint (atomically) and returns its path (or None). A failing save is
        reported on stderr and does not hide the interrupt.
    mid_step : callable, optional
        For a block whose state is only resumable between steps (see :func:`deferred`): when
        the interrupt was raised mid-step, ``save`` is not called and the sentence this
        returns (why, and where a resume starts) is added to the exception's ``remarks``.
    remark : callable, optional
        Called after a save: a sentence about the checkpoint for the exception's
        ``remarks`` (e.g. that it will not resume bitwise), or None.

    Notes
    -----
    Further SIGINT / SIGTERM during the save are ignored, so the checkpoint is complete.
    """
    try:
        yield
    except (KeyboardInterrupt, Interrupted) as exc:
        acknowledge()  # delivered: the save below must not see it again
        if mid_step is not None and getattr(exc, "mid_step", False):
            _add(exc, "remarks", mid_step())
            raise
        main = threading.current_thread() is threading.main_thread()
        previous = ({sig: signal.signal(sig, _hold) for sig in (signal.SIGINT, signal.SIGTERM)}
                    if main else {})
        try:
            path = save()
        except Exception as err:  # noqa: BLE001 - the interrupt must still propagate
            print(f"eorinfer: could not write a checkpoint on interrupt: {err}",
                  file=sys.stderr, flush=True)
            path = None
        finally:
            for sig, handler in previous.items():
                signal.signal(sig, handler)
        if path is not None:
            _add(exc, "checkpoints", str(path))
            note = remark() if remark is not None else None
            if note:
                _add(exc, "remarks", note)
        raise


def _add(exc: BaseException, key: str, text: str) -> None:
    """Append ``text`` to the list ``exc.<key>`` (made when missing)."""
    items = getattr(exc, key, None)
    if items is None:
        items = []
        setattr(exc, key, items)
    items.append(text)


def interrupt_line(command: str, exc: BaseException) -> str:
    """The one line the CLI prints for an interrupt: signal, checkpoints written, remarks.

    Parameters
    ----------
    command : str
        The sub-command (``"run"``).
    exc : KeyboardInterrupt or Interrupted
    """
    how = getattr(exc, "signal_name", "SIGINT")
    saved = getattr(exc, "checkpoints", None) or []
    note = f"; checkpoint written: {', '.join(saved)}" if saved else ""
    for text in getattr(exc, "remarks", None) or []:
        note += f"; {text}"
    return f"eorinfer {command}: interrupted ({how}){note}"
