"""Export a run's results to the formats of getdist, anesthetic, bilby and plain CSV.

One result (``<sampler>.nc``) becomes, in the output folder, with ``root`` = the sampler name:

- ``getdist``: ``root.txt`` (columns weight, -ln(prior x likelihood), then the parameters),
  ``root.paramnames`` (name and LaTeX label) and ``root.ranges`` (the resolved priors'
  bounds; ``N`` for an unbounded side);
- ``anesthetic`` (nested runs with birth contours only): PolyChord's ``root_dead-birth.txt``
  (the parameters, ln L, ln L_birth; ``-inf`` for a point drawn from the prior) and
  ``root.paramnames``, which ``anesthetic.read_chains(root)`` reads as ``NestedSamples``;
- ``bilby``: ``root_result.json``, a bilby result that ``bilby.core.result.read_in_result``
  loads: ``posterior`` (the equal-weight draws of the arviz file), ``nested_samples`` (every
  weighted sample with ``weights`` and ``log_likelihood``), ln Z and its error, labels, and the
  resolved priors in ``meta_data``;
- ``csv``: ``root.csv``, one row per weighted sample: ``weight, log_likelihood, log_prior``,
  the parameters and, for nested runs, ``logl_birth, nlive, run_id``.

Numbers are written with 17 significant digits, so a reader gets the stored values back.
Only these named files are written (atomically); nothing else in the folder is touched.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer._version import __version__
from eorinfer.errors import ConfigError, InputError
from eorinfer.products.result import Result
from eorinfer.utils.io import atomic_write_text

FORMATS = ("getdist", "anesthetic", "bilby", "csv")
#: Result files a fit folder holds, in the order they are exported.
RESULT_NAMES = ("dynesty", "emcee", "referee")


def _num(x: Any) -> str:
    return repr(float(x)) if np.isfinite(x) else ("-inf" if x < 0 else "inf" if x > 0
                                                  else "nan")


def _table(columns: list[np.ndarray]) -> str:
    data = np.column_stack([np.asarray(c, float) for c in columns])
    return "".join(" ".join(_num(v) for v in row) + "\n" for row in data)


def _labels(result: Result) -> dict[str, tuple[str, str]]:
    from eorinfer.products.result_io import param_labels

    return param_labels(result.param_names, result.meta.get("foreground_model"), result.meta)


def _paramnames(result: Result) -> str:
    return "".join(f"{name}    {label.strip('$')}\n"
                   for name, (label, _) in _labels(result).items())


def prior_ranges(result: Result) -> dict[str, tuple[float, float]]:
    """Hard bounds of each parameter's resolved prior (``meta["resolved_priors"]``).

    Returns
    -------
    dict
        ``name -> (lower, upper)``; ``-inf`` / ``inf`` for an unbounded side (a normal prior,
        or no prior stored).
    """
    pri = result.meta.get("resolved_priors") or {}
    out = {}
    for name in result.param_names:
        p = pri.get(name) or {}
        if p.get("dist") in ("uniform", "loguniform") and "min" in p and "max" in p:
            out[name] = (float(p["min"]), float(p["max"]))
        else:
            out[name] = (-np.inf, np.inf)
    return out


def _getdist(result: Result, out: Path, root: str) -> list[Path]:
    minus_lp = -(result.log_likelihood + result.log_prior)
    ranges = "".join(f"{n}    {'N' if not np.isfinite(lo) else _num(lo)}    "
                     f"{'N' if not np.isfinite(hi) else _num(hi)}\n"
                     for n, (lo, hi) in prior_ranges(result).items())
    body = _table([result.weights, minus_lp, *result.samples.T])
    return [atomic_write_text(out / f"{root}.txt", body),
            atomic_write_text(out / f"{root}.paramnames", _paramnames(result)),
            atomic_write_text(out / f"{root}.ranges", ranges)]


def _anesthetic(result: Result, out: Path, root: str) -> list[Path]:
    if not result.has_birth_contours:
        raise InputError(f"--to anesthetic needs a nested-sampling run with birth contours; "
                         f"the {result.sampler} result has none (use --to getdist or csv)")
    body = _table([*result.samples.T, result.log_likelihood, result.logl_birth])
    return [atomic_write_text(out / f"{root}_dead-birth.txt", body),
            atomic_write_text(out / f"{root}.paramnames", _paramnames(result))]


def _frame(columns: dict[str, np.ndarray]) -> dict[str, Any]:
    return {"__dataframe__": True,
            "content": {k: [float(v) for v in np.asarray(c, float)] for k, c in columns.items()}}


def _finite(x: Any) -> float | None:
    return float(x) if x is not None and np.isfinite(x) else None


def bilby_dict(result: Result) -> dict[str, Any]:
    """The bilby ``Result`` keyword arguments of a result, as JSON-ready values."""
    from eorinfer.products.result_io import posterior_size

    labels = _labels(result)
    names = list(result.param_names)
    idx = result.equal_weight_index(size=posterior_size(result)) if result.is_weighted \
        else np.arange(result.samples.shape[0])
    post = {n: result.samples[idx, j] for j, n in enumerate(names)}
    post.update(log_likelihood=result.log_likelihood[idx], log_prior=result.log_prior[idx])
    nested = {n: result.samples[:, j] for j, n in enumerate(names)}
    nested.update(weights=result.weights, log_likelihood=result.log_likelihood)
    return {
        "label": result.sampler, "outdir": ".", "sampler": result.sampler,
        "search_parameter_keys": names, "fixed_parameter_keys": [],
        "constraint_parameter_keys": [], "posterior": _frame(post),
        "nested_samples": _frame(nested) if result.is_weighted else None,
        "log_evidence": _finite(result.logz), "log_evidence_err": _finite(result.logzerr),
        "parameter_labels": [labels[n][0] for n in names],
        "parameter_labels_with_unit": [labels[n][0] + (f" [{labels[n][1]}]" if labels[n][1]
                                                       not in ("", "1") else "")
                                       for n in names],
        "meta_data": {"eorinfer_version": __version__, "seed": int(result.seed),
                      "config_hash": result.config_hash,
                      "resolved_priors": result.meta.get("resolved_priors") or {},
                      "units": {n: labels[n][1] for n in names}},
        "sampling_time": _finite(result.meta.get("wall_s", np.nan)),
        "num_likelihood_evaluations": result.meta.get("n_calls"),
        "version": f"eorinfer={__version__}",
    }


def _bilby(result: Result, out: Path, root: str) -> list[Path]:
    text = json.dumps(bilby_dict(result), allow_nan=False, indent=1)
    return [atomic_write_text(out / f"{root}_result.json", text + "\n")]


def _csv(result: Result, out: Path, root: str) -> list[Path]:
    cols = {"weight": result.weights, "log_likelihood": result.log_likelihood,
            "log_prior": result.log_prior}
    cols.update({n: result.samples[:, j] for j, n in enumerate(result.param_names)})
    for name in ("logl_birth", "nlive", "run_id"):
        if getattr(result, name) is not None:
            cols[name] = getattr(result, name)
    body = _table(list(cols.values())).replace(" ", ",")
    return [atomic_write_text(out / f"{root}.csv", ",".join(cols) + "\n" + body)]


WRITERS: dict[str, Callable[[Result, Path, str], list[Path]]] = {
    "getdist": _getdist, "anesthetic": _anesthetic, "bilby": _bilby, "csv": _csv}


def check_format(to: str) -> str:
    """``to`` if it is one of :data:`FORMATS`, else :class:`ConfigError`."""
    if to not in FORMATS:
        raise ConfigError("--to", to, ", ".join(FORMATS))
    return to


def export_result(result: Result, to: str, out: str | os.PathLike[str],
                  root: str | None = None) -> list[Path]:
    """Write one result in one format.

    Parameters
    ----------
    result : Result
    to : {"getdist", "anesthetic", "bilby", "csv"}
    out : path
        Existing folder to write into.
    root : str, optional
        File-name root (default the sampler name).

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    return WRITERS[check_format(to)](result, Path(out), root or result.sampler)


