"""Options and helpers shared by the sub-commands."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # eorinfer.config loads every section (~0.1 s): commands import it on use
    from eorinfer.config import AnalysisConfig




def add_command_arguments(parser: argparse.ArgumentParser, *, config: str | None = "optional",
                          out: bool = True, json_flag: bool = True, quiet: bool = True,
                          plots: bool = False, resume: str | None = None,
                          out_default: str | None = "...") -> None:
    """Add the flags every command spells the same way.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        The sub-command's parser.
    config : {"optional", "required", None}
        Add ``CONFIG`` (optional: the built-in defaults without it) and ``--set KEY=VALUE``
        (a configuration override; repeatable). None: the command takes no configuration.
    out, json_flag, quiet : bool
        Add ``--out DIR`` (where the command writes), ``--json`` (one JSON object on stdout)
        and ``--quiet`` (no progress output). Every command that writes has all three.
    plots : bool
        The command draws figures: add ``--no-plots`` (and the deprecated ``--no-plot``).
    resume : {None, "flag", "default"}
        The command can continue an earlier run: add ``--resume``. ``"flag"``: only with it
        (``fit``); ``"default"``: it always does (``run``, ``design``, ``tolerance`` keep a
        checkpoint or ledger), and ``--resume`` says so explicitly.
    out_default : str, optional
        Folder under ``chains/<name>/`` that ``--out`` defaults to (for the help text); None:
        the command writes nothing without ``--out``.
    """
    if config == "required":
        parser.add_argument("config", metavar="CONFIG", help="analysis TOML file (models/*.toml)")
    elif config == "optional":
        parser.add_argument("config", metavar="CONFIG", nargs="?", default=None,
                            help="analysis TOML file (default: built-in defaults)")
    if config is not None:
        parser.add_argument("--set", dest="overrides", action="append", default=[],
                            metavar="KEY=VALUE",
                            help="override a setting of the configuration, e.g. "
                                 "--set sky.spectral_index=-2.6 (repeatable)")
    if out:
        where = ("nothing is written without it" if out_default is None
                 else f"default: chains/<name>/{out_default}")
        parser.add_argument("--out", metavar="DIR", default=None, help=f"output folder ({where})")
    if json_flag:
        parser.add_argument("--json", action="store_true",
                            help="print one JSON object with the results on stdout")
    if quiet:
        parser.add_argument("--quiet", action="store_true", help="no progress output")
    if plots:
        parser.add_argument("--no-plots", dest="no_plots", action="store_true",
                            help="do not draw the figures")
        add_deprecated(parser, "--no-plot", dest="no_plots", use="--no-plots")
    if resume == "flag":
        parser.add_argument("--resume", action="store_true",
                            help="reuse finished runs and continue interrupted ones")
    elif resume == "default":
        parser.add_argument("--resume", action="store_true",
                            help="continue the run in --out after its last finished step (the "
                                 "default of this command; --force starts over)")


class _Deprecated(argparse.Action):
    """An old spelling: does what it did, after one line on stderr naming the new one."""

    def __init__(self, option_strings: list[str], dest: str, *, use: str,
                 **kwargs: Any) -> None:
        self.use = use
        super().__init__(option_strings, dest, **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        new = self.use.format(value=values if self.nargs != 0 else "")
        deprecated(f"{option_string}", new)
        setattr(namespace, self.dest, self.const if self.nargs == 0 else values)


def add_deprecated(parser: argparse.ArgumentParser, flag: str, *, dest: str, use: str,
                   value: bool = False, **kwargs: Any) -> None:
    """Add an old spelling of an option that keeps working for one release.

    Parameters
    ----------
    parser : argparse.ArgumentParser
    flag : str
        The old option, e.g. ``"--no-plot"`` or ``"--grid"``.
    dest : str
        Attribute it sets (the command's body reads it as before).
    use : str
        The new spelling for the message; ``{value}`` is replaced by the value given, e.g.
        ``"--set array.size={value}"``.
    value : bool
        The old option takes a value (else it is a switch that stores True).
    **kwargs
        ``type``, ``metavar``, ``choices`` of a valued option.
    """
    hidden = argparse.SUPPRESS  # listed in CHANGELOG.md, not in --help
    if value:
        parser.add_argument(flag, dest=dest, action=_Deprecated, use=use, help=hidden, **kwargs)
    else:
        parser.add_argument(flag, dest=dest, action=_Deprecated, use=use, nargs=0, const=True,
                            help=hidden)


def deprecated(old: str, new: str) -> None:
    """One line on stderr: ``old`` is an old spelling, removed in the next release."""
    print(f"eorinfer: {old} is deprecated and will be removed in the next release; use {new}",
          file=sys.stderr, flush=True)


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
    from eorinfer.utils.outdir import check_foreign, check_owner, check_writable, claim_outdir

    if mpi_rank() != 0:  # MPI workers write nothing; rank 0 holds the lock
        check_writable(outdir)
        check_owner(outdir, command)
        check_foreign(outdir)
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
