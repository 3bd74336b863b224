"""Pools for parallel likelihood evaluation: processes on one machine, or MPI ranks.

:func:`make_pool` returns None (serial), a :class:`multiprocessing.pool.Pool` with ``n``
worker processes, or, when the program runs under ``mpiexec -n N`` (``MPI.COMM_WORLD.size >
1``), an :class:`MPIPool`: rank 0 drives the sampler and the other ranks evaluate the
likelihood. Use it as a context manager; worker ranks block inside it until the master
closes the pool, and then the program should exit on them (see :func:`is_master`).
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterable
from typing import Any

from eorinfer.utils.interrupt import stop_signals_blocked

_TAG_TASK, _TAG_RESULT = 11, 12


def mpi_comm() -> Any:
    """``MPI.COMM_WORLD`` if mpi4py is importable and the world has > 1 rank, else None."""
    try:
        from mpi4py import MPI
    except ImportError:
        return None
    comm = MPI.COMM_WORLD
    return comm if comm.Get_size() > 1 else None


def is_master() -> bool:
    """True on MPI rank 0 or without MPI."""
    comm = mpi_comm()
    return comm is None or comm.Get_rank() == 0


class MPIPool:
    """A minimal master-worker pool over MPI with a ``map`` (what emcee and dynesty use).

    Parameters
    ----------
    comm : mpi4py communicator
        Usually ``MPI.COMM_WORLD``.
    """

    def __init__(self, comm: Any) -> None:
        self.comm = comm
        self.rank = comm.Get_rank()
        self.size = comm.Get_size()

    def is_master(self) -> bool:
        """True on rank 0."""
        return self.rank == 0

    def wait(self) -> None:
        """Worker loop: evaluate chunks until the master sends ``None``."""
        while True:
            task = self.comm.recv(source=0, tag=_TAG_TASK)
            if task is None:
                return
            func, items = task
            self.comm.send([func(x) for x in items], dest=0, tag=_TAG_RESULT)

    def map(self, func: Callable[[Any], Any], iterable: Iterable[Any]) -> list[Any]:
        """``[func(x) for x in iterable]``, the items spread over all ranks (master too)."""
        items = list(iterable)
        chunks = [items[i::self.size] for i in range(self.size)]
        for worker in range(1, self.size):
            self.comm.send((func, chunks[worker]), dest=worker, tag=_TAG_TASK)
        results = [None] * self.size
        results[0] = [func(x) for x in chunks[0]]
        for worker in range(1, self.size):
            results[worker] = self.comm.recv(source=worker, tag=_TAG_RESULT)
        out: list[Any] = [None] * len(items)
        for r, res in enumerate(results):
            out[r::self.size] = res
        return out

    def close(self) -> None:
        """Release the workers (master only)."""
        if self.is_master():
            for worker in range(1, self.size):
                self.comm.send(None, dest=worker, tag=_TAG_TASK)

    def __enter__(self) -> MPIPool:
        if not self.is_master():
            self.wait()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _worker_init() -> None:
    """Pool workers leave SIGINT / SIGTERM to the parent, and die with it.

    A worker stopped by a signal mid-task loses the task and the parent's ``map`` waits for
    it forever; the parent stops on the signal instead and closes the pool. Linux's
    ``PR_SET_PDEATHSIG`` kills a worker whose parent was killed (SIGKILL).
    """
    import ctypes
    import signal

    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, signal.SIG_IGN)
    try:
        ctypes.CDLL(None).prctl(1, int(signal.SIGKILL))  # 1 = PR_SET_PDEATHSIG
    except (OSError, AttributeError):  # not Linux
        pass


class _ProcessPool:
    """A multiprocessing pool with a ``size`` attribute (dynesty's queue size)."""

    def __init__(self, n: int) -> None:
        ctx = multiprocessing.get_context("fork")
        with stop_signals_blocked():  # a signal in the forks' callbacks would be lost
            self._pool = ctx.Pool(n, initializer=_worker_init)
        self.size = n

    def map(self, func: Callable[[Any], Any], iterable: Iterable[Any]) -> list[Any]:
        """Parallel map."""
        return self._pool.map(func, list(iterable))

    def close(self) -> None:
        """Stop the workers."""
        self._pool.close()
        self._pool.join()

    def __enter__(self) -> _ProcessPool:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def make_pool(n_processes: int = 1) -> Any:
    """An MPI pool under mpiexec, a process pool for n > 1, else None (serial).

    Parameters
    ----------
    n_processes : int
        Worker processes when not under MPI.

    Returns
    -------
    MPIPool, process pool or None
    """
    comm = mpi_comm()
    if comm is not None:
        return MPIPool(comm)
    if n_processes > 1:
        return _ProcessPool(int(n_processes))
    return None
