"""``eorinfer fit`` and ``eorinfer run`` on a measured spectrum (bundled synthetic file)."""

import json

import numpy as np

from eorinfer.cli import main

EXAMPLE = "models/measured_example.toml"
# plumbing tests: the trough's shape fixed at the truth, A and sigma0_k free (fast)
FAST = ["--set", "sampler.progress=false", "--set", "sampler.dynesty.nlive=40", "--set",
        "sampler.dynesty.dlogz=1.0", "--set", 'sampler.dynesty.sample="unif"',
        "--set", 'priors.nu0={dist="fixed", value=78.0}',
        "--set", 'priors.w={dist="fixed", value=19.0}',
        "--set", 'priors.tau_flat={dist="fixed", value=7.0}']


def test_fit_on_the_example_writes_measured_outputs(tmp_path, capsys):
    out = tmp_path / "fit"
    code = main(["fit", EXAMPLE, "--set", "sampler.name=dynesty", "--out", str(out), "--json",
                 *FAST])
    assert code == 0
    payload = json.loads(capsys.readouterr().out)
    assert payload["samplers"]["dynesty"]["params"][-1] == "sigma0_k"
    res = json.loads((out / "residuals.json").read_text())["dynesty"]
    assert res["dof"] == 112 - 7 and res["k"] == 7  # A, sigma0 and 5 foreground coefficients
    assert 0.5 < res["chi2_dof"] < 2.0
    assert payload["residuals"]["dynesty"]["verdict"] == "consistent with the noise"
    assert (out / "predictive_dynesty.png").is_file()
    from eorinfer.pipeline.observed_data import read_spectrum_data

    obs = read_spectrum_data(out / "observed.nc")
    assert obs.truth is None and obs.meta["measured"] and obs.t_k.size == 112


def test_data_file_set_overrides_the_file_and_bad_grid_is_refused(tmp_path, capsys):
    from eorinfer.inference.synthetic import write_synthetic

    flat = write_synthetic(tmp_path / "flat.csv", trough=False)
    code = main(["fit", EXAMPLE, "--set", f"data.file={flat}", "--set", "sampler.name=dynesty",
                 "--no-plots", "--out", str(tmp_path / "f"), *FAST,
                 "--set", "data.band_mhz=[60.0, 90.0]"])
    assert code == 0
    from eorinfer.pipeline.observed_data import read_spectrum_data

    obs = read_spectrum_data(tmp_path / "f" / "observed.nc")
    assert obs.meta["data_file"].endswith("flat.csv")
    assert np.all((obs.freq_mhz >= 60) & (obs.freq_mhz <= 90))
    capsys.readouterr()
    code = main(["fit", EXAMPLE, "--set", "sampler.name=dynesty", "--out", str(tmp_path / "g"),
                 *FAST, "--set", 'data.freqs="error"'])
    assert code == 2
    assert "freqs" in capsys.readouterr().err


def test_run_on_the_example_is_data_fit_report(tmp_path):
    out = tmp_path / "run"
    code = main(["run", EXAMPLE, "--out", str(out), "--quiet", *FAST, "--set",
                 'sampler.name="dynesty"'])
    assert code == 0
    stages = json.loads((out / "stages.json").read_text())["stages"]
    assert [s["name"] for s in stages][:2] == ["inject", "fit"]
    assert stages[0]["summary"]["measured"] and stages[0]["summary"]["n_flagged"] == 8
    md = (out / "report.md").read_text()
    assert "no true values" in md and "chi^2/dof" in md and "predictive_dynesty" in md
    assert "NOT DRAWN" not in md


def test_chi2_verdict_says_a_poor_fit_plainly():
    from eorinfer.inference.residuals import chi2_verdict

    assert chi2_verdict(103.0, 102) == "consistent with the noise"
    assert chi2_verdict(300.0, 102).startswith("NOT consistent: chi^2 is 13.9 sd above")
    assert chi2_verdict(40.0, 102).startswith("NOT consistent")
