"""Names that moved to another module keep working for one release, with a warning."""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable, Mapping
from typing import Any


def moved_names(module: str, homes: Mapping[str, str]) -> Callable[[str], Any]:
    """A module-level ``__getattr__`` serving names that moved, with a DeprecationWarning.

    Parameters
    ----------
    module : str
        The old module (``__name__`` of the module that assigns the result to
        ``__getattr__``).
    homes : mapping of str -> str
        Moved name -> the module that now holds it.

    Returns
    -------
    callable
        ``__getattr__(name)``; raises AttributeError for any other name.
    """

    def __getattr__(name: str) -> Any:
        home = homes.get(name)
        if home is None:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        warnings.warn(f"{module}.{name} moved to {home}.{name}; the old path will be removed "
                      "in the next release", DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module(home), name)

    return __getattr__
