"""Posterior summary tables (mean, sd, HDI, R-hat, ESS, emcee tau) and their CSV files."""

from __future__ import annotations

import csv
import io
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from eorinfer.results.io import summary_table
from eorinfer.results.result import Result
from eorinfer.utils.io import atomic_write_text

SUMMARY_COLUMNS = ("sampler", "param", "mean", "sd", "hdi_low", "hdi_high", "r_hat",
                   "ess_bulk", "ess_tail", "tau", "truth")


def summarise(results: Sequence[Result], truth: dict[str, float] | None = None,
              hdi_prob: float = 0.94) -> list[dict[str, Any]]:
    """Rows of :data:`SUMMARY_COLUMNS` for every parameter of every result.

    Parameters
    ----------
    results : sequence of Result
    truth : dict, optional
        Injected values, added as a column.
    hdi_prob : float
        Mass of the highest-density interval.

    Returns
    -------
    list of dict
    """
    rows = []
    for res in results:
        for row in summary_table(res, hdi_prob):
            row = {"sampler": res.sampler, **row}
            row.setdefault("tau", float("nan"))
            row["truth"] = float((truth or {}).get(row["param"], float("nan")))
            rows.append(row)
    return rows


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
