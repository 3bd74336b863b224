"""The instrument simulator: a drift-scan spectrum from a sky, a beam and a site.

>>> from eorinfer.beam import GaussianBeam
>>> from eorinfer.config.simulate import FreqsConfig, ObservationConfig, SiteConfig, SkyConfig
>>> spec = simulate_spectrum(FreqsConfig(), SkyConfig(), SiteConfig(), ObservationConfig(),
...                          GaussianBeam(15.0, 75.0, 0.0))  # analytic sky, 45 N, 24 h
>>> spec.t_ant_k.shape == spec.freq_mhz.shape
True

:func:`simulate_spectrum` is a pure function of its sections and beam (no randomness: the
simulated spectrum is noiseless); the configuration layer's
:func:`eorinfer.pipeline.assemble_simulate.simulate` builds the beam a configuration names and
calls it. Its product format (:class:`SimulatedSpectrum`, ``write_spectrum``,
``read_spectrum``) lives in :mod:`eorinfer.products.spectrum`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from eorinfer.products.spectrum import SimulatedSpectrum

if TYPE_CHECKING:
    from eorinfer.beam.base import Beam
    from eorinfer.config.simulate import FreqsConfig, ObservationConfig, SiteConfig, SkyConfig


def simulate_spectrum(freqs: FreqsConfig, sky: SkyConfig, site: SiteConfig,
                      observation: ObservationConfig, beam: Beam | Callable[[], Beam], *,
                      progress: bool = False) -> SimulatedSpectrum:
    """Simulate the drift-scan spectrum of a sky seen through a beam at a site.

    Parameters
    ----------
    freqs : FreqsConfig
        The channels (``freqs.grid()``, MHz).
    sky : SkyConfig
        The ``[sky]`` section (:func:`eorinfer.sky.make_sky`).
    site : SiteConfig
        ``site.latitude_deg``, deg.
    observation : ObservationConfig
        ``observation.lst_bins`` (0: only the 24 h average; K > 0: also K LST bins, each the
        mean of ``observation.lst_samples_per_bin`` instants).
    beam : Beam or callable
        The beam, or a function of no arguments that builds it, called once the channels,
        the site and the sky are checked (so their errors come first).
    progress : bool
        Print progress messages on stderr.

    Returns
    -------
    SimulatedSpectrum
    """
    import sys

    from eorinfer.beam.base import Beam
    from eorinfer.drift import drift_average, drift_lst
    from eorinfer.drift.checks import check_inputs
    from eorinfer.sky import make_sky

    freq, _ = check_inputs(freqs.grid(), site.latitude_deg)
    if progress:
        print(f"simulate: {freq.size} channels {freq[0]:g}-{freq[-1]:g} MHz", file=sys.stderr)
    sky_model = make_sky(sky)
    if not isinstance(beam, Beam) and callable(beam):
        beam = beam()
    if progress:
        print(f"simulate: sky {sky_model.label}; beam {beam.label}", file=sys.stderr)
    lat = site.latitude_deg
    t_avg = drift_average(beam, sky_model, freq, lat)
    lst_hours = t_lst = None
    if observation.lst_bins > 0:
        lst_hours, t_lst = drift_lst(beam, sky_model, freq, lat, observation.lst_bins,
                                     samples_per_bin=observation.lst_samples_per_bin)
    return SimulatedSpectrum(freq_mhz=freq, t_ant_k=t_avg, lst_hours=lst_hours, t_lst_k=t_lst,
                             sky_label=sky_model.label, beam_label=beam.label,
                             is_approximation=sky_model.is_approximation,
                             latitude_deg=float(lat))
