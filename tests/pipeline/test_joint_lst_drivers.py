"""LST-resolved joint fits through the drivers: ``eorinfer run``, ``sbc``, ``tolerance`` and
the text format with an LST column (issue #25, item 1).

K >= 2 bins: the run's simulate stage makes K LST spectra, its inject stage adds the signal
and each bin's own noise, its fit is the joint one; a configuration that cannot work is
refused before any stage. K = 0 and 1 give the same fit bit for bit.
"""

from __future__ import annotations

import json
import time

import numpy as np
import pytest

from eorinfer.cli import main

TINY = ["freqs.step_mhz=5.0", "sky.nside=8", "array.size=5", "design.nside=8",
        "design.theta_b_deg=30.0", "foreground.model=linlog", "foreground.degree=4",
        "sampler.progress=false", "sampler.emcee.walkers=12", "sampler.emcee.steps=200",
        "sampler.emcee.burn=50", "sampler.name=emcee", "sampler.referee.run=false",
        "likelihood.marginalise_foreground=true",
        'run.stages=["design","prune","simulate","inject","fit"]']


def _run_args(out, *extra: str) -> list[str]:
    args = ["run", "--out", str(out), "--quiet", "--no-plots"]
    for o in (*TINY, *extra):
        args += ["--set", o]
    return args


# --------------------------------------------------------------------------- eorinfer run


def test_run_refuses_mismatched_lst_bins_before_any_stage(tmp_path, capsys):
    out = tmp_path / "run"
    t0 = time.perf_counter()
    rc = main(_run_args(out, "likelihood.lst_bins=2"))  # observation.lst_bins stays 0
    wall = time.perf_counter() - t0
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and wall < 5.0
    assert len(err) == 1 and "likelihood.lst_bins = 2" in err[0]
    assert "observation.lst_bins = 2" in err[0] and "Traceback" not in err[0]
    assert not out.exists()  # nothing designed, simulated or written


@pytest.mark.slow  # 3.5 s of stages on an idle machine (design 1.6 s), 10-15 s when loaded
def test_run_k2_simulates_injects_and_fits_two_bins(tmp_path):
    from eorinfer.pipeline.observed_data import read_spectrum_data
    from eorinfer.products.result_io import read_result
    from eorinfer.products.spectrum import read_spectrum

    out = tmp_path / "run"
    assert main(_run_args(out, "likelihood.lst_bins=2", "observation.lst_bins=2")) == 0
    spec = read_spectrum(out / "spectrum_array.nc")
    assert spec.t_lst_k.shape == (2, spec.freq_mhz.size)
    np.testing.assert_allclose(spec.lst_hours, [6.0, 18.0])
    data = read_spectrum_data(out / "data.nc")
    assert data.t_k.shape == (2, spec.freq_mhz.size)
    # the noiseless part of each bin is that bin's simulated sky, plus the one signal
    fg = np.asarray(data.meta["t_fg_k"])
    np.testing.assert_array_equal(fg, spec.t_lst_k)
    noise = data.t_k - fg - 1e-3 * np.asarray(data.meta["signal_mk"])[None, :]
    z = noise / data.sigma_k
    assert abs(z.mean()) < 1.5 and 0.3 < z.std() < 2.0  # noise of each bin's own sd
    # each bin integrates half the time: sigma / T is at least sqrt(2) x the 24 h one's
    # for the same noise factor, and the bins' factors differ (their skies differ)
    rel = data.sigma_k / (fg + 1e-3 * np.asarray(data.meta["signal_mk"])[None, :])
    assert not np.allclose(rel[0], rel[1], rtol=1e-6)
    ledger = json.loads((out / "stages.json").read_text())
    inj = next(s for s in ledger["stages"] if s["name"] == "inject")["summary"]
    assert inj["lst_bins"] == 2 and len(inj["per_bin"]) == 2
    snr = np.hypot(*[b["snr_after_foreground"] for b in inj["per_bin"]])
    assert inj["snr_after_foreground"] == pytest.approx(snr, rel=1e-12)
    res = read_result(out / "fit" / "emcee.nc")
    assert res.meta["lst_bins"] == 2 and res.meta["lst_hours"] == [6.0, 18.0]
    assert all("_lst" not in n for n in res.param_names)  # marginalised per bin


