"""Names moved by the restructuring keep working from their old module, with a warning."""

from __future__ import annotations

import importlib

import pytest

MOVED = [
    ("eorinfer.pipeline.tolerance", "InstrumentErrors", "eorinfer.beam.antenna_errors"),
    ("eorinfer.pipeline.tolerance", "pair_coupling", "eorinfer.beam.perturbed"),
    ("eorinfer.pipeline.tolerance", "gaussian_taper_design", "eorinfer.pipeline.tolerance_inputs"),
    ("eorinfer.pipeline.tolerance", "write_tolerance", "eorinfer.pipeline.tolerance_io"),
    ("eorinfer.pipeline.compare", "max_full_loglike", "eorinfer.inference.fitter"),
    ("eorinfer.pipeline.compare", "write_compare", "eorinfer.pipeline.compare_io"),
]


@pytest.mark.parametrize(("old", "name", "new"), MOVED)
def test_old_path_warns_and_gives_the_same_object(old, name, new):
    with pytest.warns(DeprecationWarning, match=f"moved to {new}.{name}"):
        obj = getattr(importlib.import_module(old), name)
    assert obj is getattr(importlib.import_module(new), name)


def test_other_missing_names_still_raise():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        importlib.import_module("eorinfer.pipeline.tolerance").nope  # noqa: B018
