"""Complex embedded far fields from PyNEC: against necpp's gains, mirror images, k = 1."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.beam.coupling import replicate, solve_array
from eorinfer.beam.embedded import EmbeddedElementBeam, neighbourhood
from eorinfer.beam.lpda import LPDAGeometry
from eorinfer.beam.nec import compute_pattern, halfwave_dipole_model

pytest.importorskip("PyNEC")

from eorinfer.beam.embedded_fields import (  # noqa: E402
    NEC_C_M_MHZ,
    array_fields,
    element_field,
    mirror_field,
)

SMALL_LPDA = LPDAGeometry(n_elements=4, segment_m=0.1)
THETA = np.linspace(0.0, 90.0, 19)
PHI = np.linspace(0.0, 360.0, 37)


def test_isolated_field_squared_is_the_necpp_gain():
    model = SMALL_LPDA.nec_model()
    for f in (55.0, 95.0):
        pat = compute_pattern(model, [f], THETA, PHI)
        fld = element_field(model, f, THETA, PHI)
        gain = pat.gain[0]
        assert fld.e_theta.shape == (1, 19, 37)
        ok = gain > 0  # necpp's -999 dB (the horizon over the ground) is 0
        assert np.allclose(fld.gain()[0][ok], gain[ok], rtol=1e-9, atol=0.0)
        assert np.all(fld.gain()[0][~ok] < 1e-12 * gain.max())
        assert np.isclose(fld.impedance_ohm[0], pat.impedance_ohm[0], rtol=1e-12)


def test_every_port_of_a_3x3_neighbourhood_matches_its_own_necpp_run():
    # one PyNEC context, every port loaded, the ports driven in turn, against necpp runs with
    # only that port driven (unloaded) and the others in 100 ohm
    offs = neighbourhood(1, 1, 3, 3)
    arr = replicate(SMALL_LPDA.nec_model(), np.array(offs, float) * 1.5)
    fld = array_fields(arr, 80.0, 100.0, THETA, PHI)
    assert fld.e_theta.shape == (9, 19, 37) and fld.ports == tuple(range(9))
    for port in (offs.index((0, 0)), 0, 5):
        gain, cur = solve_array(arr, 80.0, {port: 1.0},
                                {i: 100.0 for i in range(9) if i != port},
                                (0.0, 5.0, 19), (0.0, 10.0, 37))
        ok = gain > 0
        assert np.allclose(fld.gain()[port][ok], gain[ok], rtol=1e-9, atol=0.0)
        assert np.isclose(fld.impedance_ohm[port], 1.0 / cur[0], rtol=1e-9)
    # coupling: the corner port's field is not the centre's
    centre = fld.e_theta[offs.index((0, 0))]
    assert np.max(np.abs(fld.e_theta[0] - centre)) > 0.05 * np.max(np.abs(centre))


def _position_field(p: int, q: int) -> tuple[np.ndarray, np.ndarray]:
    offs = neighbourhood(p, q, 3, 3)
    arr = replicate(SMALL_LPDA.nec_model(), np.array(offs, float) * 1.5)
    fld = array_fields(arr, 75.0, 100.0, THETA, PHI, driven=[offs.index((0, 0))])
    return fld.e_theta[0], fld.e_phi[0]


@pytest.mark.parametrize(("a", "b", "sx", "sy"), [((0, 1), (2, 1), -1, 1),
                                                  ((1, 0), (1, 2), 1, -1),
                                                  ((0, 0), (2, 2), -1, -1)])
def test_mirror_image_positions_have_mirrored_fields(a, b, sx, sy):
    # F_b(n) = (s_x F_theta,a(M n), s_y F_phi,a(M n)): the copies are translated, not mirrored,
    # so an x mirror reverses every dipole's reference direction
    fa, fb = _position_field(*a), _position_field(*b)
    peak = np.sqrt(np.max(np.abs(fa[0]) ** 2 + np.abs(fa[1]) ** 2))
    mt, mp = mirror_field(fa[0], fa[1], sx, sy)
    assert np.max(np.abs(mt - fb[0])) < 1e-6 * peak
    assert np.max(np.abs(mp - fb[1])) < 1e-6 * peak
    assert np.max(np.abs(fa[0] - fb[0])) > 0.05 * peak  # the edges are not symmetric


def test_k_1_neighbourhood_is_the_isolated_complex_field():
    beam = EmbeddedElementBeam(SMALL_LPDA, k=1, grid_size=1)
    arr, driven = beam.structure(beam.classes[0].offsets)
    got = array_fields(arr, 70.0, 100.0, THETA, PHI, driven=[driven])
    iso = element_field(SMALL_LPDA.nec_model(), 70.0, THETA, PHI)
    assert np.array_equal(got.e_theta, iso.e_theta) and np.array_equal(got.e_phi, iso.e_phi)


def test_fields_are_referred_to_the_antenna_position():
    # a dipole 30 m east: its field referred to its own point is the undisplaced one, which
    # fixes the phase convention exp(+i k n . r) and NEC's speed of light
    model = halfwave_dipole_model(100.0, n_segments=21)
    theta, phi = np.linspace(10.0, 170.0, 17), np.linspace(0.0, 360.0, 37)
    here = array_fields(replicate(model, np.zeros((1, 2))), 100.0, 1.0, theta, phi)
    there = array_fields(replicate(model, np.array([[30.0, 0.0]])), 100.0, 1.0, theta, phi)
    ok = np.abs(here.e_theta) > 1e-3 * np.abs(here.e_theta).max()
    ratio = there.e_theta[ok] / here.e_theta[ok]
    assert np.max(np.abs(ratio - 1.0)) < 1e-6
    assert 299.7950 < NEC_C_M_MHZ < 299.7960


def test_without_pynec_the_error_names_the_extra(monkeypatch):
    import sys

    from eorinfer.errors import ConfigError

    monkeypatch.setitem(sys.modules, "PyNEC", None)  # import PyNEC raises ImportError
    with pytest.raises(ConfigError, match=r"eorinfer\[coupling\]"):
        element_field(SMALL_LPDA.nec_model(), 70.0, THETA, PHI)
