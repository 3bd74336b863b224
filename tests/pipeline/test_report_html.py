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
