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

MODEL = Path(__file__).resolve().parents[2] / "models" / "paper_example.toml"


@pytest.mark.slow
def test_paper_example_recovery(tmp_path, haslam_path):
    cfg = load_config(MODEL, ['beam.kind="gaussian"', "beam.theta_b_deg=15.0",
                              "noise.eta_max=2.5", "sampler.progress=false",
                              f'sky.map="{haslam_path}"', "sampler.emcee.max_wall_s=600"])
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
    # nothing silent: an emcee run cut by its wall-time limit says it is not converged, and
    # the samplers either agree in their MC errors or the disagreement is stated
    import json

    ver = json.loads((tmp_path / "verdicts.json").read_text())
    emcee_conv = ver["samplers"]["emcee"]["convergence"]
    assert ver["samplers"]["emcee"]["converged"] == (not emcee_conv["reasons"])
    assert emcee_conv["stopped_by"] in ("converged", "wall_time", "steps")
    if emcee_conv["stopped_by"] != "converged":
        assert not ver["samplers"]["emcee"]["converged"]
    # certified: every run converged, and emcee, dynesty and the referee agree pairwise in
    # their own MC errors (dynesty as 8 independent runs: a single run's errors are too
    # small here, docs/inference.md "Monte Carlo errors")
    assert ver["converged"], [ver["samplers"][n]["convergence"]["reasons"] for n in results]
    assert ver["agreement"]["verdict"] == "pass", ver["lines"]
    for name in ("emcee", "dynesty"):
        assert ver["referee"]["samplers"][name]["agreement"]["verdict"] == "pass", ver["lines"]
    # the two published tail figures, sd(dz_T) and P(dz_T > 2.2), agree within MC errors
    sd_dzt = ver["agreement"]["per_parameter"]["dzT"]
    assert abs(sd_dzt["z_sd"]) < ver["agreement"]["z_crit"], sd_dzt
    tails = {}
    for name, res in results.items():
        j = res.param_names.index("dzT")
        p = float(np.sum(res.weights[res.samples[:, j] > 2.2]) / np.sum(res.weights))
        ess = res.meta["convergence"]["per_parameter"]["dzT"]["ess_tail"]
        tails[name] = (p, np.sqrt(p * (1 - p) / ess))
    (pe, ee), (pd, ed) = tails["emcee"], tails["dynesty"]
    assert abs(pe - pd) < 4 * np.hypot(ee, ed), tails
    assert ver["referee"]["pareto_k"] < 0.7  # measured 0.36-0.51
    # the referee's ln Z agrees with dynesty's (measured 136.79-136.86 against 136.87-136.97,
    # +- 0.05)
    from eorinfer.products.result_io import read_result

    ref_result = read_result(tmp_path / "referee.nc")
    dyn = results["dynesty"]
    assert abs(ver["referee"]["logz"] - dyn.logz) < 4 * np.hypot(dyn.logzerr,
                                                                 ver["referee"]["logzerr"])
    # the power of the verdicts: a deliberately short emcee run (300 steps from the optimum,
    # ensemble moves only) is not converged and disagrees with the referee and with the
    # certified emcee run (measured on seed 42: J0, T0 and zT fail, means, quantiles and ECDF;
    # at 1000 steps it still fails against emcee but agrees with the referee within the
    # referee's larger errors, as an unbiased short run may)
    from eorinfer.inference.build import build_problem
    from eorinfer.inference.data import mock_data
    from eorinfer.results.agreement import compare_pair
    from eorinfer.samplers.emcee import EmceeSampler

    prob = build_problem(cfg, mock_data(cfg))
    short = EmceeSampler(walkers=32, steps=300, until_converged=False, start="optimum",
                         moves="de").run(prob.likelihood, prob.priors, seed=3)
    assert short.meta["converged"] is False
    assert compare_pair(short, ref_result)["verdict"] == "fail"
    assert compare_pair(short, results["emcee"])["verdict"] == "fail"
