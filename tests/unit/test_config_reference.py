"""docs/configuration.md is generated from the configuration classes and kept up to date."""

from __future__ import annotations

import dataclasses
import re
import typing
from pathlib import Path

from eorinfer.config import AnalysisConfig
from eorinfer.config.inference import PriorSpec
from eorinfer.config.reference import reference_markdown

DOC = Path(__file__).resolve().parents[2] / "docs" / "configuration.md"


def _leaf_fields(cls: type, prefix: str = "") -> dict[str, dataclasses.Field]:
    hints = typing.get_type_hints(cls)
    out: dict[str, dataclasses.Field] = {}
    for f in dataclasses.fields(cls):
        if dataclasses.is_dataclass(hints[f.name]):
            out.update(_leaf_fields(hints[f.name], f"{prefix}{f.name}."))
        else:
            out[f"{prefix}{f.name}"] = f
    return out


def _rows(text: str) -> dict[str, list[str]]:
    """Table rows by key: key -> [type, default, quick start, unit, meaning]."""
    rows = {}
    for line in text.splitlines():
        m = re.match(r"^\| `([^`]+)` \| (.*) \|$", line)
        if m:
            rows[m.group(1)] = [c.strip() for c in re.split(r"(?<!\\)\|", m.group(2))]
    return rows


def test_committed_reference_equals_a_fresh_generation():
    assert DOC.read_text(encoding="utf-8") == reference_markdown(), (
        "docs/configuration.md is out of date: run python docs/make_configuration.py")


def test_every_setting_has_one_documented_row():
    rows = _rows(reference_markdown())
    fields = _leaf_fields(AnalysisConfig)
    fields.update({f"priors.<name>.{k}": f for k, f in _leaf_fields(PriorSpec).items()})
    assert sorted(rows) == sorted(fields)
    undocumented = [k for k, row in rows.items() if not row[4]]
    assert undocumented == []
    for key, f in fields.items():  # the unit column is the field's own unit
        assert rows[key][3] == f.metadata.get("unit", ""), key


def test_rows_show_library_default_and_quick_start_value():
    rows = _rows(reference_markdown())
    assert rows["array.size"][1:4] == ["13", "7", ""]
    assert rows["likelihood.marginalise_foreground"][1:3] == ["false", "true"]
    assert rows["freqs.step_mhz"][1:4] == ["1.0", "1.0", "MHz"]
    assert rows["sky.map"][1:3] == ["unset", ""]  # the quick start leaves it to the library
    assert rows["beam.kind"][1:3] == ['"gaussian"', '"station"']
