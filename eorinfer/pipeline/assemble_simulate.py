"""Configuration -> simulated spectrum: :func:`simulate` of an analysis configuration.

The simulator itself (:func:`eorinfer.simulate.simulate_spectrum`) takes the ``[freqs]``,
``[sky]``, ``[site]`` and ``[observation]`` sections and a beam; :func:`simulate` builds the
beam the configuration names (:func:`eorinfer.pipeline.assemble_design.make_beam`, a station
beam from ``design`` or the design.nc ``design.file`` names) and calls it.

>>> from eorinfer.config import load_config
>>> spec = simulate(load_config(None))          # analytic sky, Gaussian beam, 45 N, 24 h
>>> spec.t_ant_k.shape == spec.freq_mhz.shape
True
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from eorinfer.config import AnalysisConfig
    from eorinfer.products.design import DesignProduct
    from eorinfer.products.spectrum import SimulatedSpectrum

__all__ = ["simulate"]


def simulate(cfg: AnalysisConfig, *, progress: bool = False,
             design: DesignProduct | None = None) -> SimulatedSpectrum:
    """Simulate the drift-scan spectrum an analysis configuration describes.

    Parameters
    ----------
    cfg : AnalysisConfig
        Uses ``freqs``, ``sky``, ``site.latitude_deg``, ``beam`` (and ``design.file`` for a
        station beam without ``design``) and ``observation.lst_bins`` (0: only the 24 h
        average; K > 0: also K LST bins, each the mean of
        ``observation.lst_samples_per_bin`` instants).
    progress : bool
        Print progress messages on stderr.
    design : DesignProduct, optional
        The design product of a station beam (default: the file ``design.file`` names).

    Returns
    -------
    SimulatedSpectrum
        :func:`eorinfer.simulate.simulate_spectrum` of the sections and the beam.
    """
    from eorinfer.pipeline.assemble_design import make_beam
    from eorinfer.simulate import simulate_spectrum

    return simulate_spectrum(cfg.freqs, cfg.sky, cfg.site, cfg.observation,
                             lambda: make_beam(cfg, design), progress=progress)
