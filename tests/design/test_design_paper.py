"""The paper's worked example (slow): 13 x 13, d = 1.5 m, 50-110 MHz, theta_b = 15 deg, LPDA."""

from pathlib import Path

import numpy as np
import pytest

from eorinfer.config import load_config
from eorinfer.design.optimise import idft_guess, solve_channel, solve_sequence
from eorinfer.design.pso import PSO
from eorinfer.pipeline.assemble_design import build_setup, chromaticity_check
from eorinfer.products.design import DesignProduct

REPO = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def setup(haslam_path_module):
    pytest.importorskip("necpp")
    cfg = load_config(REPO / "models" / "paper_example.toml")
    return cfg, build_setup(cfg)


@pytest.fixture(scope="module")
def haslam_path_module():
    p = REPO.parent / "shared" / "data" / "haslam408_nside64.fits"
    if not p.is_file():
        pytest.skip("shared Haslam map not found")
    return p


def test_paper_example_counts(setup):
    cfg, s = setup
    assert s.freq_mhz.size == 61 and s.layout.n_free == 48 and s.layout.n_antennas == 169


def test_fast_objective_not_above_pso_on_every_channel(setup):
    cfg, s = setup
    worse = []
    for i, prob in enumerate(s.problems):
        pso = PSO(prob, n_particles=cfg.design.pso_particles).run(
            idft_guess(prob), cfg.design.pso_iterations, rng=i)
        fast = solve_channel(prob)
        if not fast.objective <= pso.objective:
            worse.append((s.freq_mhz[i], fast.objective, pso.objective))
    assert not worse, worse


def test_designed_beam_is_less_chromatic_than_the_element(setup):
    """The 24 h spectrum: degree-7 residual at the mK level, well below the element alone."""
    cfg, s = setup
    thetas = np.array([sol.theta for sol in solve_sequence(s.problems)])
    prod = DesignProduct(freq_mhz=s.freq_mhz, weights=s.layout.expand(thetas),
                         x_m=s.layout.x_m, y_m=s.layout.y_m,
                         kept=np.ones(s.layout.n_antennas, bool),
                         eta_max=np.full(s.freq_mhz.size, np.nan))
    res = chromaticity_check(cfg, prod, s.element)
    array7, elem7 = res["array"]["7"], res["element"]["7"]
    print(f"degree-7 rms: array {array7 * 1e3:.3f} mK, element {elem7 * 1e3:.3f} mK")
    assert array7 < 3e-3  # mK level
    assert array7 < 0.3 * elem7
