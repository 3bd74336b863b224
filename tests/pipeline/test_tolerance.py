"""Instrument tolerance: exactness at zero error, invariances, linearity, radiometer statistics."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from eorinfer.beam.analytic import GaussianBeam
from eorinfer.beam.antenna_errors import InstrumentErrors, draw_errors, pattern_basis, zero_errors
from eorinfer.beam.perturbed import PerturbedStationBeam
from eorinfer.config import load_config
from eorinfer.errors import ConfigError
from eorinfer.geometry import hemisphere
from eorinfer.inference.fitter import SpectrumFitter
from eorinfer.pipeline import tolerance as tol
from eorinfer.pipeline.tolerance import run_tolerance
from eorinfer.pipeline.tolerance_inputs import gaussian_taper_design
from eorinfer.products.design import write_design

FREQ = np.arange(50.0, 110.5, 1.0)


def _cfg(haslam_path, *extra):
    return load_config(None, [f"sky.map={haslam_path}", "sky.nside=16", "array.size=3",
                              "beam.element=gaussian", "signal.model=gaussian",
                              "noise.eta_max=2.5", "tolerance.fit_params=['A', 'nu0']",
                              *extra])


def test_zero_errors_reproduce_the_error_free_fit_exactly(haslam_path, tmp_path):
    cfg = _cfg(haslam_path, "tolerance.kinds=['gain', 'cable']", "tolerance.gain_rms=[0.0, 1e-4]",
               "tolerance.cable_rms_m=[0.0]", "tolerance.n_draws=2")
    res = run_tolerance(cfg)
    zero = [r for r in res.rows if r["level"] == 0.0]
    assert len(zero) == 4
    for r in zero:
        for name in res.reference["quantities"]:
            assert r[f"bias_{name}"] == 0.0 and r[f"z_{name}"] == 0.0
            assert r[name] == res.reference["error_free_fit"][name]
    nonzero = [r for r in res.rows if r["level"] > 0]
    assert all(r["max_abs_z"] > 0 for r in nonzero)

    # independent path: the simulator with a plain station beam from a design.nc
    from eorinfer.pipeline.assemble_simulate import simulate
    from eorinfer.signal.registry import signal_from_config

    design = gaussian_taper_design(3, 1.5, FREQ, 15.0)
    path = write_design(design, tmp_path / "design.nc")
    scfg = load_config(None, [f"sky.map={haslam_path}", "sky.nside=16", "beam.kind=station",
                              f"design.file={path}", "beam.element=gaussian"])
    t_sim = simulate(scfg).t_ant_k
    assert np.allclose(t_sim, res.reference["t_ref_k"], rtol=1e-12, atol=0)
    model, theta = signal_from_config(cfg.signal)
    fitter = SpectrumFitter(FREQ, np.array(res.reference["sigma_k"]), model, theta,
                            ("A", "nu0"), cfg.foreground.degree, cfg.foreground.ref_freq_mhz)
    out = fitter.fit(t_sim + 1e-3 * model(FREQ, theta))
    ref = res.reference["design_fit"]  # the fit of the simulated error-free spectrum
    assert out.signal_theta[0] == pytest.approx(ref["A"], rel=1e-7, abs=1e-6)
    assert out.signal_theta[1] == pytest.approx(ref["nu0"], rel=1e-9)
    # with the smooth reference the error-free fit recovers the truth itself
    assert res.reference["error_free_fit"]["A"] == pytest.approx(-100.0, abs=1e-5)
    assert res.reference["error_free_fit"]["nu0"] == pytest.approx(70.0, abs=1e-6)


def test_common_gain_and_cable_errors_do_not_change_the_normalised_beam():
    design = gaussian_taper_design(3, 1.5, FREQ[::20], 15.0)
    element = GaussianBeam(30.0, 75.0, 0.0)
    n = hemisphere(8).n
    nominal = PerturbedStationBeam(element, design, zero_errors(4, 9)).power(FREQ[::20], n)
    base = zero_errors(4, 9)
    common = InstrumentErrors(np.full((4, 9), 3e-3), np.full((4, 9), 0.2), np.full(9, 0.37),
                              None, np.zeros(4), base.velocity_factor)
    p = PerturbedStationBeam(element, design, common).power(FREQ[::20], n)
    assert np.allclose(p, nominal * (1 + 3e-3) ** 2, rtol=1e-10, atol=0)
    # a differential error does change the beam shape
    rng = np.random.default_rng(3)
    diff = draw_errors("phase", 1e-2, 4, 9, rng)
    p2 = PerturbedStationBeam(element, design, diff).power(FREQ[::20], n)
    ratio = p2 / nominal
    assert np.ptp(ratio) > 1e-6


def test_pattern_basis_and_draws_have_the_stated_rms():
    n = hemisphere(64).n
    rms = np.sqrt(np.mean(pattern_basis(n) ** 2, axis=1))
    assert np.allclose(rms, 1.0, atol=5e-3)
    rng = np.random.default_rng(5)
    err = draw_errors("pattern", 1e-3, 11, 400, rng)
    x = np.linspace(-1, 1, 11)
    coef = err.pattern[0][None] + x[:, None, None] * err.pattern[1][None]  # (F, K, A)
    pert = np.einsum("fka,kp->fap", coef, pattern_basis(n[::50]))
    assert np.sqrt(np.mean(pert**2)) == pytest.approx(1e-3, rel=0.1)
    assert draw_errors("cable", 0.0, 3, 5, rng).cable_m.tolist() == [0.0] * 5


def test_bias_is_linear_in_small_antenna_errors(haslam_path):
    cfg = _cfg(haslam_path)
    from eorinfer.drift import drift_average
    from eorinfer.signal.registry import signal_from_config
    from eorinfer.sky import make_sky

    sky = make_sky(cfg.sky)
    design = gaussian_taper_design(3, 1.5, FREQ, 15.0)
    element = GaussianBeam(15.0, 75.0, 0.0)
    model, theta = signal_from_config(cfg.signal)
    sig = 1e-3 * model(FREQ, theta)

    def spectrum(err):
        return drift_average(PerturbedStationBeam(element, design, err), sky, FREQ, 45.0)

    t0 = spectrum(zero_errors(FREQ.size, 9))
    fitter = SpectrumFitter(FREQ, t0 * 2.5 / np.sqrt(1e6 * 864000), model, theta, ("A", "nu0"),
                            7, 75.0)
    ref = fitter.fit(t0 + sig)
    biases = []
    for level in (1e-6, 1e-5):
        err = draw_errors("phase", level, FREQ.size, 9, np.random.default_rng(11))
        biases.append(fitter.fit(spectrum(err) + sig).signal_theta[:2] - ref.signal_theta[:2])
    ratio = biases[1] / biases[0]
    assert np.all(np.abs(biases[0]) > 0)
    assert np.allclose(ratio, 10.0, rtol=0.02)


def test_spectrum_calibration_error_gives_the_radiometer_scatter(haslam_path):
    # With e(nu) ~ N(0, level^2) per channel and sigma = T eta / sqrt(dnu tau), the data error
    # is white with sd r = level sqrt(dnu tau) / eta in units of sigma, so a (linear) estimate's
    # bias is N(0, r^2) in posterior sd.
    level = 8e-7  # r ~ 0.3: shifts well inside the linear regime (and away from A = 0)
    cfg = _cfg(haslam_path, "tolerance.kinds=['bandpass']", f"tolerance.bandpass_rms=[{level}]",
               "tolerance.n_draws=24", "tolerance.fit_params=['A']")
    res = run_tolerance(cfg)
    r = level * np.sqrt(1e6 * 10 * 86400) / 2.5
    z = np.array([row["z_A"] for row in res.rows])
    rms = np.sqrt(np.mean(z**2))
    print(f"\nbandpass rms {level:g}: expected |z| rms {r:.3f}, got {rms:.3f} over {z.size}")
    assert 0.6 * r < rms < 1.5 * r
    assert abs(np.mean(z)) < 3 * r / np.sqrt(z.size)


def test_cli_writes_outputs_and_resumes(haslam_path, tmp_path, capsys, monkeypatch):
    from eorinfer.cli import main

    toml = tmp_path / "tol.toml"
    toml.write_text(f"""
