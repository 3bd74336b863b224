"""Lazy MPI helpers: nothing here imports mpi4py until asked.

A run is an "MPI run" when mpi4py imports and ``MPI.COMM_WORLD`` has more than one rank
(``mpiexec -n 4 eorinfer design ...``). Without mpi4py, or with a single rank, everything runs
in one process (or a local process pool).
"""

from __future__ import annotations

import os
from typing import Any


def get_mpi_comm() -> Any | None:
    """``MPI.COMM_WORLD`` when mpi4py is importable and the world has > 1 rank, else None.

    Setting the environment variable ``EORINFER_NO_MPI=1`` disables MPI detection.

    Returns
    -------
    mpi4py.MPI.Comm or None
    """
    if os.environ.get("EORINFER_NO_MPI", "") not in ("", "0"):
        return None
    try:
        from mpi4py import MPI
    except ImportError:  # no mpi4py, or no MPI runtime behind it
        return None
    except RuntimeError:
        return None
    comm = MPI.COMM_WORLD
    return comm if comm.Get_size() > 1 else None


def is_mpi_run() -> bool:
    """True when launched under an MPI launcher with more than one rank."""
    return get_mpi_comm() is not None


def mpi_rank() -> int:
    """Rank of this process (0 outside MPI)."""
    comm = get_mpi_comm()
    return 0 if comm is None else int(comm.Get_rank())
