"""`eorinfer compare` over the number N of index regions (issue #25 item 3): the grid, the scan
statistics, the tables, and (slow) the evidence on a sky of two index values."""

from __future__ import annotations

import json

import numpy as np
import pytest

from eorinfer.config import config_from_dict
from eorinfer.pipeline.compare import (
    EvidenceRun,
    compare_table,
    comparison_specs,
    regions_scan,
    spec_config,
)
from eorinfer.pipeline.compare_io import regions_markdown, write_compare


def _cfg(fg: dict | None = None, compare: dict | None = None, priors: dict | None = None):
    return config_from_dict({
        "sky": {"nside": 8, "index_map": "brightness_latitude"}, "beam": {"kind": "gaussian"},
        "freqs": {"step_mhz": 5.0}, "noise": {"sigma_k": 0.01},
        "signal": {"model": "gaussian", "params": {"A": -150.0, "nu0": 75.0, "sigma": 10.0}},
        "foreground": {"model": "regions", "regions": 2, **(fg or {})},
        "priors": {"A": {"dist": "uniform", "min": -400.0, "max": 0.0},
                   "beta_3": {"dist": "uniform", "min": 2.4, "max": 2.7}, **(priors or {})},
        "compare": {"regions": [1, 2, 3, 3], "signal_models": ["none", "gaussian"],
                    "degrees": [3, 5], **(compare or {})}})


def test_the_grid_scans_n_and_each_row_has_its_regions_and_priors():
    """Configured regions family: reference and signal rows labelled by N, no degree rows (the
    family has no degree), one row per other listed N (duplicates once); each row's
    configuration has its N, and [priors.beta_3] only where region 3 exists."""
    cfg = _cfg()
    specs = comparison_specs(cfg)
    assert [s.label for s in specs] == ["gaussian, 2 regions", "none, 2 regions",
                                       "gaussian, 1 region", "gaussian, 3 regions"]
    assert [s.scan for s in specs] == ["reference", "signal", "regions", "regions"]
    assert [s.regions for s in specs] == [2, 2, 1, 3]
    for s in specs:
        scfg = spec_config(cfg, s)
        assert scfg.foreground.model == "regions" and scfg.foreground.regions == s.regions
        assert ("beta_3" in scfg.priors) == (s.regions >= 3)
    # another configured family: its degree scan stays, the N rows use the regions family
    other = comparison_specs(_cfg(fg={"model": "logpoly", "degree": 4},
                                  compare={"regions": [1, 2]}))
    assert [s.label for s in other][-2:] == ["gaussian, 1 region", "gaussian, 2 regions"]
    assert "gaussian, degree 3" in [s.label for s in other]
    assert spec_config(_cfg(fg={"model": "logpoly"}), other[-1]).foreground.model == "regions"
    assert "beta_3" not in spec_config(_cfg(fg={"model": "logpoly"}), other[0]).priors


def _runs(three: tuple[float, ...] = (15.0, 15.2, 15.4)) -> tuple[list[EvidenceRun], list]:
    specs = comparison_specs(_cfg(compare={"signal_models": []}))
    z = {"gaussian, 2 regions": [10.0, 11.0, 12.0], "gaussian, 1 region": [-500.0] * 3,
         "gaussian, 3 regions": list(three)}
    runs = [EvidenceRun(label, seed, v, 0.3, v + 20.0, 2, 13,
                        signal_mean={"A": -150.0 - seed, "beta_1": 2.5},
                        signal_sd={"A": 10.0, "beta_1": 1e-5})
            for label, vals in z.items() for seed, v in enumerate(vals, 1)]
    return runs, specs


def test_the_scan_names_the_evidence_preferred_n_with_ln_b_against_it():
    """ln B vs the best N is the difference of seed means, its error the two rows' errors in
    quadrature (each the larger of scatter / sqrt(3) and sqrt(mean logzerr^2 / 3)); the 21 cm
    posterior of each row is that of its seed of the largest ln Z, without the region
    indices."""
    runs, specs = _runs()
    rows = compare_table(runs, specs, specs[0].label)
    scan = regions_scan(rows)
    assert scan["preferred_regions"] == 3
    by_n = {r["regions"]: r for r in scan["rows"]}
    assert [r["regions"] for r in scan["rows"]] == [1, 2, 3]
    err2 = max(1.0 / np.sqrt(3), 0.3 / np.sqrt(3))  # scatter of 10, 11, 12 is 1
    err3 = max(0.2 / np.sqrt(3), 0.3 / np.sqrt(3))
    assert by_n[2]["ln_bayes_vs_best"] == pytest.approx(11.0 - 15.2)
    assert by_n[2]["ln_bayes_vs_best_err"] == pytest.approx(np.hypot(err2, err3))
    assert by_n[3]["ln_bayes_vs_best"] == 0.0 and by_n[3]["verdict"] == "best"
    assert by_n[1]["verdict"] == "strong (against)"
    assert by_n[2]["signal_mean"] == {"A": -153.0} and by_n[2]["signal_sd"] == {"A": 10.0}
    assert scan["within_error"] == []  # N = 2 is 7 errors below N = 3
    assert regions_scan(rows[:1]) is None  # one N is no scan


