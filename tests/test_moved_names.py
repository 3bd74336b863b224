"""Names moved by the 0.1 restructuring live only in their new modules since 0.2.0."""

from __future__ import annotations

import importlib

import pytest

MOVED = [
    ("eorinfer.pipeline.tolerance", "InstrumentErrors", "eorinfer.beam.antenna_errors"),
    ("eorinfer.pipeline.tolerance", "N_BASIS", "eorinfer.beam.antenna_errors"),
    ("eorinfer.pipeline.tolerance", "pattern_basis", "eorinfer.beam.antenna_errors"),
    ("eorinfer.pipeline.tolerance", "pair_coupling", "eorinfer.beam.perturbed"),
    ("eorinfer.pipeline.tolerance", "gaussian_taper_design", "eorinfer.pipeline.tolerance_inputs"),
    ("eorinfer.pipeline.tolerance", "write_tolerance", "eorinfer.pipeline.tolerance_io"),
    ("eorinfer.pipeline.compare", "max_full_loglike", "eorinfer.inference.fitter"),
    ("eorinfer.pipeline.compare", "write_compare", "eorinfer.pipeline.compare_io"),
    ("eorinfer.inference", "fit", "eorinfer.pipeline.fit"),
    # configuration -> design objects at the pipeline layer (#22 item 2)
    ("eorinfer.design.run", "run_design", "eorinfer.pipeline.assemble_design"),
    ("eorinfer.design.run", "check_design_matches", "eorinfer.pipeline.assemble_design"),
    ("eorinfer.design.run", "chromaticity_check", "eorinfer.pipeline.assemble_design"),
    ("eorinfer.design.pruned", "prune_design", "eorinfer.pipeline.assemble_design"),
    ("eorinfer.design.setup", "build_setup", "eorinfer.pipeline.assemble_design"),
    ("eorinfer.design.element", "element_beam", "eorinfer.pipeline.assemble_design"),
    ("eorinfer.beam.factory", "make_beam", "eorinfer.pipeline.assemble_design"),
    ("eorinfer.beam", "make_beam", "eorinfer.pipeline.assemble_design"),
    ("eorinfer.products.design", "check_design_for", "eorinfer.pipeline.assemble_design"),
    ("eorinfer.design.radiometer", "noise_factor_for", "eorinfer.pipeline.assemble_noise"),
    ("eorinfer.design.radiometer", "delta_rel_for", "eorinfer.pipeline.assemble_noise"),
    ("eorinfer.design.radiometer", "relative_noise", "eorinfer.pipeline.assemble_noise"),
    ("eorinfer.simulate", "simulate", "eorinfer.pipeline.assemble_simulate"),
]


@pytest.mark.parametrize(("old", "name", "new"), MOVED)
def test_the_old_path_is_gone_and_the_new_one_holds_the_name(old, name, new):
    with pytest.raises(AttributeError, match=f"no attribute '{name}'"):
        getattr(importlib.import_module(old), name)
    assert callable(getattr(importlib.import_module(new), name)) or name == "N_BASIS"
