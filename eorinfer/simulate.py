"""The instrument simulator: a drift-scan spectrum from a sky, a beam and a site.

>>> from eorinfer.config import load_config
>>> spec = simulate(load_config(None))          # analytic sky, Gaussian beam, 45 N, 24 h
>>> spec.t_ant_k.shape == spec.freq_mhz.shape
True

:func:`simulate` is a pure function of the configuration (no randomness: the simulated
spectrum is noiseless). Its product format (:class:`SimulatedSpectrum`, ``write_spectrum``,
``read_spectrum``) lives in :mod:`eorinfer.products.spectrum`.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

from eorinfer.products.spectrum import SimulatedSpectrum

if TYPE_CHECKING:
    from eorinfer.config.design import DesignConfig
    from eorinfer.config.simulate import (
        BeamConfig,
        FreqsConfig,
        ObservationConfig,
        SiteConfig,
        SkyConfig,
    )
    from eorinfer.products.design import DesignProduct


class SimulationSections(Protocol):
    """The sections :func:`simulate` reads (a whole configuration has them)."""

    @property
    def freqs(self) -> FreqsConfig: ...  # noqa: D102
    @property
    def sky(self) -> SkyConfig: ...  # noqa: D102
    @property
    def site(self) -> SiteConfig: ...  # noqa: D102
    @property
    def beam(self) -> BeamConfig: ...  # noqa: D102
    @property
    def observation(self) -> ObservationConfig: ...  # noqa: D102
    @property
    def design(self) -> DesignConfig: ...  # noqa: D102


def simulate(cfg: SimulationSections, *, progress: bool = False,
             design: DesignProduct | None = None) -> SimulatedSpectrum:
    """Simulate the drift-scan spectrum the sections of a configuration describe.

    Parameters
    ----------
    cfg : SimulationSections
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
    """
    import sys

    from eorinfer.beam.factory import build_beam
    from eorinfer.drift import drift_average, drift_lst
    from eorinfer.drift.checks import check_inputs
    from eorinfer.sky import make_sky

    freq, _ = check_inputs(cfg.freqs.grid(), cfg.site.latitude_deg)
    if progress:
        print(f"simulate: {freq.size} channels {freq[0]:g}-{freq[-1]:g} MHz", file=sys.stderr)
    sky = make_sky(cfg.sky)
    beam = build_beam(cfg.beam, design, cfg.design.file)
    if progress:
        print(f"simulate: sky {sky.label}; beam {beam.label}", file=sys.stderr)
    lat = cfg.site.latitude_deg
    t_avg = drift_average(beam, sky, freq, lat)
    lst_hours = t_lst = None
    if cfg.observation.lst_bins > 0:
        lst_hours, t_lst = drift_lst(beam, sky, freq, lat, cfg.observation.lst_bins,
                                     samples_per_bin=cfg.observation.lst_samples_per_bin)
    return SimulatedSpectrum(freq_mhz=freq, t_ant_k=t_avg, lst_hours=lst_hours, t_lst_k=t_lst,
                             sky_label=sky.label, beam_label=beam.label,
                             is_approximation=sky.is_approximation, latitude_deg=float(lat))
