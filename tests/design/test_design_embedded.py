"""The weight design and the pruning with a complex field per antenna (embedded LPDAs)."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.beam.embedded import EmbeddedElementBeam
from eorinfer.beam.lpda import LPDAGeometry
from eorinfer.beam.station import StationBeam
from eorinfer.config import load_config
from eorinfer.config.design import ArrayConfig, DesignConfig
from eorinfer.design.antenna_fields import (
    FieldChannelProblem,
    channel_fields,
    pruning_pattern_error,
)
from eorinfer.design.layouts import make_layout
from eorinfer.design.objective import ChannelProblem, full_pixels
from eorinfer.design.optimise import amplitude_lstsq, solve_channel
from eorinfer.design.setup import make_setup
from eorinfer.geometry import C_LIGHT_M_S, hemisphere

pytest.importorskip("PyNEC")

SMALL_LPDA = LPDAGeometry(n_elements=4, segment_m=0.1)
FREQ = np.array([70.0, 95.0])
ARRAY = ArrayConfig(layout="grid", size=3, spacing_m=1.5)
DESIGN = DesignConfig(nside=8, theta_b_deg=30.0)


def _beam(tmp_path, k: int = 3, cls: type = EmbeddedElementBeam) -> EmbeddedElementBeam:
    return cls(SMALL_LPDA, k=k, grid_size=3, cache_dir=tmp_path, theta_step_deg=5.0,
               phi_step_deg=10.0)


class _Lopsided(EmbeddedElementBeam):
    """The embedded beam with the east column's fields scaled by 1.2 (breaks the mirror)."""

    def position_field(self, p, q, freq_mhz, n):
        out = super().position_field(p, q, freq_mhz, n)
        return out * 1.2 if p == 2 else out


def test_the_field_objective_is_the_station_beam_and_its_jacobian_is_exact(tmp_path, rng):
    beam = _beam(tmp_path)
    setup = make_setup(FREQ, ARRAY, DESIGN, beam)
    assert setup.folded and setup.patterns["per_antenna"]
    assert setup.patterns["mirror_asymmetry"] < 1e-6 and "respect" in setup.patterns["text"]
    assert setup.settings()["element_patterns"]["n_distinct"] == 9
    prob = setup.problems[1]
    assert isinstance(prob, FieldChannelProblem)
    theta = rng.uniform(0.3, 1.5, prob.n_free)
    w = setup.layout.expand(theta)
    station = StationBeam(beam, setup.layout.x_m, setup.layout.y_m, np.stack([w, w]), FREQ)
    zen = station.power(FREQ[1:], np.array([[0.0, 0.0, 1.0]]))[0, 0]
    direct = station.power(FREQ[1:], setup.pixels.n)[0] / zen
    assert np.allclose(prob.beam(theta), direct, rtol=1e-10, atol=1e-12)
    jac = prob.jacobian(theta)
    h = 1e-6
    for j in range(prob.n_free):
        d = np.zeros(prob.n_free)
        d[j] = h
        num = (prob.residuals(theta + d) - prob.residuals(theta - d)) / (2 * h)
        assert np.allclose(jac[:, j], num, rtol=1e-5, atol=1e-8)
    batch = prob.objective(np.stack([theta, 2 * theta]))
    assert np.allclose(batch, [prob.objective(theta), prob.objective(2 * theta)])


def test_identical_fields_give_todays_objective(tmp_path, rng):
    # k = 1: every antenna has the isolated field; the field objective is then Eq. fobj with
    # |g|^2 = |F|^2 exactly (ChannelProblem's own formula on the same problem's g2), and
    # today's setup (the necpp gain interpolated, not |interpolated F|^2) to interpolation
    per = make_setup(FREQ, ARRAY, DESIGN, _beam(tmp_path, k=1))
    plain = _beam(tmp_path, k=1)
    plain.per_antenna_fields = False
    one = make_setup(FREQ, ARRAY, DESIGN, plain)
    assert per.folded and one.folded and per.pixels.n.shape == one.pixels.n.shape
    theta = rng.uniform(0.3, 1.5, per.layout.n_free)
    for a, b in zip(per.problems, one.problems, strict=True):
        assert isinstance(a, FieldChannelProblem)
        assert np.allclose(a.beam(theta), ChannelProblem.beam(a, theta), rtol=1e-10,
                           atol=1e-14)
        assert np.isclose(a.objective(theta), b.objective(theta), rtol=0.02)


def test_the_design_on_embedded_fields_beats_the_centre_pattern_design(tmp_path):
    beam = _beam(tmp_path)
    setup = make_setup(FREQ, ARRAY, DESIGN, beam)
    centre = _beam(tmp_path)
    centre.per_antenna_fields = False  # every antenna the centre's pattern
    approx = make_setup(FREQ, ARRAY, DESIGN, centre)
    for prob, prob_c in zip(setup.problems, approx.problems, strict=True):
        th_c = solve_channel(prob_c, amplitude_lstsq(prob_c)).theta
        th = solve_channel(prob, th_c).theta
        assert prob.objective(th) < prob.objective(th_c)


def test_patterns_that_break_the_mirror_are_reported_and_not_folded(tmp_path):
    setup = make_setup(FREQ, ARRAY, DESIGN, _beam(tmp_path, cls=_Lopsided))
    assert not setup.folded
    assert setup.patterns["mirror_asymmetry"] > 1e-3
    assert "break the mirror symmetry" in setup.settings()["element_patterns"]["text"]
    assert len(setup.pixels.omega) == len(hemisphere(8).n)


