import numpy as np
import pytest

from eorinfer.beam.base import Beam
from eorinfer.design.layouts import grid_layout, line_layout, positions_layout
from eorinfer.design.objective import (
    array_factor,
    build_problem,
    eta2_full,
    fold_quadrant,
    full_pixels,
)
from eorinfer.design.optimise import EtaPenalty
from eorinfer.design.targets import GaussianTarget, ProfileTarget
from eorinfer.errors import ConfigError
from eorinfer.geometry import C_LIGHT_M_S, hemisphere


class GroundDipole(Beam):
    """Horizontal short dipole along x, height h above a perfect ground (test element)."""

    label = "test dipole"

    def __init__(self, height_m=1.0):
        self.h = height_m

    def power(self, freq_mhz, n):
        lam = C_LIGHT_M_S / (np.asarray(freq_mhz)[:, None] * 1e6)
        nz = n[None, :, 2]
        p = (1 - n[None, :, 0] ** 2) * np.sin(2 * np.pi * self.h * nz / lam) ** 2
        return np.where(nz > 0, p, 0.0)


ZEN = np.array([[0.0, 0.0, 1.0]])


def _problem(layout, f=70.0, nside=8, fold=False, elem=None):
    hemi = hemisphere(nside)
    px = fold_quadrant(hemi.n, hemi.domega_sr)[0] if fold else full_pixels(hemi.n,
                                                                            hemi.domega_sr)
    elem = elem or GroundDipole()
    g2 = elem.power(np.array([f]), px.n)[0]
    g2z = elem.power(np.array([f]), ZEN)[0, 0]
    return build_problem(layout, f, px, g2, g2z, GaussianTarget(15.0)(px.n)), px, elem


@pytest.mark.parametrize("layout", [grid_layout(5, 1.5), grid_layout(5, 1.5, symmetric=False),
                                    line_layout(5, 1.5),
                                    positions_layout([0, 1.3, -2.1, 0.4], [0, 0.7, 1.1, -1.9])])
def test_matrix_form_equals_brute_force_station_beam(layout, rng):
    prob, px, elem = _problem(layout)
    theta = rng.normal(0.3, 0.2, layout.n_free)
    w = layout.expand(theta)
    ga = array_factor(layout, w, 70.0, px.n)
    brute = elem.power(np.array([70.0]), px.n)[0] * np.abs(ga) ** 2
    brute /= elem.power(np.array([70.0]), ZEN)[0, 0] * np.sum(w) ** 2
    np.testing.assert_allclose(prob.beam(theta), brute, rtol=1e-10, atol=1e-14)
    # the objective is Eq. fobj on the HEALPix grid
    f = np.sum(4 * np.pi / (12 * 64) * (brute - GaussianTarget(15.0)(px.n)) ** 2)
    np.testing.assert_allclose(prob.objective(theta), f, rtol=1e-10)


def test_matrix_form_matches_simulator_station_beam(rng):
    from eorinfer.beam.station import StationBeam

    layout = grid_layout(5, 1.5)
    prob, px, elem = _problem(layout)
    theta = rng.normal(0.3, 0.2, layout.n_free)
    w = layout.expand(theta)
    sb = StationBeam(elem, layout.x_m, layout.y_m, w[None, :], np.array([70.0]))
    p = sb.power(np.array([70.0]), px.n)[0] / sb.power(np.array([70.0]), ZEN)[0, 0]
    np.testing.assert_allclose(prob.beam(theta), p, rtol=1e-9, atol=1e-14)


def test_symmetric_grid_is_the_cosine_sum_of_eq_array_gain_grid_real(rng):
    layout = grid_layout(5, 1.5)
    prob, px, _ = _problem(layout)
    theta = rng.normal(0.3, 0.2, layout.n_free)
    w = {(int(p), int(q)): wi for p, q, wi in zip(layout.p, layout.q, layout.expand(theta))}
    dl = 1.5 * 70e6 / C_LIGHT_M_S
    ga = np.zeros(len(px.n))
    for p in range(3):
        for q in range(3):
            ga += (w[(p, q)] * (2 - (p == 0)) * np.cos(2 * np.pi * dl * p * px.n[:, 0])
                   * (2 - (q == 0)) * np.cos(2 * np.pi * dl * q * px.n[:, 1]))
    np.testing.assert_allclose(prob.cmat @ theta + prob.c0, ga, rtol=1e-10, atol=1e-12)
    assert prob.smat is None


def test_jacobian_matches_finite_differences(rng):
    for layout in (grid_layout(5, 1.5), grid_layout(3, 1.5, symmetric=False)):
        prob, _, _ = _problem(layout)
        theta = rng.normal(0.3, 0.1, layout.n_free)
        jac = prob.jacobian(theta)
        eps = 1e-6
        for k in range(layout.n_free):
            e = np.zeros(layout.n_free)
            e[k] = eps
            fd = (prob.residuals(theta + e) - prob.residuals(theta - e)) / (2 * eps)
            np.testing.assert_allclose(jac[:, k], fd, rtol=1e-5, atol=1e-8 * np.abs(jac).max())


