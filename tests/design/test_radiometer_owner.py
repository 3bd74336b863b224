"""One owner for Delta_rel and the noise-factor lookup; one key for the design file."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest

from eorinfer.config import load_config
from eorinfer.design.noise import SECONDS_PER_DAY, delta_rel
from eorinfer.errors import ConfigError
from eorinfer.pipeline.assemble_design import run_design
from eorinfer.pipeline.assemble_noise import delta_rel_for, noise_factor_for
from eorinfer.products.design import write_design

SMALL = ["freqs.start_mhz=60.0", "freqs.stop_mhz=64.0", "freqs.step_mhz=2.0", "array.size=3",
         "design.nside=8", "sky.nside=8", "beam.element='gaussian'", "design.workers=1",
         "prune.strategy='greedy'", "beam.kind='station'"]


def test_delta_rel_for_is_the_radiometer_equation():
    cfg = load_config(None, ["freqs.step_mhz=1.0", "observation.integration_days=10"])
    # the paper's number: eta_max = 2.5, 1 MHz, 10 days
    assert delta_rel_for(cfg, [2.5])[0] == pytest.approx(2.5 / math.sqrt(1e6 * 864000.0))
    assert delta_rel_for(cfg, [2.5])[0] == pytest.approx(2.69e-6, rel=2e-3)
    np.testing.assert_allclose(delta_rel_for(cfg, [1.0, 2.0], step_mhz=4.0),
                               delta_rel([1.0, 2.0], 4e6, 10 * SECONDS_PER_DAY), rtol=1e-15)


@pytest.fixture(scope="module")
def designed(tmp_path_factory):
    cfg = load_config(None, SMALL)
    return cfg, run_design(cfg)


def test_missing_curves_are_derived_only_when_asked(designed, tmp_path):
    cfg, product = designed
    old = product.replace(noise_factor=None, eta_max=np.full(product.freq_mhz.size, np.nan))
    f = product.freq_mhz
    with pytest.raises(ConfigError, match="noise.radiometer"):
        noise_factor_for(cfg, f, design=old)
    np.testing.assert_allclose(noise_factor_for(cfg, f, design=old, derive_missing=True),
                               product.noise_factor, rtol=1e-10)
    app = load_config(None, SMALL + ["noise.radiometer='appendix'"])
    np.testing.assert_allclose(noise_factor_for(app, f, design=old, derive_missing=True),
                               product.eta_max, rtol=1e-10)
    # a typed design wins over the file design.file names
    path = write_design(product.replace(noise_factor=2 * product.noise_factor),
                        tmp_path / "other.nc")
    cfg_file = load_config(None, SMALL + [f"design.file='{path}'"])
    np.testing.assert_allclose(noise_factor_for(cfg_file, f), 2 * product.noise_factor)
    np.testing.assert_allclose(noise_factor_for(cfg_file, f, design=product),
                               product.noise_factor)


def test_the_removed_beam_design_key_is_refused_naming_design_file(designed, tmp_path):
    _, product = designed
    path = write_design(product, tmp_path / "d.nc")
    with pytest.raises(ConfigError, match="expected design.file instead") as err:
        load_config(None, SMALL + [f"beam.design='{path}'"])
    assert err.value.field == "beam.design"
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the new key reads without a warning
        new = load_config(None, SMALL + [f"design.file='{path}'"])
    assert new.design.file == str(path)
    np.testing.assert_array_equal(noise_factor_for(new, product.freq_mhz),
                                  product.noise_factor)
