"""Results to and from netCDF (arviz InferenceData); the product format of a sampler run.

File layout of ``chains/<run>/<sampler>.nc`` (format 2; docs/results.md):

- ``posterior``: one variable per parameter, dims (chain, draw). emcee: the walkers after
  burn-in and thinning. A weighted run (dynesty, the referee): an equal-weight resample
  (seeded, systematic) whose size is the run's reported effective sample size
  (:meth:`~eorinfer.products.result.Result.reported_ess`), so ``az.ess`` on it tells the
  information the run holds, not the number of points. Its attributes say which
  (``posterior_kind``, ``posterior_draws``, ``reported_ess``, ``kish_ess``, ``weighted_group``).
- ``sample_stats``: ``lp`` (ln posterior) and ``log_likelihood``, dims (chain, draw).
- ``log_likelihood``: ``spectrum`` = ln L of the whole spectrum, dims (chain, draw).
- ``observed_data`` (when the fitted spectrum is known): ``spectrum`` (T, K) and
  ``spectrum_sigma`` (its noise sd, K), dims (freq,); ``constant_data``: ``freq_mhz`` (MHz).
- ``nested`` (weighted runs only): every weighted sample, ``samples (sample, param)``,
  ``weights``, ``log_likelihood``, ``log_prior`` and, for nested sampling, ``logl_birth``,
  ``nlive`` and ``run_id`` (dims (sample,)); :func:`read_result` reads the run from here.
- every variable carries ``units`` and a LaTeX ``long_name``;
- attributes of every group: ``eorinfer_version``, ``format_version``, ``sampler``, ``seed``,
  ``config_hash``, ``n_chains``, ``meta`` (JSON), ``param_names`` (JSON), ``converged``
  ("true" / "false") and ``convergence`` (JSON: the verdict and its reasons).

Files are written to a temporary name and renamed, so a killed run never leaves a
half-written result. Format-1 files (no birth contours, a posterior of n draws) read too.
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

FORMAT_VERSION = 2

#: LaTeX label and unit of the built-in parameters (signal models, noise fit). Foreground
#: coefficients ``a<i>`` are labelled by :func:`param_labels`; other names are set in roman.
PARAM_LABELS: dict[str, tuple[str, str]] = {
    "A": (r"$A$", "mK"), "nu0": (r"$\nu_0$", "MHz"), "w": (r"$w$", "MHz"),
    "tau_flat": (r"$\tau$", "1"), "sigma": (r"$\sigma_\nu$", "MHz"), "b": (r"$b$", "mK"),
    "J0": (r"$J_0$", "J21"), "zJ": (r"$z_J$", "1"), "dzJ": (r"$\Delta z_J$", "1"),
    "T0": (r"$T_0$", "K"), "zT": (r"$z_T$", "1"), "dzT": (r"$\Delta z_T$", "1"),
    "x0": (r"$x_0$", "1"), "zx": (r"$z_x$", "1"), "dzx": (r"$\Delta z_x$", "1"),
    "s_T": (r"$s_T$", "1"), "b_T": (r"$b_T$", "mK"), "s_nu": (r"$s_\nu$", "1"),
    "b_nu": (r"$b_\nu$", "MHz"), "f_star": (r"$f_\star$", "1"), "f_esc": (r"$f_\mathrm{esc}$", "1"),
    "f_X": (r"$f_X$", "1"), "T_min": (r"$T_\mathrm{min}$", "K"),
    "N_ion": (r"$N_\mathrm{ion}$", "photons/baryon"), "N_lw": (r"$N_\mathrm{LW}$",
                                                                 "photons/baryon"),
    "xi_UV": (r"$\xi_\mathrm{UV}$", "photons/baryon"), "xi_LW": (r"$\xi_\mathrm{LW}$",
                                                                 "photons/baryon"),
    "xi_X": (r"$\xi_X$", "1"), "sigma0_k": (r"$\sigma_0$", "K"),
    "sigma_index": (r"$\beta_\sigma$", "1"),
}
#: Labels of the statistics stored beside the parameters.
STAT_LABELS: dict[str, tuple[str, str]] = {
    "lp": (r"$\ln[\pi(\theta)\,\mathcal{L}(\theta)]$", "1"),
    "log_likelihood": (r"$\ln \mathcal{L}$", "1"), "spectrum": (r"$\ln \mathcal{L}$", "1"),
    "weights": (r"$w$", "1"), "log_prior": (r"$\ln \pi(\theta)$", "1"),
    "logl_birth": (r"$\ln \mathcal{L}_\mathrm{birth}$", "1"),
    "nlive": (r"$n_\mathrm{live}$", "1"), "run_id": (r"$\mathrm{run}$", "1"),
    "freq_mhz": (r"$\nu$", "MHz"), "spectrum_sigma": (r"$\sigma_T$", "K"),
}


def _az() -> Any:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        import arviz as az
    from eorinfer.utils.console import tame_arviz

    tame_arviz(az)  # a nested-sampling run is one chain: no "Shape validation failed" noise
    return az


def param_labels(names: Any, foreground_model: str | None = None,
                 meta: dict[str, Any] | None = None) -> dict[str, tuple[str, str]]:
    """LaTeX label and unit of each parameter.

    Parameters
    ----------
    names : sequence of str
    foreground_model : str, optional
        ``foreground.model``: the coefficients ``a<i>`` of ``"logpoly"`` (ln T = sum a_i x^i)
        are dimensionless, those of the linear families are in K; unknown: unit ``""``.
    meta : dict, optional
        A result's meta; ``param_labels`` / ``param_units`` there (name -> str) win.

    Returns
    -------
    dict
        ``name -> (LaTeX long_name, units)``.
    """
    meta = meta or {}
    own_labels, own_units = meta.get("param_labels") or {}, meta.get("param_units") or {}
    out = {}
    for name in names:
        label, unit = PARAM_LABELS.get(name, (r"$\mathrm{" + name.replace("_", r"\_") + "}$",
                                              ""))
        if name.startswith("a") and name[1:].isdigit():
            label = f"$a_{{{name[1:]}}}$"
            unit = ("" if foreground_model is None
                    else "1" if foreground_model == "logpoly" else "K")
        out[name] = (str(own_labels.get(name, label)), str(own_units.get(name, unit)))
    return out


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


def posterior_size(result: Result) -> int:
    """Draws of the ``posterior`` group: all of an unweighted run, else its reported ESS."""
    n = result.samples.shape[0]
    if not result.is_weighted:
        return n
    return int(min(n, max(2, round(result.reported_ess()))))


def _split_ess(x: np.ndarray) -> float:
    """Bulk ESS of one chain of draws, shape (m,).

    Rank-normalised, split in two halves, Geyer's initial positive sequence: the estimator
    of ``arviz.ess`` (Vehtari et al. 2021), without importing arviz.
    """
    from scipy.special import ndtri

    m = x.size // 2 * 2
    r = np.argsort(np.argsort(x[:m], kind="stable"), kind="stable") + 1.0
    z = ndtri((r - 0.375) / (m + 0.25)).reshape(2, m // 2)
    n = m // 2
    between = np.var(z.mean(axis=1), ddof=1)
    z = z - z.mean(axis=1, keepdims=True)
    f = np.fft.rfft(z, 2 * n, axis=1)
    acov = np.fft.irfft(f * np.conj(f), 2 * n, axis=1)[:, :n] / n
    w_var = acov[:, 0].mean() * n / (n - 1)
    var = w_var * (n - 1) / n + between
    rho = 1.0 - (w_var - acov.mean(axis=0)) / var if var > 0 else np.zeros(n)
    rho[0] = 1.0
    total, t = 0.0, 0
    while t + 1 < n and rho[t] + rho[t + 1] > 0:
        total += rho[t] + rho[t + 1]
        t += 2
    return float(2 * n / max(2 * total - 1.0, 1.0 / np.log10(2 * n)))


def _even_order(result: Result, idx: np.ndarray, tries: int = 16) -> np.ndarray:
    """An order of the resampled draws in which arviz sees them as uncorrelated.

    The draws are exchangeable, so their order carries no information; but ``az.ess`` on a
    few hundred independent draws scatters by +-25 % around their number. Of ``tries`` seeded
    orders the one whose bulk ESS (:func:`_split_ess`, arviz's estimator) of every parameter
    is closest to the number of draws is kept, so ``az.ess`` on the file reads the run's ESS
    rather than that scatter.
    """
    rng = np.random.default_rng([int(result.seed), 0x657373])  # "ess"
    m = idx.size
    best, best_err = idx, np.inf
    for _ in range(tries if m > 7 else 0):
        cand = idx[rng.permutation(m)]
        x = result.samples[cand]
        errs = [abs(np.log(_split_ess(x[:, j]) / m)) for j in range(x.shape[1])
                if np.ptp(x[:, j]) > 0]
        err = max(errs, default=0.0)
        if err < best_err:
            best, best_err = cand, err
        if best_err < 0.05:
            break
    return best


def _posterior_attrs(result: Result, m: int) -> dict[str, Any]:
    if not result.is_weighted:
        return {"posterior_kind": "draws of the sampler (every draw, equal weights)",
                "posterior_draws": m, "weighted_group": ""}
    return {"posterior_kind": "equal-weight systematic resample of the weighted run, as many "
                              "draws as its reported effective sample size; the full weighted "
                              "samples are in the 'nested' group",
            "posterior_draws": m, "reported_ess": float(result.reported_ess()),
            "kish_ess": float(result.ess()), "weighted_group": "nested",
            "resample_seed": int(result.seed)}


def _weighted_group(result: Result, attrs: dict[str, Any]) -> Any:
    import xarray as xr

    data = {"samples": (("sample", "param"), np.asarray(result.samples)),
            "weights": (("sample",), np.asarray(result.weights)),
            "log_likelihood": (("sample",), np.asarray(result.log_likelihood)),
            "log_prior": (("sample",), np.asarray(result.log_prior))}
    for name in ("logl_birth", "nlive", "run_id"):
        value = getattr(result, name)
        if value is not None:
            data[name] = (("sample",), np.asarray(value))
    ds = xr.Dataset(data, coords={"param": list(result.param_names)}, attrs=attrs)
    for name in ds.data_vars:
        if name != "samples":
            label, unit = STAT_LABELS[name]
            ds[name].attrs.update(units=unit, long_name=label)
    ds["samples"].attrs.update(units=json.dumps([u for _, u in _labels(result).values()]),
                               long_name="weighted samples of the parameters (param)")
    return ds


def _labels(result: Result, foreground_model: str | None = None) -> dict[str, tuple[str, str]]:
    return param_labels(result.param_names, foreground_model or
                        result.meta.get("foreground_model"), result.meta)


def _observed_groups(observed: Any) -> dict[str, Any]:
    """``observed_data`` and ``constant_data`` of a fitted spectrum (fields or a product)."""
    import xarray as xr

    get = (observed.get if isinstance(observed, dict)
           else lambda k, d=None: getattr(observed, k, d))
    freq = np.asarray(get("freq_mhz"), float)
    t_k = np.asarray(get("t_k"), float)
    dims = ("freq",) if t_k.ndim == 1 else ("lst", "freq")  # LST-resolved: (lst, freq)
    obs = {"spectrum": (dims, t_k)}
    sigma = get("sigma_k")
    if sigma is not None:
        obs["spectrum_sigma"] = (dims, np.asarray(sigma, float))
    od = xr.Dataset(obs, coords={"freq": np.arange(freq.size)})
    od["spectrum"].attrs.update(units="K", long_name=r"$T_\mathrm{obs}$")
    if "spectrum_sigma" in od:
        od["spectrum_sigma"].attrs.update(units="K", long_name=r"$\sigma_T$")
    cd = xr.Dataset({"freq_mhz": (("freq",), freq)}, coords={"freq": np.arange(freq.size)})
    cd["freq_mhz"].attrs.update(units="MHz", long_name=r"$\nu$")
    return {"observed_data": od, "constant_data": cd}


def result_groups(result: Result, observed: Any = None,
                  foreground_model: str | None = None) -> dict[str, Any]:
    """The groups of a result file as xarray Datasets, by name (see the module docstring).

    The layout is arviz's ``InferenceData`` (dimensions ``chain``, ``draw``; the attributes
    ``created_at`` and ``arviz_version`` of ``arviz.from_dict``), built with xarray alone, so
    writing or reading a result never imports arviz (nor matplotlib and scipy.signal, which
    arviz imports). Parameters as in :func:`to_inference_data`.
    """
    import datetime
    import importlib.metadata

    import xarray as xr

    m = posterior_size(result)
    if result.is_weighted:
        idx = _even_order(result, result.equal_weight_index(size=m))
        post, ll, lp = result.samples[idx], result.log_likelihood[idx], result.log_prior[idx]
        n_chains = 1
    else:
        post, ll, lp = result.samples, result.log_likelihood, result.log_prior
        n_chains = result.n_chains
    n_draw = post.shape[0] // n_chains
    keep = n_chains * n_draw
    shape = (n_chains, n_draw)
    attrs = result_attrs(result)
    try:
        made = {"arviz_version": importlib.metadata.version("arviz")}
    except importlib.metadata.PackageNotFoundError:
        made = {}
    made = {"created_at": datetime.datetime.now(datetime.UTC).isoformat(), **made}
    coords = {"chain": np.arange(n_chains), "draw": np.arange(n_draw)}

    def chains(values: dict[str, np.ndarray], labels: dict[str, tuple[str, str]]) -> Any:
        ds = xr.Dataset({k: (("chain", "draw"), np.asarray(v)[:keep].reshape(shape))
                         for k, v in values.items()}, coords=coords, attrs={**made, **attrs})
        for name in ds.data_vars:
            label, unit = labels[name]
            ds[name].attrs.update(units=unit, long_name=label)
        return ds

    groups = {"posterior": chains({n: post[:, j] for j, n in enumerate(result.param_names)},
                                  _labels(result, foreground_model)),
              "sample_stats": chains({"lp": ll + lp, "log_likelihood": ll}, STAT_LABELS),
              "log_likelihood": chains({"spectrum": ll}, STAT_LABELS)}
    if observed is not None:
        groups.update(_observed_groups(observed))
    if result.is_weighted:
        groups["nested"] = _weighted_group(result, attrs)
    for ds in groups.values():
        ds.attrs.update(attrs)
    groups["posterior"].attrs.update(_posterior_attrs(result, keep))
    return groups


def to_inference_data(result: Result, observed: Any = None,
                      foreground_model: str | None = None) -> Any:
    """Build an arviz InferenceData of a result (see the module docstring).

    Parameters
    ----------
    result : Result
    observed : ObservedSpectrum or dict, optional
        The fitted spectrum (``freq_mhz`` MHz, ``t_k`` K, ``sigma_k`` K, shape (n_freq,)):
        the ``observed_data`` and ``constant_data`` groups.
    foreground_model : str, optional
        ``foreground.model``, for the units of the coefficients (:func:`param_labels`).
    """
    az = _az()
    groups = result_groups(result, observed, foreground_model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return az.InferenceData(**groups)


def _write_groups(groups: dict[str, Any], path: Path) -> None:
    """Write Datasets as the groups of one netCDF file (h5netcdf; numbers zlib-compressed)."""
    mode = "w"
    for name, ds in groups.items():
        encoding = {k: {"zlib": True} for k, v in ds.variables.items()
                    if v.dtype.kind in "biufc"}
        ds.to_netcdf(str(path), mode=mode, group=name, engine="h5netcdf", encoding=encoding)
        mode = "a"


def _read_groups(path: Path) -> dict[str, Any]:
    """The ``posterior``, ``sample_stats`` and ``nested`` groups of a result file, loaded."""
    import h5netcdf
    import xarray as xr

    with h5netcdf.File(str(path), "r") as f:
        names = [g for g in ("posterior", "sample_stats", "nested") if g in f.groups]
    if "posterior" not in names:
        raise KeyError("no posterior group")
    out = {}
    for name in names:
        with xr.open_dataset(str(path), group=name, engine="h5netcdf") as ds:
            out[name] = ds.load()
    return out


def _beside(path: Path) -> tuple[Any, str | None]:
    """The fitted spectrum and ``foreground.model`` of a fit folder, where present.

    They are ``observed.nc`` and ``config_complete.toml`` next to the result.
    """
    import tomllib

    from eorinfer.products.observed import read_observed_fields

    observed, fg = None, None
    if (path.parent / "observed.nc").is_file():
        try:
            observed = read_observed_fields(path.parent / "observed.nc")
        except InputError:
            observed = None
    cfg = path.parent / "config_complete.toml"
    if cfg.is_file():
        try:
            model = tomllib.loads(cfg.read_text(encoding="utf-8")).get("foreground", {})
            fg = model.get("model") if isinstance(model, dict) else None
        except (OSError, tomllib.TOMLDecodeError):
            fg = None
    return observed, fg if isinstance(fg, str) else None


def write_result(result: Result, path: str | os.PathLike[str], observed: Any = None) -> Path:
    """Write a result to netCDF atomically.

    Parameters
    ----------
    result : Result
    path : path
        Destination, e.g. ``chains/run/fit/emcee.nc``.
    observed : ObservedSpectrum or dict, optional
        The fitted spectrum (``observed_data`` / ``constant_data``); default the
        ``observed.nc`` beside ``path`` where there is one. ``config_complete.toml`` beside it
        gives ``foreground.model`` for the coefficients' units.

    Returns
    -------
    pathlib.Path
    """
    found, fg = _beside(Path(path))
    groups = result_groups(result, observed if observed is not None else found, fg)

    def _write(tmp: Path) -> None:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            _write_groups(groups, tmp)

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
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            idata = _read_groups(p)
        attrs = dict(idata["posterior"].attrs)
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
    if "nested" in idata:
        ds = idata["nested"]
        birth = {k: ds[k].values for k in ("logl_birth", "nlive", "run_id") if k in ds}
        return Result(samples=ds["samples"].values, weights=ds["weights"].values,
                      log_likelihood=ds["log_likelihood"].values,
                      log_prior=ds["log_prior"].values, n_chains=1, **common, **birth)
    post = idata["posterior"]
    n_chain, n_draw = post.sizes["chain"], post.sizes["draw"]
    samples = np.column_stack([post[n].values.reshape(-1) for n in names])
    ll = idata["sample_stats"]["log_likelihood"].values.reshape(-1)
    lp = idata["sample_stats"]["lp"].values.reshape(-1) - ll
    n = n_chain * n_draw
    return Result(samples=samples, weights=np.full(n, 1.0 / n), log_likelihood=ll, log_prior=lp,
                  n_chains=int(n_chain), **common)


def read_inference_data(path: str | os.PathLike[str]) -> Any:
    """The raw arviz InferenceData of a result file."""
    az = _az()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return az.from_netcdf(str(path), engine="h5netcdf")
