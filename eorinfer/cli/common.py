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
        Add ``CONFIG`` (optional: the quick-start analysis without it, as with a file that
        sets nothing) and ``--set KEY=VALUE``
        (a configuration override; repeatable). None: the command takes no configuration.
    out, json_flag, quiet : bool
        Add ``--out DIR`` (where the command writes), ``--json`` (one JSON object on stdout)
        and ``--quiet`` (no progress output). Every command that writes has all three.
    plots : bool
        The command draws figures: add ``--no-plots``.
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
                            help="analysis TOML file: the quick-start analysis plus its keys "
                                 "(default: the quick start itself, what `eorinfer config` "
                                 "prints)")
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
    if resume == "flag":
        parser.add_argument("--resume", action="store_true",
                            help="reuse finished runs and continue interrupted ones")
    elif resume == "default":
        parser.add_argument("--resume", action="store_true",
                            help="continue the run in --out after its last finished step (the "
                                 "default of this command; --force starts over)")


#: Options removed in 0.2.0, per command: old spelling -> what to type now. ``{value}`` is
#: the value given with the old option (``--grid 7`` -> ``--set array.size=7``); without one
#: the placeholder after ``=`` is shown.
REMOVED_FLAGS: dict[str, dict[str, str]] = {
    "signal": {"--plot": "--out DIR (writes DIR/signal.png)",
               "--model": "--set signal.model={value:NAME}",
               "--convention": "--set signal.convention={value:NAME}",
               "--parameterisation": "--set signal.parameterisation={value:NAME}",
               "--hmf": "--set signal.hmf_model={value:NAME}",
               "--nuisance": "--set signal.nuisance=true"},
    "prune": {"--grid": "--set array.size={value:S}",
              "--strategy": "--set prune.strategy={value:NAME}",
              "--order": "--set prune.order={value:NAME}",
              "--budget": "--set prune.budget={value:N}",
              "--seed": "--set prune.seed={value:N}",
              "--attempts": "--set prune.search_attempts={value:N}",
              "--iterations": "--set prune.search_iterations={value:N}"},
    "fit": {"--sampler": "--set sampler.name={value:NAME}",
            "--data": "--set data.file={value:FILE}"},
    "run": {"--data": "--set data.file={value:FILE}"},
    "compare": {"--data": "--set data.file={value:FILE}"},
    "sbc": {"--n": "--set sbc.n={value:N}"},
}
for _command in ("simulate", "design", "prune", "signal", "fit", "run", "tolerance", "sbc"):
    REMOVED_FLAGS.setdefault(_command, {})["--no-plot"] = "--no-plots"  # the figure drawers


def refuse_removed_flags(command: str, argv: list[str]) -> None:
    """Refuse an option spelling removed in 0.2.0, naming what replaced it.

    Checked before argparse parses, because argparse would either call it an unrecognised
    argument or, worse, accept it as an abbreviation (``--no-plot`` of ``--no-plots``,
    ``--n`` of ``--no-plots``).

    Parameters
    ----------
    command : str
        The sub-command (``argv[0]`` of ``eorinfer``).
    argv : list of str
        Its arguments after the command name (a bare ``--`` ends the options).

    Raises
    ------
    InputError
        One line: ``--grid 7 was removed in 0.2.0; use --set array.size=7``.
    """
    from eorinfer.errors import InputError

    removed = REMOVED_FLAGS.get(command, {})
    for i, token in enumerate(argv):
        if token == "--":
            return
        flag, eq, inline = token.partition("=")
        if flag not in removed:
            continue
        use = removed[flag]
        if "{value:" not in use:
            raise InputError(f"{flag} was removed in 0.2.0; use {use}")
        value = inline if eq else (argv[i + 1] if i + 1 < len(argv)
                                   and not argv[i + 1].startswith("-") else None)
        head, _, rest = use.partition("{value:")
        placeholder, _, tail = rest.partition("}")
        old = flag if value is None else f"{flag} {value}"
        raise InputError(f"{old} was removed in 0.2.0; use {head}"
                         f"{placeholder if value is None else value}{tail}")


def config_from_args(args: argparse.Namespace) -> AnalysisConfig:
    """The configuration a command runs: ``args.config`` with ``args.overrides`` applied.

    A file is the quick-start analysis plus its keys; no file is the quick start itself
    (:func:`eorinfer.pipeline.defaults.load_run_config`), exactly what ``eorinfer config``
    prints.
    """
    from eorinfer.pipeline.defaults import load_run_config

    return load_run_config(args.config, list(args.overrides))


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
