"""``eorinfer config [CONFIG] [--set ...] [--plugins]``: print the resolved configuration as TOML.

Without CONFIG it prints the quick-start analysis: exactly what every command without a file
runs (``eorinfer run``, ``fit``, ``simulate``...; :mod:`eorinfer.pipeline.defaults`). With
CONFIG it prints that analysis plus the file's keys, which is what every command runs from the
file (see :func:`eorinfer.config.load_config` and docs/configuration.md). Under
``[signal.params]`` the parameters the configuration leaves unset are listed as comments with
the model's defaults, the values injected into the mock data.

``--plugins`` lists, per family (signal models, foreground families, beams, samplers), the
built-in names and the plug-ins installed through entry points (see docs/extending.md).
"""

from __future__ import annotations

import argparse
import sys

import tomli_w

from eorinfer.cli.common import add_command_arguments, config_from_args
from eorinfer.config import AnalysisConfig, config_to_dict


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``config`` sub-command."""
    parser = subparsers.add_parser("config", help="validate a configuration and print it "
                                   "resolved (defaults and overrides applied)")
    add_command_arguments(parser, out=False, json_flag=False, quiet=False)
    parser.add_argument("--plugins", action="store_true",
                        help="list the signal models, foreground families, beams and samplers "
                             "available (built-in and installed entry points) and exit")
    parser.set_defaults(func=run)


def plugin_lines() -> list[str]:
    """One block per family: its key, entry-point group, built-in names and plug-ins.

    Nothing is imported: an entry point is shown by its value.
    """
    from eorinfer.utils.registry import FAMILIES

    lines = []
    for key, reg in FAMILIES.items():
        lines.append(f"{key} ({reg.family}; entry points: {reg.group})")
        lines.append(f"  built-in: {', '.join(reg.builtin_names())}"
                     + (", both" if key == "sampler.name" else ""))
        plugins = reg.plugins()
        if not plugins:
            lines.append("  plug-ins: none installed (any 'package.module:Name' works too)")
        for name, where in plugins.items():
            lines.append(f"  plug-in {name}: {where}")
    return lines


def run(args: argparse.Namespace) -> int:
    """Validate and print (or, with ``--plugins``, list the plug-ins)."""
    if args.plugins:
        sys.stdout.write("\n".join(plugin_lines()) + "\n")
        return 0

    cfg = config_from_args(args)
    sys.stdout.write(with_injected_params(tomli_w.dumps(config_to_dict(cfg)), cfg))
    return 0


def with_injected_params(text: str, cfg: AnalysisConfig) -> str:
    """The printed TOML with the signal parameters it leaves unset shown as comments.

    Parameters
    ----------
    text : str
        ``tomli_w.dumps`` of the resolved configuration.
    cfg : AnalysisConfig
        That configuration.

    Returns
    -------
    str
        ``text`` with, after the ``[signal.params]`` keys, one comment line per parameter the
        configuration does not set: ``# zJ = 20.0`` (the model's default, what is injected).
        Read back, it is the same configuration.

    Raises
    ------
    ConfigError
        For an unknown signal parameter or a value outside its domain.
    """
    from eorinfer.signal.registry import signal_from_config

    model, theta = signal_from_config(cfg.signal)
    unset = [(n, float(v)) for n, v in zip(model.param_names, theta, strict=True)
             if n not in cfg.signal.params]
    header = "[signal.params]\n"
    if not unset or header not in text:
        return text
    start = text.index(header) + len(header)
    end = text.find("\n[", start - 1)  # the next table header (or the end of the text)
    end = len(text) if end < 0 else end + 1
    keys = text[start:end].rstrip("\n")
    what = ("data.file is set: nothing is injected" if cfg.data.file
            else "the values injected into the mock data")
    lines = [f"# not set here: the {model.name} model's defaults ({what})"]
    lines += [f"# {name} = {value!r}" + (f"  # {model.units[name]}" if model.units.get(name)
                                          else "") for name, value in unset]
    block = (keys + "\n" if keys else "") + "\n".join(lines) + "\n\n"
    return text[:start] + block + text[end:].lstrip("\n")
