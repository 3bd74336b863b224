"""The HTML report is self-contained (base64 figures), the Markdown links the same files."""

from __future__ import annotations

import base64
import re

import numpy as np

from eorinfer.report.html import Code, FigureRef, Section, Table, Text, figure_files, write_report


def _png(path):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2, 2))
    fig.subplots().plot([0, 1], [1, 0])
    fig.savefig(path, format="png")


def test_report_embeds_figures_and_tables(tmp_path):
    _png(tmp_path / "a.png")
    sections = [Section("Design", (Text("eta_max < 3 & rising"), FigureRef("a", "a.png", "cap"))),
                Section("Numbers", (Table(("x", "y"), ((1, 0.5), ("b|c", np.float64(2.0).item()))),
                                    Code("[freqs]\nstart_mhz = 50.0")))]
    h, m = write_report(tmp_path, "Run <x>", sections)
    html = h.read_text()
    src = re.search(r'id="fig-a"><img alt="a" src="data:image/png;base64,([^"]+)"', html).group(1)
    assert base64.b64decode(src) == (tmp_path / "a.png").read_bytes()
    assert "Run &lt;x&gt;" in html and "&amp; rising" in html and "<td>0.5</td>" in html
    assert "src=\"a.png\"" not in html  # nothing refers to a file outside the page
    md = m.read_text()
    assert "![a](a.png)" in md and "| b\\|c | 2 |" in md and "```\n[freqs]" in md
    assert figure_files(sections) == {"a": "a.png"}


def test_missing_figure_is_flagged(tmp_path):
    h, _ = write_report(tmp_path, "t", [Section("s", (FigureRef("gone", "gone.png"),))])
    assert "figure missing: gone.png" in h.read_text()


def test_report_opens_with_the_verdicts(tmp_path):
    import json as _json

    import numpy as _np

    from eorinfer.pipeline.fit import verdicts
    from eorinfer.pipeline.report_verdicts import verdict_sections
    from eorinfer.products.result import Result
    from eorinfer.report.html import Code, Text
    from eorinfer.results.agreement import agreement

    rng = _np.random.default_rng(1)

    def res(name, scale, conv):
        x = scale * rng.standard_normal((4000, 1))
        return Result(samples=x, weights=_np.full(4000, 1 / 4000),
                      log_likelihood=_np.zeros(4000), log_prior=_np.zeros(4000),
                      param_names=("a",), sampler=name,
                      meta={"convergence": {"converged": conv, "reasons": [] if conv else
                                            ["chain of 100 steps < 50 tau_max = 500"],
                                            "per_parameter": {"a": {"rhat": 1.0,
                                                                    "ess_bulk": 4000.0,
                                                                    "ess_tail": 4000.0,
                                                                    "tau": 1.0}}}})

    results = {"emcee": res("emcee", 0.5, False), "dynesty": res("dynesty", 1.0, True)}
    body = verdicts(results, agreement(list(results.values())))
    (tmp_path / "fit").mkdir()
    (tmp_path / "fit" / "verdicts.json").write_text(_json.dumps(body))
    sec = verdict_sections(tmp_path)[0]
    first = sec.blocks[0]
    assert isinstance(first, Text) and "NOT CONVERGED" in first.text and "DISAGREE" in first.text
    lines = next(b for b in sec.blocks if isinstance(b, Code)).text
    assert "emcee: NOT CONVERGED: chain of 100 steps" in lines and "FAIL on a (sd" in lines


def test_no_plots_report_lists_every_figure_as_not_drawn(tmp_path):
    """``eorinfer run --no-plots``: the report keeps its tables and names each figure it skipped."""
    import json as _json

    from eorinfer.pipeline.defaults import default_config
    from eorinfer.pipeline.report import build_run_report

    drawn = build_run_report(tmp_path / "with", default_config(), {}, plots=True)
    assert (tmp_path / "with" / "figures" / "stage_times.png").is_file()
    files = build_run_report(tmp_path / "without", default_config(), {}, plots=False)
    info = _json.loads((tmp_path / "without" / "report.json").read_text())
    assert info["figures"] == {} and not list((tmp_path / "without").rglob("*.png"))
    assert info["missing"]["stage_times"] == "not drawn (--no-plots)"
    assert set(info["missing"]) >= set(_json.loads(
        (tmp_path / "with" / "report.json").read_text())["figures"])
    html = (tmp_path / "without" / "report.html").read_text()
    assert "NOT DRAWN: --no-plots" in html and "Stage timings" in html
    assert len(files) == 3 and len(drawn) > 3
