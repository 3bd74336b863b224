"""An MPI run (mpiexec -n 2) of dynesty through eorinfer's MPIPool, against the serial run.

    python benchmarks/bench_mpi.py            # serial baseline, then mpiexec -n 2 of the same
    mpiexec -n 2 python benchmarks/bench_mpi.py --mpi   # only the MPI run

The likelihood is made artificially expensive (a 2 ms sleep per call, standing in for a
physical 21 cm model), because the point of a pool is to spread expensive calls; with the
microsecond likelihoods of the tanh model the messaging would dominate. Printed: wall time,
likelihood calls, ln Z of both runs, and the speed-up.
"""

import argparse
import os
import shutil
import subprocess
import sys
import time

import numpy as np

from eorinfer.inference.likelihood import LinearGaussianLikelihood
from eorinfer.inference.priors import Normal, PriorSet
from eorinfer.samplers.dynesty import DynestySampler
from eorinfer.samplers.pool import MPIPool, make_pool


class Expensive(LinearGaussianLikelihood):
    def log_likelihood(self, theta):
        time.sleep(2e-3 * (1 if np.ndim(theta) == 1 else len(theta)))
        return super().log_likelihood(theta)

    __call__ = log_likelihood


def problem():
    rng = np.random.default_rng(3)
    x = np.linspace(-0.4, 0.4, 61)
    design = np.vander(x, 3, increasing=True)
    y = design @ np.array([7.6, -2.5, 0.1]) + 0.01 * rng.standard_normal(61)
    like = Expensive(design, y, np.full(61, 0.01))
    return like, PriorSet(like.param_names, {n: Normal(0.0, 10.0) for n in like.param_names})


def run(pool):
    like, priors = problem()
    t0 = time.perf_counter()
    res = DynestySampler(nlive=100, dlogz=0.5, sample="unif").run(like, priors, seed=5, pool=pool)
    return time.perf_counter() - t0, res


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--mpi", action="store_true")
    args = ap.parse_args()
    if args.mpi:
        pool = make_pool(1)
        if not isinstance(pool, MPIPool):
            print("not under mpiexec with > 1 rank")
            return 1
        with pool:
            if pool.is_master():
                wall, res = run(pool)
                print(f"MPI ({pool.size} ranks): wall {wall:.2f} s, calls "
                      f"{res.meta['n_calls']}, lnZ {res.logz:.3f} +- {res.logzerr:.3f}",
                      flush=True)
        return 0
    wall, res = run(None)
    print(f"serial          : wall {wall:.2f} s, calls {res.meta['n_calls']}, lnZ "
          f"{res.logz:.3f} +- {res.logzerr:.3f}", flush=True)
    mpiexec = shutil.which("mpiexec")
    if mpiexec is None:
        print("mpiexec not found (pip install mpich); MPI run skipped")
        return 0
    t0 = time.perf_counter()
    out = subprocess.run([mpiexec, "-n", "2", sys.executable, os.path.abspath(__file__),
                          "--mpi"], capture_output=True, text=True, timeout=600)
    total = time.perf_counter() - t0
    print(out.stdout.strip() or out.stderr[-2000:])
    for line in out.stdout.splitlines():
        if line.startswith("MPI"):
            mpi_wall = float(line.split("wall")[1].split("s")[0])
            print(f"speed-up serial / MPI: {wall / mpi_wall:.2f} (process start-up excluded; "
                  f"mpiexec total {total:.1f} s)")
    return out.returncode


if __name__ == "__main__":
    sys.exit(main())