@pytest.mark.slow
def test_run_k0_and_k1_fit_bit_for_bit(tmp_path):
    from eorinfer.products.result_io import read_result

    outs = {}
    for k in (0, 1):
        outs[k] = tmp_path / f"k{k}"
        assert main(_run_args(outs[k], f"likelihood.lst_bins={k}")) == 0
    r0, r1 = (read_result(outs[k] / "fit" / "emcee.nc") for k in (0, 1))
    np.testing.assert_array_equal(r0.samples, r1.samples)
    np.testing.assert_array_equal(r0.log_likelihood, r1.log_likelihood)
    assert r0.param_names == r1.param_names


# --------------------------------------------------------------------------- eorinfer sbc

# Two LST bins of a Gaussian beam on the analytic sky, linlog foreground per bin
# (marginalised exactly), a Gaussian trough of free depth A and fixed shape: for each draw the
# joint posterior of A is exactly Gaussian (truncated by its uniform prior).
SBC_K2 = {
    "name": "sbc_lst2",
    "freqs": {"start_mhz": 50.0, "stop_mhz": 110.0, "step_mhz": 4.0},
    "sky": {"nside": 8},
    "beam": {"kind": "gaussian", "theta_b_deg": 20.0},
    "signal": {"model": "gaussian"},
    "foreground": {"model": "linlog", "degree": 3},
    "likelihood": {"marginalise_foreground": True, "lst_bins": 2},
    "observation": {"integration_days": 0.2, "lst_bins": 2},
    "priors": {"A": {"dist": "uniform", "min": -300.0, "max": -20.0},
               "nu0": {"dist": "fixed", "value": 78.0},
               "sigma": {"dist": "fixed", "value": 10.0},
               "b": {"dist": "fixed", "value": 0.0},
               "foreground": {"dist": "auto_foreground", "width": 1000.0}},
    "sbc": {"n": 3, "samplers": ["dynesty"], "n_post": 20,
            "sampler": {"dynesty": {"nlive": 40, "dlogz": 1.0}}},
}


def _grid_posterior(problem, rng, n_grid=400, n_draws=100):
    """The exact posterior of the one free parameter on a fine grid over its prior."""
    (lo, hi), = problem.priors.bounds()
    g = np.linspace(lo, hi, n_grid)[:, None]
    lp = np.asarray(problem.likelihood.log_likelihood(problem.priors.full(g)), float)
    w = np.exp(lp - lp.max())
    idx = rng.choice(n_grid, size=n_draws, p=w / w.sum())
    return g[idx] + (rng.uniform(size=(n_draws, 1)) - 0.5) * (hi - lo) / (n_grid - 1)


@pytest.mark.slow  # 6 s: 2 x 80 draws with the exact grid posterior
def test_sbc_k2_passes_with_the_true_noise_and_fails_with_a_halved_one():
    import dataclasses

    from eorinfer.config import config_from_dict
    from eorinfer.pipeline.problem import build_problem
    from eorinfer.pipeline.sbc import run_sbc, sbc_problem
    from eorinfer.pipeline.sbc_verdict import sbc_verdict

    cfg = config_from_dict(SBC_K2)
    prob = sbc_problem(cfg)
    assert prob.param_names == ("A",)
    data = prob.simulate(np.array([-150.0]), np.random.default_rng(1)).data
    assert data.n_bins == 2 and data.t_k.shape == (2, 16)

    def halved(theta, rng):  # the data's noise is twice what the likelihood assumes
        d = prob.simulate(theta, rng).data
        return build_problem(cfg, dataclasses.replace(d, sigma_k=d.sigma_k / 2,
                                                      delta_rel=d.delta_rel / 2))

    n = 80
    runs = {label: run_sbc(prob.draw_prior, sim, _grid_posterior, n, 7,
                           param_names=prob.param_names, n_post=100, sampler=label)
            for label, sim in (("true", prob.simulate), ("halved", halved))}
    true, bad = (sbc_verdict([runs[k]]) for k in ("true", "halved"))
    cover = {k: float(r.hits[0.68][:, 0].mean()) for k, r in runs.items()}
    print(f"\nK = 2 SBC, {n} draws: 68 % coverage {cover['true']:.2f} (true noise), "
          f"{cover['halved']:.2f} (noise halved in the likelihood); verdicts "
          f"{true['verdict']}, {bad['verdict']}")
    assert true["verdict"] == "pass", true["flagged"]
    assert bad["verdict"] == "fail"
    # a likelihood twice too sharp covers 68 % intervals about erf(0.5 / sqrt 2) = 38 %
    assert cover["halved"] < 0.5 < cover["true"]


