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

Progress bars belong on a terminal only: :func:`progress_bars` is True when stderr is one
(and the command is not writing ``--json``: ``quiet_console(bars=False)``).
:func:`progress_meter` is the long stages' one way to show progress: a tqdm bar (stage, done,
rate, time left) on a terminal, one :class:`ProgressLine` per interval in a log, nothing when
disabled (``--quiet``).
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
#: False inside ``quiet_console(bars=False)`` (a ``--json`` command): interval lines, no bars
_BARS = [True]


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


def progress_bars(stream: Any = None) -> bool:
    """True when ``stream`` (default stderr) is a terminal and bars are not switched off.

    Carriage-return progress bars make sense on a terminal only; ``quiet_console(bars=False)``
    (the CLI under ``--json``) switches them off so that stderr gets interval lines.
    """
    if not _BARS[-1]:
        return False
    try:
        return bool((sys.stderr if stream is None else stream).isatty())
    except (AttributeError, ValueError):
        return False


@contextlib.contextmanager
def quiet_console(bars: bool = True) -> Iterator[None]:
    """Run a command with the third-party warning handling described in the module docstring.

    Parameters
    ----------
    bars : bool
        False: no progress bars inside, even on a terminal (interval lines instead); the CLI
        passes ``not --json``.
    """
    _BARS.append(bool(bars))
    try:
        with _quiet_warnings():
            yield
    finally:
        _BARS.pop()


@contextlib.contextmanager
def _quiet_warnings() -> Iterator[None]:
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
        Number of steps expected (for the percentage and the time left).
    every_s : float
        Seconds between lines.
    file : text stream, optional
        Where the lines go (default: ``sys.stderr`` at the time of each line).
    """

    def __init__(self, label: str, total: int | None = None, every_s: float = 30.0,
                 file: Any = None) -> None:
        import time

        self.label = label
        self.total = total
        self.every_s = float(every_s)
        self.file = file
        self._clock = time.perf_counter
        self._t0 = self._last = self._clock()
        self.n = self._shown = 0
        self._extra = ""

    def __call__(self, done: int, extra: str = "") -> None:
        """Print ``label: done/total (pct), extra, elapsed, time left`` if ``every_s`` passed.

        Parameters
        ----------
        done : int
            Steps done so far (not an increment).
        extra : str
            Appended after the count.
        """
        self.n = int(done)
        self._extra = extra
        now = self._clock()
        if now - self._last < self.every_s:
            return
        self._last = now
        self._shown = self.n
        elapsed = now - self._t0
        frac = f"/{self.total} ({100.0 * done / self.total:.0f} %)" if self.total else ""
        more = f", {extra}" if extra else ""
        left = ""
        if self.total and 0 < done < self.total:
            left = f", ~{elapsed * (self.total - done) / done:.0f} s left"
        self.write(f"  {self.label}: {done}{frac}{more}, {elapsed:.0f} s{left}")

    def write(self, message: str) -> None:
        """Print one message line."""
        print(message, file=self.file if self.file is not None else sys.stderr, flush=True)

    def close(self) -> None:
        """Print the last count if it was not shown yet (a log ends with the final state)."""
        if self.n and self.n != self._shown:
            self.every_s, self._last = 0.0, -float("inf")
            self(self.n, self._extra)

    def __enter__(self) -> ProgressLine:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def dynesty(self, results: Any, niter: int, ncall: int, **kwargs: Any) -> None:
        """dynesty's ``print_func`` signature: one line per ``every_s`` with calls and dlogz."""
        dlogz = kwargs.get("dlogz")
        self(int(niter), f"{int(ncall)} likelihood calls" +
             (f", stop at dlogz < {dlogz:g}" if dlogz is not None else ""))


class ProgressBar(ProgressLine):
    """A tqdm bar on a terminal: stage, done / total, rate, elapsed and time left.

    Same calls as :class:`ProgressLine` (``bar(done, extra)``, ``write``, ``close``), so a
    stage does not care which one :func:`progress_meter` chose.

    Parameters
    ----------
    label : str
        The stage, shown first.
    total : int, optional
    unit : str
        What a step is (``"draw"``, ``"channel"``).
    file : text stream, optional
        Default ``sys.stderr``.
    """

    def __init__(self, label: str, total: int | None = None, unit: str = "it",
                 file: Any = None) -> None:
        from tqdm import tqdm

        super().__init__(label, total, every_s=0.0, file=file)
        self.bar = tqdm(total=total, desc=label, unit=unit, dynamic_ncols=True,
                        file=file if file is not None else sys.stderr, leave=True)

    def __call__(self, done: int, extra: str = "") -> None:
        """Move the bar to ``done`` steps (not an increment); ``extra`` as its postfix."""
        if extra:
            self.bar.set_postfix_str(extra, refresh=False)
        step = int(done) - int(self.bar.n)
        if step:
            self.bar.update(step)
        self.n = int(self.bar.n)

    def write(self, message: str) -> None:
        """Print a line above the bar (tqdm keeps the bar intact)."""
        self.bar.write(message, file=self.bar.fp)

    def close(self) -> None:
        """Finish the bar's line."""
        self.bar.close()


class _Silent(ProgressLine):
    """No progress at all (``--quiet``)."""

    def __call__(self, done: int, extra: str = "") -> None:
        self.n = int(done)

    def write(self, message: str) -> None:
        """Print nothing."""


def progress_meter(label: str, total: int | None = None, *, enabled: bool = True,
                   every_s: float = 30.0, unit: str = "it", file: Any = None) -> ProgressLine:
    """The progress display of a long stage: a bar on a terminal, interval lines in a log.

    Parameters
    ----------
    label : str
        The stage, e.g. ``"sbc dynesty"``.
    total : int, optional
        Steps expected.
    enabled : bool
        False: nothing is shown (``--quiet``).
    every_s : float
        Seconds between the lines of a log.
    unit : str
        What a step is, for the bar's rate.
    file : text stream, optional
        Default ``sys.stderr`` (whose ``isatty()`` chooses: see :func:`progress_bars`).

    Returns
    -------
    ProgressLine
        A :class:`ProgressBar` when the stream is a terminal, a :class:`ProgressLine` when it
        is not, a silent one when not ``enabled``; call it as ``meter(done, extra="")``,
        ``meter.write(message)``, ``meter.close()`` (or use it as a context manager).
    """
    stream = sys.stderr if file is None else file
    if not enabled:
        return _Silent(label, total, every_s, file)
    if progress_bars(stream):
        return ProgressBar(label, total, unit=unit, file=stream)
    return ProgressLine(label, total, every_s, file)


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
