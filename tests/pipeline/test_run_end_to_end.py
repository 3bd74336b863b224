"""`eorinfer run` on a tiny configuration: every stage, every figure of the report."""

from __future__ import annotations

import base64
import json
import re

import pytest

from eorinfer.cli import main
from eorinfer.pipeline.report import REQUIRED_FIGURES

TINY = ["freqs.step_mhz=5.0", "sky.nside=8", "array.size=5", "design.nside=8",
        "design.theta_b_deg=30.0", "foreground.model=linlog", "foreground.degree=4",
        "sampler.progress=false", "sampler.emcee.walkers=12", "sampler.emcee.steps=200",
        "sampler.emcee.burn=50", "sampler.dynesty.nlive=40", "sampler.dynesty.dlogz=2.0",
        "sampler.dynesty.sample=unif"]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("tiny") / "run"
    args = ["run", "--out", str(out), "--quiet", "--json"]
    for o in TINY:
        args += ["--set", o]
    assert main(args) == 0
    return out, args


def test_every_stage_ran_and_is_timed(tiny_run):
    out, _ = tiny_run
    ledger = json.loads((out / "stages.json").read_text())
    names = [s["name"] for s in ledger["stages"]]
    assert names == ["design", "prune", "simulate", "inject", "fit", "report"]
    assert all(s["wall_s"] >= 0 for s in ledger["stages"])
    for s in ledger["stages"]:
        for f in s["outputs"]:
            assert (out / f).is_file(), f
    md = (out / "report.md").read_text()
    for name in names[:-1]:
        assert re.search(rf"\| {name} \| \d+\.\d \|", md), name  # the stage-time table


def test_report_has_every_figure(tiny_run):
    out, _ = tiny_run
    info = json.loads((out / "report.json").read_text())
    assert info["missing"] == {}
    drawn = info["figures"]
    for key in REQUIRED_FIGURES:
        if key == "corner":
            assert {"corner", "corner_dynesty"} & set(drawn) and "corner_emcee" in drawn or \
                "corner" in drawn
        else:
            assert key in drawn, key
    html = (out / "report.html").read_text()
    md = (out / "report.md").read_text()
    for key, rel in drawn.items():
        png = (out / rel).read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 2000, key
        assert f"]({rel})" in md
        m = re.search(rf'id="fig-{re.escape(key)}"><img alt="[^"]*" '
                      r'src="data:image/png;base64,([^"]+)"', html)
        assert m and base64.b64decode(m.group(1)) == png, key
    for section in ("Array design", "Chromaticity", "Inference", "Model comparison",
                    "Stage timings", "Resolved configuration", "Versions"):
        assert f">{section}" in html
    assert "sampler comparison" in md and "posterior summary" in md


def test_rerun_skips_every_stage(tiny_run, capsys):
    out, args = tiny_run
    before = json.loads((out / "stages.json").read_text())["stages"]
    assert main([a for a in args if a != "--quiet"]) == 0
    err = capsys.readouterr().err
    # every computing stage is skipped; the report is redrawn (it collects later studies)
    assert err.count("done earlier") == 5 and "[6/6] report: report.html" in err
    after = json.loads((out / "stages.json").read_text())["stages"]
    assert after[:5] == before[:5]


def test_different_config_in_the_folder_is_refused(tiny_run, capsys):
    out, args = tiny_run
    assert main(args + ["--set", "observation.integration_days=3.0"]) == 2
    assert "--force" in capsys.readouterr().err


def test_report_collects_studies_added_later(tiny_run, rng):
    from eorinfer.pipeline.compare import EvidenceRun, compare_table, grid_specs
    from eorinfer.pipeline.compare_io import write_compare
    from eorinfer.pipeline.sbc import run_sbc
    from eorinfer.pipeline.sbc_files import write_sbc

    out, args = tiny_run
    specs = grid_specs("tanh", 4, ("none",), ())
    runs = [EvidenceRun(s.label, 1, -10.0 * i, 0.1, 0.0, 4, 13) for i, s in enumerate(specs)]
    write_compare(compare_table(runs, specs, specs[0].label), runs, out / "compare")
    res = run_sbc(lambda g: g.normal(size=1), lambda t, g: t + g.normal(size=1),
                  lambda y, g: y + g.normal(size=(200, 1)), 20, rng, param_names=("x",),
                  sampler="toy")
    write_sbc([res], out / "sbc")
    assert main(args) == 0
    html = (out / "report.html").read_text()
    assert "<td>none, degree 4</td>" in html and "strong (against)" in html
    assert "Simulation-based calibration" in html and 'id="fig-sbc_ranks_toy"' in html


def test_report_in_a_real_browser(tiny_run, tmp_path):
    """report.html in headless Chromium: every figure decodes, no errors, every link lands."""
    from browser import render

    out, _ = tiny_run
    verdict, log = render(out / "report.html", tmp_path)
    drawn = json.loads((out / "report.json").read_text())["figures"]
    assert verdict["images"] >= len(drawn) > 0
    assert verdict["bad_images"] == []
    assert verdict["links"] >= 5 and verdict["broken_links"] == []
    for href in verdict["other_links"]:  # links to files of the run folder must exist
        if not re.match(r"^[a-z]+:", href):
            assert (out / href).exists(), href
    assert verdict["errors"] == []
    assert not re.search(r"CONSOLE.*(Uncaught|Error)", log), log[-2000:]


def test_fit_records_the_pruned_design_it_used(tiny_run):
    """The design travels as an object; the fit's config_complete.toml names it by digest."""
    import numpy as np

    from eorinfer.config import read_config_complete
    from eorinfer.products.design import read_design
    from eorinfer.utils.provenance import array_digest

    out, _ = tiny_run
    _, meta = read_config_complete(out / "fit" / "config_complete.toml")
    d = read_design(out / "design_pruned.nc")
    assert meta["design_digest"] == array_digest(d.freq_mhz, d.weights, d.x_m, d.y_m, d.kept,
                                                 d.noise_factor)
    # one antenna more or less is another design, hence another digest
    kept = d.kept.copy()
    kept[int(np.flatnonzero(~kept)[0])] = True
    assert meta["design_digest"] != array_digest(d.freq_mhz, d.weights, d.x_m, d.y_m, kept,
                                                 d.noise_factor)
