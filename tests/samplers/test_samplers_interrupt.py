"""An interrupt (Ctrl-C / SIGTERM) mid-run writes a checkpoint first; the run resumes from it."""

from __future__ import annotations

import os
import signal
import time
import weakref

import numpy as np
import pytest

from eorinfer.inference.likelihood import LinearGaussianLikelihood
from eorinfer.inference.priors import Normal, PriorSet
from eorinfer.samplers.dynesty import DynestySampler
from eorinfer.samplers.emcee import EmceeSampler
from eorinfer.utils.interrupt import (
    Interrupted,
    deferred,
    handle_termination,
    pending,
    raise_pending,
)


class InterruptAfter(LinearGaussianLikelihood):
    """Raises ``exc`` on the ``n``-th call: an interrupt at a known point of the run."""

    def __init__(self, *args, n: int, exc: BaseException, **kwargs):
        super().__init__(*args, **kwargs)
        self.left = n
        self.exc = exc

    def log_likelihood(self, theta):
        self.left -= 1
        if self.left == 0:
            raise self.exc
        return super().log_likelihood(theta)

    __call__ = log_likelihood


def _problem(n, exc):
    rng = np.random.default_rng(5)
    x = np.linspace(-0.4, 0.4, 30)
    design = np.vander(x, 2, increasing=True)
    y = design @ np.array([1.0, -2.0]) + 0.05 * rng.standard_normal(30)
    args = (design, y, np.full(30, 0.05))
    like = InterruptAfter(*args, n=n, exc=exc)
    plain = LinearGaussianLikelihood(*args)
    priors = PriorSet(plain.param_names, {k: Normal(0.0, 5.0) for k in plain.param_names})
    return like, plain, priors


@pytest.mark.parametrize("exc", [KeyboardInterrupt(), Interrupted("SIGTERM")],
                         ids=["SIGINT", "SIGTERM"])
def test_emcee_interrupt_checkpoints_then_resumes(exc, tmp_path):
    like, plain, priors = _problem(150, exc)
    sampler = EmceeSampler(walkers=8, steps=400, checkpoint_every=3600.0)
    with pytest.raises(type(exc)) as info:
        sampler.run(like, priors, seed=3, outdir=tmp_path)
    assert info.value.checkpoints == [str(tmp_path / "emcee.h5")]
    import h5py

    with h5py.File(tmp_path / "emcee.h5", "r") as f:
        done = int(f["mcmc"].attrs["iteration"])
    assert 0 < done < 400  # the steps finished before the interrupt were kept
    res = sampler.run(plain, priors, seed=3, outdir=tmp_path, resume=True)
    assert res.meta["resumed_from_step"] == done and res.meta["n_steps"] == 400
    # bitwise the run that was never interrupted (the checkpoint keeps the generator's state
    # at the last completed step, not mid-step where the interrupt landed)
    whole = sampler.run(plain, priors, seed=3, outdir=tmp_path / "whole")
    np.testing.assert_array_equal(res.samples, whole.samples)


@pytest.mark.slow
def test_dynesty_interrupt_checkpoints_then_resumes(tmp_path):
    exc = Interrupted("SIGTERM")  # KeyboardInterrupt takes the same path (emcee test above)
    like, plain, priors = _problem(600, exc)
    sampler = DynestySampler(nlive=40, dlogz=0.5, checkpoint_every=3600.0, sample="unif")
    with pytest.raises(type(exc)) as info:
        sampler.run(like, priors, seed=3, outdir=tmp_path)
    assert info.value.checkpoints == [str(tmp_path / "dynesty.pkl")]
    res = sampler.run(plain, priors, seed=3, outdir=tmp_path, resume=True)
    assert res.meta["resumed"]
    full = sampler.run(plain, priors, seed=3, outdir=tmp_path / "fresh")
    # the resumed run is a valid run: its evidence agrees with an uninterrupted one
    err = np.hypot(res.logzerr, full.logzerr)
    assert abs(res.logz - full.logz) < 4 * err


