"""The model-comparison figures draw the table's ln B and errors and each model's posterior."""

from __future__ import annotations

import json

import numpy as np

from eorinfer.report.compare_plots import evidence_figure, plot_compare, posterior_overlay_figure

ROWS = [
    {"model": "tanh, degree 7", "ln_bayes_vs_reference": 0.0, "ln_bayes_err": 0.0,
     "logz_mean": 200.83, "verdict": "reference"},
    {"model": "none, degree 7", "ln_bayes_vs_reference": 0.27, "ln_bayes_err": 0.07,
     "logz_mean": 201.10, "verdict": "inconclusive"},
    {"model": "tanh, degree 5", "ln_bayes_vs_reference": 14.43, "ln_bayes_err": 0.16,
     "logz_mean": 215.26, "verdict": "strong (for)"},
]
RUNS = [
    {"label": "tanh, degree 7", "seed": 1, "width_factor": 1.0,
     "signal_mean": {"J0": 25.0, "zJ": 21.0}, "signal_sd": {"J0": 12.0, "zJ": 3.0}},
    {"label": "tanh, degree 7", "seed": 2, "width_factor": 1.0,  # a later seed: not drawn
     "signal_mean": {"J0": 99.0, "zJ": 99.0}, "signal_sd": {"J0": 1.0, "zJ": 1.0}},
    {"label": "none, degree 7", "seed": 1, "width_factor": 1.0,
     "signal_mean": None, "signal_sd": None},
    {"label": "tanh, degree 5", "seed": 1, "width_factor": 10.0,  # wider prior: not drawn
     "signal_mean": {"J0": -50.0, "zJ": 5.0}, "signal_sd": {"J0": 1.0, "zJ": 1.0}},
    {"label": "tanh, degree 5", "seed": 1, "width_factor": 1.0,
     "signal_mean": {"J0": 26.0, "zJ": 18.5}, "signal_sd": {"J0": 10.0, "zJ": 1.0}},
]


def test_evidence_bars_are_the_table_ln_b_and_errors():
    fig = evidence_figure(ROWS)
    (ax,) = fig.axes
    (bars,) = ax.containers
    x, y = bars.lines[0].get_data()
    np.testing.assert_array_equal(x, [r["ln_bayes_vs_reference"] for r in ROWS])
    (segments,) = bars.lines[2]
    half = [abs(s[1, 0] - s[0, 0]) / 2 for s in segments.get_segments()]
    np.testing.assert_allclose(half, [r["ln_bayes_err"] for r in ROWS], atol=1e-12)
    labels = [t.get_text() for t in ax.get_yticklabels()]
    assert labels == [r["model"] for r in ROWS] and np.all(np.diff(y) < 0)  # table order


def test_posteriors_overlaid_per_parameter_with_each_models_mean_and_sd():
    fig = posterior_overlay_figure(RUNS, truths={"J0": 10.0})
    panels = {ax.get_title(): ax for ax in fig.axes if ax.get_title()}
    assert set(panels) == {"J0", "zJ"}
    want = {"tanh, degree 7": {"J0": (25.0, 12.0), "zJ": (21.0, 3.0)},
            "tanh, degree 5": {"J0": (26.0, 10.0), "zJ": (18.5, 1.0)}}
    for name, ax in panels.items():
        curves = {ln.get_label(): ln for ln in ax.get_lines() if ln.get_label() in want}
        assert set(curves) == set(want)  # none has no 21 cm posterior; seed 2 and W x 10 not
        for label, ln in curves.items():
            x, y = (np.asarray(v, float) for v in ln.get_data())
            mu, sd = want[label][name]
            mass = np.trapezoid(y, x)  # a normal density over +-4 sd
            mean = np.trapezoid(x * y, x) / mass
            var = np.trapezoid((x - mean) ** 2 * y, x) / mass
            assert abs(mass - 1) < 1e-3
            assert abs(mean - mu) < 1e-6 * sd and abs(np.sqrt(var) - sd) < 2e-3 * sd
    truth = [ln for ln in panels["J0"].get_lines() if ln.get_label() == "injected"]
    assert len(truth) == 1 and truth[0].get_xdata()[0] == 10.0
    assert not [ln for ln in panels["zJ"].get_lines() if ln.get_label() == "injected"]


def test_plot_compare_writes_both_figures_next_to_compare_json(tmp_path):
    src = tmp_path / "compare.json"
    src.write_text(json.dumps({"rows": ROWS, "runs": RUNS}))
    files = plot_compare(src)
    assert files == {"evidence": tmp_path / "compare_evidence.png",
                     "posteriors": tmp_path / "compare_posteriors.png"}
    assert all(p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" for p in files.values())