def test_a_seed_that_missed_the_mode_leaves_the_preference_unresolved():
    """One seed of N = 3 far below the others (a missed mode): its seed mean drops below N = 2
    but with a scatter error that makes ln B(3 vs best) unresolved, and the scan says so."""
    runs, specs = _runs(three=(15.0, 15.2, -130.0))
    scan = regions_scan(compare_table(runs, specs, specs[0].label))
    assert scan["preferred_regions"] == 2
    assert scan["within_error"] == [3]
    md = "\n".join(regions_markdown(scan))
    assert "N = 2 (not resolved against N = 3: ln B within 2 errors of 0" in md


def test_the_tables_say_the_preferred_n_and_that_prior_sensitivity_was_not_checked(tmp_path):
    """compare.md carries the N table and 'not checked' (None) instead of 'no'; compare.json
    the scan under 'regions'."""
    from eorinfer.pipeline.compare import _mark_unchecked

    runs, specs = _runs()
    cfg = _cfg()
    rows = compare_table(runs, specs, specs[0].label)
    _mark_unchecked(cfg, rows, specs)
    assert all(r["prior_sensitive"] is None for r in rows)
    assert all(r["prior_sensitivity"].startswith("not checked") for r in rows)
    scan = regions_scan(rows)
    write_compare(rows, runs, tmp_path, {}, scan)
    md = (tmp_path / "compare.md").read_text()
    assert "preferred by the evidence: N = 3." in md
    assert "| 2 | 11.00 +- 0.58 | -4.20 +- 0.60 | moderate (against) | not checked | " \
           "A = -153 +- 10 |" in md
    assert "Foreground degree chosen" not in md  # the family has no degree scan
    body = json.loads((tmp_path / "compare.json").read_text())
    assert body["regions"]["preferred_regions"] == 3


def test_compare_regions_must_be_positive():
    from eorinfer.errors import ConfigError

    with pytest.raises(ConfigError, match="compare.regions"):
        _cfg(compare={"regions": [0, 2]})


CMP_TOML = """
name = "regionscmp"
[beam]
kind = "gaussian"
width_index = 0.5
[sky]
nside = 8
index_map = "two_index.fits"
[freqs]
step_mhz = 5.0
[noise]
sigma_k = 0.01
[signal]
model = "gaussian"
params = {A = -150.0, nu0 = 75.0, sigma = 10.0, b = 0.0}
[foreground]
model = "regions"
regions = 2
[priors]
A = {dist = "uniform", min = -400.0, max = 0.0}
nu0 = {dist = "fixed", value = 75.0}
sigma = {dist = "fixed", value = 10.0}
b = {dist = "fixed", value = 0.0}
[sampler]
name = "dynesty"
progress = false
[sampler.dynesty]
nlive = 50
dlogz = 0.5
sample = "rslice"
[compare]
regions = [1, 2]
signal_models = []
seeds = [1, 2]
[compare.sampler.dynesty]
nlive = 50
dlogz = 0.5
sample = "rslice"
"""


@pytest.mark.slow
def test_eorinfer_compare_over_n_prefers_the_true_number_of_regions(tmp_path, capsys):
    """A sky of two index values (2.5 / 2.6 on the two halves by brightness): `eorinfer
    compare --json` over N = 1, 2 prefers N = 2 by far more than its error, names it, and its
    A posterior holds the injected -150 mK within 4 sd."""
    import healpy as hp

    from eorinfer.cli import main
    from eorinfer.config.simulate import SkyConfig
    from eorinfer.sky import make_sky

    sky = make_sky(SkyConfig(nside=8))
    order = np.argsort(sky.t_ref_k, kind="stable")
    alpha = np.full(sky.npix, -2.6)
    alpha[order[sky.npix // 2:]] = -2.5
    hp.write_map(str(tmp_path / "two_index.fits"), alpha, coord="C", dtype=np.float64)
    (tmp_path / "cmp.toml").write_text(CMP_TOML)
    import os

    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        assert main(["compare", "cmp.toml", "--out", "out", "--json", "--quiet"]) == 0
    finally:
        os.chdir(cwd)
    out = json.loads(capsys.readouterr().out)
    scan = out["regions"]
    assert scan["preferred_regions"] == 2
    one = next(r for r in scan["rows"] if r["regions"] == 1)
    two = next(r for r in scan["rows"] if r["regions"] == 2)
    assert one["ln_bayes_vs_best"] < -100 * one["ln_bayes_vs_best_err"]
    assert abs(two["signal_mean"]["A"] + 150.0) < 4 * two["signal_sd"]["A"]
    assert all(r["prior_sensitive"] is None for r in out["rows"])


def test_a_band_of_the_regions_family_says_not_checked(tmp_path):
    """compare_bands.md keeps a band's unchecked prior sensitivity (None) as 'not checked'."""
    from eorinfer.pipeline.compare_io import write_bands

    row = {"band_mhz": [50.0, 80.0], "n_channels": 7, "ln_b_signal_vs_none": 23.4,
           "ln_b_err": 0.9, "verdict": "strong (for)", "dBIC_signal_vs_none": -45.8,
           "rms_signal_mk": 7.9, "rms_none_mk": 27.3, "prior_sensitive": None,
           "few_seeds": False}
    write_bands([row, {**row, "band_mhz": [80.0, 110.0], "prior_sensitive": False}], tmp_path)
    md = (tmp_path / "compare_bands.md").read_text()
    assert "| 50-80 | 7 | +23.40 +- 0.90 | strong (for) | not checked |" in md
    assert "| 80-110 | 7 | +23.40 +- 0.90 | strong (for) | no |" in md
    assert "WARNING" not in md
