"""Comparison axes for measured spectra: foreground families and bands (``eorinfer compare``).

- **Foreground families** (``compare.foreground_models``): the configured 21 cm model and no
  signal, each with every listed family at the configured degree (degree 4 for
  ``edges_physical``). These rows share the data with the reference row, so their ln B against
  it are meaningful.
- **Bands** (``compare.bands_mhz``): in each band the configured model against no signal on
  the channels inside that band. Evidences of different bands are evidences of different data
  and cannot be compared with each other; what is compared is ln B(signal vs none) in each
  band, with its error, the change in BIC and the residual rms of both models. Written to
  ``compare_bands.json`` and ``compare_bands.md``, and each band's own tables to
  ``band_<min>_<max>/``.
"""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from eorinfer.pipeline.compare import ModelSpec, jeffreys
from eorinfer.utils.io import atomic_write_text

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig
    from eorinfer.inference.data import ObservedSpectrum


def comparison_data(cfg: AnalysisConfig, out: Path) -> ObservedSpectrum:
    """The spectrum a comparison runs on when none is given.

    The measured spectrum of ``[data]`` when ``data.file`` is set, else ``data.nc`` of the run
    folder above ``out`` if it exists, else :func:`eorinfer.inference.data.mock_data` of
    ``cfg``.
    """
    from eorinfer.inference.data import mock_data, read_spectrum_data
    from eorinfer.utils.console import progress_log

    if cfg.data.file:
        from eorinfer.inference.measured import load_measured

        return load_measured(cfg, log=progress_log())
    run_data = out.parent / "data.nc"
    return read_spectrum_data(run_data, cfg) if run_data.is_file() else mock_data(cfg)


def foreground_specs(cfg: AnalysisConfig) -> list[ModelSpec]:
    """Rows of the foreground-family scan (empty without ``compare.foreground_models``)."""
    from eorinfer.foreground.edges import PHYSICAL_DEGREE

    out = []
    sig = cfg.signal.model
    for fam in cfg.compare.foreground_models:
        if fam == cfg.foreground.model:
            continue
        deg = PHYSICAL_DEGREE if fam == "edges_physical" else int(cfg.foreground.degree)
        models = [sig] + (["none"] if sig != "none" else [])
        out += [ModelSpec(f"{m}, {fam} degree {deg}", m, deg, "foreground", fam) for m in models]
    return out


def band_scan(cfg: AnalysisConfig, data: ObservedSpectrum, outdir: str | os.PathLike[str], *,
              progress: bool = True) -> list[dict[str, Any]]:
    """ln B(configured signal vs none) in each band of ``compare.bands_mhz``.

    Parameters
    ----------
    cfg : AnalysisConfig
    data : ObservedSpectrum
        The whole spectrum; each band keeps the channels inside it.
    outdir : path
        The comparison folder.
    progress : bool

    Returns
    -------
    list of dict
        One row per band: ``band_mhz``, ``n_channels``, ``ln_b_signal_vs_none``, ``ln_b_err``,
        ``verdict``, ``dBIC_signal_vs_none``, ``rms_signal_mk``, ``rms_none_mk``,
        ``prior_sensitive`` and ``few_seeds`` (the band's own checks of its ln B).
    """
    from eorinfer.inference.measured import subset_spectrum
    from eorinfer.pipeline.compare import compare_from_config

    out = Path(outdir)
    rows = []
    for lo, hi in cfg.compare.bands_mhz:
        freq = np.asarray(data.freq_mhz)
        keep = (freq >= lo) & (freq <= hi)
        sub = subset_spectrum(data, keep)
        bcfg = dataclasses.replace(
            cfg, compare=dataclasses.replace(cfg.compare, signal_models=("none",), degrees=(),
                                             foreground_models=(), bands_mhz=()),
            data=dataclasses.replace(cfg.data, band_mhz=(lo, hi)))
        res = compare_from_config(bcfg, out / f"band_{lo:g}_{hi:g}", data=sub,
                                  progress=progress)
        ref, none = res["rows"][0], next(r for r in res["rows"] if r["signal_model"] == "none")
        ln_b = -float(none["ln_bayes_vs_reference"])
        rows.append({"band_mhz": [float(lo), float(hi)], "n_channels": int(keep.sum()),
                     "ln_b_signal_vs_none": ln_b, "ln_b_err": float(none["ln_bayes_err"]),
                     "verdict": jeffreys(ln_b), "dBIC_signal_vs_none":
                     -float(none["dBIC_vs_reference"]),
                     "rms_signal_mk": ref.get("residual_rms_mk"),
                     "rms_none_mk": none.get("residual_rms_mk"),
                     # the band's own checks of this ln B (prior width, seeds)
                     "prior_sensitive": bool(none.get("prior_sensitive", False)),
                     "few_seeds": bool(none.get("few_seeds", False))})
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
                  f"{'YES' if r['prior_sensitive'] else 'no'} | "
                  f"{r['dBIC_signal_vs_none']:+.1f} | {r['rms_signal_mk']:.3g} / "
                  f"{r['rms_none_mk']:.3g} |")
    md += ["", "Each band is its own data set: compare ln B(signal vs none) across bands, never "
           "the evidences themselves. dBIC < 0 favours the signal."]
    atomic_write_text(out / "compare_bands.md", "\n".join(md) + "\n")
    atomic_write_text(out / "compare_bands.json", json.dumps({"rows": rows}, indent=1) + "\n")
    return rows
