import json

import numpy as np
import pytest

import eorinfer.design.channels as dchan
import eorinfer.design.run as drun
from eorinfer.cli import main
from eorinfer.config import load_config
from eorinfer.errors import ConfigError
from eorinfer.pipeline.assemble_design import check_design_matches, run_design
from eorinfer.products.design import read_design, write_design

SMALL = ["freqs.start_mhz=60.0", "freqs.stop_mhz=64.0", "array.size=5", "design.nside=8",
         "beam.element='dipole'", "beam.height_m=1.0", "design.workers=1",
         "prune.strategy='greedy'"]


def _cfg(*extra):
    return load_config(None, SMALL + list(extra))


def test_run_design_product_contract():
    cfg = _cfg()
    prod = run_design(cfg)
    assert prod.weights.shape == (5, 25)
    centre = np.nonzero((prod.p == 0) & (prod.q == 0))[0][0]
    np.testing.assert_allclose(prod.weights[:, centre], 1.0)  # w(0,0) = 1
    assert set(prod.p.tolist()) == {-2, -1, 0, 1, 2}
    assert np.all(np.isfinite(prod.objective)) and np.all(prod.max_dev_db < 0)
    assert prod.settings["quadrant_fold"] and prod.settings["n_free"] == 8
    assert "P(zenith)" in prod.settings["normalisation"]
    # pruning and eta_max come from the pruning / noise modules when present
    if np.any(np.isfinite(prod.eta_max)):
        assert prod.kept.sum() < 25 and np.all(prod.eta_max >= 1 / np.sqrt(prod.kept.sum()))


def test_fast_not_worse_than_pso_and_idft_through_run_design():
    fast = run_design(_cfg("design.coupling='independent'"))
    pso = run_design(_cfg("design.optimizer='pso'", "design.pso_iterations=30",
                          "design.pso_particles=12"))
    idft = run_design(_cfg("design.optimizer='idft'"))
    assert np.all(fast.objective <= pso.objective * (1 + 1e-9))
    assert np.all(pso.objective <= idft.objective * (1 + 1e-12))
    assert pso.optimizer == "pso" and fast.optimizer == "fast/independent"


def test_checkpoint_resume_skips_finished_channels(tmp_path, monkeypatch):
    cfg = _cfg("design.coupling='independent'")
    reference = run_design(cfg)
    real = dchan._fast_job
    calls = []

    def dying(*args):
        if len(calls) == 2:
            raise KeyboardInterrupt
        calls.append(args[1])
        return real(*args)

    monkeypatch.setattr(dchan, "_fast_job", dying)
    with pytest.raises(KeyboardInterrupt):
        run_design(cfg, outdir=tmp_path)
    assert (tmp_path / drun.CHECKPOINT).is_file()
    calls.clear()
    monkeypatch.setattr(dchan, "_fast_job", lambda *a: (calls.append(a[1]), real(*a))[1])
    resumed = run_design(cfg, outdir=tmp_path)
    assert calls == [62.0, 63.0, 64.0]  # 60 and 61 MHz came from the checkpoint
    np.testing.assert_allclose(resumed.weights, reference.weights, rtol=1e-12)
    # another configuration does not reuse the checkpoint
    calls.clear()
    run_design(_cfg("design.coupling='independent'", "design.theta_b_deg=20.0"),
               outdir=tmp_path)
    assert len(calls) == 5


def test_design_file_round_trip_and_mismatch(tmp_path):
    cfg = _cfg()
    prod = run_design(cfg)
    path = write_design(prod, tmp_path / "design.nc")
    back = read_design(path)
    np.testing.assert_allclose(back.weights, prod.weights)
    np.testing.assert_array_equal(back.p, prod.p)
    reuse = _cfg(f"design.file='{path}'")
    np.testing.assert_allclose(run_design(reuse).weights, prod.weights)
    with pytest.raises(ConfigError) as err:
        check_design_matches(back, _cfg("array.size=7"))
    assert err.value.field == "array.size"
    with pytest.raises(ConfigError) as err:
        check_design_matches(back, _cfg("array.spacing_m=2.0"))
    assert err.value.field == "array.spacing_m"
    with pytest.raises(ConfigError) as err:
        check_design_matches(back, _cfg("freqs.stop_mhz=70.0"))
    assert err.value.field == "freqs"
    with pytest.raises(ConfigError) as err:
        check_design_matches(back, _cfg("array.layout='grid_free'"))
    assert err.value.field == "array.layout"


def test_rotated_element_grid_free():
    cfg = _cfg("array.layout='grid_free'", "array.size=3", "array.element_rotation_deg=45.0")
    prod = run_design(cfg)
    assert not prod.settings["quadrant_fold"] and prod.settings["n_free"] == 8
    assert "rotated by 45" in prod.settings["element"]
    assert np.all(np.isfinite(prod.objective))


def test_cli_design_writes_product_and_figures(tmp_path, capsys):
    out = tmp_path / "d"
    args = ["design", "--out", str(out), "--json", "--no-check"]
    for s in SMALL:
        args += ["--set", s]
    assert main(args) == 0
    payload = json.loads(capsys.readouterr().out)
    for name in ("design.nc", "config_complete.toml", "weights.png", "beam_profiles.png",
                 "eta_max.png", "layout.png"):
        assert (out / name).is_file(), name
    assert payload["summary"]["n_channels"] == 5
    prod = read_design(out / "design.nc")
    assert prod.optimizer == "fast/warm_start" and prod.meta["config_hash"]
    assert main(["design", "--set", "array.size=4"]) == 2
    assert "array.size" in capsys.readouterr().err


def test_joint_coupling_gives_polynomial_weights_and_resumes(tmp_path):
    from eorinfer.design.joint import legendre_basis

    cfg = _cfg("design.coupling='joint'", "design.joint_degree=2")
    prod = run_design(cfg, outdir=tmp_path)
    assert prod.optimizer == "fast/joint" and prod.settings["joint"]["degree"] == 2
    basis = legendre_basis(prod.freq_mhz, 3)
    coef, *_ = np.linalg.lstsq(basis, prod.weights, rcond=None)
    np.testing.assert_allclose(basis @ coef, prod.weights, atol=1e-9)
    again = run_design(cfg, outdir=tmp_path)  # joint stage read back from the checkpoint
    assert again.settings["joint"] == {}
    np.testing.assert_allclose(again.weights, prod.weights)
