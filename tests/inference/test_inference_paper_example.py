"""The paper's example: degree-7 log-polynomial foreground, tanh signal, noise for 10 days.

The station beam needs a design product from ``eorinfer design``; here the target beam it is
designed for (a Gaussian, theta_b = 15 deg) stands in for it and eta_max = 2.5 (the paper's
largest value, at 50 MHz) is used in every channel.
"""

from pathlib import Path

import numpy as np
import pytest

from eorinfer.config import load_config
from eorinfer.inference.build import make_signal
from eorinfer.inference.derived import trough
from eorinfer.pipeline.fit import fit
from eorinfer.results.io import read_result

MODEL = Path(__file__).resolve().parents[2] / "models" / "paper_example.toml"


@pytest.mark.slow
def test_paper_example_recovery(tmp_path, haslam_path):
    cfg = load_config(MODEL, ['beam.kind="gaussian"', "beam.theta_b_deg=15.0",
                              "noise.eta_max=2.5", "sampler.progress=false",
                              f'sky.map="{haslam_path}"', "sampler.emcee.max_wall_s=900",
                              "sampler.emcee.steps=200000"])
    results = fit(cfg, "both", tmp_path, plots=True)
    sig = make_signal(cfg)
    truth_c = trough(sig, sig.theta_from(cfg.signal.params)[None, :])
    stats = {}
    for name, res in results.items():
        phi = res.equal_weight()
        full = np.tile(sig.theta_from(cfg.signal.params), (phi.shape[0], 1))
        idx = [sig.param_names.index(n) for n in res.param_names]
        full[:, idx] = phi
        nu_c, t_c = trough(sig, full)
        for q, true in (("nu_c", truth_c[0][0]), ("t_c", truth_c[1][0])):
            x = nu_c if q == "nu_c" else t_c
            assert abs(np.median(x) - true) < 2 * np.std(x), (name, q, np.median(x), true)
        stats[name] = (res.mean(), res.std())
    (me, se), (md, sd) = stats["emcee"], stats["dynesty"]
    assert np.all(np.abs(me - md) / np.sqrt(0.5 * (se**2 + sd**2)) < 0.5)
    for f in ("emcee.nc", "dynesty.nc", "referee.nc", "recovery.png", "corner_emcee.png",
              "comparison.csv", "verdicts.json"):
        assert (tmp_path / f).is_file()
    import json

    ver = json.loads((tmp_path / "verdicts.json").read_text())
    assert ver["referee"]["pareto_k"] < 0.7  # measured 0.37-0.49
    # the referee's ln Z agrees with dynesty's (measured 136.85-136.89 against 136.79 +- 0.11)
    dyn = results["dynesty"]
    assert abs(ver["referee"]["logz"] - dyn.logz) < 4 * np.hypot(dyn.logzerr,
                                                                 ver["referee"]["logzerr"])
    # certified: every run converged (emcee to its own verdict, not its wall-time cap) and
    # every pair agrees within the agreement verdict's MC-error tolerances (sd and 5 / 95 %
    # quantiles included)
    for name in ("emcee", "dynesty"):
        conv = ver["samplers"][name]["convergence"]
        assert ver["samplers"][name]["converged"], (name, conv["reasons"])
    assert ver["samplers"]["emcee"]["convergence"]["stopped_by"] == "converged"
    assert ver["referee"]["converged"], ver["referee"]["convergence"]["reasons"]
    assert ver["agreement"]["verdict"] == "pass", ver["agreement"]["failing"]
    for name in ("emcee", "dynesty"):
        verdict = ver["referee"]["samplers"][name]["agreement"]
        assert verdict["verdict"] == "pass", (name, verdict["failing"])
    # the plateau's tail mass P(dzT > 2.2): each sampler against the referee, in the MC error
    # of a proportion at each run's effective sample size
    ref = read_result(tmp_path / "referee.nc")
    p_ref, e_ref = _tail_mass(ref, ref.meta["kish_ess"])
    for name in ("emcee", "dynesty"):
        res = results[name]
        per = res.meta["convergence"]["per_parameter"]["dzT"]
        ess = res.meta["kish_ess"] if name == "dynesty" else per["ess_tail"]
        p, e = _tail_mass(res, ess)
        assert abs(p - p_ref) < 4 * np.hypot(e, e_ref), (name, p, p_ref)


def _tail_mass(res, ess, cut=2.2):
    """P(dzT > cut) and its MC error sqrt(p (1 - p) / ESS)."""
    j = res.param_names.index("dzT")
    p = float(np.sum(res.weights[res.samples[:, j] > cut]))
    return p, float(np.sqrt(max(p * (1 - p), 1e-12) / ess))
