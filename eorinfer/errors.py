"""Exception types raised on bad user input.

Every message names the field (or file), the offending value and what is allowed, so that a
user can fix the input without reading the code.
"""

from __future__ import annotations

from typing import Any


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
        super().__init__(f"{field} = {value!r} is not allowed: expected {allowed}")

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