def test_sbc_k2_cli_end_to_end(tmp_path, capsys):
    import tomli_w

    toml = tmp_path / "sbc.toml"
    toml.write_bytes(tomli_w.dumps(SBC_K2).encode())
    out = tmp_path / "sbc"
    assert main(["sbc", str(toml), "--out", str(out), "--no-plots", "--quiet", "--json"]) == 0
    body = json.loads(capsys.readouterr().out)
    assert body["verdict"]["verdict"] in ("pass", "fail")
    assert [r["parameter"] for r in body["rows"]] == ["A"]
    md = (out / "sbc.md").read_text()
    assert "2 LST bins fitted jointly" in md
    assert main(["sbc", str(toml), "--out", str(tmp_path / "sbc2"), "--no-plots",
                 "--quiet"]) == 0
    assert "verdict" in capsys.readouterr().err.lower()


# --------------------------------------------------------------------------- eorinfer tolerance


def test_joint_fitter_of_two_identical_bins_is_the_one_spectrum_fit():
    # Two bins with the same spectrum, each with sqrt(2) x the noise (half the time each):
    # the joint estimate is the one-spectrum estimate and its Fisher sd the same (the
    # Schur complement of [[F/2, 0, G/2], [0, F/2, G/2], [G'/2, G'/2, H]] is that of F, G, H).
    from eorinfer.inference.fitter import SpectrumFitter
    from eorinfer.pipeline.tolerance_joint import JointSpectrumFitter
    from eorinfer.signal.registry import get_signal_model

    freq = np.arange(50.0, 110.5, 2.0)
    model = get_signal_model("gaussian")
    theta = np.array([-150.0, 75.0, 10.0, 0.0])
    sky = 3000.0 * (freq / 75.0) ** (-2.5 + 0.05 * np.log(freq / 75.0))
    data = sky + 1e-3 * np.asarray(model(freq, theta)) + 0.02 * np.sin(freq / 3.0)
    sigma = 0.05 * sky / 3000.0
    one = SpectrumFitter(freq, sigma, model, theta, ("A", "nu0"), 4, 75.0)
    two = JointSpectrumFitter(freq, np.sqrt(2.0) * np.stack([sigma, sigma]), model, theta,
                              ("A", "nu0"), 4, 75.0)
    assert two.n_fg == 10 and two.n_data == 2 * freq.size
    a, b = one.fit(data), two.fit(np.stack([data, data]))
    assert a.success and b.success
    np.testing.assert_allclose(b.signal_theta, a.signal_theta, rtol=1e-6, atol=1e-7)
    np.testing.assert_allclose(b.fg_coeffs.reshape(2, 5), [a.fg_coeffs] * 2, rtol=1e-6,
                               atol=1e-8)
    assert b.chi2 == pytest.approx(a.chi2, rel=1e-6)  # 2 x (r / sqrt 2)^2 = r^2
    sd_a = np.concatenate(one.posterior_sd(a, data))
    sd_b = np.concatenate(two.posterior_sd(b, np.stack([data, data])))
    np.testing.assert_allclose(sd_b, sd_a, rtol=1e-5)


