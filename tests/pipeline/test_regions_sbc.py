"""Simulation-based calibration of the regions foreground through the Python route (#25 item 3).

``eorinfer sbc`` refuses the family (its draws project the simulated sky onto a foreground
family built from the name alone); :func:`eorinfer.pipeline.sbc.sbc_of_problem` takes the
configuration's problem as it is, and each draw simulates the data from the drawn 21 cm
amplitude and region indices through the problem's own sky model.
"""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.config import config_from_dict


@pytest.mark.slow
def test_sbc_of_the_regions_problem_passes(tmp_path):
    """Two regions of a two-index sky (nside 8), A and beta_1, beta_2 drawn from their priors,
    noise 10 mK: 30 dynesty fits give ranks consistent with uniform (ECDF band and coverage),
    no draw skipped. About 3 min on the shared machine."""
    import healpy as hp

    from eorinfer.config.simulate import SkyConfig
    from eorinfer.pipeline.problem import Problem
    from eorinfer.pipeline.sbc import sbc_of_problem
    from eorinfer.sky import make_sky

    sky = make_sky(SkyConfig(nside=8))
    order = np.argsort(sky.t_ref_k, kind="stable")
    alpha = np.full(sky.npix, -2.6)
    alpha[order[sky.npix // 2:]] = -2.5
    path = tmp_path / "two.fits"
    hp.write_map(str(path), alpha, coord="C", dtype=np.float64)
    truth = {"A": -150.0, "nu0": 75.0, "sigma": 10.0, "b": 0.0}
    cfg = config_from_dict({
        "sky": {"nside": 8, "index_map": str(path)},
        "beam": {"kind": "gaussian", "width_index": 0.5}, "freqs": {"step_mhz": 5.0},
        "noise": {"sigma_k": 0.01}, "signal": {"model": "gaussian", "params": truth},
        "foreground": {"model": "regions", "regions": 2},
        "priors": {"A": {"dist": "uniform", "min": -400.0, "max": 0.0},
                   **{k: {"dist": "fixed", "value": v} for k, v in truth.items() if k != "A"}}})
    prob = Problem.from_config(cfg)
    names, sky_model = prob.likelihood.param_names, prob.sky_model

    def simulate(params, rng):
        theta = np.array([params[n] for n in names])
        return sky_model(theta) + 0.01 * rng.standard_normal(prob.data.t_k.size)

    out = sbc_of_problem(prob, simulate, ["dynesty"], n=30, n_post=20, seed=11,
                         settings={"dynesty": {"nlive": 50, "sample": "rslice", "dlogz": 1.0}})
    assert out["n_skipped"] == {"dynesty": 0}
    assert out["verdict"]["verdict"] == "pass", out["verdict"]["flagged"]
    assert {r["parameter"] for r in out["rows"]} == {"A", "beta_1", "beta_2"}
