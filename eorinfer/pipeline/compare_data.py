"""Comparison axes for measured spectra: foreground families and bands (``eorinfer compare``).

- **Foreground families** (``compare.foreground_models``): the configured 21 cm model and no
  signal, each with every listed family at the configured degree (degree 4 for
  ``edges_physical``). These rows share the data with the reference row, so their ln B against
  it are meaningful.
- **Index regions** (``compare.regions``): the configured 21 cm model with the ``"regions"``
  foreground (:mod:`eorinfer.foreground.regions`) at each listed number N of index regions;
  the data are the same for every N, so the rows' ln Z are compared directly and the
  evidence-preferred N is named (:func:`eorinfer.pipeline.compare_stats.regions_scan`).
- **Bands** (``compare.bands_mhz``): in each band the configured model against no signal on
  the channels inside that band. Evidences of different bands are evidences of different data
  and cannot be compared with each other; what is compared is ln B(signal vs none) in each
  band, with its error, the change in BIC and the residual rms of both models. Written to
  ``compare_bands.json`` and ``compare_bands.md``, and each band's own tables to
  ``band_<min>_<max>/``.

This module builds the spectrum, the foreground-family and the region rows; the band scan,
which reruns the comparison per band, is :func:`eorinfer.pipeline.compare.band_scan`.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from eorinfer.pipeline.compare_stats import ModelSpec

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig
    from eorinfer.products.observed import ObservedSpectrum


def comparison_data(cfg: AnalysisConfig, out: Path) -> ObservedSpectrum:
    """The spectrum a comparison runs on when none is given.

    The measured spectrum of ``[data]`` when ``data.file`` is set, else ``data.nc`` of the run
    folder above ``out`` if it exists, else :func:`eorinfer.pipeline.observed_data.mock_data` of
    ``cfg``.
    """
    from eorinfer.pipeline.observed_data import mock_data, read_spectrum_data
    from eorinfer.utils.console import progress_log

    if cfg.data.file:
        from eorinfer.pipeline.measured_data import load_measured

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


def regions_label(signal_model: str, n_regions: int) -> str:
    """The row label of a ``"regions"`` foreground row, e.g. ``"gaussian, 3 regions"``."""
    return f"{signal_model}, {n_regions} region{'' if n_regions == 1 else 's'}"


def regions_specs(cfg: AnalysisConfig) -> list[ModelSpec]:
    """Rows of the scan over N (``compare.regions``), without the configured N.

    Each row is the configured 21 cm model with ``foreground.model = "regions"`` and
    ``foreground.regions = N`` (the configured ``regions_index_map`` and amplitude option);
    empty without ``compare.regions``.
    """
    sig = cfg.signal.model
    configured = int(cfg.foreground.regions) if cfg.foreground.model == "regions" else 0
    return [ModelSpec(regions_label(sig, int(n)), sig, int(cfg.foreground.degree), "regions",
                      "regions", int(n))
            for n in dict.fromkeys(cfg.compare.regions) if int(n) != configured]
