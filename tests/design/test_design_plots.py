import numpy as np

from eorinfer.beam.analytic import DipoleBeam
from eorinfer.design.layouts import grid_layout
from eorinfer.design.objective import array_factor
from eorinfer.products.design import DesignProduct
from eorinfer.report.design_plots import beam_profiles, pick_channels, write_design_figures


def _product(rng):
    lay = grid_layout(5, 1.5)
    f = np.array([50.0, 70.0, 90.0, 110.0, 120.0])
    w = lay.expand(rng.normal(0.3, 0.2, (5, lay.n_free)))
    kept = np.ones(25, bool)
    kept[::3] = False
    return lay, DesignProduct(freq_mhz=f, weights=w, x_m=lay.x_m, y_m=lay.y_m, kept=kept,
                              eta_max=np.linspace(2, 1, 5), p=lay.p, q=lay.q,
                              objective=np.ones(5), max_dev_db=-np.arange(5.0),
                              layout="grid", size=5, spacing_m=1.5)


def test_profiles_are_normalised_station_beam_cuts(rng):
    lay, prod = _product(rng)
    elem = DipoleBeam(1.0, 1.0)
    za = np.array([-40.0, 0.0, 25.0])
    for plane, axis in (("E", 0), ("H", 1)):
        prof = beam_profiles(prod, elem, 2, plane, za)
        assert abs(prof[1] - 1) < 1e-12  # 0 dB at the zenith
        n = np.zeros((3, 3))
        n[:, axis] = np.sin(np.deg2rad(za))
        n[:, 2] = np.cos(np.deg2rad(za))
        ga = array_factor(lay, prod.weights[2], 90.0, n)
        brute = elem.power(np.array([90.0]), n)[0] * np.abs(ga) ** 2
        g2z = elem.power(np.array([90.0]), np.array([[0, 0, 1.0]]))[0, 0]
        brute /= g2z * prod.weights[2].sum() ** 2
        np.testing.assert_allclose(prof, brute, rtol=1e-10)


def test_four_figures_written(tmp_path, rng):
    _, prod = _product(rng)
    assert list(pick_channels(prod.freq_mhz)) == [0, 1, 2, 4]  # nearest to 50, 73, 97, 120
    paths = write_design_figures(prod, tmp_path, element=DipoleBeam(1.0, 1.0), theta_b_deg=15.0)
    assert sorted(p.name for p in paths) == ["beam_profiles.png", "eta_max.png", "layout.png",
                                             "weights.png"]
    assert all(p.stat().st_size > 5000 for p in paths)
