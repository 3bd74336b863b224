"""Writing a model comparison: ``compare.csv``, ``.md``, ``.json`` and the band tables."""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from eorinfer.utils.io import atomic_write_text

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig
    from eorinfer.pipeline.compare_stats import EvidenceRun
    from eorinfer.products.observed import ObservedSpectrum


def write_compare(rows: Sequence[dict[str, Any]], runs: Sequence[EvidenceRun],
                  outdir: str | os.PathLike[str], meta: dict[str, Any] | None = None,
                  regions: dict[str, Any] | None = None) -> dict[str, Path]:
    """Write ``compare.csv``, ``compare.md`` and ``compare.json`` atomically.

    Parameters
    ----------
    rows : sequence of dict
        From :func:`compare_table`.
    runs : sequence of EvidenceRun
        Every single run (stored in the JSON).
    outdir : path
    meta : dict, optional
        Provenance (config hash, versions) for the JSON.
    regions : dict, optional
        The scan over N index regions (:func:`eorinfer.pipeline.compare_stats.regions_scan`):
        its table follows the main one and it is stored in the JSON as ``regions``.

    Returns
    -------
    dict of str -> pathlib.Path
    """
    out = Path(outdir)
    cols = list(rows[0]) if rows else []
    csv = [",".join(cols)] + [",".join(_csv_cell(r[c]) for c in cols) for r in rows]
    files = {"csv": atomic_write_text(out / "compare.csv", "\n".join(csv) + "\n")}
    wcols = [k for k in (rows[0] if rows else {}) if k.startswith("ln_bayes_width_x")]
    stable = rows[0].get("posterior_stable_degree") if rows else None
    md: list[str] = []
    if not rows or not rows[0].get("regions"):  # the regions family has no degree scan
        md += [f"Foreground degree chosen by 21 cm posterior stability (independent of the "
               f"prior width): "
               f"{stable if stable is not None else 'undetermined (scan more degrees)'}.", ""]
    flagged = [r["model"] for r in rows if r.get("prior_sensitive")]
    if flagged:
        md += ["WARNING: ln B depends on the foreground prior width (verdict flips or moves > "
               "1 nat between widths) for: " + "; ".join(flagged) + ".", ""]
    if rows and rows[0].get("few_seeds"):
        md += ["WARNING: fewer than 3 seeds per model: the ln B errors rest on dynesty's own "
               "logzerr more than on a measured scatter.", ""]
    md += ["| model | seeds | ln Z (mean) | scatter | dynesty err | ln B vs ref | verdict | "
           + "".join(f"ln B at W x {c.removeprefix('ln_bayes_width_x')} | " for c in wcols)
           + "prior-sensitive | 21 cm shift vs higher degrees [sd] | k | dBIC | dAIC |",
           "|---|---|---|---|---|---|---|" + "---|" * len(wcols) + "---|---|---|---|---|"]
    for r in rows:
        shift = r.get("posterior_shift_vs_higher_degrees")
        md.append(f"| {r['model']} | {r['n_seeds']} | {r['logz_mean']:.2f} | "
                  f"{r['logz_scatter']:.2f} | {r['logzerr_mean']:.2f} | "
                  f"{r['ln_bayes_vs_reference']:+.2f} +- {r['ln_bayes_err']:.2f} | "
                  f"{r['verdict']} | "
                  + "".join(f"{r[c]:+.2f} | " for c in wcols)
                  + f"{_sensitivity_cell(r.get('prior_sensitive'))} | "
                  f"{'' if shift is None else f'{shift:.2f}'} | "
                  f"{r['k']} | {r['dBIC_vs_reference']:+.1f} | "
                  f"{r['dAIC_vs_reference']:+.1f} |")
    md += ["", "ln B > 0 favours the row's model over the reference; BIC/AIC: lower is better "
           "(dBIC < 0 favours the row). Scatter: standard deviation of ln Z over seeds. The "
           "ln B error is the quadrature sum of each model's seed-mean error, the larger of "
           "scatter / sqrt(n) and sqrt(mean(logzerr^2) / n). W x f: ln B with the foreground "
           "prior width multiplied by f (first seed)."]
    if regions is not None:
        md += [""] + regions_markdown(regions)
    files["md"] = atomic_write_text(out / "compare.md", "\n".join(md) + "\n")
    body = {"rows": list(rows), "runs": [asdict(r) for r in runs], "meta": meta or {}}
    if regions is not None:
        body["regions"] = regions
    files["json"] = atomic_write_text(out / "compare.json",
                                      json.dumps(body, indent=1, default=str) + "\n")
    return files


def _sensitivity_cell(flag: bool | None) -> str:
    """``YES``, ``no``, or ``not checked`` (None: no prior-width reruns of the row)."""
    return "not checked" if flag is None else "YES" if flag else "no"


