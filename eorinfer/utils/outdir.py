"""Output folders that cannot be damaged: checked before computing, owned, locked.

Every command that writes a folder calls :func:`claim_outdir` before it computes anything:

- the folder (or the nearest existing folder above it) must be a writable directory;
- a folder whose ``config_complete.toml`` says another command made it (``eorinfer run``,
  ``design``, ``simulate``...) is refused, naming that command;
- a lock file (``.eorinfer.lock``) refuses a second process writing the same folder at the
  same time. The lock is an advisory ``flock`` held for the life of the process, so a process
  that is killed releases it; the file it leaves (with the dead process's id) is reported as a
  stale lock and taken over;
- a folder that is not empty and holds no eorinfer products (no ``config_complete.toml``,
  ``stages.json``, lock or ownership mark) is refused: ``--out ~``, ``--out .`` or ``--out /``
  never become an eorinfer folder, so nothing below them is ever touched;
- a folder the claim makes (or finds empty) gets an ownership mark, ``.eorinfer-owned``;
- temporary files left by a killed writer are removed once the lock is held (nobody else can be
  writing them): only the names eorinfer's own atomic writer makes
  (:data:`TEMP_PATTERN`, ``.<name>.eorinfer-<8 chars>.tmp[.suffix]`` or ``.part``), only in
  the claimed folder and in the sub-folders eorinfer writes there (:data:`OWN_SUBFOLDERS`),
  never through a symbolic link and never deeper;
- a folder the claim made is removed again at release if the command wrote nothing into it.

Run names (the folder under ``chains/``) are checked by :func:`check_run_name`.
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import os
import re
import shutil
import sys
import tomllib
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from eorinfer.errors import ConfigError, InputError
from eorinfer.utils.io import TEMP_INFIX

LOCK_NAME = ".eorinfer.lock"
OWNER_MARK = ".eorinfer-owned"
#: A temporary file of eorinfer's own writer: ``.<final name><TEMP_INFIX><mkstemp's 8 chars>``
#: followed by ``.tmp``, ``.tmp<suffix>`` or ``.part``. Nothing else is ever removed.
TEMP_PATTERN = re.compile(r"^\..+" + re.escape(TEMP_INFIX)
                          + r"[a-z0-9_]{8}\.(tmp(\.[A-Za-z0-9]+)?|part)$")
#: The sub-folders eorinfer's commands write inside their own output folder.
OWN_SUBFOLDERS = ("fit", "design", "figures", "compare", "sbc", "tolerance", "export")
#: Files that show a folder holds eorinfer products.
_PRODUCT_MARKS = ("config_complete.toml", "stages.json", LOCK_NAME, OWNER_MARK)
_NAME_OK = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._+-]*$")
_HELD: dict[str, Any] = {}
_MADE: dict[str, list[Path]] = {}
_MARKED: dict[str, Path] = {}


def check_run_name(name: str, field: str = "name") -> str:
    """A run name must be one plain folder name.

    Parameters
    ----------
    name : str
        The label (``chains/<name>``).
    field : str
        Dotted key for the message.

    Returns
    -------
    str
        ``name``.

    Raises
    ------
    ConfigError
        If it is empty, contains a path separator, is ``.``/``..``, starts with a dot or a dash,
        or holds characters other than letters, digits and ``._+-``.
    """
    if not isinstance(name, str) or not _NAME_OK.match(name) or ".." in name:
        raise ConfigError(field, name, "a plain folder name: letters, digits and . _ + - "
                          "(not empty, no '/' or '..', not starting with '.' or '-')")
    return name


def check_writable(outdir: str | os.PathLike[str], field: str = "--out") -> Path:
    """Check, before computing, that ``outdir`` is (or can be made) a writable folder.

    Parameters
    ----------
    outdir : path
    field : str
        Name of the option for the message.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    InputError
        If it is a file, if a part of its path is a file, or if it cannot be written.
    """
    p = Path(outdir)
    if p.exists() and not p.is_dir():
        raise InputError(f"{field} {str(p)!r} is a file, not a folder; choose a folder")
    probe = p
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise InputError(f"{field} {str(p)!r} cannot be made: {str(probe)!r} is a file")
    if not os.access(probe, os.W_OK | os.X_OK):
        what = "is not writable" if probe == p else f"cannot be made ({str(probe)!r} is not " \
            "writable)"
        raise InputError(f"{field} {str(p)!r} {what}; choose a folder you can write")
    return p


def folder_command(outdir: str | os.PathLike[str]) -> str | None:
    """The command recorded in ``outdir/config_complete.toml`` (None without one)."""
    p = Path(outdir) / "config_complete.toml"
    if not p.is_file():
        return None
    try:
        meta = tomllib.loads(p.read_text(encoding="utf-8")).get("meta", {})
    except (tomllib.TOMLDecodeError, UnicodeDecodeError, OSError):
        return "unknown (unreadable config_complete.toml)"
    cmd = str(meta.get("command", "fit" if "resolved_priors" in meta else "unknown"))
    return cmd.removeprefix("eorinfer ")


def check_owner(outdir: str | os.PathLike[str], command: str) -> None:
    """Refuse a folder that holds another command's products.

    Parameters
    ----------
    outdir : path
    command : str
        This command (``"run"``, ``"simulate"``...). ``--force`` never lets a command write
        into another command's folder (it would discard that command's products).

    Raises
    ------
    InputError
    """
    p = Path(outdir)
    if not p.is_dir():
        return
    other = folder_command(p)
    if other is None and command != "run" and (p / "stages.json").is_file():
        other = "run"
    if other is not None and other != command:
        hint = " (its fit/ sub-folder is the fit of that run)" if other == "run" else ""
        raise InputError(f"output folder {str(p)!r} holds the products of `eorinfer {other}`"
                         f"{hint}; `eorinfer {command}` does not write into it: choose another "
                         "--out")


def _hostname() -> str:
    """Host name of this machine (socket is imported here: the light commands never lock)."""
    import socket

    return socket.gethostname()


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _read_lock(path: Path) -> dict[str, Any]:
    try:
        return dict(json.loads(path.read_text(encoding="utf-8") or "{}"))
    except (ValueError, OSError, TypeError):
        return {}


def acquire_lock(outdir: str | os.PathLike[str], command: str,
                 log: Callable[[str], None] | None = None) -> Path:
    """Take the folder's lock for the life of this process (or until :func:`release_lock`).

    Parameters
    ----------
    outdir : path
        Existing folder.
    command : str
        Recorded in the lock file, for the message a second process gets.
    log : callable, optional
        Where the "stale lock" line goes (default stderr).

    Returns
    -------
    pathlib.Path
        The lock file.

    Raises
    ------
    InputError
        If another live process holds the lock.
    """
    import fcntl

    folder = Path(outdir).resolve()
    key = str(folder)
    path = folder / LOCK_NAME
    if key in _HELD:
        return path
    fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        info = _read_lock(path)
        who = f"process {info.get('pid', '?')} (`eorinfer {info.get('command', '?')}`, " \
              f"started {info.get('started_utc', '?')} on {info.get('host', '?')})"
        raise InputError(f"output folder {key!r} is in use by {who}; wait for it to finish, "
                         "or choose another --out") from None
    old = _read_lock(path)
    if old.get("pid") is not None:
        same_host = old.get("host") == _hostname()
        state = "no longer running" if same_host and not _pid_alive(int(old["pid"])) \
            else "its lock was released without clean-up"
        (log or _stderr)(f"eorinfer: stale lock in {key} from process {old['pid']} "
                         f"(`eorinfer {old.get('command', '?')}`, started "
                         f"{old.get('started_utc', '?')}; {state}): taken over")
    body = {"pid": os.getpid(), "host": _hostname(), "command": command,
            "started_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")}
    os.ftruncate(fd, 0)
    os.pwrite(fd, (json.dumps(body) + "\n").encode(), 0)
    os.fsync(fd)
    _HELD[key] = fd
    remove_temp_files(folder)
    return path


def release_lock(outdir: str | os.PathLike[str]) -> None:
    """Remove the lock file and release the lock (no-op if this process does not hold it)."""
    key = str(Path(outdir).resolve())
    fd = _HELD.pop(key, None)
    if fd is None:
        return
    with contextlib.suppress(FileNotFoundError):
        (Path(key) / LOCK_NAME).unlink()
    os.close(fd)
    mark = _MARKED.pop(key, None)
    if mark is not None and not any(e.name != OWNER_MARK for e in os.scandir(key)):
        mark.unlink(missing_ok=True)  # the mark this claim wrote, in a folder left empty
    for folder in _MADE.pop(key, []):  # made by claim_outdir and still empty: a refused
        try:                           # or failed command leaves no trace
            folder.rmdir()
        except OSError:
            break


def release_all() -> None:
    """Release every lock this process holds (the CLI calls it on exit, also on errors)."""
    for key in list(_HELD):
        release_lock(key)


def _own_temp_files(folder: Path) -> list[Path]:
    """The regular files directly in ``folder`` whose names match :data:`TEMP_PATTERN`."""
    found = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return found
    for entry in entries:
        if TEMP_PATTERN.match(entry.name) and entry.is_file(follow_symlinks=False):
            found.append(Path(entry.path))
    return found


def remove_temp_files(folder: str | os.PathLike[str]) -> list[Path]:
    """Delete the temporary files eorinfer's own writer left in a folder it owns.

    Only names that match :data:`TEMP_PATTERN` are removed, only directly in ``folder`` and in
    its sub-folders named in :data:`OWN_SUBFOLDERS` that are real folders (a symbolic link is
    never followed), and nothing deeper. Another program's ``.x.tmp`` or ``.y.part`` never
    matches. Only call it while holding the folder's lock.

    Parameters
    ----------
    folder : path
        The claimed output folder.

    Returns
    -------
    list of pathlib.Path
        The files removed.
    """
    root = Path(folder)
    if root.is_symlink() or not root.is_dir():
        return []
    folders = [root] + [root / name for name in OWN_SUBFOLDERS
                        if (root / name).is_dir() and not (root / name).is_symlink()]
    removed = []
    for sub in folders:
        for p in _own_temp_files(sub):
            with contextlib.suppress(OSError):
                p.unlink()
                removed.append(p)
    return removed


def holds_products(outdir: str | os.PathLike[str]) -> bool:
    """True if ``outdir`` is a folder with a mark of eorinfer products in it."""
    p = Path(outdir)
    return any((p / name).is_file() for name in _PRODUCT_MARKS)


def check_foreign(outdir: str | os.PathLike[str], field: str = "--out") -> None:
    """Refuse a folder that is not empty and holds no eorinfer products.

    Parameters
    ----------
    outdir : path
    field : str
        Name of the option for the message.

    Raises
    ------
    InputError
        If ``outdir`` exists, has entries, and none of them marks eorinfer products.
    """
    p = Path(outdir)
    if not p.is_dir() or holds_products(p):
        return
    try:
        with os.scandir(p) as it:
            empty = next(it, None) is None
    except OSError as exc:
        raise InputError(f"{field} {str(p)!r} cannot be read: {exc.strerror or exc}") from exc
    if not empty:
        raise InputError(f"{field} {str(p)!r} is not empty and holds no eorinfer run or products; "
                         "eorinfer writes only into a new or empty folder or one it made: "
                         f"choose another {field} (for example {str(p / 'eorinfer-out')!r})")


def claim_outdir(outdir: str | os.PathLike[str], command: str, *,
                 log: Callable[[str], None] | None = None) -> Path:
    """Check, create and lock an output folder before a command computes anything.

    Parameters
    ----------
    outdir : path
    command : str
        ``"run"``, ``"design"``, ``"simulate"``, ``"fit"``...
    log : callable, optional
        Where the stale-lock line goes.

    Returns
    -------
    pathlib.Path
        The folder (created).

    Raises
    ------
    InputError
        Not writable, another command's folder, or in use by another process.
    """
    p = check_writable(outdir)
    check_owner(p, command)
    check_foreign(p)
    made = [q for q in (p, *p.parents) if not q.exists()]
    fresh = not p.is_dir() or not any(True for _ in os.scandir(p))  # new, or empty
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(f"--out {str(p)!r} cannot be made: {exc.strerror or exc}") from exc
    acquire_lock(p, command, log)
    mark = p / OWNER_MARK
    if fresh and not mark.exists():  # a new or empty folder: mark it ours (a folder that
        # already holds products is recognised by them, and a refused command adds nothing)
        mark.write_text(f"made by eorinfer {command}\n", encoding="utf-8")
        _MARKED[str(p.resolve())] = mark.resolve()
    _MADE[str(p.resolve())] = [q.resolve() for q in made]
    return p


def default_outdir(run_name: str, sub: str = "") -> Path:
    """Where a command writes without ``--out``: ``chains/<run_name>[/<sub>]``.

    Parameters
    ----------
    run_name : str
        The configuration's ``name``.
    sub : str
        The command's folder inside the run (``"fit"``, ``"design"``...; empty: the run).

    Returns
    -------
    pathlib.Path
        Relative to the working directory.
    """
    base = Path("chains") / run_name
    return base / sub if sub else base


def prepare_outdir(outdir: Path, *, force: bool, start_over: Iterable[str],
                   check: Callable[[Path], None]) -> None:
    """Make a claimed folder ready for a run: start over, or check that it holds this run.

    Parameters
    ----------
    outdir : pathlib.Path
        The folder (claimed by :func:`claim_outdir`).
    force : bool
        Start over: remove every entry of ``start_over`` (a file, or a folder with everything
        in it), so that the run computes everything again.
    start_over : iterable of str
        Names inside ``outdir`` that hold the state of an earlier run.
    check : callable
        Without ``force``: ``check(outdir)`` raises (:class:`~eorinfer.errors.InputError` or
        :class:`~eorinfer.errors.ConfigError`) when the folder holds a run this one must not
        reuse or overwrite.
    """
    if not force:
        check(outdir)
        return
    for name in start_over:
        path = outdir / name
        if path.is_dir():
            shutil.rmtree(path)
        else:
            path.unlink(missing_ok=True)


def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)
