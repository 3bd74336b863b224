"""emcee against dynesty on the same posterior: do they sample the same distribution.

Per parameter: the difference of means in units of the posterior sd (pooled,
sqrt((sd_a^2 + sd_b^2) / 2)) and the ratio of sds (descriptive), and the agreement statistics
of :mod:`eorinfer.results.agreement` (each in units of its Monte Carlo error from the runs'
effective sample sizes, with an ESS-aware two-sample ECDF test instead of a naive KS p-value
on autocorrelated or duplicated draws), whose verdict is ``comparison["agreement"]``. Per run:
wall time, likelihood calls, ESS (smallest of bulk and tail ESS over parameters; Kish ESS for
dynesty) per second, the convergence verdict, and dynesty's ln Z with, where known, the
analytic value.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np

from eorinfer.products.result import Result
from eorinfer.results.agreement import agreement, effective_sizes
from eorinfer.results.convergence import verdict_of
from eorinfer.results.diagnostics import rows_to_csv
from eorinfer.utils.io import atomic_write_text

COMPARISON_COLUMNS = ("param", "mean_a", "mean_b", "dmean_over_sd", "z_mean", "sd_ratio",
                      "sd_ratio_tolerance", "z_sd", "z_q05", "z_q95", "ks_distance",
                      "ecdf_n_eff", "ecdf_pvalue", "agrees")


def compare_results(a: Result, b: Result,
                    analytic_logz: float | None = None) -> dict[str, Any]:
    """Compare two runs on the same parameters.

    Parameters
    ----------
    a, b : Result
        Usually emcee and dynesty.
    analytic_logz : float, optional
        The exact ln Z where it exists.

    Returns
    -------
    dict
        ``params`` (rows of :data:`COMPARISON_COLUMNS`), ``runs`` (per sampler: wall_s,
        n_calls, min_ess, ess_per_s, logz, logzerr, converged), ``agreement`` (the verdict of
        :func:`eorinfer.results.agreement.agreement`), ``analytic_logz``,
        ``max_dmean_over_sd``.
    """
    if tuple(a.param_names) != tuple(b.param_names):
        raise ValueError(f"different parameters: {a.param_names} vs {b.param_names}")
    agree = agreement([a, b])
    ma, mb, sa, sb = a.mean(), b.mean(), a.std(), b.std()
    rows = []
    for j, name in enumerate(a.param_names):
        pooled = float(np.sqrt(0.5 * (sa[j] ** 2 + sb[j] ** 2)))
        st = agree["per_parameter"][name]
        rows.append({"param": name, "mean_a": float(ma[j]), "mean_b": float(mb[j]),
                     "dmean_over_sd": float((ma[j] - mb[j]) / pooled) if pooled > 0 else 0.0,
                     "z_mean": st["z_mean"],
                     "sd_ratio": float(sa[j] / sb[j]) if sb[j] > 0 else float("nan"),
                     "sd_ratio_tolerance": st["sd_ratio_tolerance"], "z_sd": st["z_sd"],
                     "z_q05": st["z_q05"], "z_q95": st["z_q95"],
                     "ks_distance": st["ecdf_distance"], "ecdf_n_eff": st["ecdf_n_eff"],
                     "ecdf_pvalue": st["ecdf_pvalue"],
                     "agrees": "yes" if st["pass"] else "NO: " + " ".join(st["failed"])})
    runs = {}
    for res in (a, b):
        ess = [min(e) for e in effective_sizes(res).values()]
        min_ess = float(min(ess)) if ess else float("nan")
        wall = float(res.meta.get("wall_s", float("nan")))
        runs[res.sampler] = {"wall_s": wall, "n_calls": res.meta.get("n_calls"),
                             "min_ess": min_ess, "ess_per_s": min_ess / wall if wall else
                             float("nan"), "logz": float(res.logz), "logzerr": float(res.logzerr),
                             "converged": bool(verdict_of(res.meta)["converged"])}
    return {"samplers": [a.sampler, b.sampler], "params": rows, "runs": runs,
            "agreement": agree, "analytic_logz": analytic_logz,
            "max_dmean_over_sd": float(max(abs(r["dmean_over_sd"]) for r in rows))}


def write_comparison(comparison: dict[str, Any], outdir: str | os.PathLike[str]) -> list[Path]:
    """Write ``comparison.csv``, ``sampler_runs.csv`` and ``comparison.json``.

    The CSVs hold the per-parameter and per-run tables, the JSON both.
    """
    out = Path(outdir)
    p1 = atomic_write_text(out / "comparison.csv",
                           rows_to_csv(comparison["params"], COMPARISON_COLUMNS))
    run_rows = [{"sampler": name, **vals} for name, vals in comparison["runs"].items()]
    p0 = atomic_write_text(out / "sampler_runs.csv", rows_to_csv(
        run_rows, ("sampler", "wall_s", "n_calls", "min_ess", "ess_per_s", "logz", "logzerr",
                     "converged")))
    p2 = atomic_write_text(out / "comparison.json",
                           json.dumps(comparison, indent=1, default=float).replace("NaN", "null"))
    return [p1, p0, p2]
