"""Below the pipeline the design side runs on sections and objects, no configuration object.

Each check builds the inputs by hand from section dataclasses and compares, bit for bit, with
the configuration path of :mod:`eorinfer.pipeline.assemble_design`, ``assemble_noise`` and
``assemble_simulate`` (which resolve an ``AnalysisConfig`` into the same inputs).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from eorinfer.beam import GaussianBeam, StationBeam, build_beam
from eorinfer.config import AnalysisConfig, config_from_dict
from eorinfer.config.design import ArrayConfig, DesignConfig, PruneConfig
from eorinfer.config.inference import NoiseConfig
from eorinfer.config.simulate import (
    BeamConfig,
    FreqsConfig,
    ObservationConfig,
    SiteConfig,
    SkyConfig,
)
from eorinfer.design.element import design_element
from eorinfer.design.radiometer import Radiometer
from eorinfer.design.run import DesignInputs, design_array
from eorinfer.design.setup import make_setup
from eorinfer.design.sky_covariance import ExactNoiseInputs
from eorinfer.errors import ConfigError
from eorinfer.pipeline.assemble_design import make_beam, run_design
from eorinfer.pipeline.assemble_noise import relative_noise
from eorinfer.pipeline.assemble_simulate import simulate
from eorinfer.products.design import write_design
from eorinfer.simulate import simulate_spectrum

SETTINGS = ["freqs.start_mhz=60.0", "freqs.stop_mhz=64.0", "freqs.step_mhz=2.0",
            "array.size=3", "design.nside=8", "beam.element='gaussian'", "sky.nside=16",
            "design.noise_lst_bins=2", "prune.strategy='greedy'", "design.coupling='independent'"]


def _cfg(overrides: list[str]) -> AnalysisConfig:
    """The library defaults (those of the section classes) with ``overrides``."""
    return config_from_dict({}, overrides)


def _sections():
    """The sections of SETTINGS, built without a configuration file or object."""
    freqs = FreqsConfig(start_mhz=60.0, stop_mhz=64.0, step_mhz=2.0)
    array = ArrayConfig(size=3)
    design = DesignConfig(nside=8, noise_lst_bins=2, coupling="independent")
    beam = BeamConfig(element="gaussian")
    sky, site = SkyConfig(nside=16), SiteConfig()
    return freqs, array, design, beam, sky, site, PruneConfig(strategy="greedy")


def test_a_design_from_sections_equals_the_configuration_path():
    freqs, array, dcfg, beam, sky, site, prune = _sections()
    noise = ExactNoiseInputs(sky=sky, site=site, beam=beam, noise=NoiseConfig(), nside=8,
                             noise_lst_bins=2)
    setup = make_setup(freqs.grid(), array, dcfg, design_element(beam))
    got = design_array(setup, DesignInputs(freqs, array, dcfg, prune, noise))
    want = run_design(_cfg(SETTINGS))
    for name in ("weights", "kept", "eta_max", "noise_factor", "noise_factor_dbf",
                 "sky_efficiency", "objective"):
        np.testing.assert_array_equal(getattr(got, name), getattr(want, name), err_msg=name)
    assert got.settings == want.settings  # the prune key included: the same inputs went in
    assert got.settings["prune"]["strategy"] == "greedy" and not got.kept.all()


def test_radiometer_from_values_gives_the_paper_delta_rel():
    """eta_max = 2.5, tau = 10 days, dnu = 1 MHz: Delta_rel = 2.5 / sqrt(1e6 * 864000 s)."""
    radio = Radiometer(noise=NoiseConfig(eta_max=2.5), step_mhz=1.0, integration_days=10.0,
                       beam_kind="station")
    freq = np.array([50.0, 75.0, 100.0])
    rel = radio.relative_noise(freq)
    np.testing.assert_allclose(rel, 2.5 / math.sqrt(1e6 * 864000.0), rtol=1e-15)
    assert rel[0] == pytest.approx(2.69e-6, rel=2e-3)
    cfg = _cfg(["noise.eta_max=2.5", "freqs.step_mhz=1.0",
                             "observation.integration_days=10.0", "beam.kind='station'"])
    np.testing.assert_array_equal(relative_noise(cfg, freq), rel)
    # a station beam with neither eta_max nor a design cannot give F
    with pytest.raises(ConfigError, match="noise.eta_max"):
        Radiometer(noise=NoiseConfig(), step_mhz=1.0, integration_days=10.0,
                   beam_kind="station").noise_factor(freq)


def test_station_beam_and_spectrum_from_a_section_and_a_product(tmp_path):
    product = run_design(_cfg(SETTINGS))
    bcfg = BeamConfig(kind="station", element="gaussian")
    beam = build_beam(bcfg, product)
    assert isinstance(beam, StationBeam)
    with pytest.raises(ConfigError, match="design.file"):
        build_beam(bcfg)
    path = tmp_path / "design.nc"
    write_design(product, path, "test")
    cfg = _cfg([*SETTINGS, "beam.kind='station'", f"design.file='{path}'"])
    n = np.array([[0.0, 0.0, 1.0], [0.6, 0.0, 0.8], [0.0, 0.6, 0.8]])
    np.testing.assert_array_equal(beam.power(product.freq_mhz, n),
                                  make_beam(cfg).power(product.freq_mhz, n))
    built = []
    spec = simulate_spectrum(cfg.freqs, cfg.sky, cfg.site, ObservationConfig(),
                             lambda: built.append(1) or beam)
    assert built == [1]  # the beam is built once, after the channels and the sky
    np.testing.assert_array_equal(spec.t_ant_k, simulate(cfg).t_ant_k)


def test_single_element_spectrum_from_sections():
    cfg = _cfg(["sky.nside=16", "freqs.step_mhz=10.0"])
    spec = simulate_spectrum(FreqsConfig(step_mhz=10.0), SkyConfig(nside=16), SiteConfig(),
                             ObservationConfig(), GaussianBeam(15.0, 75.0, 0.0))
    np.testing.assert_array_equal(spec.t_ant_k, simulate(cfg).t_ant_k)
    assert spec.beam_label == simulate(cfg).beam_label
