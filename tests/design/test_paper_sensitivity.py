"""The paper example's designed weights are not superdirective and are smooth (slow)."""

from pathlib import Path

import numpy as np
import pytest

from eorinfer.config import load_config
from eorinfer.design.exact_noise import EFFICIENCY_RTOL, sensitivity_summary
from eorinfer.pipeline.assemble_design import element_beam, run_design

REPO = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def paper():
    pytest.importorskip("necpp")
    if not (REPO.parent / "shared" / "data" / "haslam408_nside64.fits").is_file():
        pytest.skip("shared Haslam map not found")
    cfg = load_config(REPO / "models" / "paper_example.toml")
    element = element_beam(cfg)
    return cfg, element, run_design(cfg, element=element)


def test_every_channel_above_the_threshold_and_no_jumps(paper):
    cfg, _, prod = paper
    eps_min = cfg.design.min_sky_efficiency
    assert eps_min > 0
    assert np.all(prod.sky_efficiency >= eps_min * (1 - EFFICIENCY_RTOL))
    assert np.all(prod.weight_change <= cfg.design.max_weight_change)
    assert sensitivity_summary(prod, eps_min, cfg.design.max_weight_change)["ok"]
    # not bought with cancellation: the exact noise stays near a single antenna's
    assert np.max(prod.noise_factor) < 1.5
    assert np.max(prod.max_dev_db) < -35.0


def test_the_old_unconstrained_design_was_superdirective(paper):
    cfg, element, _ = paper
    old = run_design(load_config(REPO / "models" / "paper_example.toml",
                                 ["design.min_sky_efficiency=0.0", "design.sweep='up'",
                                  "design.weight_smoothness=0.0"]), element=element)
    assert old.sky_efficiency[0] < 1e-8  # 50 MHz
    assert old.noise_factor[0] > 1e8 * old.eta_max[0]
    s = sensitivity_summary(old, cfg.design.min_sky_efficiency, cfg.design.max_weight_change)
    assert not s["ok"] and 50.0 in s["low_efficiency_channels_mhz"]
