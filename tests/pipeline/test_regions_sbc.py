"""Simulation-based calibration of the regions foreground (#25 item 3).

Two routes: ``eorinfer sbc`` / :func:`eorinfer.pipeline.sbc.sbc_from_config`, whose draws take
the 21 cm amplitude and the region indices beta_r from their priors and evaluate the foreground
through the instrument's beam-weighted templates
(:func:`eorinfer.pipeline.sbc.regions_sbc_problem`); and the Python route
:func:`eorinfer.pipeline.sbc.sbc_of_problem`, which takes the configuration's problem as it is
and simulates each draw through the problem's own sky model.
"""

from __future__ import annotations

import dataclasses
import json
import time

import numpy as np
import pytest

from eorinfer.config import config_from_dict

TRUTH = {"A": -150.0, "nu0": 75.0, "sigma": 10.0, "b": 0.0}
PRIORS = {"A": {"dist": "uniform", "min": -400.0, "max": 0.0},
          **{k: {"dist": "fixed", "value": v} for k, v in TRUTH.items() if k != "A"}}
TINY_DYNESTY = {"nlive": 50, "sample": "rslice", "dlogz": 1.0}


def _two_index_map(tmp_path):
    """An nside-8 index map with two values (-2.6 on the fainter half, -2.5 on the brighter)."""
    import healpy as hp

    from eorinfer.config.simulate import SkyConfig
    from eorinfer.sky import make_sky

    sky = make_sky(SkyConfig(nside=8))
    order = np.argsort(sky.t_ref_k, kind="stable")
    alpha = np.full(sky.npix, -2.6)
    alpha[order[sky.npix // 2:]] = -2.5
    path = tmp_path / "two.fits"
    hp.write_map(str(path), alpha, coord="C", dtype=np.float64)
    return path


def _two_region_cfg(tmp_path, step_mhz=5.0, **extra):
    return config_from_dict({
        "sky": {"nside": 8, "index_map": str(_two_index_map(tmp_path))},
        "beam": {"kind": "gaussian", "width_index": 0.5}, "freqs": {"step_mhz": step_mhz},
        "noise": {"sigma_k": 0.01}, "signal": {"model": "gaussian", "params": TRUTH},
        "foreground": {"model": "regions", "regions": 2}, "priors": PRIORS, **extra})


TOML = ('[beam]\nkind = "gaussian"\n[noise]\neta_max = 2.5\n[sky]\nnside = 8\n'
        '[freqs]\nstep_mhz = 10.0\n[signal]\nmodel = "gaussian"\n'
        '[signal.params]\nA = -150.0\nnu0 = 75.0\nsigma = 10.0\nb = 0.0\n'
        '[priors.A]\ndist = "uniform"\nmin = -400.0\nmax = 0.0\n'
        '[priors.nu0]\ndist = "fixed"\nvalue = 75.0\n[priors.sigma]\ndist = "fixed"\n'
        'value = 10.0\n[priors.b]\ndist = "fixed"\nvalue = 0.0\n'
        '[foreground]\nmodel = "regions"\n')


def test_cli_sbc_runs_with_the_regions_foreground(tmp_path, capsys):
    """The smallest size (nside 8, 7 channels, one region, one draw): exit 0, A and
    beta_1 ranked, a verdict in --json and the regions caveat in sbc.md."""
    from eorinfer.cli import main

    (tmp_path / "fit.toml").write_text(TOML)
    out = tmp_path / "sbc"
    rc = main(["sbc", str(tmp_path / "fit.toml"), "--set", "sbc.n=1", "--set", "sbc.n_post=10",
               "--set", 'sbc.samplers=["dynesty"]', "--set", "sbc.sampler.dynesty.nlive=20",
               "--set", "sbc.sampler.dynesty.dlogz=2.0", "--out", str(out), "--no-plots",
               "--quiet", "--json"])
    assert rc == 0
    got = json.loads(capsys.readouterr().out)
    assert got["verdict"]["verdict"] in {"pass", "fail"}
    assert got["n_skipped"] == {"dynesty": 0}
    rows = {r["parameter"]: r for r in got["rows"]}
    assert set(rows) == {"A", "beta_1"} and rows["beta_1"]["n_draws"] == 1
    assert "index region(s) through the beam" in (out / "sbc.md").read_text()


def test_regions_draws_take_the_indices_from_their_priors(tmp_path):
    """Each draw's data is the templates' T_fg at the drawn (beta_1, beta_2) plus the drawn
    signal plus noise: the noiseless part equals the sky model at the truth to 1e-7 K (noise
    sd 1e-9 K)."""
    from eorinfer.pipeline.sbc import regions_sbc_problem

    cfg = _two_region_cfg(tmp_path, step_mhz=10.0)
    prob = regions_sbc_problem(cfg)
    assert prob.param_names == ("A", "beta_1", "beta_2")
    rng = np.random.default_rng(3)
    thetas = np.array([prob.draw_prior(rng) for _ in range(200)])
    assert np.all((thetas[:, 1:] > 2.3) & (thetas[:, 1:] < 2.8))  # BETA_PRIOR
    assert abs(thetas[:, 1].mean() - 2.55) < 0.03  # uniform on (2.3, 2.8): sd 0.144 / sqrt(200)
    problem = prob.simulate(thetas[0], np.random.default_rng(4))
    model = problem.sky_model(problem.priors.full(thetas[0]))
    resid = (problem.data.t_k - model) / problem.data.sigma_k
    assert abs(resid.mean()) < 1.5 and 0.2 < resid.std() < 2.5  # 7 unit-normal channels
    quiet = dataclasses.replace(cfg, noise=dataclasses.replace(cfg.noise, sigma_k=1e-9))
    exact = regions_sbc_problem(quiet).simulate(thetas[0], np.random.default_rng(4))
    assert np.allclose(exact.data.t_k, model, rtol=0, atol=1e-7)


def test_lst_resolved_regions_draws_use_each_bins_templates(tmp_path):
    """K = 2 LST bins: each bin has its own drawn indices beta_<r>_lst<k>, and the data are
    each bin's templates at them plus the signal: with 1e-9 K noise chi^2 at the truth is that
    of the noise (14 channels), while moving one index by 1e-5 costs chi^2 > 1e6."""
    from eorinfer.pipeline.sbc import regions_sbc_problem

    cfg = _two_region_cfg(tmp_path, step_mhz=10.0, noise={"sigma_k": 1e-9},
                          likelihood={"lst_bins": 2}, observation={"lst_bins": 2})
    prob = regions_sbc_problem(cfg)
    assert prob.param_names == ("A", "beta_1_lst0", "beta_2_lst0", "beta_1_lst1",
                                "beta_2_lst1")
    rng = np.random.default_rng(6)
    theta = prob.draw_prior(rng)
    problem = prob.simulate(theta, rng)
    assert problem.data.t_k.shape == (2, 7)
    const = -np.sum(np.log(np.sqrt(2 * np.pi) * np.asarray(problem.data.sigma_k)))

    def chi2(th):
        return -2.0 * (problem.likelihood.log_likelihood(problem.priors.full(th)) - const)

    assert chi2(theta) < 14 + 6 * np.sqrt(28)
    moved = theta.copy()
    moved[3] += 1e-5
    assert chi2(moved) > 1e6


def test_marginalised_free_amplitudes_are_drawn_from_their_prior(tmp_path):
    """Free amplitudes integrated out: the fit ranks A and the betas only; the data's
    noiseless foreground is sum_r a_r column_r + c with a_r from Normal(1, 0.1)
    (sbc.foreground = "prior"), or a_r = 1 ("fixed")."""
    from eorinfer.foreground.regions import RegionsBasis
    from eorinfer.pipeline.assemble_regions import region_templates
    from eorinfer.pipeline.sbc import regions_sbc_problem

    fg = {"model": "regions", "regions": 2, "regions_amplitude": "free"}
    cfg = _two_region_cfg(tmp_path, step_mhz=10.0, foreground=fg,
                          likelihood={"marginalise_foreground": True})
    cfg = dataclasses.replace(cfg, noise=dataclasses.replace(cfg.noise, sigma_k=1e-9))
    basis = RegionsBasis(region_templates(cfg, cfg.freqs.grid()), free_amplitude=True)
    amps = []
    for mode in ("prior", "fixed"):
        c = dataclasses.replace(cfg, sbc=dataclasses.replace(cfg.sbc, foreground=mode))
        prob = regions_sbc_problem(c)
        assert prob.param_names == ("A", "beta_1", "beta_2")
        rng = np.random.default_rng(5)
        for _ in range(40 if mode == "prior" else 3):
            theta = prob.draw_prior(rng)
            problem = prob.simulate(theta, rng)
            assert problem.marginalised
            cols = basis.columns(theta[1:])  # (2, n_freq)
            signal_k = problem.sky_model.signal_k(problem.priors.full(theta)[None, :4])[0]
            fg_k = problem.data.t_k - signal_k - basis.offset_k
            a, *_ = np.linalg.lstsq(cols.T, fg_k, rcond=None)
            assert np.allclose(cols.T @ a, fg_k, rtol=1e-9, atol=1e-6)
            amps.append((mode, a))
    prior = np.array([a for m, a in amps if m == "prior"])
    assert abs(prior.mean() - 1.0) < 0.05 and 0.06 < prior.std() < 0.14
    assert np.allclose([a for m, a in amps if m == "fixed"], 1.0, atol=1e-6)


def test_python_route_rebuilds_marginalised_free_amplitudes(tmp_path):
    """problem_sbc on a free-amplitude problem: each draw's likelihood is the one
    build_problem makes on the same spectrum (RegionsAmplitudeLikelihood), to 1e-10."""
    from eorinfer.pipeline.problem import Problem, build_problem
    from eorinfer.pipeline.sbc import problem_sbc

    fg = {"model": "regions", "regions": 2, "regions_amplitude": "free"}
    cfg = _two_region_cfg(tmp_path, step_mhz=10.0, foreground=fg,
                          likelihood={"marginalise_foreground": True})
    prob = Problem.from_config(cfg)
    rng = np.random.default_rng(8)
    sbc = problem_sbc(prob, lambda params, r: prob.data.t_k + 0.01 * r.standard_normal(
        prob.data.t_k.size))
    drawn = sbc.simulate(sbc.draw_prior(rng), rng)
    ref = build_problem(cfg, drawn.data)
    thetas = prob.priors.full(prob.priors.sample(5, rng))
    assert drawn.likelihood.param_names == ref.likelihood.param_names == ("A", "nu0", "sigma",
                                                                          "b", "beta_1",
                                                                          "beta_2")
    assert np.allclose(drawn.likelihood.log_likelihood(thetas),
                       ref.likelihood.log_likelihood(thetas), rtol=0, atol=1e-10)
    assert not np.allclose(drawn.likelihood.log_likelihood(thetas),
                           prob.likelihood.log_likelihood(thetas))


@pytest.mark.slow
def test_eorinfer_sbc_regions_passes_and_detects_mis_scaled_noise(tmp_path):
    """N = 2 regions, 7 channels, noise 10 mK, tiny dynesty (nlive 50): 30 draws with the true
    likelihood pass; the same truths and data fitted with the noise sd halved (posteriors too
    narrow) fail. About 2 x 80 s on the shared machine."""
    from eorinfer.pipeline.problem import build_problem
    from eorinfer.pipeline.sbc import (
        SbcProblem,
        regions_sbc_problem,
        sbc_from_config,
        sbc_sampler,
        sbc_study,
    )

    sbc = {"n": 30, "n_post": 20, "samplers": ["dynesty"], "sampler": {"dynesty": TINY_DYNESTY}}
    cfg = _two_region_cfg(tmp_path, step_mhz=10.0, sbc=sbc)
    t0 = time.perf_counter()
    good = sbc_from_config(cfg, tmp_path / "good", progress=False, plots=False)
    wall = [time.perf_counter() - t0]
    assert good["n_skipped"] == {"dynesty": 0}
    assert good["verdict"]["verdict"] == "pass", good["verdict"]["flagged"]
    assert {r["parameter"] for r in good["rows"]} == {"A", "beta_1", "beta_2"}

    true = regions_sbc_problem(cfg)
    mis = dataclasses.replace(cfg, noise=dataclasses.replace(cfg.noise, sigma_k=0.005))
    wrong = SbcProblem(true.draw_prior,
                       lambda theta, rng: build_problem(mis, true.simulate(theta, rng).data),
                       true.param_names)
    bad = sbc_study(wrong, {"dynesty": sbc_sampler("dynesty", cfg)}, 30, cfg.sbc.seed, None,
                    n_post=20, plots=False)
    wall.append(time.perf_counter() - t0 - wall[0])
    assert bad["verdict"]["verdict"] == "fail"
    # under-coverage: the Clopper-Pearson interval of the 68 % coverage lies below nominal
    low = [r["parameter"] for r in bad["verdict"]["rows"] if r["ci_68"][1] < r["nominal_68"]]
    assert low, bad["verdict"]["rows"]
    for name, out, w in (("true", good, wall[0]), ("sigma / 2", bad, wall[1])):
        print(f"SBC regions, {name}: {out['verdict']['verdict']} in {w:.0f} s; " + "; ".join(
            f"{r['parameter']}: ECDF tail p {r['ecdf_min_tail_p']:.3g}, cov68 "
            f"{r['coverage_68']:.2f} (nominal {r['nominal_68']:.2f}, CI {r['ci_68'][0]:.2f}-"
            f"{r['ci_68'][1]:.2f})" for r in out["verdict"]["rows"]) + "; rank p " + ", ".join(
            f"{r['rank_uniform_p']:.2f}" for r in out["rows"]))


@pytest.mark.slow
def test_eorinfer_sbc_regions_free_amplitudes_marginalised_passes(tmp_path):
    """The slow setting above with free amplitudes integrated out (Normal(1, 0.1) priors, drawn
    from them for every draw): 30 draws pass, A and both indices ranked."""
    from eorinfer.pipeline.sbc import sbc_from_config

    sbc = {"n": 30, "n_post": 20, "samplers": ["dynesty"], "sampler": {"dynesty": TINY_DYNESTY}}
    cfg = _two_region_cfg(tmp_path, step_mhz=10.0, sbc=sbc,
                          foreground={"model": "regions", "regions": 2,
                                      "regions_amplitude": "free"},
                          likelihood={"marginalise_foreground": True})
    t0 = time.perf_counter()
    out = sbc_from_config(cfg, tmp_path / "free", progress=False, plots=False)
    assert out["n_skipped"] == {"dynesty": 0}
    assert out["verdict"]["verdict"] == "pass", out["verdict"]["flagged"]
    assert {r["parameter"] for r in out["rows"]} == {"A", "beta_1", "beta_2"}
    print(f"SBC regions, free amplitudes marginalised: pass in {time.perf_counter() - t0:.0f} s; "
          + "; ".join(f"{r['parameter']}: ECDF tail p {r['ecdf_min_tail_p']:.3g}, cov68 "
                      f"{r['coverage_68']:.2f}" for r in out["verdict"]["rows"])
          + "; rank p " + ", ".join(f"{r['rank_uniform_p']:.2f}" for r in out["rows"]))


@pytest.mark.slow
def test_sbc_of_the_regions_problem_passes(tmp_path):
    """Two regions of a two-index sky (nside 8), A and beta_1, beta_2 drawn from their priors,
    noise 10 mK: 30 dynesty fits give ranks consistent with uniform (ECDF band and coverage),
    no draw skipped. About 3 min on the shared machine."""
    from eorinfer.pipeline.problem import Problem
    from eorinfer.pipeline.sbc import sbc_of_problem

    cfg = _two_region_cfg(tmp_path)
    prob = Problem.from_config(cfg)
    names, sky_model = prob.likelihood.param_names, prob.sky_model

    def simulate(params, rng):
        theta = np.array([params[n] for n in names])
        return sky_model(theta) + 0.01 * rng.standard_normal(prob.data.t_k.size)

    out = sbc_of_problem(prob, simulate, ["dynesty"], n=30, n_post=20, seed=11,
                         settings={"dynesty": TINY_DYNESTY})
    assert out["n_skipped"] == {"dynesty": 0}
    assert out["verdict"]["verdict"] == "pass", out["verdict"]["flagged"]
    assert {r["parameter"] for r in out["rows"]} == {"A", "beta_1", "beta_2"}
