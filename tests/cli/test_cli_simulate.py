"""``eorinfer simulate``: outputs on the built-in defaults and on Haslam, settings, bad input."""

from __future__ import annotations

import json

import healpy as hp
import numpy as np
import pytest
from astropy.io import fits

from eorinfer.cli import main
from eorinfer.products.spectrum import read_spectrum
from eorinfer.utils.outdir import OWNER_MARK


def _run(capsys, *argv):
    code = main(["simulate", *argv])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def test_default_run_writes_spectrum_plot_and_config(tmp_path, capsys):
    out = tmp_path / "sim"  # the quick start on a Gaussian beam (its station beam needs a design)
    code, stdout, _ = _run(capsys, "--out", str(out), "--json", "--set", "beam.kind=gaussian")
    assert code == 0
    payload = json.loads(stdout)
    freq = np.array(payload["freq_mhz"])
    np.testing.assert_allclose(freq, np.arange(50.0, 110.5, 1.0))
    assert payload["sky_is_approximation"] is True
    assert {p.name for p in out.iterdir()} - {OWNER_MARK} == {"spectrum.nc", "spectrum.png",
                                               "config_complete.toml"}
    spec = read_spectrum(out / "spectrum.nc")
    np.testing.assert_allclose(spec.t_ant_k, payload["t_ant_k"], rtol=1e-12)
    assert spec.is_approximation and "approximation" in spec.sky_label
    assert spec.meta["config_hash"] and spec.meta["eorinfer_version"]
    # synchrotron-like: T falls with frequency with a slope near the sky's -2.7
    slope = np.polyfit(np.log(freq), np.log(spec.t_ant_k), 1)[0]
    assert -2.75 < slope < -2.6


def test_haslam_run_with_the_documented_settings(tmp_path, capsys, haslam_path):
    out = tmp_path / "haslam"
    code, stdout, _ = _run(
        capsys, "--out", str(out), "--json",
        "--set", f"sky.map={haslam_path}", "--set", "sky.spectral_index=-2.5",
        "--set", "site.latitude_deg=-26.7", "--set", "beam.kind=gaussian",
        "--set", "beam.theta_b_deg=20", "--set", "beam.ref_freq_mhz=80",
        "--set", "beam.width_index=0.5", "--set", "freqs.start_mhz=60",
        "--set", "freqs.stop_mhz=80", "--set", "freqs.step_mhz=2",
        "--set", "observation.lst_bins=6")
    assert code == 0
    payload = json.loads(stdout)
    assert payload["freq_mhz"] == [60.0 + 2 * i for i in range(11)]  # stop is inclusive
    assert not payload["sky_is_approximation"]
    spec = read_spectrum(out / "spectrum.nc")
    assert spec.t_lst_k.shape == (6, 11) and spec.lst_hours.shape == (6,)
    assert spec.latitude_deg == -26.7
    np.testing.assert_allclose(spec.t_lst_k.mean(axis=0), spec.t_ant_k, rtol=0.05)


@pytest.mark.parametrize(("kind", "label"), [("dipole", "dipole L = 1 m"),
                                             ("halfwave_dipole", "half-wave dipole"),
                                             ("isotropic", "isotropic")])
def test_other_beam_kinds(tmp_path, capsys, kind, label):
    code, stdout, _ = _run(capsys, "--out", str(tmp_path), "--json", "--no-plots",
                           "--beam-profiles", "--set", f"beam.kind={kind}",
                           "--set", "freqs.stop_mhz=54", "--set", "sky.nside=16")
    assert code == 0 and label in json.loads(stdout)["beam"]
    assert {p.name for p in tmp_path.iterdir()} - {OWNER_MARK} == {
        "spectrum.nc", "beam_profiles.png", "config_complete.toml"}


def _bad_maps(tmp_path):
    image = tmp_path / "image.fits"
    fits.PrimaryHDU(np.zeros((4, 4))).writeto(image)
    holes = tmp_path / "holes.fits"
    m = np.full(hp.nside2npix(8), 20.0)
    m[5] = hp.UNSEEN
    hp.write_map(str(holes), m, dtype=np.float64, coord="G")
    from eorinfer.beam.cube import write_beam_cube

    cube = write_beam_cube(tmp_path / "cube.fits", [60.0, 80.0],
                           np.ones((2, hp.nside2npix(8))))
    return image, holes, cube


@pytest.mark.parametrize(("settings", "message"), [
    (["freqs.start_mhz=0"], "freqs.start_mhz"),
    (["freqs.start_mhz=90", "freqs.stop_mhz=80"], "freqs.stop_mhz"),
    (["site.latitude_deg=91"], "site.latitude_deg"),
    (["sky.map=MISSING"], "does not exist"),
    (["sky.map=IMAGE"], "not a HEALPix map"),
    (["sky.map=HOLES"], "UNSEEN"),
    (["beam.kind=file", "beam.file=CUBE"], "covers 60-80 MHz"),
    (["beam.kind=station"], "design.file"),
    ([], "design.file"),  # no file: the quick start, whose station beam needs a design.nc
])
def test_bad_input_is_a_clear_error_and_writes_nothing(tmp_path, capsys, settings, message):
    image, holes, cube = _bad_maps(tmp_path)
    subs = {"MISSING": str(tmp_path / "absent.fits"), "IMAGE": str(image),
            "HOLES": str(holes), "CUBE": str(cube)}
    argv = ["--out", str(tmp_path / "out")]
    for s in settings:
        key, value = s.split("=", 1)
        argv += ["--set", f"{key}={subs.get(value, value)}"]
    code, stdout, stderr = _run(capsys, *argv)
    assert code == 2
    assert message in stderr and stdout == ""
    assert not (tmp_path / "out").exists()


def test_config_file_with_relative_map_path(tmp_path, capsys, haslam_path):
    import os

    folder = tmp_path / "analysis"
    folder.mkdir()
    rel = os.path.relpath(haslam_path, folder)  # relative to the TOML file, not to the cwd
    (folder / "run.toml").write_text(
        f'name = "rel"\n[sky]\nmap = "{rel}"\nnside = 16\n'
        "[freqs]\nstart_mhz = 70.0\nstop_mhz = 74.0\n"
        '[beam]\nkind = "gaussian"\n')  # a file starts from the quick start's station beam
    code, stdout, _ = _run(capsys, str(folder / "run.toml"), "--json", "--no-plots",
                           "--out", str(tmp_path / "o"))
    assert code == 0
    payload = json.loads(stdout)
    assert payload["freq_mhz"] == [70.0, 71.0, 72.0, 73.0, 74.0]
    assert "haslam408_nside64.fits" in payload["sky"] and not payload["sky_is_approximation"]
