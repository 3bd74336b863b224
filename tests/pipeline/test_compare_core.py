"""Model-comparison bookkeeping: grid, Bayes factors with seed scatter, BIC/AIC."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.pipeline.compare import (
    EvidenceRun,
    compare_table,
    grid_specs,
    information_criteria,
    jeffreys,
)
from eorinfer.pipeline.compare_io import write_compare


def test_grid_is_two_scans_without_duplicates():
    specs = grid_specs("tanh", 7, ("none", "tanh", "gaussian"), (3, 5, 7, 8))
    labels = [s.label for s in specs]
    assert labels[0] == "tanh, degree 7" and len(set(labels)) == len(labels) == 6
    assert {s.scan for s in specs} == {"reference", "signal", "degree"}


def test_information_criteria():
    bic, aic = information_criteria(-10.0, 3, 100)
    assert bic == pytest.approx(3 * np.log(100) + 20) and aic == pytest.approx(26.0)


def test_table_bayes_factor_and_scatter():
    specs = grid_specs("tanh", 7, ("none", "tanh"), ())
    runs = [EvidenceRun("tanh, degree 7", s, z, 0.1, 5.0, 12, 61) for s, z in
            enumerate((10.0, 10.2, 9.8))]
    runs += [EvidenceRun("none, degree 7", s, z, 0.1, -50.0, 8, 61) for s, z in
             enumerate((-40.0, -40.4))]
    rows = {r["model"]: r for r in compare_table(runs, specs, "tanh, degree 7")}
    ref, none = rows["tanh, degree 7"], rows["none, degree 7"]
    assert ref["ln_bayes_vs_reference"] == 0 and ref["logz_scatter"] == pytest.approx(0.2)
    assert none["ln_bayes_vs_reference"] == pytest.approx(-50.2)
    expected_err = np.sqrt(np.var([-40.0, -40.4], ddof=1) / 2 + np.var([10, 10.2, 9.8], ddof=1) / 3)
    assert none["ln_bayes_err"] == pytest.approx(expected_err)
    assert none["dBIC_vs_reference"] == pytest.approx(-4 * np.log(61) + 110.0)
    assert none["verdict"] == "strong (against)"
    assert jeffreys(0.3) == "inconclusive" and jeffreys(3.0) == "moderate (for)"


def test_write_compare(tmp_path):
    specs = grid_specs("tanh", 7, ("none",), ())
    runs = [EvidenceRun(s.label, 1, -1.0 * i, 0.1, 0.0, 3, 10) for i, s in enumerate(specs)]
    files = write_compare(compare_table(runs, specs, specs[0].label), runs, tmp_path)
    assert "none, degree 7" in files["md"].read_text()
    assert files["csv"].read_text().count("\n") == 3


def test_prior_width_sensitivity_and_error_combination():
    specs = grid_specs("tanh", 7, ("none",), ())
    ref, none = specs[0].label, specs[1].label
    runs = [EvidenceRun(ref, s, 10.0 + d, 0.3, 5.0, 12, 61) for s, d in enumerate((0, .1, -.1))]
    runs += [EvidenceRun(none, s, 7.0, 0.0, 0.0, 8, 61) for s in range(3)]
    # at W/10 the signal model loses 3 nats more than the no-signal model: the verdict flips
    runs += [EvidenceRun(ref, 0, 20.0, 0.3, 5.0, 12, 61, width_factor=0.1),
             EvidenceRun(none, 0, 20.0, 0.0, 0.0, 8, 61, width_factor=0.1),
             EvidenceRun(ref, 0, 0.0, 0.3, 5.0, 12, 61, width_factor=10.0),
             EvidenceRun(none, 0, -3.0, 0.0, 0.0, 8, 61, width_factor=10.0)]
    rows = {r["model"]: r for r in compare_table(runs, specs, ref)}
    r = rows[none]
    assert r["ln_bayes_vs_reference"] == pytest.approx(-3.0)
    assert r["ln_bayes_width_x0.1"] == pytest.approx(0.0)
    assert r["ln_bayes_width_x10"] == pytest.approx(-3.0)
    assert r["prior_sensitive"] and not rows[ref]["prior_sensitive"]
    # the error of the reference mean is dynesty's 0.3 / sqrt(3), larger than the scatter
    assert r["ln_bayes_err"] == pytest.approx(0.3 / np.sqrt(3))
    assert not r["few_seeds"]


def test_degree_chosen_by_posterior_stability():
    from eorinfer.pipeline.compare import stable_degree

    specs = grid_specs("tanh", 7, (), (3, 5, 7, 9))
    means = {3: 2.0, 5: 1.2, 7: 1.02, 9: 1.0}  # degree 3 and 5 pull the 21 cm posterior
    runs = [EvidenceRun(s.label, 1, 0.0, 0.1, 0.0, 10, 61, signal_mean={"zT": means[s.degree]},
                        signal_sd={"zT": 0.1}) for s in specs]
    out = stable_degree(runs, specs)
    assert out["degree"] == 7
    assert out["shifts"][3] == pytest.approx(10.0) and out["shifts"][7] == pytest.approx(0.2)
