"""The sensitivity constraint of the weight design and the exact noise in design.nc."""

from __future__ import annotations

import json

import numpy as np
import pytest

from eorinfer.cli import main
from eorinfer.config import load_config
from eorinfer.design import exact_noise as xn
from eorinfer.design.layouts import make_layout
from eorinfer.design.optimise import SensitivityConstraint
from eorinfer.design.run import weight_change
from eorinfer.errors import ConfigError
from eorinfer.pipeline.assemble_design import noise_inputs, run_design
from eorinfer.products.design import read_design, write_design

# 7 x 7 at 1.5 m, 50-54 MHz (d ~ lambda / 4, a 9 m aperture): a 10 deg beam needs
# cancellation here, so without the constraint the optimiser lands on superdirective weights
SMALL = ["freqs.start_mhz=50.0", "freqs.stop_mhz=54.0", "array.size=7", "design.nside=16",
         "design.theta_b_deg=10.0",
         "beam.element='dipole'", "beam.height_m=1.0", "design.workers=1",
         "prune.strategy='greedy'", "sky.nside=16"]


def _cfg(*extra: str):
    return load_config(None, SMALL + list(extra))


@pytest.fixture(scope="module")
def designs():
    free = run_design(_cfg("design.min_sky_efficiency=0.0"))
    held = run_design(_cfg("design.min_sky_efficiency=0.3"))
    return free, held


def test_unconstrained_design_is_superdirective_and_the_constraint_fixes_it(designs):
    free, held = designs
    assert np.min(free.sky_efficiency) < 1e-2
    assert np.all(held.sky_efficiency >= 0.3 * (1 - 1e-3))
    # the Appendix does not see the difference; the exact noise factor does
    assert np.max(free.noise_factor) > 3 * np.max(held.noise_factor)
    assert np.max(free.noise_factor) > 5 * np.max(free.eta_max)


def test_product_noise_matches_an_independent_recomputation(designs):
    _, held = designs
    cfg = _cfg("design.min_sky_efficiency=0.3")
    layout = make_layout(cfg.array)
    # one covariance per LST bin (the default exact noise is that of the 24 h average)
    cov = xn.sky_covariance_for(noise_inputs(cfg), layout,
                               held.freq_mhz, n_lst=cfg.design.noise_lst_bins)
    t_rcv = xn.receiver_temperature(cfg.noise.receiver_temperature_k, held.freq_mhz)
    kp = layout.p[:, None] - layout.p[None, :] + 6
    kq = layout.q[:, None] - layout.q[None, :] + 6
    q_mat = np.zeros((held.freq_mhz.size, 49, 49))
    from eorinfer.design.correlation import correlation_weights

    for i, w in enumerate(held.weights):
        q_mat[i] = correlation_weights(layout.p, layout.q, w, held.kept)
    per_lst = [xn.exact_noise_matrix(held.weights, c[:, kp, kq], t_rcv, q_mat) for c in cov]
    e_sky = np.mean([b.e_sky for b in per_lst], axis=0)  # the day means
    variance = np.mean([b.variance for b in per_lst], axis=0)
    t_ant = np.mean([b.t_ant_k for b in per_lst], axis=0)
    np.testing.assert_allclose(held.noise_factor, np.sqrt(variance) / e_sky, rtol=1e-8)
    np.testing.assert_allclose(held.sky_efficiency, e_sky / (per_lst[0].sum_w2 * t_ant),
                               rtol=1e-8)
    np.testing.assert_allclose(held.receiver_temperature_k, 250.0)


def test_design_nc_round_trip_keeps_the_exact_noise(tmp_path, designs):
    _, held = designs
    back = read_design(write_design(held, tmp_path / "design.nc"))
    for name in ("sky_efficiency", "noise_factor", "noise_factor_dbf", "t_ant_k",
                 "weight_change", "eta_max"):
        np.testing.assert_allclose(getattr(back, name), getattr(held, name))


