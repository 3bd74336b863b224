"""The user cache folder shared by every cached product (NEC patterns, downloaded maps)."""

from __future__ import annotations

import os
from pathlib import Path


def cache_root() -> Path:
    """``$EORINFER_CACHE`` if set, else ``$XDG_CACHE_HOME/eorinfer``, else ``~/.cache/eorinfer``.

    Returns
    -------
    pathlib.Path
        The folder (not created here).
    """
    if os.environ.get("EORINFER_CACHE"):
        return Path(os.environ["EORINFER_CACHE"])
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "eorinfer"
