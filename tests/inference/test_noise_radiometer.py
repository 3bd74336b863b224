"""noise.radiometer: the likelihood and the mock noise use the exact noise factor by default."""

import math

import numpy as np
import pytest

from eorinfer.config import load_config
from eorinfer.errors import ConfigError
from eorinfer.pipeline.observed_data import mock_data, noise_factor_for, relative_noise
from eorinfer.products.design import read_design, write_design

SMALL = ["beam.kind=station", "beam.element=gaussian", "array.size=3", "freqs.start_mhz=60",
         "freqs.stop_mhz=80", "freqs.step_mhz=10", "design.nside=8", "prune.strategy=greedy",
         "sky.nside=8", "foreground.degree=1"]
ROOT = math.sqrt(10e6 * 10 * 86400.0)  # dnu tau for 10 MHz channels and the default 10 days


@pytest.fixture(scope="module")
def station(tmp_path_factory):
    from eorinfer.pipeline.assemble_design import run_design

    d = tmp_path_factory.mktemp("design")
    (d / "design").mkdir()
    write_design(run_design(load_config(None, SMALL)), d / "design" / "design.nc", "small")
    return load_config(None, SMALL + [f"design.file='{d / 'design' / 'design.nc'}'"])


def test_exact_is_the_default_and_reads_noise_factor(station):
    prod = read_design(station.design.file)
    assert station.noise.radiometer == "exact"
    rel = relative_noise(station, prod.freq_mhz)
    np.testing.assert_allclose(rel, prod.noise_factor / ROOT, rtol=1e-12)
    app = load_config(None, SMALL + ["noise.radiometer='appendix'",
                                     f"design.file='{station.design.file}'"])
    np.testing.assert_allclose(relative_noise(app, prod.freq_mhz), prod.eta_max / ROOT,
                               rtol=1e-12)
    assert not np.allclose(prod.noise_factor, prod.eta_max)


def test_mock_noise_follows_the_exact_factor(station):
    data = mock_data(station)
    prod = read_design(station.design.file)
    np.testing.assert_allclose(data.delta_rel, prod.noise_factor / ROOT, rtol=1e-12)


def test_a_design_without_exact_noise_is_refused_in_exact_mode(station, tmp_path):
    old = read_design(station.design.file).replace(noise_factor=None, sky_efficiency=None)
    path = write_design(old, tmp_path / "old.nc")
    cfg = load_config(None, SMALL + [f"design.file='{path}'"])
    with pytest.raises(ConfigError, match="noise.radiometer"):
        relative_noise(cfg, old.freq_mhz)
    app = load_config(None, SMALL + [f"design.file='{path}'", "noise.radiometer='appendix'"])
    np.testing.assert_allclose(relative_noise(app, old.freq_mhz), old.eta_max / ROOT)


def test_single_element_adds_the_receiver():
    f = np.array([60.0, 70.0])
    t = np.array([3000.0, 2000.0])
    cfg = load_config(None, ["beam.kind=gaussian", "noise.receiver_temperature_k=300.0"])
    np.testing.assert_allclose(noise_factor_for(cfg, f, t), 1 + 300.0 / t)
    zero = load_config(None, ["beam.kind=gaussian", "noise.receiver_temperature_k=0.0"])
    np.testing.assert_allclose(noise_factor_for(zero, f, t), 1.0)
    app = load_config(None, ["beam.kind=gaussian", "noise.radiometer='appendix'"])
    np.testing.assert_allclose(noise_factor_for(app, f, t), 1.0)
