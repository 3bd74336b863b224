"""A light start: refusals and measured-spectrum fits never import the heavy libraries.

Each check runs the CLI in a fresh interpreter and reads its ``sys.modules``: a configuration
refused by any command, and a dynesty fit of the bundled EDGES-like spectrum with
``--no-plots``, load none of healpy, matplotlib, scipy.signal and astropy (issue #21, item 6).
The time of a refusal is printed by ``benchmarks/bench_fit_process.py``, not asserted here.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("healpy", "matplotlib", "scipy.signal", "astropy")
PROBE = (
    "import json, sys\n"
    "from eorinfer.cli import main\n"
    "code = main(sys.argv[1:])\n"
    f"heavy = {HEAVY!r}\n"
    'print(json.dumps({"code": code, "loaded": [m for m in heavy if m in sys.modules]}))\n'
)


def _probe(argv: list[str], cwd: Path) -> dict:
    """Exit code of ``eorinfer argv`` and the heavy modules it loaded (fresh interpreter)."""
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.run([sys.executable, "-c", PROBE, *argv], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300)
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("{")]
    assert lines, proc.stdout + proc.stderr
    out = json.loads(lines[-1])
    out["stderr"] = proc.stderr
    return out


@pytest.mark.parametrize("command", ["fit", "run", "simulate", "design", "compare", "prune"])
def test_refused_configuration_loads_no_heavy_module(command, tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('[sampler]\nnmae = "dynesty"\n')  # one misspelt key
    out = _probe([command, str(bad)], tmp_path)
    assert out["code"] == 2, out["stderr"]
    assert "sampler.nmae" in out["stderr"] and "did you mean 'name'" in out["stderr"]
    assert out["loaded"] == []


@pytest.mark.slow  # ~3 s of CPU, ~10 s on a loaded machine
def test_measured_fit_without_plots_loads_no_heavy_module(tmp_path):
    cfg = ROOT / "models" / "measured_example.toml"
    out = _probe(["fit", str(cfg), "--no-plots", "--out", str(tmp_path / "o"),
                  "--set", "sampler.name=dynesty", "--set", "sampler.dynesty.nlive=20",
                  "--set", "sampler.dynesty.dlogz=50", "--set",
                  "sampler.dynesty.advanced.mcse_replicates=10"], tmp_path)
    assert out["code"] == 0, out["stderr"]
    assert out["loaded"] == []
    from eorinfer.products.result_io import read_result

    res = read_result(tmp_path / "o" / "dynesty.nc")  # the file is complete and readable
    assert res.sampler == "dynesty" and res.param_names[:4] == ("A", "nu0", "w", "tau_flat")
    assert (tmp_path / "o" / "summary.csv").is_file()