def test_sensitivity_constraint_gradient():
    cfg = _cfg()
    layout = make_layout(cfg.array)
    cov = xn.sky_covariance_for(noise_inputs(cfg), layout, [52.0])
    kp = layout.p[:, None] - layout.p[None, :] + 6
    kq = layout.q[:, None] - layout.q[None, :] + 6
    con = SensitivityConstraint.from_covariance(layout, cov[0][kp, kq], 0.3)
    rng = np.random.default_rng(2)
    theta = rng.normal(0, 0.5, layout.n_free)
    le, g = con.log_grad(theta)
    h = 1e-6
    num = np.array([(con.log_grad(theta + h * e)[0] - con.log_grad(theta - h * e)[0]) / (2 * h)
                    for e in np.eye(layout.n_free)])
    np.testing.assert_allclose(g, num, rtol=1e-5, atol=1e-8)
    assert np.isclose(np.exp(le), con.efficiency(theta))


def test_weight_change_metric():
    w = np.array([[1.0, 0.0], [2.0, 0.0], [1.0, 1.0]])
    np.testing.assert_allclose(weight_change(w), [0.0, 0.0, np.sqrt((1 - 2**-0.5) ** 2 + 0.5)])


def test_sensitivity_summary_names_the_channels(designs):
    free, held = designs
    bad = xn.sensitivity_summary(free, 0.3, 10.0)
    assert not bad["ok"] and "min_sky_efficiency" in bad["warnings"][0]
    low = np.asarray(free.freq_mhz)[np.asarray(free.sky_efficiency) < 0.3]
    assert bad["low_efficiency_channels_mhz"] == low.tolist()
    assert all(f"{x:g}" in bad["warnings"][0] for x in low)
    good = xn.sensitivity_summary(held, 0.3, 10.0)
    assert good["ok"] and good["sky_efficiency_min"] >= 0.3 * (1 - 1e-3)


def test_cli_design_warns_in_console_and_json(tmp_path, capsys):
    args = ["design", "--out", str(tmp_path / "d"), "--no-plots", "--no-check"]
    for s in SMALL + ["design.min_sky_efficiency=0.0", "freqs.stop_mhz=51.0"]:
        args += ["--set", s]
    assert main(args) == 0
    err = capsys.readouterr().err
    assert "sensitivity, worst channel" in err
    assert "WARNING" not in err  # threshold 0: nothing to warn about
    args_json = [a if a != "design.min_sky_efficiency=0.0" else "design.min_sky_efficiency=0.0"
                 for a in args] + ["--json", "--force"]
    # same design, checked against a threshold: the warning shows in --json
    args_json[args_json.index("--out") + 1] = str(tmp_path / "e")
    args_json += ["--set", "design.max_weight_change=1e-9"]
    assert main(args_json) == 0
    out = json.loads(capsys.readouterr().out)
    sens = out["summary"]["sensitivity"]
    assert not sens["ok"] and "max_weight_change" in sens["warnings"][0]
    assert len(out["sky_efficiency"]) == 2 and len(out["noise_factor"]) == 2


def test_config_validation():
    with pytest.raises(ConfigError, match="receiver_temperature_k"):
        load_config(None, ["noise.receiver_temperature_k=-3.0"])
    with pytest.raises(ConfigError, match="receiver_temperature_k"):
        load_config(None, ["noise.receiver_temperature_k=[[80, 10], [60, 20]]"])
    cfg = load_config(None, ["noise.receiver_temperature_k=[[50, 300], [110, 150]]"])
    assert cfg.noise.receiver_temperature_k == ((50.0, 300.0), (110.0, 150.0))
    with pytest.raises(ConfigError, match="radiometer"):
        load_config(None, ["noise.radiometer='approx'"])
    with pytest.raises(ConfigError, match="min_sky_efficiency"):
        load_config(None, ["design.min_sky_efficiency=-1.0"])


def test_joint_coupling_keeps_the_constraint():
    prod = run_design(_cfg("design.coupling='joint'", "design.joint_degree=2",
                           "design.min_sky_efficiency=0.3"))
    assert prod.optimizer == "fast/joint"
    assert np.all(prod.sky_efficiency >= 0.3 * (1 - 1e-2))
