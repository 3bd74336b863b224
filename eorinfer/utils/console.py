"""A quiet, honest console: third-party warnings handled in one place.

:func:`quiet_console` (the CLI runs every command inside it) does three things:

- drops the third-party messages that say nothing the user can act on, because eorinfer
  reports the underlying fact itself (:data:`KNOWN`): arviz's "Shape validation failed"
  (a nested-sampling run is one chain by nature), corner's and dynesty's "Too few points to
  create valid contours" (a posterior piled up at a prior edge; eorinfer's own prior-edge
  diagnostic says so, see :mod:`eorinfer.results.edges`) and dynesty's "enlargement factor ...
  very large" bootstrap note (its efficiency is in the run's record);
- shows every other warning once per place in the code that raised it, as one line
  ``warning (<package>): <first line of the message>``, however often it repeats;
- counts what it dropped (:func:`dropped`), so tests and the report can tell.

Progress bars belong on a terminal only: :func:`progress_bars` is True when stderr is one.
"""

from __future__ import annotations

import contextlib
import logging
import sys
import warnings
from collections import Counter
from collections.abc import Callable, Iterator
from typing import Any

KNOWN: tuple[tuple[str, str], ...] = (
    ("arviz", "Shape validation failed"),
    ("corner", "Too few points to create valid contours"),
    ("dynesty", "Too few points to create valid contours"),
    ("dynesty", "No points at all in the plotted region"),
    ("dynesty", "The enlargement factor for the ellipsoidal bounds"),
)
_DROPPED: Counter[str] = Counter()


def dropped() -> dict[str, int]:
    """How many times each known third-party message was dropped in this process."""
    return dict(_DROPPED)


def _known(text: str) -> str | None:
    for owner, start in KNOWN:
        if text.startswith(start):
            return f"{owner}: {start}"
    return None


class _DropKnown(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        key = _known(str(record.getMessage()))
        if key is not None:
            _DROPPED[key] += 1
            return False
        return True


def tame_arviz(az: Any) -> None:
    """Drop arviz's known messages from its logger.

    arviz's logger is not in :mod:`logging`'s registry, so the filter is attached where arviz
    is imported (:mod:`eorinfer.products.result_io`).
    """
    log = getattr(az, "_log", None)
    if isinstance(log, logging.Logger) and not any(isinstance(f, _DropKnown)
                                                   for f in log.filters):
        log.addFilter(_DropKnown())


def progress_bars() -> bool:
    """True when stderr is a terminal (carriage-return progress bars make sense there)."""
    try:
        return bool(sys.stderr.isatty())
    except (AttributeError, ValueError):
        return False


@contextlib.contextmanager
def quiet_console() -> Iterator[None]:
    """Run a command with the third-party warning handling described in the module docstring."""
    seen: set[tuple[str, int]] = set()
    original = warnings.showwarning

    def show(message: Any, category: type[Warning], filename: str, lineno: int,
             file: Any = None, line: str | None = None) -> None:
        text = str(message)
        key = _known(text)
        if key is not None:
            _DROPPED[key] += 1
            return
        if (filename, lineno) in seen:
            return
        seen.add((filename, lineno))
        package = _package_of(filename)
        first = text.strip().splitlines()[0] if text.strip() else category.__name__
        print(f"warning ({package}): {first}", file=sys.stderr, flush=True)

    filt = _DropKnown()
    loggers = [logging.getLogger(), logging.getLogger("arviz")]
    handlers = [h for lg in loggers for h in lg.handlers]
    for lg in loggers:
        lg.addFilter(filt)
    for h in handlers:
        h.addFilter(filt)
    warnings.showwarning = show
    try:
        yield
    finally:
        warnings.showwarning = original
        for lg in loggers:
            lg.removeFilter(filt)
        for h in handlers:
            h.removeFilter(filt)


def _package_of(filename: str) -> str:
    parts = filename.replace("\\", "/").split("/")
    if "site-packages" in parts:
        i = parts.index("site-packages")
        if i + 1 < len(parts):
            return parts[i + 1].removesuffix(".py")
    return "eorinfer" if "eorinfer" in parts else parts[-1].removesuffix(".py")


class ProgressLine:
    """Periodic one-line progress on stderr, for logs (stderr not a terminal).

    Parameters
    ----------
    label : str
        Prefix, e.g. ``"emcee"``.
    total : int, optional
        Number of steps expected (for the percentage).
    every_s : float
        Seconds between lines.
    """

    def __init__(self, label: str, total: int | None = None, every_s: float = 30.0) -> None:
        import time

        self.label = label
        self.total = total
        self.every_s = float(every_s)
        self._clock = time.perf_counter
        self._t0 = self._last = self._clock()

    def __call__(self, done: int, extra: str = "") -> None:
        """Print ``label: done/total (pct), elapsed`` if ``every_s`` passed since the last line."""
        now = self._clock()
        if now - self._last < self.every_s:
            return
        self._last = now
        frac = f"/{self.total} ({100.0 * done / self.total:.0f} %)" if self.total else ""
        more = f", {extra}" if extra else ""
        print(f"  {self.label}: {done}{frac}{more}, {now - self._t0:.0f} s", file=sys.stderr,
              flush=True)

    def dynesty(self, results: Any, niter: int, ncall: int, **kwargs: Any) -> None:
        """dynesty's ``print_func`` signature: one line per ``every_s`` with calls and dlogz."""
        dlogz = kwargs.get("dlogz")
        self(int(niter), f"{int(ncall)} likelihood calls" +
             (f", stop at dlogz < {dlogz:g}" if dlogz is not None else ""))


def progress_log(enabled: bool = True, prefix: str = "") -> Callable[[str], None]:
    """A progress logger: ``log(message)`` prints ``prefix + message`` on stderr, or nothing.

    The drivers' one way to report progress (stdout stays clean for ``--json``).

    Parameters
    ----------
    enabled : bool
        False gives a logger that prints nothing (``--quiet``).
    prefix : str
        Put before every message, e.g. ``"tolerance: "``.

    Returns
    -------
    callable
        ``log(message: str) -> None``.
    """

    def log(message: str) -> None:
        if enabled:
            print(f"{prefix}{message}", file=sys.stderr, flush=True)

    return log
