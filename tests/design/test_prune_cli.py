"""``eorinfer prune``: one JSON object, full coverage, files, and errors that name the problem."""

from __future__ import annotations

import json

import numpy as np
import pytest

from eorinfer.cli import main
from eorinfer.design.baselines import grid_indices
from eorinfer.design.noise import eta_max
from eorinfer.design.pruning import check_coverage
from eorinfer.pipeline.assemble_design import noise_inputs
from eorinfer.products.design import DesignProduct, read_design, write_design


def _run(capsys, argv):
    code = main(argv)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_prune_grid_13_json_has_at_most_37_with_full_coverage(capsys):
    code, out, _ = _run(capsys, ["prune", "--set", "array.size=13", "--json", "--set",
                                 "prune.strategy=search", "--set", "prune.search_attempts=1",
                                 "--set", "prune.search_iterations=200"])
    assert code == 0
    payload = json.loads(out)
    assert payload["grid"] == 13 and payload["n"] <= 37
    assert payload["n"] == len(payload["antennas"])
    assert payload["coverage_ok"] and payload["n_baselines"] == 313
    p, q = grid_indices(13)
    kept = np.zeros(169, bool)
    for a, b in payload["antennas"]:
        kept[(a + 6) * 13 + b + 6] = True
    assert check_coverage(p, q, kept)


def test_prune_greedy_paper_order(capsys):
    code, out, _ = _run(capsys, ["prune", "--set", "array.size=13", "--set",
                                 "prune.strategy=greedy", "--set", "prune.order=paper",
                                 "--json"])
    assert code == 0 and json.loads(out)["n"] == 37


@pytest.mark.parametrize("argv, needle", [
    (["--set", "array.size=12"], "array.size = 12"),
    (["--set", "array.size=1"], "array.size = 1"),
    (["--set", "prune.strategy=best"], "prune.strategy = 'best'"),
    (["--set", "prune.order=zigzag"], "prune.order = 'zigzag'"),
    (["--set", "array.size=7", "--set", "prune.strategy=budget"], "prune.budget"),
    (["--set", "array.size=7", "--set", "prune.strategy=budget", "--set", "prune.budget=10"],
     "at least 14"),
    (["--set", "array.size=7", "--set", "prune.budget=20"],
     "only with prune.strategy = 'budget'"),
    (["--design", "nonexistent.nc"], "does not exist"),
])
def test_bad_input_exits_2_naming_the_problem(capsys, argv, needle):
    code, out, err = _run(capsys, ["prune", *argv])
    assert code == 2 and out == ""
    assert needle in err


def test_budget_with_design_writes_pruned_design(tmp_path, capsys):
    p, q = grid_indices(5)
    freq = np.array([50.0, 80.0])
    w = np.exp(-(p**2 + q**2)[None, :] / np.array([[4.0], [8.0]]))
    product = DesignProduct(freq_mhz=freq, weights=w, x_m=1.5 * p, y_m=1.5 * q,
                            kept=np.ones(25, bool), eta_max=np.full(2, np.nan), p=p, q=q,
                            layout="grid", size=5, spacing_m=1.5)
    path = write_design(product, tmp_path / "design.nc")
    out_dir = tmp_path / "out"
    code, out, _ = _run(capsys, ["prune", "--design", str(path), "--set",
                                 "prune.strategy=budget", "--set", "prune.budget=14",
                                 "--set", "prune.search_attempts=0", "--json",
                                 "--out", str(out_dir)])
    assert code == 0
    payload = json.loads(out)
    assert payload["n"] == 14 and payload["weights"] == "design"
    pruned = read_design(out_dir / "design_pruned.nc")
    assert pruned.kept.sum() == 14 and check_coverage(p, q, pruned.kept)
    assert np.allclose(pruned.eta_max, eta_max(p, q, w, pruned.kept))
    assert payload["eta_max_worst"] == pytest.approx(pruned.eta_max.max(), rel=1e-12)
    # the exact noise is that of the new kept set, on the sky of the configuration prune ran:
    # without a file, the quick start
    from eorinfer.design import exact_noise as xn
    from eorinfer.pipeline.defaults import default_config

    cfg = default_config()
    # the default exact noise: the day mean over design.noise_lst_bins LSTs
    cov = xn.sky_covariance_for(noise_inputs(cfg), pruned, freq,
                                n_lst=cfg.design.noise_lst_bins)
    ex = xn.exact_noise_for(pruned, w, pruned.kept, cov, 250.0)
    assert np.allclose(pruned.noise_factor, ex.noise_factor, rtol=1e-10)
    assert payload["noise_factor_worst"] == pytest.approx(ex.noise_factor.max(), rel=1e-10)
    record = json.loads((out_dir / "prune.json").read_text())
    assert record["provenance"]["eorinfer_version"]
    assert (out_dir / "pruning.png").stat().st_size > 0
    assert (out_dir / "config_complete.toml").is_file()
