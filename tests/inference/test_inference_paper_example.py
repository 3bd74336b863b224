"""The paper's example: degree-7 log-polynomial foreground, tanh signal, noise for 10 days.

The station beam needs a design product from ``eorinfer design``; here the target beam it is
designed for (a Gaussian, theta_b = 15 deg) stands in for it and eta_max = 2.5 (the paper's
largest value, at 50 MHz) is used in every channel.
"""

from pathlib import Path

import numpy as np
import pytest

from eorinfer.config import load_config
from eorinfer.inference.derived import trough
from eorinfer.pipeline.fit import fit
from eorinfer.pipeline.problem import make_signal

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
    from eorinfer.pipeline.observed_data import mock_data
    from eorinfer.pipeline.problem import build_problem
    from eorinfer.results.agreement import compare_pair
    from eorinfer.samplers.emcee import EmceeSampler

    prob = build_problem(cfg, mock_data(cfg))
    short = EmceeSampler(walkers=32, steps=300, until_converged=False, start="optimum",
                         moves="de").run(prob.likelihood, prob.priors, seed=3)
    assert short.meta["converged"] is False
    assert compare_pair(short, ref_result)["verdict"] == "fail"
    assert compare_pair(short, results["emcee"])["verdict"] == "fail"


@pytest.mark.slow
def test_the_referee_converges_on_the_designed_station_beam(tmp_path, haslam_path):
    """The paper example's own data (designed 13 x 13 station beam, not the stand-in).

    The earlier referee (one t per stage, untempered fits) ended NOT CONVERGED here: Kish ESS
    213-288, Pareto k 0.53-0.66. Its first stage's Kish ESS is a handful of draws (J0, zJ,
    dzJ and T0 nearly prior-wide, z_T and dz_T on a narrow ridge); the annealed fits lead
    the proposal onto the ridge. One run of 80000 draws here (12 seeds: Kish ESS 1866-4360,
    k 0.34-0.60). The paper example's own 4 runs x 40000 draws: ``eorinfer run
    models/paper_example.toml`` and ``benchmarks/calibrate_referee.py``.
    """
    from eorinfer.pipeline.observed_data import read_spectrum_data
    from eorinfer.pipeline.problem import build_problem
    from eorinfer.pipeline.run import run_pipeline
    from eorinfer.samplers.referee import ImportanceReferee

    # design.noise_lst_bins = 0: the reference below was computed on the data the 24 h
    # mean-sky noise made (the default is now the per-LST exact noise, which changes sigma by
    # 2-3 % and so the data and ln Z)
    cfg = load_config(MODEL, ["sampler.progress=false", f'sky.map="{haslam_path}"',
                              "run.stages=['design', 'prune', 'simulate', 'inject']",
                              "design.noise_lst_bins=0"])
    run_pipeline(cfg, tmp_path / "run", progress=False)
    problem = build_problem(cfg, read_spectrum_data(tmp_path / "run" / "data.nc", cfg))
    res = ImportanceReferee(n_draws=80000).run(problem.likelihood, problem.priors, seed=49)
    assert res.meta["converged"], res.meta["convergence"]["reasons"]
    assert res.meta["pareto_k"] < 0.7 and res.meta["kish_ess"] > 1000
    stages = res.meta["stages"]
    assert stages[0]["kish_ess"] < 50  # the first stage alone: the case the annealing is for
    betas = [s["fit_beta"] for s in stages]
    assert betas[0] == 0.0 and np.all(np.diff(betas) >= 0)
    # against a referee of 8 runs x 120000 draws on the same data: dz_T mean 1.718 (its error
    # 0.001), ln Z 176.112 +- 0.006
    j = res.param_names.index("dzT")
    assert abs(res.mean()[j] - 1.718) < 4 * np.hypot(res.meta["mcse"]["dzT"]["mean"], 0.001)
    assert abs(res.logz - 176.112) < 4 * np.hypot(res.logzerr, 0.006)
