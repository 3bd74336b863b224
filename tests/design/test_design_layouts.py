import numpy as np
import pytest

from eorinfer.config import load_config
from eorinfer.design.layouts import (
    grid_layout,
    line_layout,
    make_layout,
    positions_layout,
    random_circle_positions,
    read_positions,
)
from eorinfer.errors import ConfigError, InputError


@pytest.mark.parametrize("s", [3, 5, 13])
def test_grid_free_parameter_counts(s):
    sym = grid_layout(s, 1.5)
    free = grid_layout(s, 1.5, symmetric=False)
    line = line_layout(s, 1.5)
    assert sym.n_free == (s + 1) ** 2 // 4 - 1  # the paper: 48 for s = 13
    assert free.n_free == s * s - 1
    assert line.n_free == (s - 1) // 2
    assert sym.n_antennas == free.n_antennas == s * s
    # the reference antenna is the centre, w(0,0) = 1
    for lay in (sym, free, line):
        assert lay.x_m[lay.reference] == 0 and lay.y_m[lay.reference] == 0
        assert lay.expand(np.zeros(lay.n_free))[lay.reference] == 1


def test_symmetric_expansion_obeys_eq_w_symmetry(rng):
    lay = grid_layout(7, 2.0)
    w = lay.expand(rng.standard_normal(lay.n_free))
    lookup = {(int(p), int(q)): wi for p, q, wi in zip(lay.p, lay.q, w)}
    for (p, q), wi in lookup.items():
        assert lookup[(-p, q)] == wi and lookup[(p, -q)] == wi
    np.testing.assert_allclose(lay.x_m, 2.0 * lay.p)
    np.testing.assert_allclose(lay.y_m, 2.0 * lay.q)


def test_expand_reduce_roundtrip(rng):
    for lay in (grid_layout(5, 1.5), grid_layout(5, 1.5, symmetric=False), line_layout(7, 1.0)):
        theta = rng.standard_normal(lay.n_free)
        np.testing.assert_allclose(lay.reduce(3.0 * lay.expand(theta)), theta)
        np.testing.assert_allclose(lay.expand(theta) @ lay.expansion() / lay.expansion().sum(0),
                                   theta)


def test_line_is_on_the_meridian():
    lay = line_layout(9, 1.5)
    assert np.all(lay.x_m == 0)
    np.testing.assert_allclose(np.sort(lay.y_m), 1.5 * np.arange(-4, 5))


def test_random_circle_seeded_inside_and_separated():
    x, y = random_circle_positions(256, 35.0, 7, min_separation_m=1.0)
    x2, y2 = random_circle_positions(256, 35.0, 7, min_separation_m=1.0)
    np.testing.assert_array_equal(x, x2)
    assert np.all(np.hypot(x, y) <= 17.5 + 1e-12)
    d = np.hypot(x[:, None] - x[None], y[:, None] - y[None])
    assert d[~np.eye(256, dtype=bool)].min() >= 1.0
    # uniform in area: about half of the antennas inside r = D / (2 sqrt 2)
    frac = np.mean(np.hypot(x, y) < 17.5 / np.sqrt(2))
    assert 0.4 < frac < 0.6
    x3, _ = random_circle_positions(256, 35.0, 8, min_separation_m=1.0)
    assert not np.array_equal(x, x3)


def test_positions_layout_and_file(tmp_path):
    f = tmp_path / "pos.txt"
    f.write_text("# x y\n0 0\n3 0\n0 4\n-1 -1\n")
    x, y = read_positions(f)
    lay = positions_layout(x, y)
    assert lay.n_free == 3 and not lay.symmetric
    np.testing.assert_allclose([lay.x_m.mean(), lay.y_m.mean()], 0, atol=1e-12)
    with pytest.raises(InputError, match="same position"):
        positions_layout([0, 0], [1, 1])
    with pytest.raises(InputError, match="does not exist"):
        read_positions(tmp_path / "missing.txt")


@pytest.mark.parametrize("override, field", [
    ("array.size=12", "array.size"),
    ("array.size=1", "array.size"),
    ("array.spacing_m=0", "array.spacing_m"),
    ("array.spacing_m=-1.5", "array.spacing_m"),
    ("design.theta_b_deg=0", "design.theta_b_deg"),
    ("freqs.start_mhz=0", "freqs.start_mhz"),
    ("freqs.start_mhz=-10", "freqs.start_mhz"),
    ("design.coupling='smooth'", "design.coupling"),
])
def test_bad_input_names_the_field(override, field):
    with pytest.raises(ConfigError) as err:
        load_config(None, [override])
    assert err.value.field == field


def test_direct_api_rejects_bad_grid():
    with pytest.raises(ConfigError, match="odd integer"):
        grid_layout(4, 1.5)
    with pytest.raises(ConfigError, match="spacing"):
        line_layout(5, 0.0)
    cfg = load_config(None, ["array.layout='random_circle'", "array.n_antennas=20",
                             "array.diameter_m=10"])
    assert make_layout(cfg.array).n_antennas == 20
    with pytest.raises(ConfigError, match="positions_file"):
        load_config(None, ["array.layout='file'"])
