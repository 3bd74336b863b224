"""The files of a simulation-based calibration: ``sbc.json``, ``sbc.csv``, ``sbc.md``, figures."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from eorinfer.pipeline.sbc_ranks import SbcResult
from eorinfer.pipeline.sbc_verdict import sbc_verdict
from eorinfer.utils.io import atomic_write_text


def write_sbc(results: Sequence[SbcResult], outdir: str | os.PathLike[str],
              note: str = "", plots: bool = True) -> dict[str, Path]:
    """Write ``sbc.json``, ``sbc.csv``, ``sbc.md`` and the figures for each sampler.

    Parameters
    ----------
    results : sequence of SbcResult
    outdir : path
    note : str
        Caveat written into the Markdown table.
    plots : bool
        Draw ``sbc_ranks_<sampler>.png`` and ``sbc_coverage_<sampler>.png`` (``--no-plots``
        leaves them out; the Markdown then says so).

    Returns
    -------
    dict of str -> pathlib.Path
    """
    from eorinfer.report.pipeline_plots import plot_coverage, plot_rank_histograms

    out = Path(outdir)
    rows = [row for r in results for row in r.table()]
    verdict = sbc_verdict(results)
    files: dict[str, Path] = {}
    body = {"rows": rows, "note": note, "verdict": verdict,
            "n_skipped": {r.sampler: r.n_skipped for r in results},
            "ranks": {r.sampler: {"param_names": list(r.param_names), "n_post": r.n_post,
                                  "ranks": r.ranks.tolist(), "wall_s": r.wall_s}
                      for r in results}}
    files["json"] = atomic_write_text(out / "sbc.json", json.dumps(body, indent=1) + "\n")
    cols = list(rows[0]) if rows else []
    csv = [",".join(cols)] + [",".join(str(row[c]) for c in cols) for row in rows]
    files["csv"] = atomic_write_text(out / "sbc.csv", "\n".join(csv) + "\n")
    md = [f"SBC verdict: {verdict['verdict'].upper()}"
          + (": " + "; ".join(verdict["flagged"]) if verdict["flagged"] else
             " (simultaneous ECDF bands and exact binomial coverage intervals, Bonferroni-"
             "corrected)"),
          "", "| sampler | parameter | draws | cov 68 % | cov 95 % | rank p |",
          "|---|---|---|---|---|---|"]
    def num(value: Any) -> str:
        return "-" if value is None else f"{value:.3f}"

    for row in rows:
        md.append(f"| {row['sampler']} | {row['parameter']} | {row['n_draws']} | "
                  f"{num(row.get('coverage_68'))} +- {num(row.get('err_68', 0))} | "
                  f"{num(row.get('coverage_95'))} +- {num(row.get('err_95', 0))} | "
                  f"{num(row['rank_uniform_p'])} |")
    md += ["", "The coverages in this table are those of the draws' sample-quantile intervals, "
           "whose expected value for L draws is below nominal even when calibrated (95 % of 100 "
           "draws: 0.931); the verdict uses the central rank intervals, whose probability is "
           "exact, and their Clopper-Pearson intervals (sbc.json, verdict.rows)."]
    md += ["", "Skipped fits (not converged, or too few near-independent draws): "
           + ", ".join(f"{r.sampler} {r.n_skipped}" for r in results)]
    if note:
        md += ["", note]
    if not plots:
        md += ["", "Figures not drawn (--no-plots)."]
    files["md"] = atomic_write_text(out / "sbc.md", "\n".join(md) + "\n")
    for r in results if plots else ():
        files[f"ranks_{r.sampler}"] = plot_rank_histograms(
            {n: r.ranks[:, j] for j, n in enumerate(r.param_names)}, r.n_post,
            out / f"sbc_ranks_{r.sampler}.png", title=f"SBC ranks, {r.sampler}, {r.n_draws} draws")
        levels = sorted(r.hits)
        files[f"coverage_{r.sampler}"] = plot_coverage(
            levels, {n: [r.coverage(lv)[j] for lv in levels] for j, n in enumerate(r.param_names)},
            {n: [r.coverage_error(lv) for lv in levels] for n in r.param_names},
            out / f"sbc_coverage_{r.sampler}.png", title=f"coverage, {r.sampler}")
    return files
