"""A station of embedded elements, each antenna its own complex field (PyNEC)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import eorinfer.beam.embedded_fields as fields_mod
from eorinfer.beam.embedded import EmbeddedElementBeam, neighbourhood
from eorinfer.beam.factory import build_beam
from eorinfer.beam.lpda import LPDAGeometry
from eorinfer.beam.station import StationBeam
from eorinfer.config.simulate import BeamConfig
from eorinfer.geometry import C_LIGHT_M_S
from eorinfer.products.design import DesignProduct

pytest.importorskip("PyNEC")

SMALL_LPDA = LPDAGeometry(n_elements=4, segment_m=0.1)
FREQ = np.array([65.0, 90.0])


def _beam(tmp_path, k: int = 3) -> EmbeddedElementBeam:
    return EmbeddedElementBeam(SMALL_LPDA, k=k, grid_size=3, cache_dir=tmp_path,
                               theta_step_deg=5.0, phi_step_deg=10.0)


def _grid3() -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    q, p = np.meshgrid(np.arange(3), np.arange(3), indexing="ij")
    p, q = p.ravel(), q.ravel()
    return 1.5 * (p - 1.0), 1.5 * (q - 1.0), p, q


def _nodes() -> np.ndarray:
    """Directions on NEC grid nodes above the horizon (no interpolation error)."""
    th, ph = np.meshgrid(np.radians([0.0, 20.0, 45.0, 70.0]),
                         np.radians([0.0, 30.0, 100.0, 210.0, 330.0]), indexing="ij")
    th, ph = th.ravel(), ph.ravel()
    return np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], axis=1)


def _weights(rng, n_ant: int) -> np.ndarray:
    return rng.normal(size=(FREQ.size, n_ant)) + 1j * rng.normal(size=(FREQ.size, n_ant))


def test_station_beam_is_the_sum_of_each_antennas_own_field(tmp_path, rng):
    # brute force: every position's own neighbourhood solved directly (no classes, no
    # mirrors), its field at the grid nodes, summed with the weights and the phases
    beam = _beam(tmp_path)
    x, y, p, q = _grid3()
    w = _weights(rng, x.size)
    station = StationBeam(beam, x, y, w, FREQ)
    assert "complex embedded field per antenna (9 groups)" in station.label
    n = _nodes()
    th_deg = np.degrees(np.arccos(np.clip(n[:, 2], -1, 1)))
    ph_deg = np.degrees(np.arctan2(n[:, 1], n[:, 0])) % 360.0
    it, ip = np.round(th_deg / 5.0).astype(int), np.round(ph_deg / 10.0).astype(int)
    theta, phi = np.linspace(0, 90, 19), np.linspace(0, 360, 37)
    want = np.zeros((1, n.shape[0]))
    for f, nu in enumerate(FREQ[:1]):
        k = 2 * np.pi * nu * 1e6 / C_LIGHT_M_S
        e = np.zeros((2, n.shape[0]), complex)
        for i in range(x.size):
            offs = neighbourhood(int(p[i]), int(q[i]), 3, 3)
            arr, d = beam.structure(offs)
            fld = fields_mod.array_fields(arr, nu, 100.0, theta, phi, driven=[d])
            a = w[f, i] * np.exp(1j * k * (x[i] * n[:, 0] + y[i] * n[:, 1]))
            e += a * np.array([fld.e_theta[0][it, ip], fld.e_phi[0][it, ip]])
        want[f] = (np.abs(e) ** 2).sum(axis=0)
    got = station.power(FREQ[:1], n)
    assert np.allclose(got, want, rtol=1e-6, atol=1e-9 * want.max())
    # and it is not the interior-element approximation |F_centre|^2 |G_a|^2
    approx = StationBeam(beam, x, y, w, FREQ, per_antenna=False).power(FREQ[:1], n)
    assert np.max(np.abs(approx - got)) > 0.02 * got.max()


def test_equal_fields_give_the_single_pattern_formula(tmp_path, rng):
    # k = 1 built directly: one group, |sum w a F|^2 = |F|^2 |G_a|^2, with |F|^2 = necpp's gain
    beam = _beam(tmp_path, k=1)
    x, y, _, _ = _grid3()
    w = _weights(rng, x.size)
    n = _nodes()
    per = StationBeam(beam, x, y, w, FREQ)
    assert per._groups is not None and len(per._groups) == 1
    single = StationBeam(beam, x, y, w, FREQ, per_antenna=False)
    # 1e-7: the single path interpolates the gain (a quadrant, mirrored), this one the field
    assert np.allclose(per.power(FREQ, n), single.power(FREQ, n), rtol=1e-7, atol=0.0)


def test_coupling_off_station_products_are_todays_bit_for_bit(tmp_path, rng):
    x, y, p, q = _grid3()
    w = rng.normal(size=(FREQ.size, x.size))
    design = DesignProduct(freq_mhz=FREQ, weights=w, x_m=x, y_m=y, kept=np.ones(x.size, bool),
                           eta_max=np.full(FREQ.size, np.nan), p=p, q=q, layout="grid",
                           size=3, spacing_m=1.5, optimizer="test")
    opts = {"cache_dir": str(tmp_path), "lpda_theta_step_deg": 5.0,
            "lpda_phi_step_deg": 10.0, "lpda_n_elements": 4, "lpda_segment_m": 0.1}
    cfg = BeamConfig(kind="station", element="lpda", **opts)
    today = build_beam(cfg, design)
    off = build_beam(dataclasses.replace(cfg, element="embedded", embedded_k=1,
                                         embedded_grid_size=3), design)
    n = _nodes()
    assert off.label == today.label and off._groups is None
    assert np.array_equal(off.power(FREQ, n), today.power(FREQ, n))


def test_fields_are_cached_on_disk(tmp_path, monkeypatch):
    beam = _beam(tmp_path)
    cls = beam.classes[1]
    first = beam.class_field(cls, [80.0])
    assert len(list(tmp_path.glob("fld-*.npz"))) == 1

    def _no_nec(*args, **kwargs):
        raise AssertionError("NEC ran although the field is cached")

    monkeypatch.setattr(fields_mod, "array_fields", _no_nec)
    again = _beam(tmp_path).class_field(cls, [80.0])
    assert np.array_equal(first[0], again[0]) and np.array_equal(first[1], again[1])
    # |F|^2 is the class's necpp gain (the power-pattern path, its own cache)
    gain = beam.class_pattern(cls, [80.0]).gain
    ok = gain > 0
    got = np.abs(first[0]) ** 2 + np.abs(first[1]) ** 2
    assert np.allclose(got[ok], gain[ok], rtol=1e-9)


def test_precompute_fields_in_a_pool_equals_the_serial_fields(tmp_path):
    serial = _beam(tmp_path / "a")
    assert serial.precompute([80.0], fields=True) == 4
    pooled = _beam(tmp_path / "b")
    assert pooled.precompute([80.0], workers=2, fields=True) == 4
    assert len(list((tmp_path / "b").glob("fld-*.npz"))) == 4
    for cls in serial.classes:
        a, b = serial.class_field(cls, [80.0]), pooled.class_field(cls, [80.0])
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert pooled.precompute([80.0], fields=True) == 0  # all cached now
