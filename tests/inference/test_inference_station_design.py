"""`eorinfer fit` on a station-beam configuration designs the weights it needs."""

import numpy as np

from eorinfer.config import load_config
from eorinfer.pipeline.fit import station_design
from eorinfer.products.design import read_design

SMALL = ["beam.kind=station", "beam.element=gaussian", "array.size=3", "freqs.start_mhz=60",
         "freqs.stop_mhz=80", "freqs.step_mhz=10", "design.nside=8", "prune.strategy=greedy"]


def test_station_design_is_made_once_and_recorded(tmp_path):
    cfg = load_config(None, SMALL)
    out = station_design(cfg, tmp_path / "design")
    path = tmp_path / "design" / "design.nc"
    assert path.is_file()
    product = read_design(path)
    np.testing.assert_array_equal(out.weights, product.weights)  # the product travels typed
    np.testing.assert_allclose(product.freq_mhz, [60.0, 70.0, 80.0])
    assert product.kept.sum() < product.n_antennas and np.all(np.isfinite(product.eta_max))
    stamp = path.stat().st_mtime_ns
    again = station_design(cfg, tmp_path / "design")
    assert path.stat().st_mtime_ns == stamp  # reused, not redesigned
    np.testing.assert_array_equal(again.weights, out.weights)
    np.testing.assert_array_equal(again.kept, out.kept)


def test_non_station_configs_are_untouched(tmp_path):
    cfg = load_config(None, ["beam.kind=gaussian"])
    assert station_design(cfg, tmp_path) is None
    assert not any(tmp_path.iterdir())
