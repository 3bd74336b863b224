"""Provenance stamps: package version, dependency versions, git hash, time."""

from __future__ import annotations

import datetime as _dt
import hashlib
import importlib.metadata
import json
import platform
import subprocess
from pathlib import Path
from typing import Any

from eorinfer._version import __version__

_TRACKED = ("numpy", "scipy", "healpy", "astropy", "xarray", "emcee", "dynesty", "arviz",
            "pyswarms", "necpp")


def git_hash() -> str:
    """The git commit of the eorinfer source tree, or ``"unknown"``."""
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                             text=True, timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 else "unknown"


def package_versions() -> dict[str, str]:
    """Versions of eorinfer's main dependencies (missing ones are left out)."""
    versions = {}
    for name in _TRACKED:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            continue
    return versions


def provenance() -> dict[str, Any]:
    """A provenance record to store with every output file.

    Returns
    -------
    dict
        ``eorinfer_version``, ``git_hash``, ``python``, ``created_utc`` and ``packages``.
    """
    return {
        "eorinfer_version": __version__,
        "git_hash": git_hash(),
        "python": platform.python_version(),
        "created_utc": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "packages": package_versions(),
    }


def config_hash(config: dict[str, Any]) -> str:
    """SHA-256 (first 16 hex digits) of a configuration dictionary, key-order independent."""
    blob = json.dumps(config, sort_keys=True, default=str).encode("utf-8")
    return hashlib.sha256(blob).hexdigest()[:16]


def array_digest(*arrays: Any) -> str:
    """SHA-256 (first 16 hex digits) of arrays' float64 values in order; None counts as absent.

    Two products with this digest equal hold the same numbers (shapes aside), so a run can record
    which design it used without its path.
    """
    import numpy as np

    h = hashlib.sha256()
    for a in arrays:
        h.update(b"-" if a is None else np.ascontiguousarray(a, dtype=float).tobytes())
    return h.hexdigest()[:16]
