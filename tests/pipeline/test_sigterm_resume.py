"""SIGTERM stops every stage of `eorinfer run` at once; a resume gives the uninterrupted products.

The fast cases run the dynesty adapter in this process with a real SIGTERM sent from inside
a likelihood call (the moment a signal most often lands). The slow case stops a real
`eorinfer run` in the design, the simulation and the fit, resumes it each time, and compares
every product with those of a run that was never stopped.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from eorinfer.inference.likelihood import LinearGaussianLikelihood
from eorinfer.inference.priors import Normal, PriorSet
from eorinfer.samplers.dynesty import DynestySampler
from eorinfer.utils.interrupt import DEFER_MAX_S, Interrupted, handle_termination

STOP_S = 2.0  # the promise: any stage stops within 2 s of the signal


class SignalAt(LinearGaussianLikelihood):
    """Sends SIGTERM to this process on the ``n``-th call; after it, optionally never accepts.

    ``stall=True`` returns ln L = -inf from then on, so no iteration of a nested sampler can
    end (no proposal passes the contour): the case of a likelihood too slow to finish one.
    """

    def __init__(self, *args, n: int, stall: bool = False, **kwargs):
        super().__init__(*args, **kwargs)
        self.left = n
        self.stall = stall
        self.sent_at: float | None = None

    def log_likelihood(self, theta):
        self.left -= 1
        if self.left == 0:
            self.sent_at = time.monotonic()
            os.kill(os.getpid(), signal.SIGTERM)
        if self.stall and self.sent_at is not None:
            # a guard, not the check: a stop that never comes fails here instead of running
            # away (a stalled dynesty keeps every rejected point: 19 GB once in a full suite)
            assert time.monotonic() - self.sent_at < 30.0, "no interrupt 30 s after SIGTERM"
            return np.full(np.shape(theta)[:-1], -np.inf) if np.ndim(theta) > 1 else -np.inf
        return super().log_likelihood(theta)

    __call__ = log_likelihood


def _problem(n: int, stall: bool = False):
    rng = np.random.default_rng(5)
    x = np.linspace(-0.4, 0.4, 30)
    design = np.vander(x, 2, increasing=True)
    y = design @ np.array([1.0, -2.0]) + 0.05 * rng.standard_normal(30)
    args = (design, y, np.full(30, 0.05))
    plain = LinearGaussianLikelihood(*args)
    priors = PriorSet(plain.param_names, {k: Normal(0.0, 5.0) for k in plain.param_names})
    return SignalAt(*args, n=n, stall=stall), plain, priors


def _stopped(sampler, like, priors, outdir):
    """Run until the SIGTERM that ``like`` sends; (the Interrupted, seconds to the stop)."""
    with handle_termination(), pytest.raises(Interrupted) as info:
        sampler.run(like, priors, seed=3, outdir=outdir)
    return info.value, time.monotonic() - like.sent_at


def _same_run(a, b):
    np.testing.assert_array_equal(a.samples, b.samples)
    np.testing.assert_array_equal(a.weights, b.weights)
    np.testing.assert_array_equal(a.log_likelihood, b.log_likelihood)
    assert a.logz == b.logz and a.logzerr == b.logzerr
    assert a.meta["n_calls"] == b.meta["n_calls"]


def test_dynesty_sigterm_checkpoint_resumes_bitwise(tmp_path):
    like, plain, priors = _problem(500)
    sampler = DynestySampler(nlive=30, dlogz=1.0, checkpoint_every=3600.0, sample="unif")
    exc, took = _stopped(sampler, like, priors, tmp_path / "a")
    assert took < STOP_S
    assert exc.checkpoints == [str(tmp_path / "a" / "dynesty.pkl")] and not exc.mid_step
    resumed = sampler.run(plain, priors, seed=3, outdir=tmp_path / "a", resume=True)
    assert resumed.meta["resumed"]
    whole = sampler.run(plain, priors, seed=3, outdir=tmp_path / "b")
    # bitwise, call counts included: the checkpoint is the state between two iterations,
    # generator state and proposal queue included, as a periodic checkpoint would hold it
    # (the checkpoint written mid-iteration before gave ln Z and call counts of another run)
    _same_run(resumed, whole)


def test_emcee_sigterm_resumes_bitwise_with_its_call_count(tmp_path):
    from eorinfer.samplers.emcee import EmceeSampler

    like, plain, priors = _problem(100)
    sampler = EmceeSampler(walkers=8, steps=150, checkpoint_every=3600.0)
    exc, took = _stopped(sampler, like, priors, tmp_path / "a")
    assert took < STOP_S and exc.checkpoints == [str(tmp_path / "a" / "emcee.h5")]
    resumed = sampler.run(plain, priors, seed=3, outdir=tmp_path / "a", resume=True)
    assert 0 < resumed.meta["resumed_from_step"] < 150
    whole = sampler.run(plain, priors, seed=3, outdir=tmp_path / "b")
    np.testing.assert_array_equal(resumed.samples, whole.samples)
    # the calls before the stop are in the checkpoint: the total is the uninterrupted run's
    assert resumed.meta["n_calls"] == whole.meta["n_calls"]


def test_dynesty_stuck_in_an_iteration_stops_and_says_why(tmp_path, capfd):
    like, plain, priors = _problem(300, stall=True)
    sampler = DynestySampler(nlive=20, dlogz=1.0, checkpoint_every=3600.0, sample="unif")
    exc, took = _stopped(sampler, like, priors, tmp_path / "a")
    assert DEFER_MAX_S <= took < STOP_S  # waited for the iteration's end, then stopped anyway
    assert exc.mid_step and exc.checkpoints == []  # a mid-iteration state is not saved
    assert not (tmp_path / "a" / "dynesty.pkl").exists()
    assert len(exc.remarks) == 1 and "starts this sampler again" in exc.remarks[0]
    out, err = capfd.readouterr()
    assert "Traceback" not in out + err and "Exception while calling" not in out + err
    resumed = sampler.run(plain, priors, seed=3, outdir=tmp_path / "a", resume=True)
    whole = sampler.run(plain, priors, seed=3, outdir=tmp_path / "b")
    _same_run(resumed, whole)


# --------------------------------------------------------------------------- eorinfer run

# tests/pipeline/test_run_end_to_end.py's TINY, with a finer sky map so that the simulation
# lasts long enough (about 4 s) to be stopped in the middle
RUN = ["freqs.step_mhz=5.0", "sky.nside=256", "array.size=5", "design.nside=8",
       "design.theta_b_deg=30.0", "foreground.model=linlog", "foreground.degree=4",
       "sampler.progress=false", "sampler.emcee.walkers=12", "sampler.emcee.steps=8000",
       "sampler.emcee.until_converged=false",
       "sampler.emcee.burn=50", "sampler.dynesty.nlive=40", "sampler.dynesty.dlogz=2.0",
       "sampler.dynesty.sample=unif"]


def _cmd(out):
    cmd = [sys.executable, "-m", "eorinfer", "run", "--out", str(out), "--quiet"]
    for o in RUN:
        cmd += ["--set", o]
    return cmd


def _env():
    return {**os.environ, "MPLBACKEND": "Agg"}


def _ledger(out):
    try:
        return [s["name"] for s in json.loads((out / "stages.json").read_text())["stages"]]
    except (FileNotFoundError, ValueError):
        return []


def _stop_in(out, stage, after, delay_s, group=False):
    """Start the run, SIGTERM it ``delay_s`` after ``after`` is done, check how it stopped.

    ``group``: the signal goes to the whole process group (a terminal's Ctrl-C, ``kill --
    -PGID``, a batch system), the fit's second process included; else to the main process
    alone (``kill PID``). Returns the one line the stopped process wrote on stderr.
    """
    proc = subprocess.Popen(_cmd(out), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, env=_env(), start_new_session=True)
    t0 = time.monotonic()
    while proc.poll() is None and time.monotonic() - t0 < 600:
        if after is None and (out / "config_complete.toml").is_file() or \
                after is not None and after in _ledger(out):
            break
        time.sleep(0.02)
    time.sleep(delay_s)
    assert proc.poll() is None, f"the run ended before the signal meant for {stage}"
    sent = time.monotonic()
    if group:
        os.killpg(proc.pid, signal.SIGTERM)
    else:
        proc.send_signal(signal.SIGTERM)
    err = proc.stderr.read()
    proc.wait()
    took = time.monotonic() - sent
    assert proc.returncode == 143, err
    assert stage not in _ledger(out), f"{stage} finished before the signal"
    assert took < STOP_S, f"{stage}: stopped {took:.2f} s after SIGTERM"
    assert "Traceback" not in err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("eorinfer run: interrupted (SIGTERM)"), err
    return lines[0]


def _products(out):
    from eorinfer.products.design import read_design
    from eorinfer.products.result_io import read_result
    from eorinfer.products.spectrum import read_spectrum

    got = {"design": read_design(out / "design.nc").weights,
           "pruned": read_design(out / "design_pruned.nc").kept,
           "t_array": read_spectrum(out / "spectrum_array.nc").t_ant_k,
           "t_element": read_spectrum(out / "spectrum_element.nc").t_ant_k}
    import xarray as xr

    with xr.open_dataset(out / "data.nc") as ds:
        got["data"] = {k: np.asarray(v) for k, v in ds.data_vars.items()}
    for name in ("emcee", "dynesty"):
        res = read_result(out / "fit" / f"{name}.nc")
        got[name] = {"samples": res.samples, "weights": res.weights, "logz": res.logz,
                     "logzerr": res.logzerr, "n_calls": res.meta.get("n_calls")}
    return got


def _assert_equal(a, b, where=""):
    if isinstance(a, dict):
        assert a.keys() == b.keys(), where
        for k in a:
            _assert_equal(a[k], b[k], f"{where}/{k}")
    else:
        np.testing.assert_array_equal(a, b, err_msg=where)


@pytest.fixture(scope="module")
def whole_run(tmp_path_factory):
    """The products of a run that was never stopped."""
    whole = tmp_path_factory.mktemp("whole") / "run"
    ran = subprocess.run(_cmd(whole), capture_output=True, text=True, env=_env(), timeout=900)
    assert ran.returncode == 0, ran.stderr[-2000:]
    return whole


@pytest.mark.slow
@pytest.mark.parametrize("group", [False, True], ids=["kill-pid", "kill-group"])
def test_sigterm_in_design_simulation_and_fit_then_resume(tmp_path, whole_run, group):
    whole = whole_run
    out = tmp_path / "stopped"
    _stop_in(out, "design", None, 1.0, group)
    # the simulation at sky nside 256 lasts a few seconds (nside 128 took under 1 s once the
    # sky was scaled in one pass); the fit is signalled once its samplers are running (its
    # set-up alone took over 3 s beside the slow suite once). emcee runs all its 8000 steps
    # (until_converged off: it stops on convergence otherwise), about 11 s on an idle machine;
    # with 2000 steps the whole fit had ended in 4.8 s and the signal found it writing products
    _stop_in(out, "simulate", "prune", 0.3, group)
    line = _stop_in(out, "fit", "inject", 3.0, group)
    assert "checkpoint written:" in line and "fit/" in line
    ran = subprocess.run(_cmd(out), capture_output=True, text=True, env=_env(), timeout=900)
    assert ran.returncode == 0, ran.stderr[-2000:]
    assert _ledger(out) == _ledger(whole)
    # every product bitwise: samples, weights, ln Z, its error and the call counts included
    _assert_equal(_products(out), _products(whole))


def test_sigterm_stops_a_long_nec_solve_at_once():
    """One NEC solve is a C call of seconds that holds the GIL; it runs in a child process."""
    import dataclasses
    import multiprocessing

    from eorinfer.beam.lpda import LPDAGeometry
    from eorinfer.beam.nec import compute_pattern

    # 1 cm segments: about 1 s per frequency on an idle core (3 s under load), in one C call
    model = dataclasses.replace(LPDAGeometry(), segment_m=0.01).nec_model()
    theta, phi = np.linspace(0.0, 90.0, 91), np.linspace(0.0, 90.0, 46)
    # the signal comes from another process (a thread here would wait for the GIL); it
    # prints when it sent it (CLOCK_MONOTONIC is the same clock for every process)
    killer = subprocess.Popen(
        [sys.executable, "-c", "import os, signal, sys, time; time.sleep(1.0); "
         f"print(time.monotonic(), flush=True); os.kill({os.getpid()}, signal.SIGTERM)"],
        stdout=subprocess.PIPE, text=True)
    with handle_termination(), pytest.raises(Interrupted):
        compute_pattern(model, [60.0, 70.0, 80.0, 90.0], theta, phi)
        killer.wait()  # finished before the signal: the test fails below
    took = time.monotonic() - float(killer.communicate()[0])
    assert took < 0.5 * STOP_S  # inline, the solve under way would finish first (seconds)
    assert multiprocessing.active_children() == []  # the solving child is killed and reaped


# set while the test below wants a SIGTERM sent from inside the fork's own callbacks
_SIGNAL_IN_FORK = []


def _signal_in_fork() -> None:
    if _SIGNAL_IN_FORK:
        _SIGNAL_IN_FORK.clear()
        os.kill(os.getpid(), signal.SIGTERM)


def test_sigterm_inside_the_fork_of_a_nec_solve_is_not_lost():
    """A SIGTERM that lands while the solving child is forked (CI saw it land in logging's
    after-fork lock release, where Python prints "Exception ignored" and drops the exception)
    still stops the solve: the stop signals are blocked across the fork."""
    import multiprocessing

    from eorinfer.beam.lpda import LPDAGeometry
    from eorinfer.beam.nec import compute_pattern

    if not hasattr(os, "register_at_fork"):
        pytest.skip("no os.register_at_fork")
    if not getattr(_signal_in_fork, "registered", False):
        os.register_at_fork(after_in_parent=_signal_in_fork)
        _signal_in_fork.registered = True  # type: ignore[attr-defined]
    model = LPDAGeometry().nec_model()
    theta, phi = np.linspace(0.0, 90.0, 19), np.linspace(0.0, 90.0, 10)
    _SIGNAL_IN_FORK.append(True)
    try:
        with handle_termination(), pytest.raises(Interrupted):
            compute_pattern(model, [60.0, 70.0, 80.0, 90.0], theta, phi)
    finally:
        _SIGNAL_IN_FORK.clear()
    assert multiprocessing.active_children() == []


def test_emcee_run_to_convergence_resumes_to_the_same_length(tmp_path):
    """Stopped between two convergence checks, the resumed run checks at the same absolute
    lengths as the uninterrupted one (not ``check_every`` after the resume) and so stops at
    the same step with the same samples (a review found 5855 against 5000 steps)."""
    from eorinfer.samplers.emcee import EmceeSampler, check_schedule

    assert check_schedule(50, 700)[:4] == [50, 100, 150, 200] and check_schedule(50, 700)[-1] == 700
    # two (vectorised) likelihood calls a step: the signal after about 75 steps, between checks
    like, plain, priors = _problem(2 * 75)
    sampler = EmceeSampler(walkers=8, steps=3000, check_every=50, checkpoint_every=3600.0,
                           tau_factor=10.0, ess_min=100.0)
    _stopped(sampler, like, priors, tmp_path / "a")
    resumed = sampler.run(plain, priors, seed=3, outdir=tmp_path / "a", resume=True)
    whole = sampler.run(plain, priors, seed=3, outdir=tmp_path / "b")
    start = resumed.meta["resumed_from_step"]
    assert 50 < start < 100 and start % 50  # a relative schedule would check at start + 50 k
    assert whole.meta["convergence"]["converged"] and whole.meta["n_steps"] < 3000
    assert resumed.meta["n_steps"] == whole.meta["n_steps"]
    # the power of the test: the lengths a schedule counted from the resume would check at
    # never include the uninterrupted run's stopping length
    assert (whole.meta["n_steps"] - start) % 50 != 0
    np.testing.assert_array_equal(resumed.samples, whole.samples)


def test_an_interrupt_wrapped_by_library_code_is_still_one_line(capsys, monkeypatch):
    """A SIGTERM during an extension's import comes out as ``ImportError: initialization
    failed`` raised from it (seen in scipy.signal): still the one-line stop, exit 143."""
    from eorinfer import cli
    from eorinfer.cli import _interrupt_in

    def wrapped():
        try:
            raise Interrupted("SIGTERM")
        except Interrupted as exc:
            raise ImportError("initialization failed") from exc

    try:
        wrapped()
    except ImportError as exc:
        assert isinstance(_interrupt_in(exc, (Interrupted,)), Interrupted)
    assert _interrupt_in(ValueError("x"), (Interrupted,)) is None

    parser_run = cli.build_parser
    monkeypatch.setattr(cli, "build_parser", lambda *a: _with_func(parser_run(*a), wrapped))
    assert cli.main(["config"]) == 143
    err = capsys.readouterr().err
    assert err.strip().splitlines() == [err.strip()] and "interrupted (SIGTERM)" in err
    assert "Traceback" not in err


def _with_func(parser, func):
    """The parser, with every command's function replaced by ``func``."""
    parse = parser.parse_args

    def parse_args(argv=None):
        args = parse(argv)
        args.func = lambda a: func()
        return args

    parser.parse_args = parse_args
    return parser
