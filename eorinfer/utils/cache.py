"""The user cache folder shared by every cached product (NEC patterns, downloaded maps, tables).

:func:`cached_arrays` is the one helper for derived numerical tables: an ``.npz`` per key,
written atomically, re-built when absent, unreadable, truncated or not what the key says,
and bypassed when ``$EORINFER_NO_CACHE`` is set (to anything but ``0``, ``false``, ``no``).
"""

from __future__ import annotations

import hashlib
import io
import logging
import os
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np

SHIPPED_TABLES = Path(__file__).resolve().parents[1] / "tables"
"""Read-only tables shipped with the package (the default cosmology's, so that a first run on a
fresh machine is as fast as a warm one); looked up after the user cache, by the same key."""

NO_CACHE_ENV = "EORINFER_NO_CACHE"
"""Environment variable that turns the table cache off (``EORINFER_NO_CACHE=1``)."""

_log = logging.getLogger(__name__)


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


def cache_disabled() -> bool:
    """True when ``$EORINFER_NO_CACHE`` is set to something other than ``""``, 0, false, no."""
    value = os.environ.get(NO_CACHE_ENV, "").strip().lower()
    return value not in ("", "0", "false", "no")


def cache_key(*parts: object) -> str:
    """32 hex digits of the SHA-256 of the ``repr`` of ``parts``.

    Floats are written by ``repr`` (shortest round-trip form), so two inputs share a key
    only if they are equal bit for bit.

    Parameters
    ----------
    *parts : object
        Everything the cached product depends on (inputs, grid settings, format and code
        versions); use types whose ``repr`` is stable (numbers, strings, tuples).

    Returns
    -------
    str
    """
    return hashlib.sha256(repr(parts).encode()).hexdigest()[:32]


def load_arrays(path: str | os.PathLike[str], names: Iterable[str]
                ) -> dict[str, np.ndarray] | None:
    """The named arrays of an ``.npz``, or None if it is absent, unreadable or incomplete.

    Every member is read in full, so a truncated or bit-flipped file fails its zip CRC
    check here and is reported as None instead of raising.

    Parameters
    ----------
    path : str or PathLike
    names : iterable of str
        Members that must be present.

    Returns
    -------
    dict or None
    """
    import zipfile

    try:
        with np.load(path, allow_pickle=False) as data:
            return {name: np.array(data[name]) for name in names}
    except FileNotFoundError:
        return None
    except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
        _log.info("ignoring unreadable cache file %s (%s)", path, exc)
        return None


def store_arrays(path: str | os.PathLike[str], arrays: dict[str, np.ndarray]) -> bool:
    """Write ``arrays`` to an ``.npz`` atomically; False (logged) if the folder is not writable.

    Parameters
    ----------
    path : str or PathLike
    arrays : dict of str to ndarray

    Returns
    -------
    bool
        Whether the file was written.
    """
    from eorinfer.utils.io import atomic_write_bytes

    buf = io.BytesIO()
    np.savez(buf, **arrays)
    try:
        atomic_write_bytes(path, buf.getvalue())
    except OSError as exc:
        _log.warning("could not write cache file %s (%s); continuing without it", path, exc)
        return False
    return True


def cached_arrays(folder: str, key: str, names: tuple[str, ...],
                  build: Callable[[], dict[str, np.ndarray]],
                  check: Callable[[dict[str, np.ndarray]], bool] | None = None,
                  use_cache: bool = True) -> dict[str, np.ndarray]:
    """Arrays from ``<cache_root>/<folder>/<key>.npz``, built and stored on a miss.

    Between the user cache and a build, the package's own :data:`SHIPPED_TABLES` folder is
    read (same layout and key; never written at run time).

    A file that is absent, unreadable, truncated, misses a member, was stored under another
    key or fails ``check`` is rebuilt and overwritten; a cache folder that cannot be written
    only costs the rebuild.

    Parameters
    ----------
    folder : str
        Sub-folder of :func:`cache_root` (e.g. ``"signal"``).
    key : str
        File stem; make it a :func:`cache_key` of everything the arrays depend on.
    names : tuple of str
        The members ``build`` returns and a cached file must have.
    build : callable
        ``build() -> {name: ndarray}``: computes the arrays.
    check : callable, optional
        ``check(arrays) -> bool``: extra validation of loaded arrays (shapes, finiteness).
    use_cache : bool
        False: just call ``build`` (so does ``$EORINFER_NO_CACHE``, see
        :func:`cache_disabled`).

    Returns
    -------
    dict of str to ndarray
        The arrays named by ``names``.
    """
    if not use_cache or cache_disabled():
        return build()
    path = cache_root() / folder / f"{key}.npz"
    for where in (path, SHIPPED_TABLES / folder / f"{key}.npz"):
        hit = load_arrays(where, (*names, "_key"))
        if hit is not None:
            if str(hit.pop("_key")) == key and (check is None or check(hit)):
                return hit
            _log.info("ignoring cache file %s (stale or inconsistent)", where)
    arrays = build()
    store_arrays(path, {**{n: arrays[n] for n in names}, "_key": np.str_(key)})
    return arrays
