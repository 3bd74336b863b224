"""The recovery study's harness (docs/recovery.md): the numbers it reports mean what they say.

On an achromatic beam, where the fitted foreground family holds the sky exactly the 21 cm
trough is recovered without bias and with calibrated intervals; a foreground too stiff for
the sky (degree 1) biases it by many posterior sd and the row says so (the test's power).
"""

from __future__ import annotations

import pytest

from eorinfer.config import load_config
from eorinfer.errors import ConfigError
from eorinfer.pipeline.recovery_study import StudyCell, run_study, summarise

# an achromatic Gaussian beam on a curved power-law sky (log T quadratic in log nu, so a
# degree-2 log-polynomial holds it exactly), 31 channels, a 200 mK Gaussian trough, 5 mK noise
BASE = ["likelihood.marginalise_foreground=true", "sky.cmb_handling=\"include\"",
        "sky.index_curvature=3e-4",
        "beam.kind=\"gaussian\"", "beam.element=\"gaussian\"", "beam.width_index=0.0",
        "freqs.step_mhz=2.0", "signal.model=\"gaussian\"", "signal.params.A=-200.0",
        "noise.sigma_k=0.005", "sampler.dynesty.nlive=80",
        "sampler.dynesty.ess_min=100.0", "sampler.progress=false",
        "priors.A={dist=\"uniform\", min=-1000.0, max=0.0}",
        "priors.nu0={dist=\"uniform\", min=55.0, max=95.0}",
        "priors.sigma={dist=\"uniform\", min=3.0, max=25.0}",
        "priors.b={dist=\"fixed\", value=0.0}"]


def _study(degree: int) -> dict:
    cfg = load_config(None, overrides=BASE)
    rows = run_study(cfg, [StudyCell("element", "uniform", "logpoly", degree)], [1, 2, 3])
    return rows[0]


def test_an_exact_foreground_recovers_the_trough_and_detects_it():
    row = _study(2)
    assert row["n_converged"] == row["n_seeds"] == 3, row
    for p in ("A", "nu0", "sigma"):
        assert abs(row["bias_sd"][p]) < 3.0 * max(row["bias_sd_err"][p], 0.5), (p, row)
    assert row["width"]["A"] < 60.0  # mK: the trough is measured, not prior-wide
    assert row["ln_b"] > 10.0 and row["ln_b_err_max"] < 1.0, row
    assert row["coverage_95"]["A"] >= 2 / 3


def test_a_stiff_foreground_shows_as_a_bias_of_many_sd():
    row = _study(1)  # a straight line in log-log misses the curvature (about 0.5 K)
    assert max(abs(v) for v in row["bias_sd"].values()) > 5.0, row


def test_unconverged_fits_are_counted_and_left_out():
    rec = {"converged": True, "z": {"A": 0.5}, "sd": {"A": 2.0}, "in68": {"A": True},
           "in95": {"A": True}, "ln_b": 3.0, "ln_b_err": 0.1, "sigma_min_mk": 5.0}
    bad = {**rec, "converged": False, "z": {"A": 99.0}}
    row = summarise(StudyCell("element", "uniform", "logpoly", 3), [rec, rec, bad])
    assert row["n_converged"] == 2 and row["bias_sd"]["A"] == 0.5
    assert row["verdict"] == "1 unconverged fits left out"
    none = summarise(StudyCell("element", "uniform", "logpoly", 3), [bad])
    assert none["verdict"] == "no converged fit" and "bias_sd" not in none


@pytest.mark.parametrize("cell", [StudyCell("dish", "uniform", "logpoly", 3),
                                  StudyCell("element", "uniform", "logpoly", 3, lst_bins=1)])
def test_a_bad_cell_is_refused_in_one_line(cell):
    with pytest.raises(ConfigError, match="study"):
        run_study(load_config(None, overrides=BASE), [cell], [1, 2])
