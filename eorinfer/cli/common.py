"""Options and helpers shared by the sub-commands."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # eorinfer.config loads every section (~0.1 s): commands import it on use
    from eorinfer.config import AnalysisConfig


def add_config_arguments(parser: argparse.ArgumentParser, *, config_required: bool = False,
                         out: bool = True, json_flag: bool = True) -> None:
    """Add ``CONFIG``, ``--set KEY=VALUE``, ``--out DIR`` and ``--json`` to a parser."""
    if config_required:
        parser.add_argument("config", metavar="CONFIG", help="analysis TOML file (models/*.toml)")
    else:
        parser.add_argument("config", metavar="CONFIG", nargs="?", default=None,
                            help="analysis TOML file (default: built-in defaults)")
    parser.add_argument("--set", dest="overrides", action="append", default=[],
                        metavar="KEY=VALUE",
                        help="override a setting, e.g. --set sky.spectral_index=-2.6 "
                             "(repeatable)")
    if out:
        parser.add_argument("--out", metavar="DIR", default=None,
                            help="output folder (default: chains/<name>/...)")
    if json_flag:
        parser.add_argument("--json", action="store_true",
                            help="print one JSON object with the results on stdout")


def config_from_args(args: argparse.Namespace) -> AnalysisConfig:
    """Load the configuration named by ``args.config`` with ``args.overrides`` applied."""
    from eorinfer.config import load_config

    return load_config(args.config, list(args.overrides))


def claim(outdir: str | Path, command: str) -> Path:
    """Check, create and lock an output folder before the command computes anything.

    See :func:`eorinfer.utils.outdir.claim_outdir`; the lock is released when the command
    ends (:func:`eorinfer.cli.main`).
    """
    from eorinfer.utils.mpi import mpi_rank
    from eorinfer.utils.outdir import check_owner, check_writable, claim_outdir

    if mpi_rank() != 0:  # MPI workers write nothing; rank 0 holds the lock
        check_writable(outdir)
        check_owner(outdir, command)
        return Path(outdir)
    return claim_outdir(outdir, command, log=log)


def add_verbose_argument(parser: argparse.ArgumentParser) -> None:
    """``--verbose``: one line per designed channel (and other per-item detail)."""
    parser.add_argument("--verbose", "-v", action="store_true",
                        help="print per-channel detail (one line per designed channel)")


def print_json(payload: dict[str, Any]) -> None:
    """Print one JSON object on stdout (strict JSON: NaN and infinities become null)."""
    from eorinfer.utils.jsonable import jsonable

    text = json.dumps(jsonable(payload), allow_nan=False)
    sys.stdout.write(text + "\n")
    sys.stdout.flush()


def log(message: str) -> None:
    """Progress message on stderr (stdout stays clean for --json)."""
    print(message, file=sys.stderr, flush=True)
