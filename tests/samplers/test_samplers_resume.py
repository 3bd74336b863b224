"""A run killed with SIGKILL mid-way resumes to a valid, complete run; no half-written files."""

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from eorinfer.inference.likelihood import LinearGaussianLikelihood
from eorinfer.inference.priors import Normal, PriorSet
from eorinfer.products.result_io import read_result, write_result
from eorinfer.samplers.dynesty import DynestySampler
from eorinfer.samplers.emcee import EmceeSampler

SCRIPT = textwrap.dedent("""
    import sys
    import numpy as np
    sys.path.insert(0, {tests!r})
    from test_samplers_resume import problem, make
    like, priors = problem()
    res = make({name!r}, slow=True).run(like, priors, seed=4, outdir={outdir!r})
    from eorinfer.products.result_io import write_result
    write_result(res, {outdir!r} + "/result.nc")
""")


class SlowLikelihood(LinearGaussianLikelihood):
    """The linear-Gaussian likelihood made slow, so that a kill lands mid-run."""

    def log_likelihood(self, theta):
        time.sleep(2e-4)
        return super().log_likelihood(theta)

    __call__ = log_likelihood


def problem(slow=True):
    rng = np.random.default_rng(11)
    x = np.linspace(-0.4, 0.4, 30)
    design = np.vander(x, 2, increasing=True)
    y = design @ np.array([1.0, -2.0]) + 0.05 * rng.standard_normal(30)
    cls = SlowLikelihood if slow else LinearGaussianLikelihood
    like = cls(design, y, np.full(30, 0.05))
    return like, PriorSet(like.param_names, {n: Normal(0.0, 5.0) for n in like.param_names})


def make(name, slow=False):
    if name == "emcee":
        return EmceeSampler(walkers=8, steps=600, checkpoint_every=0.2, until_converged=False)
    return DynestySampler(nlive=60, dlogz=0.1, checkpoint_every=0.2, sample="unif")


@pytest.mark.parametrize("name", ["emcee", "dynesty"])
def test_sigkill_then_resume(name, tmp_path):
    outdir = str(tmp_path)
    ckpt = tmp_path / ("emcee.h5" if name == "emcee" else "dynesty.pkl")
    code = SCRIPT.format(tests=os.path.dirname(__file__), name=name, outdir=outdir)
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.DEVNULL,
                            stderr=subprocess.PIPE)
    deadline = time.time() + 60
    while not ckpt.is_file() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    time.sleep(0.3)
    assert proc.poll() is None, proc.stderr.read().decode()[-2000:]
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert ckpt.is_file()
    assert not (tmp_path / "result.nc").exists()  # killed before the end: nothing half-done
    like, priors = problem(slow=False)
    res = make(name).run(like, priors, seed=4, outdir=outdir, resume=True)
    if name == "emcee":
        assert res.meta["resumed_from_step"] > 0
        assert res.meta["n_steps"] == 600
    else:
        assert res.meta["resumed"]
        assert np.isfinite(res.logz) and res.logzerr > 0
    # a valid posterior: the exact one is N(mean, cov) of the linear problem
    from eorinfer.inference.analytic import linear_gaussian_posterior

    exact = linear_gaussian_posterior(like.design, like.y, like.sigma, np.zeros(2),
                                      np.full(2, 5.0))
    assert np.all(np.abs(res.mean() - exact.mean) < 0.5 * np.sqrt(np.diag(exact.cov)))
    path = write_result(res, tmp_path / f"{name}.nc")
    back = read_result(path)
    assert np.allclose(back.samples, res.samples)
    assert [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")] == []
