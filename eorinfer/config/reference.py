"""The configuration reference, generated from the configuration classes.

:func:`reference_markdown` walks :class:`~eorinfer.config.AnalysisConfig` and writes one table
per section: every key with its type, library default, quick-start value, unit and meaning,
all read from the ``setting(..., doc=..., unit=...)`` metadata of the fields. ``docs/
configuration.md`` is this text (``python docs/make_configuration.py`` writes it; a test
checks the committed file equals a fresh generation), so the reference cannot drift from the
code.
"""

from __future__ import annotations

import dataclasses
import typing
from collections.abc import Mapping
from typing import Any

from eorinfer.config.core import _describe
from eorinfer.config.quickstart import QUICK_START

HEADER = """\
# Configuration reference

Generated from the configuration classes by `python docs/make_configuration.py` (the text of
`eorinfer.config.reference.reference_markdown()`); `tests/unit/test_config_reference.py`
checks that this file equals a fresh generation. Do not edit it by hand: change the
`setting(..., doc=..., unit=...)` of the field instead.

## What a file means

A TOML file means **the quick-start analysis plus the file's keys**: exactly what
`eorinfer config FILE` prints, and what `eorinfer run`, `fit`, `compare` and every other
command run. The file is merged onto the quick start (`models/default.toml`, the analysis
`eorinfer run` runs without a file) table by table: `[array] size = 5` alone is the quick
start on a 5 x 5 grid. A prior given in the file (`[priors.<name>]`,
`[compare.priors.<model>.<name>]`) replaces the quick start's prior of that name whole, and a
file that sets another `signal.model` keeps only the 21 cm priors it gives. `--set KEY=VALUE`
overrides apply after the merge. Keys that neither the file nor the quick start sets take the
library default of the tables below. In Python, `eorinfer.config.load_config(FILE)` and
`eorinfer.pipeline.defaults.load_run_config(FILE)` give the same configuration;
`config_from_dict(raw)` starts from the library defaults (a `config_complete.toml` is already
complete) unless given `defaults="quick_start"`.

In the tables, *default* is the library default (what a key takes when neither a file nor the
quick start sets it) and *quick start* the value the quick start gives it, where it sets one.
"""


def _cell(text: str) -> str:
    return " ".join(str(text).split()).replace("|", "\\|")


def _value(value: Any) -> str:
    """A default written as in TOML: strings quoted, lists bracketed, tables inline."""
    if value is None:
        return "unset"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, tuple | list):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        from eorinfer.config.core import to_dict

        value = to_dict(value)
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{k} = {_value(v)}" for k, v in value.items()) + "}"
    return repr(value)


def _default(f: dataclasses.Field) -> Any:
    if f.default_factory is not dataclasses.MISSING:
        return f.default_factory()
    return None if f.default is dataclasses.MISSING else f.default


_LONG = 60
"""A quick-start value longer than this (characters) is listed after the tables instead."""


def _quick(path: tuple[str, ...], long: list[str]) -> str:
    """The quick start's value of a key, or a pointer to the list of long values."""
    node: Any = QUICK_START
    for part in path:
        if not isinstance(node, Mapping) or part not in node:
            return ""
        node = node[part]
    text = _value(node)
    if len(text) <= _LONG or not isinstance(node, Mapping):
        return text
    dotted = ".".join(path)
    long += [f"- `{dotted}.{k}` = `{_value(v)}`" for k, v in node.items()]
    return "see [below](#quick-start-tables)"


def _rows(cls: type, path: tuple[str, ...],
          long: list[str]) -> tuple[list[str], list[tuple[type, tuple]]]:
    """The table rows of one section and the sub-sections it holds."""
    hints = typing.get_type_hints(cls)
    rows, subs = [], []
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        key = (*path, f.name)
        if dataclasses.is_dataclass(tp):
            subs.append((tp, key))
            continue
        meta = f.metadata
        default = _default(f)
        shown = "required" if default is None and f.default is dataclasses.MISSING \
            and f.default_factory is dataclasses.MISSING else _value(default)
        rows.append(f"| `{'.'.join(key)}` | {_cell(_describe(tp))} | {_cell(shown)} | "
                    f"{_cell(_quick(key, long))} | {_cell(meta.get('unit', ''))} | "
                    f"{_cell(meta.get('doc', ''))} |")
    return rows, subs


def _section(cls: type, path: tuple[str, ...], long: list[str]) -> list[str]:
    rows, subs = _rows(cls, path, long)
    title = f"[{'.'.join(path)}]" if path else "top level"
    doc = (cls.__doc__ or "").strip().split("\n\n")[0]
    out = [f"## `{title}`" if path else "## Top level", "", _cell(doc), ""] if rows else []
    if rows:
        out += ["| key | type | default | quick start | unit | meaning |",
                "|---|---|---|---|---|---|", *rows, ""]
    for sub, key in subs:
        out += _section(sub, key, long)
    return out


def reference_markdown() -> str:
    """The whole configuration reference (the text of ``docs/configuration.md``).

    Returns
    -------
    str
        Markdown: :data:`HEADER`, then one table per section of
        :class:`~eorinfer.config.AnalysisConfig` (nested sections after their parent), the
        keys of one prior (``[priors.<name>]``), then the quick start's long tables (its
        priors) entry by entry.
    """
    from eorinfer.config import AnalysisConfig
    from eorinfer.config.inference import PriorSpec

    long: list[str] = []
    lines = [HEADER]
    lines += _section(AnalysisConfig, (), long)
    prior_rows, _ = _rows(PriorSpec, ("priors", "<name>"), long)
    lines += ["## `[priors.<name>]`", "",
              "One prior per parameter (21 cm parameters by name, foreground coefficients "
              "a0, a1, ... or the group `[priors.foreground]`); `[compare.priors.<model>."
              "<name>]` takes the same keys.", "",
              "| key | type | default | quick start | unit | meaning |",
              "|---|---|---|---|---|---|", *prior_rows, ""]
    lines += ["## Quick-start tables", "",
              "The quick start's values too long for the tables above, entry by entry (a file "
              "that gives one of these entries replaces it whole).", "", *long, ""]
    return "\n".join(lines).rstrip("\n") + "\n"
