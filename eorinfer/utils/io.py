"""Atomic file writing: a killed process never leaves a half-written output."""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from collections.abc import Callable, Iterator
from pathlib import Path

#: The infix of every temporary name made here; :func:`eorinfer.utils.outdir.remove_temp_files`
#: removes only names that carry it (``.<name>.eorinfer-<8 chars>.tmp``).
TEMP_INFIX = ".eorinfer-"
_UMASK: int | None = None


def current_umask() -> int:
    """The process umask (read once: setting it is the only way to read it)."""
    global _UMASK
    if _UMASK is None:
        _UMASK = os.umask(0o022)
        os.umask(_UMASK)
    return _UMASK


def apply_umask(path: str | os.PathLike[str]) -> None:
    """Give a file made by :func:`tempfile.mkstemp` (mode 0600) the mode the umask allows.

    ``open(path, "w")`` creates files with ``0666 & ~umask``; temporary files are private
    until renamed into place, so they get that mode just before the rename.
    """
    os.chmod(path, 0o666 & ~current_umask())


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; rename it onto ``path`` on success.

    The temporary file lives in the same directory (same filesystem), so the final
    :func:`os.replace` is atomic. On an exception the temporary file is removed and
    ``path`` is left as it was.

    Parameters
    ----------
    path : str or PathLike
        Final destination.

    Yields
    ------
    pathlib.Path
        Where to write.
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{final.name}{TEMP_INFIX}", suffix=".tmp",
                                    dir=final.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        apply_umask(tmp)
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temp file, fsync, rename).

    Parameters
    ----------
    path : str or PathLike
        Destination.
    data : bytes
        Content.

    Returns
    -------
    pathlib.Path
        The destination.
    """
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
    return Path(path)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically.

    Parameters
    ----------
    path : str or PathLike
        Destination.
    text : str
        Content.

    Returns
    -------
    pathlib.Path
        The destination.
    """
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_with(path: str | os.PathLike[str], writer: Callable[[Path], object]) -> Path:
    """Call ``writer(tmp_path)`` and rename the result onto ``path`` atomically.

    Use it for libraries that write files themselves (``xarray.Dataset.to_netcdf``,
    ``matplotlib.figure.Figure.savefig``).

    Parameters
    ----------
    path : str or PathLike
        Destination. Its suffix is kept on the temporary name so that writers that infer the
        format from the suffix still work.
    writer : callable
        Called with the temporary path.

    Returns
    -------
    pathlib.Path
        The destination.
    """
    final = Path(path)
    final.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{final.stem}{TEMP_INFIX}",
                                    suffix=f".tmp{final.suffix}",
                                    dir=final.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        writer(tmp)
        if tmp.exists():
            apply_umask(tmp)
        os.replace(tmp, final)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    return final


def write_netcdf(dataset: object, path: str | os.PathLike[str]) -> Path:
    """Write an ``xarray.Dataset`` to netCDF-4 (h5netcdf engine) atomically.

    Parameters
    ----------
    dataset : xarray.Dataset
    path : str or PathLike
        Destination.

    Returns
    -------
    pathlib.Path
    """
    return atomic_write_with(path, lambda tmp: dataset.to_netcdf(tmp, engine="h5netcdf"))


def load_netcdf(path: str | os.PathLike[str], what: str) -> object:
    """Read a whole netCDF file into memory, with errors that name the file.

    Parameters
    ----------
    path : str or PathLike
        The file.
    what : str
        What the file should be (``"design file"``, ``"spectrum file"``...), for messages.

    Returns
    -------
    xarray.Dataset
        Loaded and closed (the file handle is released).

    Raises
    ------
    InputError
        If the file is missing or is not readable netCDF.
    """
    import xarray as xr

    from eorinfer.errors import InputError

    p = Path(path)
    if not p.is_file():
        raise InputError(f"{what} {str(p)!r} does not exist")
    try:
        with xr.open_dataset(p, engine="h5netcdf") as ds:
            return ds.load()
    except (OSError, ValueError) as exc:
        raise InputError(f"{what} {str(p)!r} is not a readable netCDF file: {exc}") from exc


def sha256_file(path: str | os.PathLike[str], block: int = 1 << 20) -> tuple[str, int]:
    """SHA-256 hex digest and size in bytes of a file, read in blocks of ``block`` bytes."""
    digest = hashlib.sha256()
    size = 0
    with open(path, "rb") as fh:
        for chunk in iter(lambda: fh.read(block), b""):
            digest.update(chunk)
            size += len(chunk)
    return digest.hexdigest(), size
