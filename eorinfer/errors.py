"""Exception types raised on bad user input.

Every message names the field (or file), the offending value and what is allowed, so that a
user can fix the input without reading the code. Values are shown with :func:`plain`, so a
numpy scalar reads as the number it holds (``nan``, ``1.5``), never ``np.float64(nan)``.
"""

from __future__ import annotations

from typing import Any


def _plain_item(value: Any) -> Any:
    """A numpy scalar or array as the Python number or list it holds; anything else as is."""
    if type(value).__module__ == "numpy" and hasattr(value, "tolist"):
        return value.tolist()  # scalar -> int/float/bool/complex/str, array -> nested list
    return value


def plain(value: Any) -> str:
    """The value as a message shows it: ``repr`` of plain Python values.

    Numpy scalars become the Python number they hold, numpy arrays lists, recursively inside
    tuples, lists and dicts, so ``np.float64(nan)`` reads ``nan`` and
    ``(np.int64(2), np.float64(1.5))`` reads ``(2, 1.5)``. Strings keep their quotes.

    Parameters
    ----------
    value : object
        What the message shows.

    Returns
    -------
    str
    """
    value = _plain_item(value)
    if isinstance(value, tuple) and not hasattr(value, "_fields"):
        inner = ", ".join(plain(v) for v in value)
        return f"({inner},)" if len(value) == 1 else f"({inner})"
    if isinstance(value, list):
        return "[" + ", ".join(plain(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{plain(k)}: {plain(v)}" for k, v in value.items()) + "}"
    return repr(value)


class EorinferError(Exception):
    """Base class of all errors raised deliberately by eorinfer."""


class ConfigError(EorinferError, ValueError):
    """A configuration key or value is invalid.

    Parameters
    ----------
    field : str
        Dotted name of the key, e.g. ``"sky.spectral_index"``.
    value : object
        The value that was given.
    allowed : str
        What would have been accepted.
    """

    def __init__(self, field: str, value: Any, allowed: str) -> None:
        self.field = field
        self.value = value
        self.allowed = allowed
        super().__init__(f"{field} = {plain(value)} is not allowed: expected {allowed}")

    def __reduce__(self) -> tuple[Any, tuple[str, Any, str]]:
        """Picklable (a fit's second process hands its errors back)."""
        return type(self), (self.field, self.value, self.allowed)


class InputError(EorinferError, ValueError):
    """An input file or array is invalid (missing, malformed or inconsistent)."""


def require(condition: bool, field: str, value: Any, allowed: str) -> None:
    """Raise :class:`ConfigError` unless ``condition`` holds.

    Parameters
    ----------
    condition : bool
        The check that must pass.
    field, value, allowed
        Passed to :class:`ConfigError`.
    """
    if not condition:
        raise ConfigError(field, value, allowed)
