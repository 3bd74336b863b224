"""dynesty and the referee beside emcee in a second process: the same files as one by one."""

import json
import os
import time

import numpy as np
import pytest
from test_sbc_pipeline import FAST

from eorinfer.config import config_from_dict
from eorinfer.errors import ConfigError
from eorinfer.pipeline.beside import start_beside, usable_cores
from eorinfer.pipeline.fit import concurrent_plan, fit
from eorinfer.products.result_io import read_result

# the SBC tests' fast problem, fitted with both samplers, the independence move and the referee
SETTINGS = ["sampler.progress=false", "sampler.referee.run=true", "sampler.referee.draws=4000",
            "sampler.emcee.walkers=12", "sampler.emcee.steps=400",
            "sampler.emcee.independence=0.2", "sampler.emcee.advanced.independence_pilot=100",
            "sampler.dynesty.nlive=60", "sampler.dynesty.dlogz=0.5"]


def _cfg(*over):
    return config_from_dict(json.loads(json.dumps(FAST)), [*SETTINGS, *over])


def _without_timings(obj):
    """verdicts.json without its wall times (the only thing that may differ)."""
    if isinstance(obj, dict):
        return {k: _without_timings(v) for k, v in obj.items() if k != "wall_s"}
    if isinstance(obj, list):
        return [_without_timings(v) for v in obj]
    return obj


@pytest.mark.slow
@pytest.mark.skipif(usable_cores() < 2, reason="needs two usable cores")
def test_beside_gives_the_serial_files_bitwise(tmp_path):
    cfg = _cfg()
    assert concurrent_plan(cfg, ("emcee", "dynesty"), None)
    par = fit(cfg, "both", tmp_path / "par", plots=False, progress=False)
    ser = fit(_cfg("sampler.concurrent=false"), "both", tmp_path / "ser", plots=False,
              progress=False)
    for name in ("emcee", "dynesty"):
        np.testing.assert_array_equal(par[name].samples, ser[name].samples)
        np.testing.assert_array_equal(par[name].weights, ser[name].weights)
        np.testing.assert_array_equal(par[name].log_likelihood, ser[name].log_likelihood)
    ref_p, ref_s = (read_result(tmp_path / d / "referee.nc") for d in ("par", "ser"))
    np.testing.assert_array_equal(ref_p.samples, ref_s.samples)
    np.testing.assert_array_equal(ref_p.weights, ref_s.weights)
    ver_p, ver_s = (json.loads((tmp_path / d / "verdicts.json").read_text())
                    for d in ("par", "ser"))
    assert _without_timings(ver_p) == _without_timings(ver_s)
    assert ver_p["referee"] is not None and ver_p["lines"] == ver_s["lines"]
    # and the same again for the same seed (deterministic)
    again = fit(cfg, "both", tmp_path / "again", plots=False, progress=False)
    np.testing.assert_array_equal(again["dynesty"].samples, par["dynesty"].samples)
    np.testing.assert_array_equal(again["emcee"].samples, par["emcee"].samples)


def test_the_plan_needs_both_samplers_no_pool_and_the_setting():
    both = ("emcee", "dynesty")
    assert not concurrent_plan(_cfg("sampler.concurrent=false"), both, None)
    assert not concurrent_plan(_cfg(), ("emcee",), None)
    assert not concurrent_plan(_cfg(), ("dynesty",), None)
    assert not concurrent_plan(_cfg(), both, object())  # a likelihood pool already spreads
    assert concurrent_plan(_cfg(), both, None) == (usable_cores() >= 2)


def _fails():
    raise ConfigError("sampler.dynesty.nlive", 1, "an integer >= 2")


def test_an_error_in_the_second_process_is_raised_here():
    child = start_beside(_fails, "dynesty")
    with pytest.raises(ConfigError, match="sampler.dynesty.nlive"):
        child.wait()


def test_stop_ends_the_second_process():
    child = start_beside(lambda: time.sleep(60), "sleeper")
    t0 = time.perf_counter()
    child.stop()
    assert time.perf_counter() - t0 < 30
    assert not child._proc.is_alive() and child._proc.exitcode != 0
    with pytest.raises(RuntimeError, match="sleeper"):
        child.wait()


def test_usable_cores_is_the_affinity():
    assert usable_cores() == len(os.sched_getaffinity(0))


def test_the_second_process_dies_with_its_parent(tmp_path):
    import signal
    import subprocess
    import sys

    script = tmp_path / "parent.py"
    script.write_text(
        "import time\n"
        "from eorinfer.pipeline.beside import start_beside\n"
        "child = start_beside(lambda: time.sleep(120), 'sleeper')\n"
        "print(child._proc.pid, flush=True)\n"
        "time.sleep(120)\n")
    env = {**os.environ, "PYTHONPATH": str(os.getcwd())}
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE, text=True,
                            env=env)
    pid = int(proc.stdout.readline())
    os.kill(pid, 0)  # the child runs
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < 20:
        try:
            os.kill(pid, 0)
        except ProcessLookupError:
            return
        time.sleep(0.1)
    os.kill(pid, signal.SIGKILL)
    pytest.fail("the second process outlived its killed parent by 20 s")


def test_on_one_core_the_samplers_run_one_after_another(tmp_path):
    import subprocess
    import sys

    script = tmp_path / "one_core.py"
    script.write_text(
        "import os, sys\n"
        "sys.path.insert(0, os.path.join(os.getcwd(), 'tests', 'pipeline'))\n"
        "os.sched_setaffinity(0, {min(os.sched_getaffinity(0))})\n"
        "from test_fit_beside import _cfg\n"
        "from eorinfer.pipeline.fit import concurrent_plan\n"
        "print(concurrent_plan(_cfg(), ('emcee', 'dynesty'), None))\n")
    env = {**os.environ, "PYTHONPATH": str(os.getcwd())}
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         env=env, timeout=120, check=True)
    assert out.stdout.strip() == "False"
