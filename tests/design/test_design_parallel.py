import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from eorinfer.design.parallel import imap_channels, n_workers
from eorinfer.utils.mpi import get_mpi_comm, is_mpi_run, mpi_rank


def _square_sum(a, b):
    return float(np.sum(np.arange(a) ** 2) + b)


def test_pool_equals_serial():
    jobs = [(n, 0.5 * n) for n in range(1, 9)]
    serial = dict(imap_channels(_square_sum, jobs, workers=1))
    pooled = dict(imap_channels(_square_sum, jobs, workers=2))
    assert serial == pooled == {i: _square_sum(*j) for i, j in enumerate(jobs)}


def test_worker_count():
    assert n_workers(0, 3) == min(os.cpu_count() or 1, 3)
    assert n_workers(8, 2) == 2 and n_workers(1, 10) == 1 and n_workers(4, 0) == 1


def test_single_process_is_not_an_mpi_run():
    assert get_mpi_comm() is None and not is_mpi_run() and mpi_rank() == 0


@pytest.mark.mpi
def test_rank_split_under_mpiexec(tmp_path):
    pytest.importorskip("mpi4py")
    launcher = shutil.which("mpiexec")
    if launcher is None:
        pytest.skip("no mpiexec")
    code = ("from eorinfer.design.parallel import imap_channels\n"
            "from tests_helper import f\n")
    (tmp_path / "tests_helper.py").write_text("def f(x):\n    return x * x\n")
    script = tmp_path / "run.py"
    script.write_text(code + "out = dict(imap_channels(f, [(i,) for i in range(7)]))\n"
                      "from mpi4py import MPI\n"
                      "assert out == {i: i * i for i in range(7)}, out\n"
                      "print('ok', MPI.COMM_WORLD.Get_rank())\n")
    res = subprocess.run([launcher, "-n", "2", sys.executable, str(script)], cwd=tmp_path,
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.count("ok") == 2
