"""NEC wrapper: the half-wave dipole, image theory over a perfect ground, grid handling."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.beam.nec import (
    NecModel,
    NecPattern,
    NecWire,
    compute_pattern,
    halfwave_dipole_model,
    interpolate_pattern,
    mirror_quadrant,
)
from eorinfer.errors import ConfigError, InputError


def test_halfwave_dipole_peak_gain_is_2_15_dbi():
    model = halfwave_dipole_model(100.0, radius_lambda=1e-5, n_segments=51)
    theta = np.linspace(0.0, 180.0, 37)
    phi = np.linspace(0.0, 90.0, 10)
    pat = compute_pattern(model, [100.0], theta, phi)
    peak_dbi = 10 * np.log10(pat.gain.max())
    print(f"NEC half-wave dipole peak gain: {peak_dbi:.3f} dBi (theory 2.15 dBi)")
    assert abs(peak_dbi - 2.15) < 0.1
    # broadside (theta = 90 in the H-plane, or theta = 0) is the maximum; the axis (x) is a null
    assert pat.gain[0, 0, 0] == pytest.approx(pat.gain.max(), rel=1e-9)
    assert pat.gain[0, 18, 0] < 1e-6 * pat.gain.max()
    # input resistance of a thin half-wave dipole: ~73 ohm (+ a few ohm for finite length)
    assert 70.0 < pat.impedance_ohm[0].real < 82.0


def test_halfwave_dipole_e_plane_matches_sinusoidal_current_pattern():
    model = halfwave_dipole_model(100.0, radius_lambda=1e-5, n_segments=51)
    theta = np.linspace(0.0, 180.0, 37)
    pat = compute_pattern(model, [100.0], theta, np.array([0.0]))
    # E-plane contains the wire (x): the angle alpha from the wire has cos(alpha) = sin(theta),
    # and the sinusoidal-current pattern is [cos(pi/2 cos alpha) / sin alpha]^2
    th = np.radians(theta[1:-1])
    ideal = (np.cos(np.pi / 2 * np.sin(th)) / np.cos(th)) ** 2
    ok = np.cos(th) > 0.2  # away from the axis null
    got = pat.gain[0, 1:-1, 0] / pat.gain[0, 0, 0]
    assert np.allclose(got[ok], ideal[ok], rtol=0.03, atol=2e-3)


def test_horizontal_dipole_over_perfect_ground_follows_image_theory():
    f, h = 100.0, 1.2
    lam = 299.792458 / f
    half = lam / 4
    model = NecModel(wires=(NecWire(1, 31, (-half, 0.0, h), (half, 0.0, h), 1e-5 * lam),),
                     feed_tag=1, feed_segment=16, ground="perfect")
    theta = np.linspace(0.0, 85.0, 18)
    pat = compute_pattern(model, [f], theta, np.array([90.0]))  # H-plane (yz): element ~ flat
    k = 2 * np.pi / lam
    ideal = np.sin(k * h * np.cos(np.radians(theta))) ** 2 / np.sin(k * h) ** 2
    got = pat.gain[0, :, 0] / pat.gain[0, 0, 0]
    assert np.allclose(got, ideal, atol=5e-3)


def test_mirror_and_interpolation_reproduce_direct_nec_grid():
    f = 90.0
    lam = 299.792458 / f
    model = NecModel(wires=(NecWire(1, 11, (-0.6, 0.0, 1.0), (0.6, 0.0, 1.0), 0.005),
                            NecWire(2, 9, (-0.4, 0.0, 1.5), (0.4, 0.0, 1.5), 0.005)),
                     feed_tag=1, feed_segment=6, ground="perfect")
    theta = np.linspace(0.0, 90.0, 19)
    quarter = compute_pattern(model, [f], theta, np.linspace(0.0, 90.0, 10))
    direct = compute_pattern(model, [f], theta, np.linspace(0.0, 360.0, 37))
    full = mirror_quadrant(quarter)
    assert np.allclose(full.phi_deg, direct.phi_deg)
    assert np.allclose(full.gain, direct.gain, rtol=1e-6, atol=1e-12)
    # interpolation is exact on grid nodes, and linear in between
    th, ph = np.radians(30.0), np.radians(250.0)
    n_node = np.array([[np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)]])
    assert interpolate_pattern(full, n_node)[0, 0] == pytest.approx(direct.gain[0, 6, 25])
    assert lam > 0


def test_interpolate_between_nodes_is_bilinear():
    theta = np.array([0.0, 10.0, 20.0])
    phi = np.linspace(0.0, 360.0, 5)
    gain = np.zeros((1, 3, 5))
    gain[0] = np.add.outer(theta, phi)  # g = theta + phi, exactly bilinear
    pat = NecPattern(np.array([1.0]), theta, phi, gain, np.zeros(1, complex))
    th, ph = np.radians(13.0), np.radians(100.0)
    n = np.array([[np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)]])
    assert interpolate_pattern(pat, n)[0, 0] == pytest.approx(113.0)


def test_bad_inputs_name_the_field():
    model = halfwave_dipole_model(100.0)
    with pytest.raises(ConfigError, match="freq_mhz"):
        compute_pattern(model, [-1.0], np.array([0.0, 10.0]), np.array([0.0]))
    with pytest.raises(InputError, match="uniformly"):
        compute_pattern(model, [100.0], np.array([0.0, 10.0, 15.0]), np.array([0.0]))
    with pytest.raises(InputError, match="does not exist"):
        NecModel(wires=(NecWire(1, 5, (0, 0, 1), (1, 0, 1), 0.01),), feed_tag=1, feed_segment=9)
    with pytest.raises(ConfigError, match="odd"):
        halfwave_dipole_model(100.0, n_segments=10)
