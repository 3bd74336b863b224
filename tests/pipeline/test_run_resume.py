"""eorinfer run up to the simulation with a reused design: resume, refusal, --force."""

from __future__ import annotations

import json

import numpy as np
import pytest

from eorinfer.design.layouts import grid_layout
from eorinfer.errors import ConfigError
from eorinfer.pipeline.defaults import default_config
from eorinfer.pipeline.run import run_pipeline
from eorinfer.products.design import DesignProduct, write_design

SMALL = ["freqs.step_mhz=3.0", "sky.nside=16", "array.size=5"]


@pytest.fixture
def given_design(tmp_path):
    cfg = default_config(SMALL)
    f = cfg.freqs.grid()
    lay = grid_layout(5, 1.5)
    w = np.exp(-(lay.p**2 + lay.q**2) / 8.0)[None, :] * np.ones((f.size, 1))
    prod = DesignProduct(freq_mhz=f, weights=w, x_m=lay.x_m, y_m=lay.y_m,
                         kept=np.ones(lay.n_antennas, bool), eta_max=np.full(f.size, np.nan),
                         p=lay.p, q=lay.q, layout="grid", size=5, spacing_m=1.5,
                         optimizer="test")
    return write_design(prod, tmp_path / "given.nc")


def _cfg(design, stages="['design', 'prune', 'simulate']", extra=()):
    return default_config([*SMALL, f"design.file={design}", f"run.stages={stages}", *extra])


def test_stages_resume_and_numbers(tmp_path, given_design):
    out = tmp_path / "run"
    res = run_pipeline(_cfg(given_design, "['design', 'prune']"), out, progress=False)
    assert list(res["stages"]) == ["design", "prune"]
    pr = res["summaries"]["prune"]
    # pruning keeps every baseline with fewer antennas; eta_max of the kept set >= 1/sqrt(N)
    assert pr["n_kept"] < 25 and pr["eta_max_first"] > 1 / np.sqrt(25)
    assert pr["delta_rel_max"] == pytest.approx(pr["eta_max_max"] / np.sqrt(3e6 * 864000))
    before = json.loads((out / "stages.json").read_text())
    # "interrupted" after prune: the same config with more stages resumes after prune
    lines = []
    res2 = run_pipeline(_cfg(given_design), out, log=lines.append)
    assert any("prune: done earlier" in s for s in lines)
    assert not any(s.startswith("[1/3] design: antenna") for s in lines)
    after = json.loads((out / "stages.json").read_text())
    assert after["stages"][:2] == before["stages"]  # finished stages are not lost or redone
    rms = res2["summaries"]["simulate"]["residual_rms_k"]
    # a higher degree always fits at least as well
    for lab in ("element", "array"):
        assert rms[lab]["7"] < rms[lab]["3"]
    assert (out / "spectrum_array.nc").is_file() and (out / "spectrum_element.nc").is_file()


def test_other_config_refused_then_forced(tmp_path, given_design):
    out = tmp_path / "run"
    run_pipeline(_cfg(given_design, "['design', 'prune']"), out, progress=False)
    other = _cfg(given_design, "['design', 'prune']", ["observation.integration_days=20.0"])
    with pytest.raises(ConfigError, match="--force"):
        run_pipeline(other, out, progress=False)
    res = run_pipeline(other, out, progress=False, force=True)
    assert res["summaries"]["prune"]["integration_days"] == 20.0
