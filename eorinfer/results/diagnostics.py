"""Posterior summary tables (mean, sd, HDI, R-hat, ESS, emcee tau, verdicts) and their CSVs.

R-hat and ESS come from each run's convergence verdict (:mod:`eorinfer.results.convergence`):
for emcee the R-hat between independent ensembles and the bulk / tail ESS, for dynesty the
Kish ESS of the weights; never an R-hat between the coupled walkers of one ensemble nor an
ESS of a resampled copy. Every row carries its run's verdict (``converged``, ``convergence``)
and, when two samplers ran, the agreement verdict of its parameter (``agreement``).
"""

from __future__ import annotations

import csv
import io
import os
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer.products.result import Result
from eorinfer.products.result_io import _az, posterior_size, to_inference_data
from eorinfer.utils.io import atomic_write_text

SUMMARY_COLUMNS = ("sampler", "param", "mean", "sd", "hdi_low", "hdi_high", "r_hat",
                   "ess_bulk", "ess_tail", "tau", "truth", "converged", "convergence",
                   "agreement")


def summarise(results: Sequence[Result], truth: dict[str, float] | None = None,
              hdi_prob: float = 0.94, agreement: dict[str, Any] | None = None
              ) -> list[dict[str, Any]]:
    """Rows of :data:`SUMMARY_COLUMNS` for every parameter of every result.

    Parameters
    ----------
    results : sequence of Result
    truth : dict, optional
        Injected values, added as a column.
    hdi_prob : float
        Mass of the highest-density interval.
    agreement : dict, optional
        An agreement verdict (:func:`eorinfer.results.agreement.agreement`) whose
        per-parameter result fills the ``agreement`` column.

    Returns
    -------
    list of dict
    """
    from eorinfer.results.convergence import verdict_of

    rows = []
    for res in results:
        verdict = verdict_of(res.meta)
        per = verdict.get("per_parameter", {})
        for row in summary_table(res, hdi_prob):
            row = {"sampler": res.sampler, **row}
            row.setdefault("tau", float("nan"))
            d = per.get(row["param"])
            if d is not None:
                row["r_hat"], row["ess_bulk"], row["ess_tail"] = (float(d["rhat"]),
                                                                  float(d["ess_bulk"]),
                                                                  float(d["ess_tail"]))
            row["truth"] = float((truth or {}).get(row["param"], float("nan")))
            row["converged"] = "yes" if verdict.get("converged") else "NO"
            row["convergence"] = "; ".join(verdict.get("reasons", [])) or "all criteria met"
            if verdict.get("precision"):
                row["convergence"] += "; IMPRECISE: " + "; ".join(verdict["precision"])
            row["agreement"] = _agreement_cell(agreement, row["param"])
            rows.append(row)
    return rows


def _agreement_cell(agreement: dict[str, Any] | None, name: str) -> str:
    if not agreement:
        return ""
    entry = agreement.get("per_parameter", {}).get(name)
    if entry is None:
        return ""
    return "pass" if entry["pass"] else "FAIL (" + ", ".join(entry["failed"]) + ")"


def rows_to_csv(rows: Sequence[dict[str, Any]], columns: Sequence[str]) -> str:
    """CSV text of ``rows`` (floats with 8 significant digits)."""
    buf = io.StringIO()
    writer = csv.writer(buf)
    writer.writerow(columns)
    for row in rows:
        writer.writerow([f"{row.get(c):.8g}" if isinstance(row.get(c), float) else row.get(c, "")
                         for c in columns])
    return buf.getvalue()


def write_summary_csv(rows: Sequence[dict[str, Any]], path: str | os.PathLike[str]) -> Path:
    """Write the summary table atomically."""
    return atomic_write_text(path, rows_to_csv(rows, SUMMARY_COLUMNS))


def draws_hdi(x: np.ndarray, hdi_prob: float) -> tuple[float, float]:
    """Highest-density interval of equal-weight draws (the estimator of ``arviz.hdi``).

    Parameters
    ----------
    x : ndarray, shape (n,)
        Draws of one parameter.
    hdi_prob : float
        Fraction of the draws inside.

    Returns
    -------
    (float, float)
        The narrowest interval between two sorted draws ``floor(hdi_prob n)`` apart.
    """
    a = np.sort(np.asarray(x, float).ravel())
    k = int(np.floor(hdi_prob * a.size))
    if k >= a.size:
        raise ValueError(f"{a.size} draws are too few for a {hdi_prob:g} interval")
    i = int(np.argmin(a[k:] - a[: a.size - k]))
    return float(a[i]), float(a[i + k])


def _weighted_table(result: Result, hdi_prob: float) -> list[dict[str, Any]]:
    """:func:`summary_table` of a weighted (nested) run, without arviz.

    The HDI is that of the file's posterior draws (the equal-weight resample of
    :func:`eorinfer.products.result_io.posterior_size` draws), the ESS the Kish ESS.
    """
    draws = result.samples[result.equal_weight_index(size=posterior_size(result))]
    mean, sd = result.mean(), result.std()
    rows = []
    for j, name in enumerate(result.param_names):
        lo, hi = draws_hdi(draws[:, j], hdi_prob)
        rows.append({"param": name, "mean": float(mean[j]), "sd": float(sd[j]),
                     "hdi_low": lo, "hdi_high": hi, "r_hat": float("nan"),
                     "ess_bulk": result.ess(), "ess_tail": float("nan")})
    return rows


def summary_table(result: Result, hdi_prob: float = 0.94) -> list[dict[str, Any]]:
    """Per-parameter mean, sd, HDI, R-hat, bulk ESS (and emcee tau), via arviz.

    A weighted (nested) run needs no arviz (:func:`_weighted_table`); arviz, which imports
    matplotlib and scipy.signal, is imported only for the R-hat and ESS of MCMC draws.

    Parameters
    ----------
    result : Result
    hdi_prob : float
        Probability mass of the highest-density interval.

    Returns
    -------
    list of dict
        One row per parameter: ``param, mean, sd, hdi_low, hdi_high, r_hat, ess_bulk,
        ess_tail`` and ``tau`` where known.
    """
    if result.is_weighted:
        return _weighted_table(result, hdi_prob)
    az = _az()
    idata = to_inference_data(result)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        table = az.summary(idata, hdi_prob=hdi_prob, kind="all", round_to="none")
    taus = result.meta.get("tau") or []
    mean, sd = result.mean(), result.std()
    rows = []
    for j, name in enumerate(result.param_names):
        row = table.loc[name]
        lo_key = [k for k in table.columns if k.startswith("hdi_")][0]
        hi_key = [k for k in table.columns if k.startswith("hdi_")][1]
        entry: dict[str, Any] = {
            "param": name, "mean": float(mean[j]), "sd": float(sd[j]),
            "hdi_low": float(row[lo_key]), "hdi_high": float(row[hi_key]),
            "r_hat": float(row["r_hat"]) if result.n_chains > 1 and not result.is_weighted
            else float("nan"),
            "ess_bulk": float(row["ess_bulk"]) if not result.is_weighted else result.ess(),
            "ess_tail": float(row["ess_tail"]) if not result.is_weighted else float("nan"),
        }
        if len(taus) == len(result.param_names):
            entry["tau"] = float(taus[j])
        rows.append(entry)
    return rows