def find_results(run: str | os.PathLike[str]) -> dict[str, Path]:
    """The result files of a run: a ``<sampler>.nc`` file, a fit folder, or a run folder.

    A run folder (``chains/<name>``) is read through its ``fit/`` sub-folder.

    Raises
    ------
    InputError
        If ``run`` does not exist or holds no result.
    """
    p = Path(run)
    if p.is_file():
        return {p.stem: p}
    if not p.is_dir():
        raise InputError(f"RUN {str(p)!r} does not exist; give a fit folder (chains/<name>/fit) "
                         "or a result file (<sampler>.nc)")
    for folder in (p, p / "fit"):
        found = {n: folder / f"{n}.nc" for n in RESULT_NAMES if (folder / f"{n}.nc").is_file()}
        if found:
            return found
    names = ", ".join(f"{n}.nc" for n in RESULT_NAMES)
    raise InputError(f"RUN {str(p)!r} holds no result ({names})")


def export_run(run: str | os.PathLike[str], to: str, out: str | os.PathLike[str],
               samplers: list[str] | None = None) -> list[Path]:
    """Export every result of a run (or those of ``samplers``) into ``out``.

    ``anesthetic`` skips results that are not nested runs with birth contours, unless that
    leaves none (then :class:`InputError`).

    Returns
    -------
    list of pathlib.Path
        The files written.
    """
    from eorinfer.products.result_io import read_result

    check_format(to)
    found = find_results(run)
    if samplers:
        missing = [s for s in samplers if s not in found]
        if missing:
            raise ConfigError("--result", missing[0], ", ".join(found))
        found = {s: found[s] for s in samplers}
    results = {name: read_result(path) for name, path in found.items()}
    if to == "anesthetic" and len(results) > 1:
        results = {n: r for n, r in results.items() if r.has_birth_contours} or results
    Path(out).mkdir(parents=True, exist_ok=True)
    return [f for name, res in results.items() for f in export_result(res, to, out, name)]
