"""Reading measured spectra: layouts, units, weights and flags, errors that name the line."""

import dataclasses
from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest

from eorinfer.config import load_config
from eorinfer.errors import ConfigError, InputError
from eorinfer.inference.measured import estimate_noise_level, weights_of
from eorinfer.inference.synthetic import bundled_path, synthetic_spectrum, write_synthetic
from eorinfer.inference.textspec import read_text_spectrum
from eorinfer.pipeline.measured_data import load_measured
from eorinfer.pipeline.observed_data import read_spectrum_data
from eorinfer.pipeline.problem import build_problem
from eorinfer.products.observed import write_observed_spectrum

FREQ = ["50.2", "50.6", "51.0", "51.4", "51.8", "52.2", "52.6", "53.0"]
T = ["4600.125", "4500.5", "0", "4330.25", "4250.0625", "4170.75", "NaN", "4020.5"]
W = ["1", "0.5", "0", "1", "1", "2", "0", "1"]


def _ghz(s):
    return str(Decimal(s).scaleb(-3))


def _mk(s):
    return s if s == "NaN" else str(Decimal(s).scaleb(3))


LAYOUTS = {
    "csv_header": "Frequency [MHz],Weight,a: Tsky [K]\n" + "".join(
        f"{f},{w},{t}\n" for f, t, w in zip(FREQ, T, W)),
    "tsv_header": "nu\tT\tweights\n" + "".join(f"{f}\t{t}\t{w}\n" for f, t, w in zip(FREQ, T, W)),
    "whitespace_units": "# a comment line\nfreq [MHz]   temp [K]  flag\n" + "".join(
        f"  {f}   {t}   {w}\n" for f, t, w in zip(FREQ, T, W)),
    "hash_header": "# freq_mhz tsky_k weight\n" + "".join(
        f"{f} {t} {w}\n" for f, t, w in zip(FREQ, T, W)),
    "no_header": "".join(f"{f} {t} 1.0 {w}\n" for f, t, w in zip(FREQ, T, W)),
    "ghz_mk": "FREQUENCY (GHz), Temperature [mK], W\n" + "".join(
        f"{_ghz(f)}, {_mk(t)}, {w}\n" for f, t, w in zip(FREQ, T, W)),
}


def _write(tmp_path, name, text, suffix=".txt"):
    p = tmp_path / f"{name}{suffix}"
    p.write_text(text)
    return p


@pytest.mark.parametrize("name", sorted(LAYOUTS))
def test_every_layout_reads_the_same_spectrum(tmp_path, name):
    ref = read_text_spectrum(_write(tmp_path, "ref", LAYOUTS["csv_header"], ".csv"))
    got = read_text_spectrum(_write(tmp_path, name, LAYOUTS[name]))
    good = ref.weights > 0
    assert np.array_equal(got.freq_mhz, ref.freq_mhz)  # exact, GHz included
    assert np.array_equal(got.weights, ref.weights)
    assert np.array_equal(got.t_k[good], ref.t_k[good])  # mK -> K exact
    assert np.array_equal(ref.freq_mhz, np.array([float(f) for f in FREQ]))
    assert np.array_equal(ref.t_k[good], np.array([float(t) for t, w in zip(T, W) if w != "0"]))


def test_columns_by_mapping_name_and_position(tmp_path):
    text = "id,nu_obs,weight,t_sky_measured,t_model\n" + "".join(
        f"{i},{f},{w},{t},1.0\n" for i, (f, t, w) in enumerate(zip(FREQ, T, W)))
    p = _write(tmp_path, "custom", text, ".csv")
    with pytest.raises(InputError, match="no freq column"):
        read_text_spectrum(p)
    by_name = read_text_spectrum(p, {"freq": "NU_OBS", "t": "t_sky_measured"})
    by_pos = read_text_spectrum(p, {"freq": 1, "t": 3, "weight": 2})
    ref = read_text_spectrum(_write(tmp_path, "ref", LAYOUTS["csv_header"], ".csv"))
    for got in (by_name, by_pos):
        assert np.array_equal(got.freq_mhz, ref.freq_mhz)
        assert np.array_equal(got.weights, ref.weights)
    with pytest.raises(InputError, match="data.columns.t = 9"):
        read_text_spectrum(p, {"freq": 1, "t": 9})


def test_unit_conversion_is_exact(tmp_path):
    p = _write(tmp_path, "u", "f [GHz],T [mK],sigma [mK]\n0.0752,1234.5,25\n0.0756,1200.25,25\n"
               "0.0760,1180,25\n")
    ts = read_text_spectrum(p)
    assert ts.freq_mhz.tolist() == [75.2, 75.6, 76.0]
    assert ts.t_k.tolist() == [1.2345, 1.20025, 1.18]
    assert ts.sigma_k.tolist() == [0.025] * 3
    assert ts.units == {"freq": "GHz", "t": "mK", "sigma": "mK"}
    p2 = _write(tmp_path, "khz", "freq [kHz],T\n75200,1.0\n75600,1.0\n")
    assert read_text_spectrum(p2).freq_mhz.tolist() == [75.2, 75.6]