def test_quadrant_fold_is_exact(rng):
    layout = grid_layout(5, 1.5)
    full, _, _ = _problem(layout, nside=16)
    folded, px, _ = _problem(layout, nside=16, fold=True)
    assert len(px.omega) < len(full.target) / 3.5
    np.testing.assert_allclose(px.omega.sum(), np.sum(full.sqrt_omega**2), rtol=1e-12)
    for _ in range(3):
        theta = rng.normal(0.2, 0.3, layout.n_free)
        np.testing.assert_allclose(folded.objective(theta), full.objective(theta), rtol=1e-10)


def test_scale_invariance_and_zero_for_exact_target(rng):
    """f is invariant to a common weight scale; a reachable target gives f = 0."""
    layout = grid_layout(3, 1.5)
    prob, px, elem = _problem(layout)
    theta = rng.normal(0.3, 0.1, layout.n_free)
    w = layout.expand(theta)
    np.testing.assert_allclose(prob.beam(layout.reduce(2.5 * w)), prob.beam(theta))
    reach = build_problem(layout, 70.0, px, prob.g2, prob.g2z, prob.beam(theta))
    assert reach.objective(theta) < 1e-28


def test_max_dev_db_definition():
    layout = grid_layout(3, 1.5)
    prob, _, _ = _problem(layout)
    theta = np.zeros(layout.n_free)  # a single antenna: P~ = element power
    dev = np.abs(prob.beam(theta) - prob.target)
    outside = prob.zenith_angle_rad >= prob.zenith_angle_rad[prob.target < 0.01].min()
    assert prob.max_dev_db(theta, -20.0) == pytest.approx(10 * np.log10(dev[outside].max()))


def test_eta_full_limits_and_gradient(rng):
    layout = grid_layout(5, 1.5)
    n = layout.n_antennas
    assert eta2_full(layout, np.ones(n)) == pytest.approx(1.0)  # uniform weights, all kept
    one = np.zeros(n)
    one[layout.reference] = 1.0
    assert eta2_full(layout, one) == pytest.approx(1.0 / n)  # only the k = 0 term
    pen = EtaPenalty.from_layout(layout)
    theta = rng.normal(0.4, 0.2, layout.n_free)
    val, grad = pen.value_and_grad(theta)
    assert val == pytest.approx(eta2_full(layout, layout.expand(theta)))
    eps = 1e-6
    fd = [(pen.value_and_grad(theta + eps * e)[0] - pen.value_and_grad(theta - eps * e)[0])
          / (2 * eps) for e in np.eye(layout.n_free)]
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-9)


def test_eta_full_matches_noise_module(rng):
    noise = pytest.importorskip("eorinfer.design.noise")
    layout = grid_layout(7, 1.5)
    w = layout.expand(rng.normal(0.3, 0.3, layout.n_free))
    assert np.sqrt(eta2_full(layout, w)) == pytest.approx(noise.eta_max(layout.p, layout.q, w),
                                                          rel=1e-10)


def test_targets():
    n = np.array([[0, 0, 1.0], [np.sin(0.3), 0, np.cos(0.3)]])
    g = GaussianTarget(15.0)(n)
    np.testing.assert_allclose(g, [1.0, np.exp(-0.5 * (0.3 / np.deg2rad(15)) ** 2)])
    prof = ProfileTarget(np.array([0.0, 90.0]), np.array([2.0, 0.0]))
    np.testing.assert_allclose(prof(n), [1.0, 1 - np.rad2deg(0.3) / 90])
    with pytest.raises(ConfigError, match="theta_b_deg"):
        GaussianTarget(0.0)


def test_eta_penalty_with_kept_set_matches_noise_and_trades_fidelity(rng):
    noise = pytest.importorskip("eorinfer.design.noise")
    pruning = pytest.importorskip("eorinfer.design.pruning")
    from eorinfer.design.optimise import solve_channel

    layout = grid_layout(7, 1.5)
    kept = pruning.prune(layout.p, layout.q, "greedy").kept
    pen = EtaPenalty.from_layout(layout, kept)
    theta = rng.normal(0.3, 0.3, layout.n_free)
    w = layout.expand(theta)
    assert np.sqrt(pen.value_and_grad(theta)[0]) == pytest.approx(
        noise.eta_max(layout.p, layout.q, w, kept), rel=1e-10)
    prob, _, _ = _problem(layout, f=50.0, nside=8, fold=True)
    free = solve_channel(prob)
    tied = solve_channel(prob, eta=pen, eta_penalty=1e-4)
    e_free = np.sqrt(pen.value_and_grad(free.theta)[0])
    e_tied = np.sqrt(pen.value_and_grad(tied.theta)[0])
    assert e_tied < e_free and tied.objective >= free.objective
