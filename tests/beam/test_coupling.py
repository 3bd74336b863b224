"""Mutual coupling through NEC: reciprocity, the induced-EMF closed form, terminations."""

from __future__ import annotations

import numpy as np
import pytest

from eorinfer.beam.coupling import (
    dipole_pair,
    dipole_pair_mutual_impedance,
    induced_emf_mutual_impedance,
    load_power_fraction,
    mismatch_efficiency,
    mutual_impedance_matrix,
    replicate,
    solve_array,
    terminated_currents,
)
from eorinfer.beam.lpda import LPDAGeometry
from eorinfer.beam.nec import halfwave_dipole_model
from eorinfer.errors import ConfigError, InputError

SMALL_LPDA = LPDAGeometry(n_elements=4, segment_m=0.1)
"""A coarse 4-dipole LPDA (44 segments): the same structure type, fast enough for the suite."""


def test_induced_emf_closed_form_reproduces_the_textbook_values():
    # two side-by-side half-wave dipoles: d -> 0 gives the self impedance
    # 30 (gamma + ln 2 pi - Ci 2 pi) + j 30 Si 2 pi = 73.08 + j42.5 ohm; at lambda/2 the
    # tabulated R12 = -12.5 and X12 = -29.9 ohm
    z0 = complex(induced_emf_mutual_impedance(1e-6))
    assert z0.real == pytest.approx(73.08, abs=0.02)
    assert z0.imag == pytest.approx(42.5, abs=0.05)
    half = complex(induced_emf_mutual_impedance(0.5))
    assert half.real == pytest.approx(-12.5, abs=0.1)
    assert half.imag == pytest.approx(-29.9, abs=0.1)
    with pytest.raises(ConfigError):
        induced_emf_mutual_impedance(0.0)


@pytest.mark.parametrize("spacing", [0.1, 0.2, 0.3, 0.5, 0.7, 1.0])
def test_two_thin_halfwave_dipoles_match_the_induced_emf_mutual_impedance(spacing):
    # very thin wires (a = 1e-9 lambda): NEC's currents are then close to sinusoidal, the
    # assumption of the closed form; the agreement improves as the wire gets thinner (4.0-4.3 %
    # here, near the limit: the zero-radius extrapolation below is the 1 % check)
    nec = dipole_pair_mutual_impedance(100.0, spacing, radius_lambda=1e-9, n_segments=101)
    emf = complex(induced_emf_mutual_impedance(spacing))
    rel = abs(nec - emf) / abs(emf)
    print(f"d = {spacing} lambda: NEC {nec:.2f}, induced EMF {emf:.2f} ohm, {100 * rel:.2f} %")
    assert rel < 0.05
    thicker = dipole_pair_mutual_impedance(100.0, spacing, radius_lambda=1e-5, n_segments=101)
    assert abs(thicker - emf) > abs(nec - emf)


@pytest.mark.parametrize("spacing", [0.1, 0.2, 0.5, 1.0])
def test_nec_mutual_impedance_extrapolated_to_a_zero_radius_is_the_induced_emf_one(spacing):
    # the residual of the thin-wire test above (3-10 %) is the finite-radius correction of
    # the current distribution, a series in 1 / Omega, Omega = 2 ln(l / a) (l = lambda / 2):
    # Z12 at four radii fitted by a quadratic in 1 / Omega and taken to 1 / Omega -> 0
    # (a -> 0) is the sinusoidal-current closed form to 0.4-0.45 %
    radii = np.array([1e-5, 1e-7, 1e-9, 1e-11])
    z = np.array([dipole_pair_mutual_impedance(100.0, spacing, radius_lambda=a,
                                               n_segments=101) for a in radii])
    emf = complex(induced_emf_mutual_impedance(spacing))
    rel = np.abs(z - emf) / abs(emf)
    assert np.all(np.diff(rel) < 0) and rel[0] > 0.08  # thinner wire, closer; not trivial
    inv_omega = 1.0 / (2.0 * np.log(0.5 / radii))
    z0 = (np.polyfit(inv_omega, z.real, 2)[-1] + 1j * np.polyfit(inv_omega, z.imag, 2)[-1])
    print(f"d = {spacing} lambda: extrapolated {z0:.3f}, induced EMF {emf:.3f} ohm, "
          f"{100 * abs(z0 - emf) / abs(emf):.2f} %")
    assert abs(z0 - emf) / abs(emf) < 0.01


def test_impedance_matrix_of_irregular_dipoles_is_reciprocal():
    # three dipoles at no symmetric arrangement: Z_ij = Z_ji is reciprocity, not a symmetry
    # of the structure (NEC's point matching makes it hold to the discretisation error)
    elem = halfwave_dipole_model(100.0, radius_lambda=1e-5, n_segments=51)
    arr = replicate(elem, np.array([[0.0, 0.0], [0.3, 1.1], [-0.7, 2.3]]))
    z = mutual_impedance_matrix(arr, 100.0)
    assert np.abs(z[0, 1] - z[0, 2]) > 0.1 * np.abs(z[0, 1])  # different distances differ
    assert np.max(np.abs(z - z.T) / np.abs(z)) < 1e-6