@pytest.mark.parametrize("text, where", [
    ("freq,T\n50,1000\n51,abc\n52,990\n", "line 3, column 'T': 'abc' is not a number"),
    ("freq,T\n50,1000\n51,1000,3\n", "line 3: 3 columns, expected 2"),
    ("freq,T,weight\n50,1000,1\n51,nan,1\n", "line 3, column 'T'"),
    ("freq,T,weight\n50,1000,1\n51,999,-1\n", "line 3, column 'weight'"),
    ("freq,T\n50,1000\n50,999\n", "line 3, column 'freq': frequencies must increase"),
    ("freq [MHz],T [furlong]\n50,1\n", "line 1, column 'T [furlong]': unknown unit"),
    ("freq,brightness\n50,1\n", "line 1: no t column"),
    ("freq,T,sigma\n50,1000,0\n", "line 2, column 'sigma'"),
])
def test_malformed_files_are_clean_errors_naming_the_line(tmp_path, text, where):
    p = _write(tmp_path, "bad", text, ".csv")
    with pytest.raises(InputError) as err:
        read_text_spectrum(p)
    assert str(p) in str(err.value) and where in str(err.value)


def test_malformed_file_from_the_cli_exits_2_naming_the_line(tmp_path, capsys):
    from eorinfer.cli import main

    p = _write(tmp_path, "bad", "freq,T\n50,1000\n51,x\n", ".csv")
    cfg = tmp_path / "c.toml"
    cfg.write_text('[noise]\nmodel = "fit"\n[signal]\nmodel = "none"\n[foreground]\n'
                   'model = "linlog"\ndegree = 2\n')
    assert main(["fit", str(cfg), "--set", f"data.file={p}", "--set", "sampler.name=dynesty",
                 "--out", str(tmp_path / "o")]) == 2
    err = capsys.readouterr().err
    assert "line 3" in err and "Traceback" not in err


def _cfg(*extra):
    return load_config(None, ['noise.model="fit"', 'foreground.model="edges_poly"',
                              "foreground.degree=3", 'signal.model="flattened_gaussian"',
                              'priors.foreground={dist="auto_foreground", width=1000}',
                              'priors.A={dist="uniform", min=0, max=1000}',
                              'priors.nu0={dist="uniform", min=60, max=90}',
                              'priors.w={dist="uniform", min=5, max=30}',
                              'priors.tau_flat={dist="uniform", min=0.5, max=10}', *extra])


@pytest.mark.parametrize("marg", [True, False])
@pytest.mark.parametrize("noise", ["fit", "given"])
def test_flagged_channels_never_enter_the_likelihood(tmp_path, marg, noise):
    cols = synthetic_spectrum()
    good = cols["weight"] > 0
    lines = ["freq,T,weight"] + [f"{float(f)!r},{float(t)!r},{float(w)!r}" for f, t, w in
                                 zip(cols["freq_mhz"], cols["t_k"], cols["weight"])]
    with_flags = _write(tmp_path, "flags", "\n".join(lines) + "\n", ".csv")
    wild = list(lines)
    for i in np.flatnonzero(~good):  # anything at all in flagged channels
        wild[i + 1] = f"{float(cols['freq_mhz'][i])!r},{1e9 if i % 2 else -5.0},0"
    wild_p = _write(tmp_path, "wild", "\n".join(wild) + "\n", ".csv")
    dropped = ["freq,T,weight"] + [ln for ln, g in zip(lines[1:], good) if g]
    dropped_p = _write(tmp_path, "dropped", "\n".join(dropped) + "\n", ".csv")
    extra = [f"likelihood.marginalise_foreground={str(marg).lower()}",
             f'noise.model="{noise}"', "noise.sigma_k=0.025"]
    cfg = _cfg(*extra)
    probs = [build_problem(cfg, load_measured(cfg, p)) for p in (with_flags, wild_p, dropped_p)]
    assert probs[0].data.t_k.size == good.sum() == probs[1].data.t_k.size
    rng = np.random.default_rng(3)
    names = probs[0].likelihood.param_names
    for _ in range(5):
        th = np.array([{"A": 500.0, "nu0": 78.0, "w": 19.0, "tau_flat": 7.0,
                        "sigma0_k": 0.025}.get(n, 0.0) for n in names])
        if not marg:  # foreground coefficients: near their least-squares values
            fg = probs[0].sky_model.foreground
            a, _ = fg.least_squares(probs[0].data.t_k, probs[0].data.sigma_k)
            th[len(probs[0].sky_model.signal_names):][:a.size] = a
        th[:4] += rng.normal(0, [20, 0.5, 0.5, 0.5])
        vals = [p.likelihood.log_likelihood(th) for p in probs]
        assert np.isfinite(vals[0])
        assert vals[0] == vals[1] == vals[2]


