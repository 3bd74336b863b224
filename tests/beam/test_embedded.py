"""Embedded LPDA element patterns: the isolated limit, mirror images, energy, cache, config."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import trapezoid

import eorinfer.beam.embedded as emb_mod
from eorinfer.beam.coupling import (
    load_power_fraction,
    mutual_impedance_matrix,
    replicate,
    solve_array,
    terminated_currents,
)
from eorinfer.beam.embedded import (
    EmbeddedElementBeam,
    canonical,
    neighbourhood,
    position_classes,
    read_load_table,
)
from eorinfer.beam.factory import make_element
from eorinfer.beam.lpda import LPDABeam, LPDAGeometry, lpda_pattern
from eorinfer.config import config_from_dict
from eorinfer.config.simulate import BeamConfig
from eorinfer.errors import ConfigError, InputError

SMALL_LPDA = LPDAGeometry(n_elements=4, segment_m=0.1)
"""A coarse 4-dipole LPDA (44 segments) keeps the NEC runs of the suite short."""


def _small_beam(tmp_path: Path, **kw) -> EmbeddedElementBeam:
    opts = {"k": 3, "grid_size": 3, "theta_step_deg": 5.0, "phi_step_deg": 10.0}
    opts.update(kw)
    return EmbeddedElementBeam(SMALL_LPDA, cache_dir=tmp_path, **opts)


def test_a_one_by_one_array_gives_the_isolated_pattern(tmp_path):
    beam = _small_beam(tmp_path, k=1, grid_size=1)
    got = beam.class_pattern(beam.classes[0], [70.0, 95.0])
    iso = lpda_pattern(SMALL_LPDA, [70.0, 95.0], tmp_path, theta_step_deg=5.0,
                       phi_step_deg=10.0)
    assert got.gain.shape == iso.gain.shape == (2, 19, 37)
    assert np.allclose(got.gain, iso.gain, rtol=1e-10, atol=0.0)
    assert np.allclose(got.impedance_ohm, iso.impedance_ohm, rtol=1e-10)


def test_classes_of_the_paper_grid():
    # 13 x 13: k = 1 one class; k = 3 interior, two kinds of edge (the LPDA's dipoles run
    # east-west, so east/west and north/south edges differ), corner; k = 5 nine classes
    assert [len(c.positions) for c in position_classes(13, 1)] == [169]
    k3 = position_classes(13, 3)
    assert [len(c.positions) for c in k3] == [121, 22, 22, 4]
    assert [len(c.offsets) for c in k3] == [9, 6, 6, 4]
    assert [c.symmetric for c in k3] == [True, False, False, False]
    k5 = position_classes(13, 5)
    assert len(k5) == 9 and sum(len(c.positions) for c in k5) == 169
    assert len(k5[0].positions) == 81 and len(k5[0].offsets) == 25
    # position (0, 0) (south-west corner) is the mirror image of (12, 12): both mirrors
    offs, sx, sy = canonical(neighbourhood(12, 12, 13, 3))
    offs0, sx0, sy0 = canonical(neighbourhood(0, 0, 13, 3))
    assert offs == offs0 and (sx * sx0, sy * sy0) == (-1, -1)


def _direct_pattern(p: int, q: int, freq: float) -> np.ndarray:
    """The embedded pattern of grid position (p, q) of a 3 x 3 grid, straight from NEC."""
    offs = neighbourhood(p, q, 3, 3)
    arr = replicate(SMALL_LPDA.nec_model(), np.array(offs, float) * 1.5)
    driven = offs.index((0, 0))
    gain, _ = solve_array(arr, freq, {driven: 1.0},
                          {i: 100.0 for i in range(arr.n_ports) if i != driven},
                          (0.0, 10.0, 10), (0.0, 10.0, 37))
    return gain


def test_mirror_image_positions_have_mirror_image_patterns(tmp_path):
    # each edge antenna of a 3 x 3 grid, computed on its own (NEC agrees with itself to
    # ~2e-8 of the peak gain here: the mirrored structures are segmented in mirrored order)
    f = 100.0
    west, east = _direct_pattern(0, 1, f), _direct_pattern(2, 1, f)
    south, north = _direct_pattern(1, 0, f), _direct_pattern(1, 2, f)
    j = np.arange(37)
    tol = 1e-7 * west.max()
    # x -> -x: phi -> 180 - phi; y -> -y: phi -> -phi (grid step 10 deg)
    assert np.max(np.abs(east - west[:, (18 - j) % 36])) < tol
    assert np.max(np.abs(north - south[:, (36 - j) % 36])) < tol
    # the edge patterns are not themselves symmetric: the test is not trivial
    assert np.max(np.abs(east - east[:, (18 - j) % 36])) > 0.01 * east.max()
    # and the beam's class shortcut gives the same numbers at the grid directions
    beam = _small_beam(tmp_path, theta_step_deg=10.0, phi_step_deg=10.0)
    th, ph = np.meshgrid(np.radians(np.arange(0.0, 90.0, 10.0)),
                         np.radians(np.arange(0, 36) * 10.0), indexing="ij")
    n = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    for (p, q), direct in (((0, 1), west), ((2, 1), east), ((1, 2), north), ((1, 0), south)):
        got = beam.position_power(p, q, [f], n.reshape(-1, 3))[0]
        assert np.max(np.abs(got - direct[:9, :36].ravel())) < tol


def test_radiated_plus_load_power_equals_input_power(tmp_path):
    # the centre of a 3 x 3 grid at 100 MHz: the neighbours' 100 ohm loads take ~4.5 % of the
    # input power; the rest is radiated into the upper half space (perfect ground)
    f = 100.0
    beam = _small_beam(tmp_path, theta_step_deg=2.0, phi_step_deg=5.0)
    cls = beam.classes[0]
    pat = beam.class_pattern(cls, [f])
    th, ph = np.radians(pat.theta_deg), np.radians(pat.phi_deg)
    radiated = trapezoid(trapezoid(pat.gain[0], ph, axis=1) * np.sin(th), th) / (4 * np.pi)
    arr, driven = beam.structure(cls.offsets)
    z = mutual_impedance_matrix(arr, f)
    loads = load_power_fraction(z, driven, 100.0)
    print(f"radiated {radiated:.4f} + loads {loads:.4f} = {radiated + loads:.4f} of the input")
    assert loads > 0.03
    assert radiated + loads == pytest.approx(1.0, abs=0.01)
    # the 0.2 % shortfall is NEC's segmentation (10 cm here) and the quadrature, both shared
    # by the isolated element: against its radiated power the balance closes to 2.5e-4
    iso = _small_beam(tmp_path, k=1, grid_size=1, theta_step_deg=2.0, phi_step_deg=5.0)
    one = iso.class_pattern(iso.classes[0], [f])
    radiated_1 = trapezoid(trapezoid(one.gain[0], ph, axis=1) * np.sin(th), th) / (4 * np.pi)
    assert radiated_1 < 0.999  # the shortfall being divided out is there
    assert (radiated + loads) / radiated_1 == pytest.approx(1.0, abs=1e-3)
    # the loaded NEC run and the impedance matrix agree on the embedded input impedance
    z_in = 1.0 / terminated_currents(z, driven, 100.0)[driven]
    assert pat.impedance_ohm[0] == pytest.approx(z_in, rel=1e-9)


def test_patterns_are_cached_on_disk_and_keyed_on_the_load(tmp_path, monkeypatch):
    first = _small_beam(tmp_path, k=3, grid_size=3)
    n = np.array([[0.0, 0.0, 1.0], [0.5, 0.1, np.sqrt(0.74)]])
    ref = first.power([90.0], n)
    assert len(list(tmp_path.glob("emb-*.npz"))) == 1

    def _no_nec(*args, **kwargs):
        raise AssertionError("NEC was called although the pattern is cached")

    monkeypatch.setattr(emb_mod, "solve_array", _no_nec)
    again = _small_beam(tmp_path, k=3, grid_size=3)
    assert np.array_equal(again.power([90.0], n), ref)
    with pytest.raises(AssertionError, match="NEC was called"):
        _small_beam(tmp_path, k=3, grid_size=3, load_ohm=50.0).power([90.0], n)
    with pytest.raises(AssertionError, match="NEC was called"):
        _small_beam(tmp_path, k=3, grid_size=3, spacing_m=1.6).power([90.0], n)
    # the segmentation is in the element's geometry hash, hence in the key: a 5 cm cache is
    # never read for a 10 cm beam
    finer = EmbeddedElementBeam(LPDAGeometry(n_elements=4, segment_m=0.05), cache_dir=tmp_path,
                                k=3, grid_size=3, theta_step_deg=5.0, phi_step_deg=10.0)
    with pytest.raises(AssertionError, match="NEC was called"):
        finer.power([90.0], n)


def test_coupling_changes_the_centre_pattern(tmp_path):
    n = np.array([[0.0, 0.0, 1.0], [np.sin(0.6), 0.0, np.cos(0.6)],
                  [0.0, np.sin(0.6), np.cos(0.6)], [0.6, 0.0, -0.8]])
    iso = _small_beam(tmp_path, k=1).power([100.0], n)
    emb = _small_beam(tmp_path, k=3).power([100.0], n)
    assert emb[0, 3] == 0.0 and iso[0, 3] == 0.0
    assert np.max(np.abs(10 * np.log10(emb[0, :3] / iso[0, :3]))) > 0.1


def test_k_1_is_the_isolated_lpda_bit_for_bit(tmp_path):
    # the factory returns the LPDA beam itself: same label, same numbers, so every product of
    # beam.kind = 'embedded' with embedded_k = 1 equals today's beam.kind = 'lpda' one
    opts = {"cache_dir": str(tmp_path), "lpda_theta_step_deg": 5.0, "lpda_phi_step_deg": 10.0}
    lpda = make_element(BeamConfig(kind="lpda", **opts))
    one = make_element(BeamConfig(kind="embedded", embedded_k=1, **opts))
    assert type(one) is LPDABeam and one.label == lpda.label
    n = np.array([[0.0, 0.0, 1.0], [0.3, -0.4, np.sqrt(0.75)]])
    assert np.array_equal(one.power([60.0, 80.0], n), lpda.power([60.0, 80.0], n))
    assert BeamConfig().kind == "gaussian" and BeamConfig().embedded_k == 3


def test_configuration_and_validation(tmp_path):
    cfg = config_from_dict({"beam": {"kind": "embedded", "embedded_k": 5,
                                     "embedded_load_ohm": 75.0, "cache_dir": str(tmp_path)}})
    beam = make_element(cfg.beam)
    assert isinstance(beam, EmbeddedElementBeam)
    assert (beam.k, beam.load_ohm, beam.spacing_m, beam.grid_size) == (5, 75.0, 1.5, 13)
    assert "5x5" in beam.label and "75 ohm" in beam.label
    # the neighbourhood is segmented with embedded_segment_m (0.1 m), not lpda_segment_m
    assert beam.geometry.segment_m == 0.1 and cfg.beam.lpda_segment_m == 0.05
    assert "0.1 m segments" in beam.label
    fine = make_element(BeamConfig(kind="embedded", embedded_segment_m=0.05))
    assert fine.geometry.segment_m == 0.05
    assert fine.geometry == LPDAGeometry.from_config(BeamConfig())
    with pytest.raises(ConfigError, match="embedded_segment_m"):
        make_element(BeamConfig(kind="embedded", embedded_segment_m=0.005))
    with pytest.raises(ConfigError, match="embedded_k"):
        make_element(BeamConfig(kind="embedded", embedded_k=4))
    with pytest.raises(ConfigError, match="embedded_load_ohm"):
        config_from_dict({"beam": {"embedded_load_ohm": 0.0}})
    with pytest.raises(ConfigError, match="lpda_ground"):
        EmbeddedElementBeam(LPDAGeometry(ground="none"))


@pytest.mark.slow
def test_k_1_simulated_spectrum_equals_the_lpda_one_bit_for_bit(tmp_path):
    # ~20 s: NEC for every channel of the default band (once; the second run reads the cache)
    from eorinfer.config import load_config
    from eorinfer.pipeline.assemble_simulate import simulate

    base = ["sky.nside=8", f"beam.cache_dir={tmp_path}", "beam.lpda_theta_step_deg=5",
            "beam.lpda_phi_step_deg=10"]
    lpda = simulate(load_config(None, base + ["beam.kind=lpda"]))
    one = simulate(load_config(None, base + ["beam.kind=embedded", "beam.embedded_k=1"]))
    assert np.array_equal(one.freq_mhz, lpda.freq_mhz)
    assert np.array_equal(one.t_ant_k, lpda.t_ant_k)
    assert np.array_equal(one.t_lst_k, lpda.t_lst_k)
    assert one.beam_label == lpda.beam_label


def test_precompute_in_a_process_pool_equals_the_serial_patterns(tmp_path):
    pooled = _small_beam(tmp_path / "pool", theta_step_deg=10.0, phi_step_deg=10.0)
    calls = []
    assert pooled.precompute([100.0], workers=2,
                             progress=lambda d, t: calls.append((d, t))) == 4
    assert calls == [(1, 4), (2, 4), (3, 4), (4, 4)]
    assert len(list((tmp_path / "pool").glob("emb-*.npz"))) == 4
    assert pooled.precompute([100.0], workers=2) == 0  # all cached now
    serial = _small_beam(tmp_path / "serial", theta_step_deg=10.0, phi_step_deg=10.0)
    for cls in serial.classes:
        assert np.array_equal(serial.class_pattern(cls, [100.0]).gain,
                              pooled.class_pattern(cls, [100.0]).gain)


def test_an_embedded_element_in_an_array_must_use_the_array_grid():
    # review item 6e: the neighbourhood grid of the patterns is the station's own grid
    from eorinfer.beam.embedded import check_embedded_array
    from eorinfer.config.design import ArrayConfig
    from eorinfer.pipeline.assemble_design import element_beam

    same = BeamConfig(element="embedded", embedded_grid_size=7, embedded_spacing_m=1.75)
    check_embedded_array(same, ArrayConfig(size=7, spacing_m=1.75))  # accepted
    with pytest.raises(ConfigError, match="embedded_grid_size = 7 .*array.size = 9"):
        check_embedded_array(same, ArrayConfig(size=9, spacing_m=1.75))
    with pytest.raises(ConfigError, match="embedded_spacing_m = 1.75 .*array.spacing_m = 1.5"):
        check_embedded_array(same, ArrayConfig(size=7, spacing_m=1.5))
    with pytest.raises(ConfigError, match="array.layout = 'random_circle'"):
        check_embedded_array(same, ArrayConfig(layout="random_circle"))
    # k = 1 is the isolated LPDA: no grid, nothing to compare
    check_embedded_array(BeamConfig(element="embedded", embedded_k=1), ArrayConfig(size=5))
    # the design's element goes through the check (before any NEC run)
    cfg = config_from_dict({"beam": {"element": "embedded"}, "array": {"size": 5}})
    with pytest.raises(ConfigError, match="embedded_grid_size"):
        element_beam(cfg)


def test_a_per_channel_complex_load_table(tmp_path):
    # review item 1d: the load as a table 'freq_MHz R_ohm X_ohm', interpolated per channel
    table = tmp_path / "lna.txt"
    table.write_text("# LNA input impedance at the antenna terminals\n80 40 10\n100 60 30\n")
    beam = _small_beam(tmp_path / "a", load_table=read_load_table(table))
    assert beam.load_at(90.0) == 50.0 + 20.0j and beam.load_at(80.0) == 40.0 + 10.0j
    cls = beam.classes[0]
    got = beam.class_pattern(cls, [90.0])
    fixed = _small_beam(tmp_path / "b", load_ohm=50.0 + 20.0j).class_pattern(cls, [90.0])
    assert np.array_equal(got.gain, fixed.gain)  # the interpolated load is what NEC gets
    other = _small_beam(tmp_path / "c", load_ohm=100.0).class_pattern(cls, [90.0])
    assert abs(other.impedance_ohm[0] - got.impedance_ohm[0]) > 1e-3 * abs(got.impedance_ohm[0])
    # the complex shunt across the LPDA terminals obeys the N-port formula
    arr, driven = beam.structure(cls.offsets)
    z = mutual_impedance_matrix(arr, 90.0)
    want = 1.0 / terminated_currents(z, driven, 50.0 + 20.0j)[driven]
    assert got.impedance_ohm[0] == pytest.approx(want, rel=1e-6)
    with pytest.raises(ConfigError, match="within the load table's 80-100 MHz"):
        beam.class_pattern(cls, [75.0])
    # the realised-gain factor uses the channel's load and the embedded input impedance
    zi = got.impedance_ohm[0]
    want_eff = 4 * zi.real * 50.0 / abs(zi + 50.0 + 20.0j) ** 2
    assert beam.mismatch_efficiency(1, 1, [90.0])[0] == pytest.approx(want_eff, rel=1e-12)
    assert 0.0 < want_eff < 1.0
    # through the configuration: the key, the label
    cfg = config_from_dict({"beam": {"kind": "embedded", "embedded_load_file": str(table),
                                     "cache_dir": str(tmp_path)}})
    emb = make_element(cfg.beam)
    assert emb.load_at(85.0) == 45.0 + 15.0j and "table of 2 channels" in emb.label
    for text, match in (("80 40 10\n100 -1 30\n", "load at 100 MHz"),
                        ("80 40\n100 60\n", "2 column"), ("90 40 10\n80 60 30\n",
                                                             "strictly increasing")):
        table.write_text(text)
        with pytest.raises(ConfigError, match=match):
            read_load_table(table)
    with pytest.raises(InputError, match="does not exist"):
        read_load_table(tmp_path / "none.txt")