TOL_K2 = """
[sky]
nside = 8
[array]
size = 3
[beam]
element = "gaussian"
[signal]
model = "gaussian"
[noise]
eta_max = 2.5
[likelihood]
lst_bins = 2
[observation]
lst_bins = 2
[tolerance]
fit_params = ["A", "nu0"]
n_draws = 2
kinds = ["bandpass", "gain"]
bandpass_rms = [0.0, 1e-5]
gain_rms = [1e-3]
"""


def test_tolerance_k2_end_to_end(tmp_path, capsys):
    from eorinfer.config import load_config
    from eorinfer.pipeline.assemble_noise import delta_rel_for

    toml = tmp_path / "tol.toml"
    toml.write_text(TOL_K2)
    out = tmp_path / "tol"
    assert main(["tolerance", str(toml), "--out", str(out), "--json", "--no-plots"]) == 0
    body = json.loads(capsys.readouterr().out)
    assert body["meta"]["lst_bins"] == 2 and len(body["rows"]) == 6
    ref = json.loads((out / "tolerance.json").read_text())["reference"]
    t_ref, sigma = np.array(ref["t_ref_k"]), np.array(ref["sigma_k"])
    n = len(ref["freq_mhz"])
    assert t_ref.shape == sigma.shape == (2, n)
    assert not np.allclose(t_ref[0], t_ref[1], rtol=1e-3)  # two LSTs, two skies
    # each bin integrates half the day: sigma_k = T_k sqrt(2) Delta_rel(eta_max)
    cfg = load_config(toml)
    rel = delta_rel_for(cfg, np.full(n, 2.5))
    np.testing.assert_allclose(sigma / t_ref, np.sqrt(2.0) * np.stack([rel, rel]), rtol=1e-12)
    assert ref["dof"] == 2 * n - 2 * (cfg.foreground.degree + 1) - 2
    # the smooth reference: the joint error-free fit recovers the injected signal
    assert ref["error_free_fit"]["A"] == pytest.approx(-100.0, abs=1e-5)
    assert ref["error_free_fit"]["nu0"] == pytest.approx(70.0, abs=1e-6)
    zero = [r for r in body["rows"] if r["level"] == 0.0]
    assert len(zero) == 2 and all(r["max_abs_z"] == 0.0 for r in zero)
    assert all(r["max_abs_z"] > 0 for r in body["rows"] if r["level"] > 0)


# --------------------------------------------------------------------------- LST text format


def _k2_mock(tmp_path):
    from eorinfer.config import config_from_dict
    from eorinfer.pipeline.observed_data import mock_data

    raw = json.loads(json.dumps(SBC_K2))
    raw["signal"]["params"] = {"A": -120.0, "nu0": 78.0, "sigma": 10.0, "b": 0.0}
    raw["sampler"] = {"name": "dynesty", "progress": False, "referee": {"run": False},
                      "dynesty": {"nlive": 30, "dlogz": 2.0}}
    cfg = config_from_dict(raw)
    return cfg, raw, mock_data(cfg)


