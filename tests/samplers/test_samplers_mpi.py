"""Two MPI ranks through MPIPool give a valid emcee run (skipped without mpiexec)."""

import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pytest

SCRIPT = textwrap.dedent("""
    import numpy as np
    from eorinfer.inference.likelihood import LinearGaussianLikelihood
    from eorinfer.inference.priors import Normal, PriorSet
    from eorinfer.samplers.emcee import EmceeSampler
    from eorinfer.samplers.pool import MPIPool, make_pool
    pool = make_pool(1)
    assert isinstance(pool, MPIPool)
    x = np.linspace(-1, 1, 20)
    like = LinearGaussianLikelihood(np.vander(x, 2, increasing=True), 1.0 + 2.0 * x,
                                    np.full(20, 0.1))
    pri = PriorSet(like.param_names, {n: Normal(0.0, 10.0) for n in like.param_names})
    with pool:
        if pool.is_master():
            res = EmceeSampler(walkers=8, steps=300).run(like, pri, seed=1, pool=pool)
            print("MEAN", *res.mean(), "RANKS", pool.size)
""")


@pytest.mark.slow
@pytest.mark.mpi
def test_emcee_under_mpiexec():
    mpiexec = shutil.which("mpiexec")
    if mpiexec is None:
        pytest.skip("mpiexec not found")
    out = subprocess.run([mpiexec, "-n", "2", sys.executable, "-c", SCRIPT],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr[-2000:]
    line = [ln for ln in out.stdout.splitlines() if ln.startswith("MEAN")][0].split()
    mean = np.array(line[1:3], float)
    assert line[-1] == "2"
    # exact posterior mean of y = 1 + 2 x: within a few sd (sd ~ 0.03, 0.05)
    assert np.all(np.abs(mean - [1.0, 2.0]) < [0.1, 0.2])
