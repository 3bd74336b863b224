"""`eorinfer run` killed with SIGKILL mid-run resumes from the last finished stage."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from test_run_end_to_end import TINY


def _ledger(out):
    try:
        return [s["name"] for s in json.loads((out / "stages.json").read_text())["stages"]]
    except (FileNotFoundError, ValueError):
        return []


@pytest.mark.slow
def test_sigkill_during_fit_then_resume(tmp_path):
    out = tmp_path / "run"
    cmd = [sys.executable, "-m", "eorinfer", "run", "--out", str(out), "--quiet"]
    for o in TINY:
        cmd += ["--set", o]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                            env={**os.environ, "MPLBACKEND": "Agg"})
    t0 = time.time()
    while "inject" not in _ledger(out) and proc.poll() is None and time.time() - t0 < 300:
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = _ledger(out)
    assert done[:4] == ["design", "prune", "simulate", "inject"]
    before = json.loads((out / "stages.json").read_text())["stages"][:4]
    res = subprocess.run(cmd + ["--json"],
                         capture_output=True, text=True, timeout=600,
                         env={**os.environ, "MPLBACKEND": "Agg"})
    assert res.returncode == 0, res.stderr[-2000:]
    after = json.loads((out / "stages.json").read_text())["stages"]
    assert after[:4] == before  # finished stages kept, not redone
    assert [s["name"] for s in after] == ["design", "prune", "simulate", "inject", "fit",
                                          "report"]
    assert (out / "report.html").is_file()
