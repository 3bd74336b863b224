"""One owner for prune -> eta_max -> exact noise: `eorinfer run` prunes once."""

from __future__ import annotations

import numpy as np
import pytest

import eorinfer.design.pruned as pruned_mod
from eorinfer.config import load_config
from eorinfer.design.exact_noise import exact_noise_for, receiver_temperature, sky_covariance_for
from eorinfer.design.noise import eta_max
from eorinfer.design.pruned import PruneSpec
from eorinfer.design.pruning import prune
from eorinfer.pipeline.assemble_design import noise_inputs, prune_design, run_design
from eorinfer.pipeline.defaults import default_config
from eorinfer.pipeline.run import run_pipeline
from eorinfer.products.design import read_design, write_design

SMALL = ["freqs.start_mhz=60.0", "freqs.stop_mhz=64.0", "freqs.step_mhz=2.0", "array.size=5",
         "design.nside=8", "sky.nside=8", "beam.element='dipole'", "beam.height_m=1.0",
         "design.workers=1", "prune.strategy='greedy'"]


@pytest.fixture
def count_prune(monkeypatch):
    calls = []

    def counted(*args, **kwargs):
        calls.append(kwargs.get("strategy", args[2] if len(args) > 2 else None))
        return prune(*args, **kwargs)

    monkeypatch.setattr(pruned_mod, "prune", counted)
    return calls


def test_run_prunes_once_when_it_designs(tmp_path, count_prune):
    cfg = default_config([*SMALL, "run.stages=['design', 'prune']"])
    res = run_pipeline(cfg, tmp_path / "run", progress=False)
    assert len(count_prune) == 1  # the design stage pruned; the prune stage found its stamp
    pr = res["summaries"]["prune"]
    assert pr["pruned_now"] is False and pr["strategy"] == "greedy"
    design = read_design(tmp_path / "run" / "design.nc")
    pruned = read_design(tmp_path / "run" / "design_pruned.nc")
    np.testing.assert_array_equal(pruned.kept, design.kept)
    assert 0 < pr["n_kept"] < 25 and pr["n_kept"] == int(design.kept.sum())
    np.testing.assert_allclose(pruned.noise_factor, design.noise_factor, rtol=0)


def test_run_prunes_a_given_design_once(tmp_path, count_prune):
    product = run_design(load_config(None, [*SMALL, "prune.strategy='none'"]))
    assert count_prune == [] and product.kept.all()
    given = write_design(product, tmp_path / "given.nc")
    run = default_config([*SMALL, f"design.file={given}", "run.stages=['design', 'prune']"])
    res = run_pipeline(run, tmp_path / "run", progress=False)
    assert count_prune == ["greedy"]
    assert res["summaries"]["prune"]["pruned_now"] is True
    assert res["summaries"]["prune"]["n_kept"] < 25


def test_prune_design_against_the_pieces(count_prune):
    """Kept set, eta_max and exact noise equal the pruning, noise and exact-noise modules."""
    cfg = load_config(None, SMALL)
    design = run_design(cfg)
    res = prune(design.p, design.q, "greedy", order=cfg.prune.order, weights=design.weights,
                seed=cfg.prune.seed)
    out = prune_design(cfg, design.replace(settings={}))
    np.testing.assert_array_equal(out.product.kept, res.kept)
    np.testing.assert_allclose(out.product.eta_max,
                               eta_max(design.p, design.q, design.weights, res.kept), rtol=1e-12)
    # the day mean over design.noise_lst_bins LSTs (the default exact noise of a 24 h average)
    cov = sky_covariance_for(noise_inputs(cfg),
                             design, design.freq_mhz, n_lst=cfg.design.noise_lst_bins)
    t_rcv = receiver_temperature(cfg.noise.receiver_temperature_k, design.freq_mhz)
    exact = exact_noise_for(design, design.weights, res.kept, cov, t_rcv, "correlation")
    np.testing.assert_allclose(out.product.noise_factor, exact.noise_factor, rtol=1e-12)
    # the product carries the stamp: the same inputs reuse it, other settings prune again
    n = len(count_prune)
    again = prune_design(cfg, out.product)
    assert again.reused and again.product is out.product and len(count_prune) == n
    other = prune_design(cfg, out.product, PruneSpec("search", seed=1))
    assert not other.reused and len(count_prune) == n + 1
    assert other.product.kept.sum() <= out.product.kept.sum()  # search never keeps more
