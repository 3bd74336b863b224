"""Results to and from netCDF (arviz InferenceData); the product format of a sampler run.

File layout of ``chains/<run>/<sampler>.nc``:

- ``posterior``: one variable per parameter, dims (chain, draw). emcee: the walkers after
  burn-in and thinning; dynesty: an equal-weight resample (seeded) of the weighted run.
- ``sample_stats``: ``lp`` (ln posterior) and ``log_likelihood``, dims (chain, draw).
- ``log_likelihood``: ``spectrum`` = ln L of the whole spectrum, dims (chain, draw).
- ``nested`` (dynesty only): the weighted samples ``samples (sample, param)``, ``weights``,
  ``log_likelihood``, ``log_prior``; attributes ``logz``, ``logzerr``.
- attributes of every group: ``eorinfer_version``, ``format_version``, ``sampler``, ``seed``,
  ``config_hash``, ``n_chains``, ``meta`` (JSON), ``param_names`` (JSON), ``converged``
  ("true" / "false") and ``convergence`` (JSON: the verdict and its reasons).

Files are written to a temporary name and renamed, so a killed run never leaves a
half-written result.
"""

from __future__ import annotations

import json
import os
import warnings
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._version import __version__
from eorinfer.errors import InputError
from eorinfer.products.result import Result, verdict_of
from eorinfer.utils.io import atomic_write_with
from eorinfer.utils.jsonable import jsonable

FORMAT_VERSION = 1


def _az() -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        import arviz as az
    from eorinfer.utils.console import tame_arviz

    tame_arviz(az)  # a nested-sampling run is one chain: no "Shape validation failed" noise
    return az


def result_attrs(result: Result) -> dict[str, Any]:
    """The attributes stored in every group (``converged`` is "true" / "false")."""
    conv = verdict_of(result.meta)
    return {
        "eorinfer_version": __version__,
        "format_version": FORMAT_VERSION,
        "sampler": result.sampler,
        "seed": int(result.seed),
        "config_hash": result.config_hash,
        "n_chains": int(result.n_chains),
        "param_names": json.dumps(list(result.param_names)),
        "meta": json.dumps(jsonable(result.meta, finite=False), default=str),
        "logz": float(result.logz),
        "logzerr": float(result.logzerr),
        "converged": "true" if conv.get("converged") else "false",
        "convergence": json.dumps(jsonable(conv, finite=False), default=str),
    }


def to_inference_data(result: Result) -> Any:
    """Build an arviz InferenceData of a result (see the module docstring)."""
    az = _az()
    import xarray as xr

    if result.is_weighted:
        idx = result.equal_weight_index()
        post, ll, lp = result.samples[idx], result.log_likelihood[idx], result.log_prior[idx]
        n_chains = 1
    else:
        post, ll, lp = result.samples, result.log_likelihood, result.log_prior
        n_chains = result.n_chains
    n_draw = post.shape[0] // n_chains
    post = post[: n_chains * n_draw]
    shape = (n_chains, n_draw)
    posterior = {name: post[:, j].reshape(shape) for j, name in enumerate(result.param_names)}
    stats = {"lp": (ll + lp)[: n_chains * n_draw].reshape(shape),
             "log_likelihood": ll[: n_chains * n_draw].reshape(shape)}
    attrs = result_attrs(result)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        idata = az.from_dict(posterior=posterior, sample_stats=stats,
                             log_likelihood={"spectrum": stats["log_likelihood"]},
                             attrs=attrs)
        if result.is_weighted:
            nested = xr.Dataset(
                {"samples": (("sample", "param"), np.asarray(result.samples)),
                 "weights": (("sample",), np.asarray(result.weights)),
                 "log_likelihood": (("sample",), np.asarray(result.log_likelihood)),
                 "log_prior": (("sample",), np.asarray(result.log_prior))},
                coords={"param": list(result.param_names)}, attrs=attrs)
            idata.add_groups({"nested": nested})
    for group in idata.groups():
        getattr(idata, group).attrs.update(attrs)
    return idata


def write_result(result: Result, path: str | os.PathLike[str]) -> Path:
    """Write a result to netCDF atomically.

    Parameters
    ----------
    result : Result
    path : path
        Destination, e.g. ``chains/run/fit/emcee.nc``.

    Returns
    -------
    pathlib.Path
    """
    idata = to_inference_data(result)

    def _write(tmp: Path) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            idata.to_netcdf(str(tmp), engine="h5netcdf")

    return atomic_write_with(path, _write)


def read_result(path: str | os.PathLike[str]) -> Result:
    """Read a result written by :func:`write_result`.

    Raises
    ------
    InputError
        If the file is missing or not an eorinfer result.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError(f"result file {str(p)!r} does not exist")
    az = _az()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            idata = az.from_netcdf(str(p), engine="h5netcdf")
        attrs = dict(idata.posterior.attrs)
    except (OSError, ValueError, KeyError, AttributeError) as exc:
        raise InputError(f"{str(p)!r} is not a readable eorinfer result ({exc}); run the fit "
                         "again (--force)") from exc
    if "format_version" not in attrs or "sampler" not in attrs:
        raise InputError(f"{str(p)!r} is not an eorinfer result (no format_version/sampler)")
    names = tuple(json.loads(attrs["param_names"]))
    meta = json.loads(attrs.get("meta", "{}"))
    common = dict(param_names=names, sampler=str(attrs["sampler"]),
                  logz=float(attrs.get("logz", np.nan)), logzerr=float(attrs.get("logzerr",
                                                                                 np.nan)),
                  seed=int(attrs.get("seed", 0)), config_hash=str(attrs.get("config_hash", "")),
                  meta=meta)
    if "nested" in idata.groups():
        ds = idata["nested"]
        return Result(samples=ds["samples"].values, weights=ds["weights"].values,
                      log_likelihood=ds["log_likelihood"].values,
                      log_prior=ds["log_prior"].values, n_chains=1, **common)
    post = idata.posterior
    n_chain, n_draw = post.sizes["chain"], post.sizes["draw"]
    samples = np.column_stack([post[n].values.reshape(-1) for n in names])
    ll = idata.sample_stats["log_likelihood"].values.reshape(-1)
    lp = idata.sample_stats["lp"].values.reshape(-1) - ll
    n = n_chain * n_draw
    return Result(samples=samples, weights=np.full(n, 1.0 / n), log_likelihood=ll, log_prior=lp,
                  n_chains=int(n_chain), **common)


def read_inference_data(path: str | os.PathLike[str]) -> Any:
    """The raw arviz InferenceData of a result file."""
    az = _az()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return az.from_netcdf(str(path), engine="h5netcdf")