def regions_markdown(scan: dict[str, Any]) -> list[str]:
    """The scan over N index regions as Markdown lines (the evidence-preferred N first).

    Parameters
    ----------
    scan : dict
        From :func:`eorinfer.pipeline.compare_stats.regions_scan`.

    Returns
    -------
    list of str
    """
    close = scan.get("within_error") or []
    md = [f"Number of index regions preferred by the evidence: N = "
          f"{scan['preferred_regions']}" + (
              f" (not resolved against N = {', '.join(str(n) for n in close)}: ln B within 2 "
              "errors of 0; more seeds or live points)" if close else "") + ".", "",
          "| N | ln Z (mean) | ln B vs best N | verdict | prior-sensitive | 21 cm posterior "
          "(seed of the largest ln Z) |", "|---|---|---|---|---|---|"]
    for r in scan["rows"]:
        post = ", ".join(f"{k} = {v:.4g} +- {r['signal_sd'][k]:.2g}"
                         for k, v in r["signal_mean"].items()) or "(none sampled)"
        md.append(f"| {r['regions']} | {r['logz_mean']:.2f} +- {r['logz_err']:.2f} | "
                  f"{r['ln_bayes_vs_best']:+.2f} +- {r['ln_bayes_vs_best_err']:.2f} | "
                  f"{r['verdict']} | {_sensitivity_cell(r['prior_sensitive'])} | {post} |")
    md += ["", "ln B vs best N: the row's seed-mean ln Z minus the largest of the scan (one "
           "data set for every N, so the evidences compare directly); its error adds the two "
           "rows' errors in quadrature."]
    return md


def _csv_cell(v: Any) -> str:
    s = str(v)
    return f'"{s}"' if "," in s else s


def write_outputs(cfg: AnalysisConfig, data: ObservedSpectrum, out: Path,
                   rows: list[dict[str, Any]], runs: list[EvidenceRun],
                   settings: dict[str, Any], *,
                   regions: dict[str, Any] | None = None) -> dict[str, Any]:
    """Write the tables; the result dict (``outdir``, ``rows``, ``files``).

    ``regions``: the scan over N index regions, written after the main table.
    """
    from eorinfer.pipeline.run import run_config_hash
    from eorinfer.utils.provenance import provenance

    meta = {"config_hash": run_config_hash(cfg), **settings,
            "data": str(data.meta.get("source", "")), **provenance()}
    files = write_compare(rows, runs, out, meta, regions)
    return {"outdir": str(out), "rows": rows, "files": {k: str(v) for k, v in files.items()}}


def write_bands(rows: Sequence[dict[str, Any]], outdir: str | os.PathLike[str]) -> dict[str, Path]:
    """Write ``compare_bands.md`` and ``compare_bands.json`` atomically.

    Parameters
    ----------
    rows : sequence of dict
        From :func:`eorinfer.pipeline.compare.band_scan`, one per band.
    outdir : path
        The comparison folder.

    Returns
    -------
    dict of str -> pathlib.Path
        ``md`` and ``json``.
    """
    out = Path(outdir)
    md = []
    flagged = [f"{r['band_mhz'][0]:g}-{r['band_mhz'][1]:g} MHz" for r in rows
               if r["prior_sensitive"]]
    if flagged:
        md += ["WARNING: ln B depends on the foreground prior width (verdict flips or moves > 1 "
               "nat between widths) in the bands " + "; ".join(flagged) + ".", ""]
    if any(r["few_seeds"] for r in rows):
        md += ["WARNING: fewer than 3 seeds per model: the ln B errors rest on dynesty's own "
               "logzerr more than on a measured scatter.", ""]
    md += ["| band [MHz] | channels | ln B (signal vs none) | verdict | prior-sensitive | dBIC | "
           "rms signal / none [mK] |", "|---|---|---|---|---|---|---|"]
    for r in rows:
        md.append(f"| {r['band_mhz'][0]:g}-{r['band_mhz'][1]:g} | {r['n_channels']} | "
                  f"{r['ln_b_signal_vs_none']:+.2f} +- {r['ln_b_err']:.2f} | {r['verdict']} | "
                  f"{_sensitivity_cell(r['prior_sensitive'])} | "
                  f"{r['dBIC_signal_vs_none']:+.1f} | {r['rms_signal_mk']:.3g} / "
                  f"{r['rms_none_mk']:.3g} |")
    md += ["", "Each band is its own data set: compare ln B(signal vs none) across bands, never "
           "the evidences themselves. dBIC < 0 favours the signal."]
    return {"md": atomic_write_text(out / "compare_bands.md", "\n".join(md) + "\n"),
            "json": atomic_write_text(out / "compare_bands.json",
                                      json.dumps({"rows": list(rows)}, indent=1) + "\n")}
