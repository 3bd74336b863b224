"""`eorinfer fit` on a station-beam configuration reads the design it needs, never runs it."""

import numpy as np
import pytest

from eorinfer.config import load_config
from eorinfer.errors import ConfigError
from eorinfer.pipeline.fit import station_design
from eorinfer.products.design import read_design

SMALL = ["beam.kind=station", "beam.element=gaussian", "array.size=3", "freqs.start_mhz=60",
         "freqs.stop_mhz=80", "freqs.step_mhz=10", "design.nside=8", "prune.strategy=greedy"]


def test_station_design_is_read_never_run(tmp_path):
    from eorinfer.pipeline.assemble_design import run_design
    from eorinfer.products.design import write_design

    cfg = load_config(None, SMALL)
    with pytest.raises(ConfigError, match="design.file.*eorinfer design"):
        station_design(cfg, tmp_path / "design")
    assert not (tmp_path / "design").exists()  # nothing designed, nothing written
    (tmp_path / "design").mkdir()
    made = run_design(cfg)
    write_design(made, tmp_path / "design" / "design.nc", "x")
    stamp = (tmp_path / "design" / "design.nc").stat().st_mtime_ns
    got = station_design(cfg, tmp_path / "design")
    assert (tmp_path / "design" / "design.nc").stat().st_mtime_ns == stamp  # read, not rerun
    np.testing.assert_array_equal(got.weights, made.weights)  # the product travels typed
    np.testing.assert_allclose(got.freq_mhz, [60.0, 70.0, 80.0])
    # design.file wins over the folder's file
    nc = tmp_path / "design" / "design.nc"
    given = station_design(load_config(None, [*SMALL, f"design.file={nc}"]), tmp_path / "other")
    np.testing.assert_array_equal(given.weights, read_design(nc).weights)


def test_non_station_configs_are_untouched(tmp_path):
    cfg = load_config(None, ["beam.kind=gaussian"])
    assert station_design(cfg, tmp_path) is None
    assert not any(tmp_path.iterdir())