def _brute_prune_error(x, y, w, kept, fld, pix):
    """P_corr by an explicit loop over baseline vectors and their kept pairs."""
    n_ant = x.size
    k = 2 * np.pi * fld.freq_mhz * 1e6 / C_LIGHT_M_S
    f = fld.antenna_fields()  # (2, n_pix, n_ant)
    a = np.exp(1j * k * (np.outer(pix.n[:, 0], x) + np.outer(pix.n[:, 1], y)))
    u = a[None] * f
    pairs: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for i in range(n_ant):
        for j in range(n_ant):
            key = (round(1000 * (x[i] - x[j])), round(1000 * (y[i] - y[j])))
            pairs.setdefault(key, []).append((i, j))
    full = np.zeros(len(pix.omega))
    corr = np.zeros(len(pix.omega))
    for members in pairs.values():
        a_k = sum(w[i] * w[j] for i, j in members)
        kept_pairs = [(i, j) for i, j in members if kept[i] and kept[j]]
        for i, j in members:
            full += w[i] * w[j] * (u[:, :, i] * np.conj(u[:, :, j])).sum(axis=0).real
        for i, j in kept_pairs:
            corr += a_k / len(kept_pairs) * (u[:, :, i] * np.conj(u[:, :, j])).sum(axis=0).real
    return np.sqrt(np.sum(pix.omega * (corr - full) ** 2) / np.sum(pix.omega * full**2))


def test_pruning_error_is_zero_for_identical_patterns_and_brute_force_otherwise(tmp_path,
                                                                               rng):
    layout = make_layout(ARRAY)
    hemi = hemisphere(8)
    pix = full_pixels(hemi.n, hemi.domega_sr)
    w = layout.expand(rng.uniform(0.3, 1.5, (FREQ.size, layout.n_free)))
    # a 3 x 3 grid keeps every baseline vector without its south edge's centre (p, q = 0, -1)
    kept = np.ones(9, bool)
    kept[1] = False
    assert (layout.p[1], layout.q[1]) == (0, -1)
    same = channel_fields(_beam(tmp_path, k=1), layout.x_m, layout.y_m, FREQ, pix.n)
    eps0 = pruning_pattern_error(layout.x_m, layout.y_m, w, kept, same, pix)
    assert np.all(eps0 < 1e-13)
    emb = channel_fields(_beam(tmp_path), layout.x_m, layout.y_m, FREQ, pix.n)
    eps = pruning_pattern_error(layout.x_m, layout.y_m, w, kept, emb, pix)
    assert np.all(eps > 1e-3)
    for i in range(FREQ.size):
        brute = _brute_prune_error(layout.x_m, layout.y_m, w[i], kept, emb[i], pix)
        assert np.isclose(eps[i], brute, rtol=1e-10)


def _cli_design(tmp_path, rng, freq):
    from eorinfer.products.design import DesignProduct, write_design

    layout = make_layout(ARRAY)
    w = layout.expand(rng.uniform(0.3, 1.5, (freq.size, layout.n_free)))
    product = DesignProduct(freq_mhz=freq, weights=w, x_m=layout.x_m, y_m=layout.y_m,
                            kept=np.ones(9, bool), eta_max=np.full(freq.size, np.nan),
                            p=layout.p, q=layout.q, layout="grid", size=3, spacing_m=1.5,
                            optimizer="test")
    return write_design(product, tmp_path / "design.nc")


@pytest.mark.parametrize("element", ["lpda", "embedded"])
def test_eorinfer_prune_states_the_pattern_error(tmp_path, rng, capsys, element):
    from eorinfer.cli import main
    from eorinfer.products.design import read_design

    freq = np.array([70.0])
    path = _cli_design(tmp_path, rng, freq)
    sets = [f"beam.element={element}", "beam.embedded_grid_size=3", "array.size=3",
            "beam.lpda_n_elements=4", "beam.embedded_segment_m=0.1", "beam.lpda_segment_m=0.1",
            "beam.lpda_theta_step_deg=5", "beam.lpda_phi_step_deg=10",
            f"beam.cache_dir={tmp_path / 'nec'}", "design.nside=8", "prune.strategy=greedy",
            "freqs.start_mhz=70", "freqs.stop_mhz=70", "freqs.step_mhz=1"]
    argv = ["prune", "--design", str(path), "--out", str(tmp_path / "out"), "--no-plots"]
    for s in sets:
        argv += ["--set", s]
    assert main(argv) == 0
    err = capsys.readouterr().err
    record = read_design(tmp_path / "out" / "design_pruned.nc").settings["prune"]
    got = record["pattern_error"]
    assert f"pruning error from unequal element patterns: {got['worst']:.3g}" in err
    if element == "lpda":
        assert got["worst"] == 0.0 and got["rms_relative"] is None
        return
    kept = np.asarray(read_design(tmp_path / "out" / "design_pruned.nc").kept, bool)
    beam = EmbeddedElementBeam.from_config(load_config(None, sets).beam)
    hemi = hemisphere(8)
    pix = full_pixels(hemi.n, hemi.domega_sr)
    prod = read_design(path)
    fld = channel_fields(beam, prod.x_m, prod.y_m, freq, pix.n)
    want = _brute_prune_error(prod.x_m, prod.y_m, prod.weights[0], kept, fld[0], pix)
    assert got["worst"] > 1e-3 and np.isclose(got["worst"], want, rtol=1e-9)


def test_a_rotated_embedded_element_is_refused(tmp_path):
    from eorinfer.config.simulate import BeamConfig
    from eorinfer.design.element import design_element
    from eorinfer.errors import ConfigError

    cfg = BeamConfig(element="embedded", embedded_grid_size=3, cache_dir=str(tmp_path))
    with pytest.raises(ConfigError, match="array.element_rotation_deg = 45"):
        design_element(cfg, 45.0)
    assert design_element(cfg, 360.0).per_antenna_fields