def test_weights_scale_the_inverse_variance(tmp_path):
    """weight w at sigma is the same likelihood as weight 1 at sigma / sqrt(w)."""
    cols = synthetic_spectrum()
    good = cols["weight"] > 0
    f, t, w = cols["freq_mhz"][good], cols["t_k"][good], cols["weight"][good]
    a = _write(tmp_path, "a", "freq,T,sigma,weight\n" + "".join(
        f"{float(x)!r},{float(y)!r},0.025,{float(z)!r}\n" for x, y, z in zip(f, t, w)), ".csv")
    b = _write(tmp_path, "b", "freq,T,sigma\n" + "".join(
        f"{float(x)!r},{float(y)!r},{float(0.025 / np.sqrt(z))!r}\n"
        for x, y, z in zip(f, t, w)), ".csv")
    fixed_fg = [f'priors.a{i}={{dist="normal", mean=0.0, sd=1e4}}' for i in range(4)]
    cfg = _cfg('noise.model="auto"', "likelihood.marginalise_foreground=true", *fixed_fg)
    pa, pb = (build_problem(cfg, load_measured(cfg, p)) for p in (a, b))
    th = np.array([480.0, 78.2, 18.0, 6.0])
    assert pa.likelihood(th) == pytest.approx(pb.likelihood(th), rel=1e-12, abs=1e-9)
    # and the fitted-noise likelihood at the true level is that given-noise likelihood
    fit_cfg = _cfg("likelihood.marginalise_foreground=true", *fixed_fg)
    pf = build_problem(fit_cfg, load_measured(fit_cfg, a))
    # (MarginalLikelihood forms r^T N r - b^T P^-1 b, which loses ~1e-4 here: a prior mean 0
    # for a ~4000 K foreground; the fitted-noise likelihood avoids that cancellation and is
    # checked to 1e-6 against exact arithmetic in test_noise_fit.py)
    assert pf.likelihood(np.append(th, 0.025)) == pytest.approx(pa.likelihood(th), abs=1e-3)


def test_band_flag_ranges_and_the_freqs_section(tmp_path):
    cfg = _cfg(f'data.file="{bundled_path()}"', "data.band_mhz=[55.0, 95.0]",
               "data.flag_mhz=[[70.0, 72.0]]")
    d = load_measured(cfg)
    assert d.freq_mhz.min() >= 55.0 and d.freq_mhz.max() <= 95.0
    assert not np.any((d.freq_mhz >= 70.0) & (d.freq_mhz <= 72.0))
    assert d.truth is None and d.meta["measured"] and d.meta["n_flagged"] == 120 - d.t_k.size
    msgs = []
    load_measured(cfg, log=msgs.append)
    assert msgs and "data grid is used" in msgs[0]
    strict = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, freqs="error"))
    with pytest.raises(ConfigError, match="freqs"):
        load_measured(strict)
    with pytest.raises(ConfigError, match="data.band_mhz"):
        load_config(None, ["data.band_mhz=[90.0, 60.0]"])


def test_noise_models_of_a_file_without_sigma(tmp_path):
    p = bundled_path()
    with pytest.raises(ConfigError, match="noise.model"):
        load_measured(load_config(None, ['noise.model="given"']), p)
    given = load_measured(load_config(None, ["noise.sigma_k=0.025"]), p)
    w = weights_of(given)
    assert np.allclose(given.sigma_k, 0.025 / np.sqrt(w)) and set(w) == {0.5, 1.0}
    radio = load_measured(load_config(None, ['beam.kind="gaussian"']), p)
    assert np.allclose(radio.sigma_k, radio.t_k / np.sqrt(0.4e6 * 86400 * 10 * w))


def test_noise_level_estimate_is_close_to_the_truth():
    rng = np.random.default_rng(5)
    f = np.linspace(50, 100, 200)
    w = np.where(np.arange(200) % 3 == 0, 0.5, 1.0)
    t = 2000 * (f / 75) ** -2.5 + 0.03 * rng.standard_normal(200) / np.sqrt(w)
    assert estimate_noise_level(t, w) == pytest.approx(0.03, rel=0.15)


def test_measured_spectrum_round_trips_through_netcdf(tmp_path):
    cfg = _cfg()
    d = load_measured(cfg, bundled_path())
    write_observed_spectrum(d, tmp_path / "obs.nc")
    back = read_spectrum_data(tmp_path / "obs.nc", cfg)
    assert np.array_equal(back.t_k, d.t_k) and np.array_equal(weights_of(back), weights_of(d))
    assert back.meta["measured"] and back.meta["noise_model"] == "fit"
    again = load_measured(cfg, tmp_path / "obs.nc")
    assert np.array_equal(again.t_k, d.t_k)


def test_bundled_file_is_what_its_script_writes(tmp_path):
    out = write_synthetic(tmp_path / "s.csv")
    assert out.read_bytes() == Path(bundled_path()).read_bytes()
    ts = read_text_spectrum(out)
    assert ts.sigma_k is None and ts.flagged.sum() == 8 and ts.freq_mhz.size == 120