def _signal_inside_c_callback(sig: int) -> None:
    """Send ``sig`` to this process while Python runs as a C callback (libc's qsort).

    The handler's exception is raised inside the callback, where ctypes prints "Exception
    ignored" and drops it: the situation of a SIGTERM landing in numba's compiler (arviz
    calls it), which once let an interrupted ``eorinfer run`` finish with exit code 0.
    """
    import ctypes
    import ctypes.util
    import os

    libc = ctypes.CDLL(ctypes.util.find_library("c"))
    cmp_type = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.c_void_p, ctypes.c_void_p)
    sent = []

    def compare(a, b):
        if not sent:
            sent.append(True)
            os.kill(os.getpid(), sig)
            for _ in range(1000):  # bytecodes for the handler to run on
                pass
        return 0

    values = (ctypes.c_int * 4)(4, 3, 2, 1)
    libc.qsort(values, 4, ctypes.sizeof(ctypes.c_int), cmp_type(compare))


class SwallowedSignalAt(LinearGaussianLikelihood):
    """Receives ``sig`` inside a C callback on the ``n``-th call (the exception is lost there)."""

    def __init__(self, *args, n: int, sig: int, **kwargs):
        super().__init__(*args, **kwargs)
        self.left = n
        self.sig = sig

    def log_likelihood(self, theta):
        self.left -= 1
        if self.left == 0:
            _signal_inside_c_callback(self.sig)
        return super().log_likelihood(theta)


@pytest.mark.parametrize("sig,exc", [(signal.SIGTERM, Interrupted),
                                     (signal.SIGINT, KeyboardInterrupt)],
                         ids=["SIGTERM", "SIGINT"])
@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_signal_swallowed_by_c_code_still_stops_the_sampler(sig, exc, tmp_path):
    _, plain, priors = _problem(10**9, Interrupted())
    like = SwallowedSignalAt(plain.design, plain.y, plain.sigma, n=150, sig=sig)
    sampler = EmceeSampler(walkers=8, steps=400, checkpoint_every=3600.0)
    with handle_termination(), pytest.raises(exc) as info:
        sampler.run(like, priors, seed=3, outdir=tmp_path)
    assert info.value.checkpoints == [str(tmp_path / "emcee.h5")]
    # stopped at the end of the step it landed in (a red-blue step calls the likelihood once
    # per half-ensemble), not at the end of the run (400 steps)
    assert -1 <= like.left <= 0
    assert pending() is None  # delivered now


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_without_the_repeat_the_swallowed_signal_is_lost():
    """The power of the check above: outside a likelihood call nothing raises it again."""
    with handle_termination():
        _signal_inside_c_callback(signal.SIGTERM)
        assert pending() == "SIGTERM"  # the exception is gone, the record is not
        with pytest.raises(Interrupted):
            raise_pending()
        assert pending() == "SIGTERM"  # raised again until a handler acknowledges it
    assert pending() is None  # the end of handle_termination does


class _Owner:
    """Something a weakref finaliser hangs on."""


def _busy(seconds: float) -> None:
    t0 = time.monotonic()
    while time.monotonic() - t0 < seconds:  # Python bytecode: signal handlers run in here
        pass


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")
def test_a_mid_step_interrupt_swallowed_by_a_finaliser_is_raised_again():
    """A deferred block's overdue SIGTERM raised inside a weakref finaliser (the garbage
    collector's callback, where Python prints "Exception ignored" and drops it) stays pending:
    the next safe point of the likelihood raises it (before, delivery cleared it, and a
    stalled dynesty ran on: 19 GB once, in a full suite)."""
    with handle_termination():
        with pytest.raises(Interrupted) as info, deferred(max_wait_s=0.0, mute=False):
            owner = _Owner()
            weakref.finalize(owner, _busy, 0.5)
            os.kill(os.getpid(), signal.SIGTERM)  # recorded; the deadline fires 0.01 s later
            del owner  # the finaliser runs, and the deadline's raise lands inside it
            assert pending() == "SIGTERM"
            raise_pending()  # a likelihood call's safe point
        assert info.value.mid_step
    assert pending() is None