[sky]
map = "{haslam_path}"
nside = 16
[array]
size = 3
[beam]
element = "gaussian"
[signal]
model = "gaussian"
[noise]
eta_max = 2.5
[tolerance]
fit_params = ["A", "nu0"]
n_draws = 2
kinds = ["bandpass", "cable"]
bandpass_rms = [0.0, 1e-5]
cable_rms_m = [1e-3]
""")
    out = tmp_path / "out"
    assert main(["tolerance", str(toml), "--out", str(out), "--json"]) == 0
    payload = json.loads(capsys.readouterr().out)
    for name in ("tolerance.csv", "tolerance_summary.csv", "tolerance.json", "tolerance.png",
                 "config_complete.toml"):
        assert (out / name).is_file()
    assert payload["thresholds"]["bandpass"] == 1e-5
    assert len(payload["rows"]) == 6

    def _no_draws(*a, **k):
        raise AssertionError("resumed run drew errors again")

    monkeypatch.setattr(tol, "draw_errors", _no_draws)
    assert main(["tolerance", str(toml), "--out", str(out), "--json"]) == 0
    again = json.loads(capsys.readouterr().out)
    assert again["rows"] == payload["rows"]
    # another configuration in the same folder is refused
    assert main(["tolerance", str(toml), "--out", str(out), "--set",
                 "tolerance.seed=3"]) == 2


def test_bad_settings_name_the_field(haslam_path):
    with pytest.raises(ConfigError, match="tolerance.kinds"):
        load_config(None, ["tolerance.kinds=['gravity']"])
    with pytest.raises(ConfigError, match="tolerance.fit_params"):
        run_tolerance(_cfg(haslam_path, "tolerance.fit_params=['nope']", "tolerance.n_draws=1",
                           "tolerance.kinds=['bandpass']"))
    with pytest.raises(ConfigError, match="array.size"):
        gaussian_taper_design(4, 1.5, FREQ, 15.0)


def test_correlation_paradigm_of_a_pruned_design_reproduces_the_full_beam():
    from eorinfer.beam.station import StationBeam
    from eorinfer.errors import InputError

    freq = FREQ[::15]
    design = gaussian_taper_design(3, 1.5, freq, 15.0)
    kept = np.ones(9, bool)
    kept[(design.p == 0) & (design.q == 1)] = False  # every baseline survives this removal
    pruned = design.replace(kept=kept)
    element = GaussianBeam(30.0, 75.0, 0.0)
    n = hemisphere(8).n
    full = StationBeam(element, design.x_m, design.y_m, design.weights, freq).power(freq, n)
    beam = PerturbedStationBeam(element, pruned, zero_errors(freq.size, 9))
    assert beam.paradigm == "correlation"
    assert np.allclose(beam.power(freq, n), full, rtol=1e-10, atol=1e-12 * full.max())
    # a common complex gain on all receivers scales the beam by |g|^2
    common = dataclasses.replace(zero_errors(freq.size, 9),
                                 amplitude=np.full((freq.size, 9), 0.01),
                                 phase_rad=np.full((freq.size, 9), 0.3))
    p = PerturbedStationBeam(element, pruned, common).power(freq, n)
    assert np.allclose(p, full * 1.01**2, rtol=1e-10, atol=1e-12 * full.max())
    # errors on an antenna without a receiver do nothing in the correlation paradigm
    only_dropped = dataclasses.replace(zero_errors(freq.size, 9),
                                       amplitude=np.where(kept, 0.0, 0.5)[None, :]
                                       .repeat(freq.size, 0))
    p2 = PerturbedStationBeam(element, pruned, only_dropped).power(freq, n)
    assert np.allclose(p2, full, rtol=1e-10, atol=1e-12 * full.max())
    bad = design.replace(kept=np.eye(9, dtype=bool)[0] | np.eye(9, dtype=bool)[8])
    with pytest.raises(InputError, match="baseline"):
        PerturbedStationBeam(element, bad, zero_errors(freq.size, 9))


def test_unfittable_spectra_become_failed_rows_and_cross_the_line():
    from eorinfer.signal.registry import get_signal_model

    model = get_signal_model("gaussian")
    theta = model.theta_from({})
    sigma = np.full(FREQ.size, 0.01)
    fitter = SpectrumFitter(FREQ, sigma, model, theta, ("A",), 3, 75.0)
    good = fitter.fit(1000.0 * (FREQ / 75.0) ** -2.5 + 1e-3 * model(FREQ, theta))
    assert good.success and good.signal_theta[0] == pytest.approx(-100.0, abs=1e-6)
    bad = fitter.fit(-np.ones(FREQ.size))
    assert not bad.success and np.isnan(bad.signal_theta[0]) and bad.chi2 == np.inf
    sd = np.ones(3)
    rows = [tol._row("gain", 1e-3, d, bad, good, sd, fitter, 1.0) for d in range(3)]
    rows += [tol._row("gain", 0.0, 0, good, good, sd, fitter, 1.0)]
    assert all(r["flagged"] and r["max_abs_z"] == np.inf for r in rows[:3])
    summary, line = tol.summarise(rows, 1.0)
    assert line["gain"] == 1e-3
    from eorinfer.utils.jsonable import jsonable

    assert json.loads(json.dumps(jsonable(rows)))[0]["max_abs_z"] is None


def test_a_python_built_problem_is_the_model_the_study_fits(haslam_path):
    """``run_tolerance(problem=...)`` with the configuration's own model (a signal object, the
    injected truth in the data, the log-polynomial of the fit) gives the configuration's rows
    bit for bit; another problem's model gives another study, and bad problems are refused."""
    import eorinfer
    from eorinfer.inference.model import ForegroundBasis
    from eorinfer.inference.priors import Uniform
    from eorinfer.products.observed import ObservedSpectrum
    from eorinfer.signal.gaussian import GaussianModel

    cfg = _cfg(haslam_path, "tolerance.kinds=['gain']", "tolerance.gain_rms=[0.0, 1e-3]",
               "tolerance.n_draws=2")
    sim = run_tolerance(cfg).reference["t_ref_k"]
    truth = {"A": -100.0, "nu0": 70.0, "sigma": 10.0, "b": 0.0}  # the gaussian's defaults
    data = ObservedSpectrum(freq_mhz=FREQ, t_k=np.asarray(sim), sigma_k=np.ones(FREQ.size),
                            truth=truth)
    priors = {n: Uniform(-1e3, 1e3) for n in truth}

    def problem(degree: int, data=data):
        fg = ForegroundBasis(FREQ, "logpoly", degree, cfg.foreground.ref_freq_mhz)
        return eorinfer.Problem.from_objects(data, fg, GaussianModel(), priors=priors)

    same = run_tolerance(cfg, problem=problem(cfg.foreground.degree))
    base = run_tolerance(cfg)
    assert same.rows == base.rows and same.reference == base.reference
    lower = run_tolerance(cfg, problem=problem(cfg.foreground.degree - 2))
    assert lower.meta["foreground_degree"] == cfg.foreground.degree - 2
    assert lower.reference["posterior_sd"] != base.reference["posterior_sd"]
    bare = dataclasses.replace(data, truth={"A": -100.0})
    with pytest.raises(ConfigError, match="problem.data.truth"):
        run_tolerance(cfg, problem=problem(7, bare))
    short = ObservedSpectrum(freq_mhz=FREQ[:-1], t_k=np.asarray(sim)[:-1],
                             sigma_k=np.ones(FREQ.size - 1), truth=truth)
    short_problem = eorinfer.Problem.from_objects(
        short, ForegroundBasis(FREQ[:-1], "logpoly", 7, 75.0), GaussianModel(), priors=priors)
    with pytest.raises(ConfigError, match="problem.data.freq_mhz"):
        run_tolerance(cfg, problem=short_problem)
