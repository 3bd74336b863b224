"""Plain JSON values from the numpy scalars, arrays and paths the package computes with."""

from __future__ import annotations

import math
from pathlib import PurePath
from typing import Any

import numpy as np


def jsonable(obj: Any, *, finite: bool = True) -> Any:
    """A copy of ``obj`` made of plain JSON types.

    Dictionaries, lists and tuples are copied recursively; numpy arrays become (nested) lists,
    numpy scalars Python numbers, paths strings. Other objects are returned unchanged (the
    ``default`` hook of :func:`json.dumps` decides about them).

    Parameters
    ----------
    obj : object
        Value to convert.
    finite : bool
        Replace NaN and +-inf by ``None`` (strict JSON, ``null``). With ``False`` they stay
        floats (``json.dumps`` writes ``NaN``, which :func:`json.loads` reads back).

    Returns
    -------
    object
    """
    if isinstance(obj, dict):
        return {k: jsonable(v, finite=finite) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [jsonable(v, finite=finite) for v in obj]
    if isinstance(obj, np.ndarray):
        if not finite or not np.issubdtype(obj.dtype, np.inexact) or np.all(np.isfinite(obj)):
            return obj.tolist()
        return jsonable(obj.tolist(), finite=True)
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and finite and not math.isfinite(obj):
        return None
    if isinstance(obj, PurePath):
        return str(obj)
    return obj