def test_lst_text_round_trip_fits_bit_for_bit_like_the_netcdf(tmp_path):
    import tomli_w

    from eorinfer.pipeline.observed_data import read_spectrum_data
    from eorinfer.products.observed import write_lst_text, write_observed_spectrum
    from eorinfer.products.result_io import read_result

    cfg, raw, data = _k2_mock(tmp_path)
    nc = write_observed_spectrum(data, tmp_path / "k2.nc")
    txt = write_lst_text(data, tmp_path / "k2.txt")
    head = txt.read_text().splitlines()[:4]
    assert head[1] == ("# units: lst_h [h], nu_mhz [MHz], t_k [K], sigma_k [K], "
                       "delta_rel [dimensionless]")
    assert head[3] == "lst_h nu_mhz t_k sigma_k delta_rel"
    a, b = read_spectrum_data(nc, cfg), read_spectrum_data(txt, cfg)
    for key in ("freq_mhz", "lst_hours", "t_k", "sigma_k", "delta_rel"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
    assert a.truth == b.truth == data.truth
    results = {}
    for path in (nc, txt):
        toml = tmp_path / f"{path.suffix[1:]}.toml"
        toml.write_bytes(tomli_w.dumps({**raw, "data": {"file": str(path)}}).encode())
        out = tmp_path / f"fit_{path.suffix[1:]}"
        assert main(["fit", str(toml), "--out", str(out), "--no-plots", "--quiet"]) == 0
        results[path.suffix] = read_result(out / "dynesty.nc")
    r_nc, r_txt = results[".nc"], results[".txt"]
    assert r_nc.meta["lst_bins"] == r_txt.meta["lst_bins"] == 2
    np.testing.assert_array_equal(r_nc.samples, r_txt.samples)
    np.testing.assert_array_equal(r_nc.weights, r_txt.weights)
    assert r_nc.logz == r_txt.logz


def _lst_file(tmp_path, centres, n_rows=(3, 3), shift=0.0):
    lines = ["# units: lst_h [h], nu_mhz [MHz], t_k [K]", "lst_h nu_mhz t_k"]
    for c, n in zip(centres, n_rows, strict=True):
        lines.append("")
        lines += [f"{c} {60.0 + 10 * i + shift * (c != centres[0])} {2000.0 - 100 * i}"
                  for i in range(n)]
    p = tmp_path / "bins.txt"
    p.write_text("\n".join(lines) + "\n")
    return p


def test_lst_text_checks_the_bins_and_names_the_line(tmp_path):
    from eorinfer.errors import InputError
    from eorinfer.products.observed import read_observed_fields

    ok = read_observed_fields(_lst_file(tmp_path, [6.0, 18.0]))
    assert ok["t_k"].shape == (2, 3) and ok["sigma_k"] is None
    np.testing.assert_array_equal(ok["lst_hours"], [6.0, 18.0])
    # line 3 is blank, bin 0 is lines 4-6, blank 7, bin 1 starts on line 8
    with pytest.raises(InputError, match=r"bins.txt, line 8: LST bin centre 15 h; 2 bins of "
                       r"equal width need centres .* spaced by 24 / 2 = 12 h"):
        read_observed_fields(_lst_file(tmp_path, [6.0, 15.0]))
    with pytest.raises(InputError, match=r"line 8: LST bin 18 h has other channels"):
        read_observed_fields(_lst_file(tmp_path, [6.0, 18.0], shift=1.0))
    with pytest.raises(InputError, match=r"line 8: LST bin 18 h has other channels"):
        read_observed_fields(_lst_file(tmp_path, [6.0, 18.0], n_rows=(3, 2)))
    with pytest.raises(InputError, match=r"line 12: LST bin 6 h appears again"):
        read_observed_fields(_lst_file(tmp_path, [6.0, 18.0, 6.0], n_rows=(3, 3, 1)))


def test_sbc_draws_with_k0_and_k1_are_the_same_problem():
    # K = 1 is the 24 h spectrum as one bin: the same draw, data and likelihood bit for bit
    from eorinfer.config import config_from_dict
    from eorinfer.pipeline.sbc import sbc_problem

    probs = {}
    for k in (0, 1):
        raw = json.loads(json.dumps(SBC_K2))
        raw["likelihood"]["lst_bins"] = k
        raw["observation"]["lst_bins"] = 0
        raw["sbc"]["foreground"] = "prior"
        probs[k] = sbc_problem(config_from_dict(raw))
    theta = [p.draw_prior(np.random.default_rng(3)) for p in probs.values()]
    np.testing.assert_array_equal(*theta)
    p0, p1 = (p.simulate(theta[0], np.random.default_rng(4)) for p in probs.values())
    np.testing.assert_array_equal(p0.data.t_k, p1.data.t_k[0])
    grid = np.linspace(-300.0, -20.0, 7)[:, None]
    np.testing.assert_array_equal(p0.likelihood.log_likelihood(p0.priors.full(grid)),
                                  p1.likelihood.log_likelihood(p1.priors.full(grid)))
