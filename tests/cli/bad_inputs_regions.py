"""Bad-input rows for the regions foreground (issue #25 item 3).

Collected by ``tests/cli/test_bad_inputs.py`` (row: id, argv, message fragment, set-up,
environment). The regions are cut from an index map by quantiles, so a uniform sky makes one
region only; the likelihood takes a fixed noise sd; the index map is named like sky.index_map.
"""

from __future__ import annotations

from pathlib import Path

TOML = ('[beam]\nkind = "gaussian"\n[noise]\neta_max = 2.5\n[sky]\nnside = 8\n'
        '[freqs]\nstep_mhz = 10.0\n[signal]\nmodel = "none"\n'
        '[foreground]\nmodel = "regions"\n')


def _setup(tmp: Path) -> None:
    (tmp / "fit.toml").write_text(TOML)


FIT = ["fit", "{tmp}/fit.toml", "--out", "{out}", "--no-plots"]

CASES = [
    ("regions-more-than-the-uniform-sky-has", FIT + ["--set", "foreground.regions=2"],
     "foreground.regions = 2 is not allowed: expected a number of regions whose beta "
     "quantiles all hold pixels (the index map has 1 distinct value(s)", _setup, {}),
    ("regions-zero", FIT + ["--set", "foreground.regions=0"],
     "foreground.regions = 0 is not allowed", _setup, {}),
    ("regions-fitted-noise", FIT + ["--set", "noise.model=fit"],
     "foreground.model = 'regions' is not allowed: expected a family other than 'regions' "
     "with noise.model = 'fit'", _setup, {}),
    ("regions-index-map-unknown", FIT + ["--set", "foreground.regions_index_map="
                                         "brightness_latitud"],
     "foreground.regions_index_map = 'brightness_latitud' is not allowed: expected a "
     "construction name", _setup, {}),
]

SBC = ["sbc", "{tmp}/fit.toml", "--set", "sbc.n=4", "--out", "{out}"]

CASES += [
    # eorinfer sbc runs the regions fits; refused before any simulation: no 21 cm model, and
    # free amplitudes in K >= 2 LST bins (no fit supports them)
    ("regions-sbc-no-signal", SBC,
     "signal.model = 'none' is not allowed: expected a 21 cm model with parameters for SBC",
     _setup, {}),
    ("regions-sbc-free-lst-bins", SBC + ["--set", "signal.model=gaussian", "--set",
                                         "foreground.regions_amplitude=free", "--set",
                                         "likelihood.lst_bins=2", "--set",
                                         "observation.lst_bins=2"],
     "foreground.regions_amplitude = 'free' is not allowed: expected 'fixed' with "
     "likelihood.lst_bins >= 2", _setup, {}),
]

CASES += [
    # the amplitude option takes two words; free amplitudes are one set for the 24 h fit only
    ("regions-amplitude-unknown", FIT + ["--set", "foreground.regions_amplitude=half"],
     "foreground.regions_amplitude = 'half' is not allowed", _setup, {}),
    ("regions-amplitude-free-lst-bins", FIT + ["--set", "foreground.regions_amplitude=free",
                                               "--set", "likelihood.lst_bins=2", "--set",
                                               "observation.lst_bins=2"],
     "foreground.regions_amplitude = 'free' is not allowed: expected 'fixed' with "
     "likelihood.lst_bins >= 2", _setup, {}),
    ("regions-compare-zero", ["compare", "{tmp}/fit.toml", "--set", "compare.regions=[0, 2]",
                              "--out", "{out}"],
     "compare.regions", _setup, {}),
]
