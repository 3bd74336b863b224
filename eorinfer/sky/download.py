"""Download of sky maps into a user cache, with a SHA-256 checksum.

The default is the full-resolution Remazeilles et al. (2015) reprocessed (destriped and
desourced) Haslam 408 MHz map from NASA's LAMBDA archive. Files are streamed to a temporary
file in the cache folder, checked and only then renamed into place, so a failed or
interrupted download never leaves a file that looks complete. Before the rename the file must
read as a HEALPix FITS map (:func:`eorinfer.sky.io.read_healpix_map`): anything else (an HTML
error page, a truncated transfer, an unrelated file) never enters the cache.

Only ``http://`` and ``https://`` URLs are fetched; a local ``file://`` URL only with
``allow_file=True`` (``--allow-file-url``). The cached file's name is the last part of the URL
path (or ``filename``) and must be a plain file name, so nothing is written outside the cache.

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
from eorinfer.utils.io import TEMP_INFIX

REMAZEILLES_URL = ("https://lambda.gsfc.nasa.gov/data/foregrounds/haslam_2014/"
                   "haslam408_dsds_Remazeilles2014.fits")
REMAZEILLES_FILENAME = "haslam408_dsds_Remazeilles2014.fits"
_BLOCK = 1 << 16


def default_cache_dir() -> Path:
    """The user cache folder (:func:`eorinfer.utils.cache.cache_root`)."""
    return cache_root()


def sha256_file(path: str | os.PathLike[str]) -> str:
    """SHA-256 hex digest of a file (:func:`eorinfer.utils.io.sha256_file`)."""
    from eorinfer.utils.io import sha256_file as digest_and_size

    return digest_and_size(path)[0]


def _check_hex(sha256: str | None) -> str | None:
    if sha256 is None:
        return None
    text = sha256.strip().lower()
    if len(text) != 64 or any(c not in "0123456789abcdef" for c in text):
        raise ConfigError("--sha256", sha256, "64 hexadecimal digits")
    return text


def _check_name(name: str, url: str) -> str:
    if (not name or name in (".", "..") or name.startswith(".") or "/" in name
            or "\\" in name or "\0" in name):
        raise ConfigError("--url", url, "a URL whose path ends in a plain file name such as "
                          f"{REMAZEILLES_FILENAME!r} (got {name!r}); or give a filename")
    return name


def _check_healpix(path: Path, url: str) -> None:
    from eorinfer.sky.io import read_healpix_map

    try:
        read_healpix_map(path, fill="mean", field="sky download")
    except InputError as exc:
        raise InputError(f"{url} did not give a readable HEALPix FITS map ({exc}); nothing "
                         "was written to the cache") from exc


def download_map(url: str = REMAZEILLES_URL, *, sha256: str | None = None,
                 cache_dir: str | os.PathLike[str] | None = None,
                 filename: str | None = None, timeout_s: float = 60.0,
                 force: bool = False, allow_file: bool = False) -> tuple[Path, bool]:
    """Fetch a file into the cache, verifying its SHA-256 when one is given.

    Parameters
    ----------
    url : str
        http(s) URL (``file://`` only with ``allow_file``).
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
    allow_file : bool
        Accept a local ``file://`` URL.

    Returns
    -------
    path : pathlib.Path
        The cached file.
    from_cache : bool
        True when no download was needed.

    Raises
    ------
    InputError
        On a network error, a checksum mismatch or a file that is not a HEALPix map.
    ConfigError
        For a URL of another scheme or one that does not end in a plain file name.
    """
    expected = _check_hex(sha256)
    parsed = urllib.parse.urlparse(url)
    schemes = ("http", "https", "file") if allow_file else ("http", "https")
    if parsed.scheme not in schemes:
        extra = "" if allow_file else " (a local file:// URL only with --allow-file-url)"
        raise ConfigError("--url", url, f"an http:// or https:// URL{extra}")
    name = _check_name(filename or urllib.parse.unquote(parsed.path).rsplit("/", 1)[-1], url)
    folder = Path(cache_dir) if cache_dir is not None else default_cache_dir()
    if folder.exists() and not folder.is_dir():
        raise InputError(f"cache folder {str(folder)!r} is a file")
    target = folder / name
    if not force and _cached_is_good(target, expected, url):
        return target, True
    got = _fetch_into(url, folder, name, expected, timeout_s)
    from eorinfer.utils.io import atomic_write_text

    atomic_write_text(folder / f"{name}.sha256", f"{got}  {name}\n")
    return target, False


def _cached_is_good(target: Path, expected: str | None, url: str) -> bool:
    """The cache holds ``target`` with the expected digest and it reads as a HEALPix map."""
    if not target.is_file():
        return False
    if expected is not None and sha256_file(target) != expected:
        return False
    try:
        _check_healpix(target, url)
    except InputError:
        return False  # a damaged or foreign file in the cache: fetch it again
    return True


def _fetch_into(url: str, folder: Path, name: str, expected: str | None,
                timeout_s: float) -> str:
    """Download ``url`` to ``folder / name`` atomically (temp file, check, rename).

    Returns the file's SHA-256 hex digest; on any failure nothing is left in the cache.
    """
    try:
        folder.mkdir(parents=True, exist_ok=True)
        fd, tmp_name = tempfile.mkstemp(prefix=f".{name}{TEMP_INFIX}", suffix=".part",
                                        dir=folder)
    except OSError as exc:
        raise InputError(f"cache folder {str(folder)!r} cannot be written: "
                         f"{exc.strerror or exc}") from exc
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
        _check_healpix(tmp, url)
        from eorinfer.utils.io import apply_umask

        apply_umask(tmp)
        os.replace(tmp, folder / name)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        raise
    return got
