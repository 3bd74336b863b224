"""Download of sky maps into a user cache, with a SHA-256 checksum.

The default is the full-resolution Remazeilles et al. (2015) reprocessed (destriped and
desourced) Haslam 408 MHz map from NASA's LAMBDA archive. Files are streamed to a temporary
file in the cache folder, checked and only then renamed into place, so a failed or
interrupted download never leaves a file that looks complete.

The cache folder is ``$EORINFER_CACHE`` if set, else ``$XDG_CACHE_HOME/eorinfer``, else
``~/.cache/eorinfer``. Next to each file a ``<name>.sha256`` records the checksum it was
verified against (or, when none was given, the checksum that was measured).

References
----------
Remazeilles M., Dickinson C., Banday A. J., Bigot-Sazy M.-A., Ghosh T., 2015, MNRAS, 451,
4311.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
import urllib.error
import urllib.parse
import urllib.request
from pathlib import Path

from eorinfer.errors import ConfigError, InputError
from eorinfer.utils.cache import cache_root

REMAZEILLES_URL = ("https://lambda.gsfc.nasa.gov/data/foregrounds/haslam_2014/"
                   "haslam408_dsds_Remazeilles2014.fits")
REMAZEILLES_FILENAME = "haslam408_dsds_Remazeilles2014.fits"
_BLOCK = 1 << 16


def default_cache_dir() -> Path:
    """The user cache folder (:func:`eorinfer.utils.cache.cache_root`)."""
    return cache_root()


def sha256_file(path: str | os.PathLike[str]) -> str:
    """SHA-256 hex digest of a file."""
    digest = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(_BLOCK), b""):
            digest.update(block)
    return digest.hexdigest()


def _check_hex(sha256: str | None) -> str | None:
    if sha256 is None:
        return None
    text = sha256.strip().lower()
    if len(text) != 64 or any(c not in "0123456789abcdef" for c in text):
        raise ConfigError("--sha256", sha256, "64 hexadecimal digits")
    return text


def download_map(url: str = REMAZEILLES_URL, *, sha256: str | None = None,
                 cache_dir: str | os.PathLike[str] | None = None,
                 filename: str | None = None, timeout_s: float = 60.0,
                 force: bool = False) -> tuple[Path, bool]:
    """Fetch a file into the cache, verifying its SHA-256 when one is given.

    Parameters
    ----------
    url : str
        http(s) or file URL.
    sha256 : str, optional
        Expected hex digest; on mismatch nothing is left in the cache.
    cache_dir : path, optional
        Cache folder (default :func:`default_cache_dir`).
    filename : str, optional
        Name in the cache (default the last part of the URL path).
    timeout_s : float
        Network timeout in s.
    force : bool
        Download again even if the cache holds the file.

    Returns
    -------
    path : pathlib.Path
        The cached file.
    from_cache : bool
        True when no download was needed.

    Raises
    ------
    InputError
        On a network error or a checksum mismatch.
    """
    expected = _check_hex(sha256)
    parsed = urllib.parse.urlparse(url)
    if parsed.scheme not in ("http", "https", "file"):
        raise ConfigError("--url", url, "an http://, https:// or file:// URL")
    name = filename or Path(urllib.parse.unquote(parsed.path)).name
    if not name:
        raise ConfigError("--url", url, "a URL that ends in a file name (or give a filename)")
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    target = folder / name
    if target.is_file() and not force:
        if expected is None or sha256_file(target) == expected:
            return target, True
    folder.mkdir(parents=True, exist_ok=True)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{name}.", suffix=".part", dir=folder)
    tmp = Path(tmp_name)
    try:
        digest = hashlib.sha256()
        with os.fdopen(fd, "wb") as out:
            try:
                with urllib.request.urlopen(url, timeout=timeout_s) as resp:  # noqa: S310
                    for block in iter(lambda: resp.read(_BLOCK), b""):
                        digest.update(block)
                        out.write(block)
            except (urllib.error.URLError, OSError, ValueError) as exc:
                raise InputError(f"download of {url} failed: {exc}") from exc
            out.flush()
            os.fsync(out.fileno())
        got = digest.hexdigest()
        if expected is not None and got != expected:
            raise InputError(f"checksum mismatch for {url}: SHA-256 {got}, expected {expected}; "
                             "nothing was written to the cache")
        os.replace(tmp, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    from eorinfer.utils.io import atomic_write_text

    atomic_write_text(folder / f"{name}.sha256", f"{got}  {name}\n")
    return target, False
