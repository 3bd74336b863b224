"""Run independent per-channel jobs in parallel: a process pool, or a rank split under MPI.

:func:`imap_channels` yields ``(index, result)`` pairs as jobs finish, so the caller can
checkpoint each channel as soon as it is done. Under ``mpiexec`` (see
:mod:`eorinfer.utils.mpi`) rank r takes the jobs r, r + size, ... and every rank receives all
results at the end (only rank 0 should write files). Jobs must be picklable top-level
callables with picklable arguments.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any

from eorinfer.utils.mpi import get_mpi_comm


def n_workers(requested: int, n_jobs: int) -> int:
    """Pool size: ``requested`` (0 = all cores), capped by the number of jobs; at least 1."""
    cores = os.cpu_count() or 1
    want = cores if requested <= 0 else requested
    return max(1, min(want, n_jobs))


def imap_channels(fn: Callable[..., Any], jobs: Sequence[tuple], *, workers: int = 0,
                  ) -> Iterator[tuple[int, Any]]:
    """Evaluate ``fn(*job)`` for every job, yielding ``(index, result)`` as they finish.

    Parameters
    ----------
    fn : callable
        A module-level function (picklable).
    jobs : sequence of tuple
        Positional arguments of each call.
    workers : int
        Process-pool size (0 = all cores, 1 = in this process).

    Yields
    ------
    (int, object)
        Job index and result, in completion order (index order when serial or under MPI).
    """
    comm = get_mpi_comm()
    if comm is not None:
        rank, size = comm.Get_rank(), comm.Get_size()
        mine = {i: fn(*jobs[i]) for i in range(rank, len(jobs), size)}
        merged: dict[int, Any] = {}
        for part in comm.allgather(mine):
            merged.update(part)
        for i in range(len(jobs)):
            yield i, merged[i]
        return
    nw = n_workers(workers, len(jobs))
    if nw == 1:
        for i, job in enumerate(jobs):
            yield i, fn(*job)
        return
    with ProcessPoolExecutor(max_workers=nw) as pool:
        futures = {pool.submit(fn, *job): i for i, job in enumerate(jobs)}
        for fut in as_completed(futures):
            yield futures[fut], fut.result()
