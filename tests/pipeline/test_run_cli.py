"""CLI wiring of run / compare / sbc: bad input gives exit status 2 and a clear message."""

from __future__ import annotations

from eorinfer.cli import main


def test_missing_config_file(capsys, tmp_path):
    for cmd in ("run", "compare", "sbc"):
        assert main([cmd, str(tmp_path / "nope.toml")]) == 2
        assert "does not exist" in capsys.readouterr().err


def test_sbc_needs_at_least_one_draw(capsys, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[signal]\nmodel = "gaussian"\n')
    assert main(["sbc", str(cfg), "--set", "sbc.n=0", "--out", str(tmp_path / "o")]) == 2
    assert "sbc.n" in capsys.readouterr().err


def test_unknown_setting_is_named(capsys, tmp_path):
    assert main(["run", "--set", "run.stagez=['design']", "--out", str(tmp_path)]) == 2
    assert "did you mean 'stages'" in capsys.readouterr().err


def test_compare_needs_priors_of_the_other_models(capsys, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text('[beam]\nkind = "gaussian"\n[noise]\neta_max = 1.0\n'
                   '[signal]\nmodel = "tanh"\n[compare]\nsignal_models = ["flattened_gaussian"]\n'
                   'degrees = []\n[likelihood]\nmarginalise_foreground = true\n'
                   '[priors]\nJ0 = {dist = "fixed", value = 10.0}\n'
                   'zJ = {dist = "uniform", min = 14.0, max = 26.0}\n'
                   'dzJ = {dist = "fixed", value = 3.0}\nT0 = {dist = "fixed", value = 1000.0}\n'
                   'zT = {dist = "fixed", value = 8.0}\ndzT = {dist = "fixed", value = 4.0}\n'
                   'x0 = {dist = "fixed", value = 1.0}\nzx = {dist = "fixed", value = 10.0}\n'
                   'dzx = {dist = "fixed", value = 2.0}\n'
                   '[priors.foreground]\ndist = "auto_foreground"\nwidth = 1000.0\n'
                   '[sky]\nnside = 8\n[freqs]\nstep_mhz = 5.0\n')  # 13 channels > 8 fg terms
    assert main(["compare", str(cfg), "--out", str(tmp_path / "o"), "--quiet",
                 "--set", "compare.seeds=[1]", "--set", "compare.sampler.dynesty.nlive=20"]) == 2
    # the quick start brings priors for "gaussian" only: another model still needs its own
    assert "compare.priors.flattened_gaussian" in capsys.readouterr().err
