"""``eorinfer fit`` killed with SIGKILL mid-run, then ``--resume``: the run completes."""

import os
import signal
import subprocess
import sys
import time

import pytest
from test_cli_fit import CONFIG

from eorinfer.cli import main
from eorinfer.products.result_io import read_result


@pytest.mark.slow
def test_fit_sigkill_then_resume(tmp_path):
    cfg = tmp_path / "fit.toml"
    cfg.write_text(CONFIG.replace("steps = 400", "steps = 2000"))
    out = tmp_path / "out"
    args = ["fit", str(cfg), "--set", "sampler.name=emcee", "--out", str(out), "--no-plots",
            "--set", "sampler.checkpoint_every_s=1.0"]
    proc = subprocess.Popen([sys.executable, "-m", "eorinfer", *args],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 300
    while not (out / "emcee.h5").is_file() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.1)
    time.sleep(1.5)
    assert proc.poll() is None, "the run ended before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (out / "emcee.nc").exists()
    assert main([*args, "--resume"]) == 0
    res = read_result(out / "emcee.nc")
    assert res.meta["n_steps"] == 2000 and res.meta["resumed_from_step"] > 0
