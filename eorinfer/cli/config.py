"""``eorinfer config [CONFIG] [--set ...] [--plugins]``: print the resolved configuration as TOML.

Without CONFIG it prints the built-in default analysis: exactly what ``eorinfer run`` without a
file runs (:mod:`eorinfer.pipeline.defaults`). With CONFIG it prints that analysis plus the
file's keys, which is what every command runs from the file (see
:func:`eorinfer.config.load_config` and docs/configuration.md).

``--plugins`` lists, per family (signal models, foreground families, beams, samplers), the
built-in names and the plug-ins installed through entry points (see docs/extending.md).
"""

from __future__ import annotations

import argparse
import sys

import tomli_w

from eorinfer.cli.common import add_command_arguments
from eorinfer.config import config_to_dict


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
    from eorinfer.pipeline.defaults import load_run_config

    if args.plugins:
        sys.stdout.write("\n".join(plugin_lines()) + "\n")
        return 0

    cfg = load_run_config(args.config, list(args.overrides))
    sys.stdout.write(tomli_w.dumps(config_to_dict(cfg)))
    return 0