def test_impedance_matrix_of_an_irregular_lpda_trio_is_reciprocal():
    # three LPDAs over the ground, their feed lines included (2.5 cm segments)
    geom = LPDAGeometry(n_elements=4, segment_m=0.025)
    arr = replicate(geom.nec_model(), np.array([[0.0, 0.0], [1.5, 0.0], [0.4, 2.1]]))
    z = mutual_impedance_matrix(arr, 90.0)
    off = np.abs(z - np.diag(np.diag(z)))
    assert off.max() > 0.1 * np.abs(z).max()  # the antennas do couple
    assert np.abs(z[0, 1] - z[0, 2]) > 0.1 * np.abs(z[0, 1])
    assert np.max(np.abs(z - z.T)) < 1e-6 * np.abs(z).max()


def test_impedance_matrix_predicts_the_terminated_input_impedance():
    # two dipoles, the second terminated in 50 ohm through an LD card: NEC's input impedance
    # of the first equals Z11 - Z12^2 / (Z22 + Z_L)
    arr = dipole_pair(100.0, 0.25, n_segments=31)
    z = mutual_impedance_matrix(arr, 100.0)
    _, cur = solve_array(arr, 100.0, {0: 1.0}, {1: 50.0})
    want = z[0, 0] - z[0, 1] * z[1, 0] / (z[1, 1] + 50.0)
    assert 1.0 / cur[0] == pytest.approx(want, rel=1e-6)
    assert 1.0 / terminated_currents(z, 0, 50.0)[0] == pytest.approx(want, rel=1e-12)
    frac = load_power_fraction(z, 0, 50.0)
    assert 0.05 < frac < 0.95


def test_lpda_port_is_terminated_across_its_terminals():
    # on an LPDA the port segment carries the feed line: the load is a shunt at the line end,
    # so the driven LPDA's input impedance follows the two-port formula, like a dipole's
    arr = replicate(SMALL_LPDA.nec_model(), np.array([[0.0, 0.0], [1.5, 0.0]]))
    z = mutual_impedance_matrix(arr, 110.0)
    _, cur = solve_array(arr, 110.0, {0: 1.0}, {1: 100.0})
    want = z[0, 0] - z[0, 1] * z[1, 0] / (z[1, 1] + 100.0)
    assert 1.0 / cur[0] == pytest.approx(want, rel=1e-6)


def test_one_copy_is_the_element_and_bad_ports_are_refused():
    elem = halfwave_dipole_model(100.0, n_segments=11)
    arr = replicate(elem, np.zeros((1, 2)))
    assert arr.wires == elem.wires and arr.ports == ((1, 6),)
    with pytest.raises(InputError):
        solve_array(arr, 100.0, {1: 1.0})
    with pytest.raises(InputError):
        replicate(elem, np.zeros((2, 3)))


def test_mismatch_efficiency_is_the_delivered_over_the_available_power():
    # a source of internal impedance Z_in (the antenna) and a load Z_L (the LNA): the load
    # takes |I|^2 R_L / 2 with I = V / (Z_in + Z_L), at most |V|^2 / (8 R_in) (conjugate match)
    rng = np.random.default_rng(26)
    z_in = rng.uniform(0.1, 200.0, 50) + 1j * rng.uniform(-300.0, 300.0, 50)
    z_l = rng.uniform(1.0, 200.0, 50) + 1j * rng.uniform(-100.0, 100.0, 50)
    volts = 1.0
    delivered = np.abs(volts / (z_in + z_l)) ** 2 * z_l.real / 2
    available = volts**2 / (8 * z_in.real)
    assert np.allclose(mismatch_efficiency(z_in, z_l), delivered / available, rtol=1e-12)
    assert np.allclose(mismatch_efficiency(z_in, np.conj(z_in)), 1.0, rtol=1e-12)
    gamma = (z_in - 100.0) / (z_in + 100.0)  # a real load: the textbook reflection
    assert np.allclose(mismatch_efficiency(z_in, 100.0), 1 - np.abs(gamma) ** 2, rtol=1e-12)
    # the docs' isolated LPDA at 50 / 75 / 100 MHz: -30.8 / -15.0 / -4.5 dB into 100 ohm
    db = 10 * np.log10(mismatch_efficiency([0.0207 - 0.2402j, 1.481 + 91.32j,
                                            21.42 - 98.37j], 100.0))
    assert np.allclose(db, [-30.8, -15.0, -4.5], atol=0.05)
