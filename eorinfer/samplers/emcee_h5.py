"""The emcee adapter's checkpoint file: every ensemble in the layout of emcee's HDFBackend.

One HDF5 group per ensemble (ensemble 0 in ``mcmc``, ensemble k in ``mcmc_k``), each readable
by ``emcee.backends.HDFBackend(path, name=..., read_only=True)``: datasets ``chain`` (steps,
walkers, ndim), ``log_prob`` (steps, walkers), ``accepted`` (walkers,), attributes
``iteration``, ``nwalkers``, ``ndim``, ``random_state_i``, plus ``eorinfer_n_ensembles`` and
``eorinfer_log_mask``. The file is written to a temporary name and renamed (a killed run
leaves the previous complete checkpoint). h5py only: emcee itself is imported by
:mod:`eorinfer.samplers.emcee` alone.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer.errors import InputError
from eorinfer.utils.io import atomic_write_with


def _group(k: int) -> str:
    return "mcmc" if k == 0 else f"mcmc_{k}"


def write_ensembles(path: Path, chain: np.ndarray, log_prob: np.ndarray,
                    accepted: np.ndarray, n_ens: int, random_state: Sequence[Any],
                    version: str, log_mask: np.ndarray | None = None,
                    n_calls: int | None = None) -> None:
    """Write the chain of ``n_ens`` ensembles (equal walker blocks) atomically.

    Parameters
    ----------
    path : Path
    chain : ndarray, shape (steps, n_ens * walkers, ndim)
        Walker coordinates; ensemble k is the walker block k.
    log_prob : ndarray, shape (steps, n_ens * walkers)
    accepted : ndarray, shape (n_ens * walkers,)
        Accepted proposals per walker.
    n_ens : int
    random_state : sequence
        The state of the sampler's one generator (``numpy.random.RandomState.get_state()``),
        stored in every group.
    version : str
        emcee's version (the HDFBackend attribute).
    log_mask : ndarray of bool, optional
        Which parameters are walked in ln x.
    n_calls : int, optional
        Likelihood calls of the steps saved (so that a resumed run reports the total).
    """
    import h5py

    it, n_all, ndim = chain.shape
    nwalk = n_all // n_ens

    def _write(tmp: Path) -> None:
        with h5py.File(tmp, "w") as f:
            for k in range(n_ens):
                block = slice(k * nwalk, (k + 1) * nwalk)
                g = f.create_group(_group(k))
                g.attrs.update({"version": version, "nwalkers": nwalk, "ndim": ndim,
                                "has_blobs": False, "iteration": it,
                                "eorinfer_n_ensembles": n_ens})
                if log_mask is not None:
                    g.attrs["eorinfer_log_mask"] = np.asarray(log_mask, dtype=np.int8)
                if n_calls is not None:
                    g.attrs["eorinfer_n_calls"] = int(n_calls)
                g.create_dataset("accepted", data=accepted[block])
                g.create_dataset("chain", data=chain[:, block], maxshape=(None, nwalk, ndim))
                g.create_dataset("log_prob", data=log_prob[:, block], maxshape=(None, nwalk))
                for i, v in enumerate(random_state):
                    g.attrs[f"random_state_{i}"] = v

    atomic_write_with(path, _write)


def read_ensembles(path: Path) -> dict[str, Any]:
    """Read a checkpoint written by :func:`write_ensembles`.

    Returns
    -------
    dict
        ``chain`` (steps, n_ens * walkers, ndim), ``log_prob``, ``accepted``, ``iteration``
        (0: no step saved), ``n_ens``, ``random_state`` (list), ``log_mask`` (bool array or
        None), ``n_calls`` (likelihood calls of the saved steps, or None when not recorded).

    Raises
    ------
    InputError
        The file is unreadable, or its ensembles have different lengths (an older version
        ran them one after another).
    """
    import h5py

    try:
        with h5py.File(path, "r") as f:
            n_ens = int(f["mcmc"].attrs.get("eorinfer_n_ensembles", 1))
            groups = [f[_group(k)] for k in range(n_ens)]
            iters = [int(g.attrs.get("iteration", 0)) for g in groups]
            if len(set(iters)) > 1:
                raise InputError(f"cannot resume from {str(path)!r}: its ensembles have "
                                 f"different lengths {iters} (written by an older version); "
                                 "start again without --resume")
            stored = groups[0].attrs.get("eorinfer_log_mask")
            state = sorted((int(k.rsplit("_", 1)[1]), v) for k, v in groups[0].attrs.items()
                           if k.startswith("random_state_"))
            out: dict[str, Any] = {
                "iteration": iters[0], "n_ens": n_ens, "random_state": [v for _, v in state],
                "log_mask": None if stored is None else np.asarray(stored, dtype=bool),
                "n_calls": (int(groups[0].attrs["eorinfer_n_calls"])
                            if "eorinfer_n_calls" in groups[0].attrs else None)}
            if iters[0]:
                out["chain"] = np.concatenate([g["chain"][:iters[0]] for g in groups], axis=1)
                out["log_prob"] = np.concatenate([g["log_prob"][:iters[0]] for g in groups],
                                                 axis=1)
                out["accepted"] = np.concatenate([g["accepted"][:] for g in groups])
    except InputError:
        raise
    except (OSError, KeyError, ValueError, IndexError) as exc:
        raise InputError(f"cannot resume from {str(path)!r}: {exc}; start again without "
                         "--resume") from exc
    return out
